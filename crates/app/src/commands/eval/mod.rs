//! `groundtrack eval`: the paper's experiments (method.md §7) run again in the simulator — the
//! fundamental test on every floor at both speeds, the carpet test with the four-quadrant
//! rule on and off, the indoor course for 10.5 round trips, the outdoor path repeated the
//! next day, the searches' times on this machine and the memory — written as `report.md`
//! with our figures beside the paper's and PNG figures in the manner of its Figs. 10–13 and
//! 16–18. `--quick` shortens every run (CI runs it); `--readme` rewrites the measured tables
//! of the README and `docs/measured.md` from a full run.

pub mod experiments;
pub mod figures;
pub mod tables;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, Result, bail};
use groundtrack_control::ControlParams;
use groundtrack_registry::{QuadrantRule, SearchConfig};
use groundtrack_sim::Material;
use indicatif::{ProgressBar, ProgressStyle};

use crate::cli::EvalArgs;
use crate::files::output_file::{self, Named, Overwrite, Staged};
use crate::harness::floor_days::Repeated;
use experiments::{Closed, Drive, Following, Plan, SPEEDS_MPS, Steering};
use figures::{BLUE, RED};

/// Everything the experiments measured.
pub struct Evaluation {
    /// Full or quick.
    pub plan: Plan,
    /// The day it ran, `YYYY-MM-DD` (UTC).
    pub date: String,
    /// The processor and its cores.
    pub machine: String,
    /// The fundamental test's drives, floor by floor.
    pub drives: Vec<Drive>,
    /// The carpet test, rule on.
    pub carpet_on: Closed,
    /// The carpet test, rule off.
    pub carpet_off: Closed,
    /// The indoor course.
    pub indoor: Closed,
    /// The outdoor path, the next day.
    pub outdoor: Closed,
    /// Each imperfect vehicle indoors with each law.
    pub following: Vec<Following>,
    /// The outdoor path over days, as its floor changes.
    pub days: Vec<Repeated>,
    /// The process's peak resident memory, when the system says.
    pub peak_rss_mb: Option<f64>,
    /// How long it all took.
    pub wall_s: f64,
}

impl Evaluation {
    /// "Measured by `groundtrack eval …` on DATE".
    pub fn stamp(&self) -> String {
        let command = match self.plan {
            Plan::Full => {
                "groundtrack eval --out docs/eval --readme README.md --readme docs/measured.md \
                 --overwrite"
            }
            Plan::Quick => "groundtrack eval --quick --out DIR",
        };
        format!("Measured by `{command}` on {}", self.date)
    }
}

/// The figures' files, in the order [`draw_figures`] draws them.
const FIGURES: [&str; 8] = [
    "fig10_indoor_registered.png",
    "fig11_indoor_trajectories.png",
    "fig12_indoor_deviation.png",
    "fig13_indoor_localization_error.png",
    "carpet_true_deviation.png",
    "fig16_outdoor_trajectories.png",
    "fig17_outdoor_deviation.png",
    "fig18_outdoor_intervals.png",
];

/// A README to rewrite can be at most this big.
const README_LIMIT: u64 = 4 << 20;

/// The README's tables, by marker name.
const README_TABLES: [&str; 5] = [
    "fundamental",
    "teach-and-repeat",
    "vehicles",
    "floor-days",
    "processing",
];

/// Runs the experiments and writes the report, its figures and (when asked) the README.
pub fn run(args: &EvalArgs) -> Result<()> {
    let plan = if args.quick { Plan::Quick } else { Plan::Full };
    // A README that cannot be rewritten is found out before the minutes of running.
    marked_tables(&args.readme)?;
    // The report's files are looked at before the minutes of running, too.
    let overwrite = Overwrite::from_flag(args.overwrite);
    let report = args.out.join("report.md");
    let files: Vec<_> = FIGURES.iter().map(|f| args.out.join(f)).collect();
    let mut outputs = vec![Named {
        what: "--out",
        file: &report,
    }];
    outputs.extend(files.iter().map(|file| Named {
        what: "--out",
        file,
    }));
    if std::fs::metadata(&args.out).is_ok() {
        output_file::check(&outputs, &[], overwrite)?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("--out {}: cannot make the directory", args.out.display()))?;
    let e = evaluate(plan)?;
    // The report and its figures are one result: all written, or none replaced.
    let mut staged = Staged::default();
    let figures = draw_figures(&e, &args.out, &mut staged, overwrite)?;
    let text = tables::report(&e, &figures);
    staged.write(&report, "--out", overwrite, text.as_bytes())?;
    let stamp = format!("{} ({}):", e.stamp(), e.machine);
    let tables = [
        ("fundamental", tables::fundamental(&e)),
        ("teach-and-repeat", tables::teach_and_repeat(&e)),
        ("vehicles", tables::vehicles(&e)),
        ("floor-days", tables::days(&e)),
        ("processing", tables::processing(&e)),
    ]
    .map(|(name, t)| (name, format!("{stamp}\n\n{}", t.markdown())));
    for (readme, marked) in marked_tables(&args.readme)? {
        let blocks: Vec<_> = tables
            .iter()
            .filter(|(name, _)| marked.contains(name))
            .cloned()
            .collect();
        let text = replace_tables(&read_readme(readme)?, &blocks, readme)?;
        // Its own tables rewritten in place is what `--readme` asks for.
        staged.write(readme, "--readme", Overwrite::Replace, text.as_bytes())?;
    }
    staged.commit()?;
    outln!("{}", report.display());
    for readme in &args.readme {
        outln!("{}", readme.display());
    }
    Ok(())
}

/// The tables each of `readmes` marks, checked: every file marks one at least, and every
/// table is marked in one file exactly.
fn marked_tables(readmes: &[PathBuf]) -> Result<Vec<(&Path, Vec<&'static str>)>> {
    let mut marked = Vec::new();
    for readme in readmes {
        let text = read_readme(readme)?;
        let names: Vec<&str> = README_TABLES
            .into_iter()
            .filter(|name| text.contains(&format!("<!-- eval:{name} -->")))
            .collect();
        if names.is_empty() {
            bail!(
                "--readme {}: no `<!-- eval:NAME -->` marker (NAME one of {})",
                readme.display(),
                README_TABLES.join(", ")
            );
        }
        let blank: Vec<_> = names.iter().map(|n| (*n, String::new())).collect();
        replace_tables(&text, &blank, readme)?;
        marked.push((readme.as_path(), names));
    }
    if !readmes.is_empty() {
        for name in README_TABLES {
            let count = marked.iter().filter(|(_, n)| n.contains(&name)).count();
            if count != 1 {
                bail!(
                    "--readme: the table `<!-- eval:{name} -->` is marked in {count} of the files, not one"
                );
            }
        }
    }
    Ok(marked)
}

/// One experiment of the plan, with its weight on the progress bar (simulated seconds).
enum Step {
    Drives,
    Carpet(QuadrantRule),
    Indoor,
    Outdoor,
    Vehicles,
    Days,
}

impl Step {
    fn name(&self, plan: Plan) -> String {
        match self {
            Step::Drives => format!("the fundamental test, {} m on each floor", plan.drive_m()),
            Step::Carpet(rule) => format!("the carpet test, quadrant rule {}", rule.name()),
            Step::Indoor => format!("indoor, {} legs", plan.indoor_legs()),
            Step::Outdoor => {
                let (periods, legs) = plan.outdoor();
                format!("outdoor, {:.0} m, {legs} legs", periods as f64 * 30.4)
            }
            Step::Vehicles => format!(
                "{} vehicles indoor, {} legs with each law",
                plan.vehicles(),
                plan.indoor_legs()
            ),
            Step::Days => {
                let (periods, repeats) = plan.days();
                format!(
                    "outdoor, {:.0} m, {} repeats over days",
                    periods as f64 * 30.4,
                    repeats.len()
                )
            }
        }
    }

    /// Simulated seconds (0.26 m/s teaching and repeating), to weigh the bar.
    fn weight(&self, plan: Plan) -> u64 {
        let cruise = |metres: f64| (metres / 0.26) as u64;
        match self {
            Step::Drives => {
                let per_steering: u64 = SPEEDS_MPS.iter().map(|&v| drive_weight(plan, v)).sum();
                per_steering * (Material::ALL.len() * Steering::BOTH.len()) as u64
            }
            Step::Carpet(_) => cruise(20.0),
            Step::Indoor => cruise(13.4 * f64::from(1 + plan.indoor_legs())),
            Step::Outdoor => {
                let (periods, legs) = plan.outdoor();
                cruise(periods as f64 * 30.4 * f64::from(1 + legs))
            }
            Step::Vehicles => {
                // Vehicle 1 with the curve law is the indoor run.
                let runs = (2 * plan.vehicles() - 1) as f64;
                cruise(runs * 13.4 * f64::from(1 + plan.indoor_legs()))
            }
            Step::Days => {
                let (periods, repeats) = plan.days();
                cruise(periods as f64 * 30.4 * (1 + repeats.len()) as f64)
            }
        }
    }
}

/// One drive of the fundamental test on the progress bar: it renders and tracks every frame
/// on one core, about half as fast as a pipeline's simulated second goes.
fn drive_weight(plan: Plan, speed_mps: f64) -> u64 {
    (plan.drive_m() / speed_mps / 2.0) as u64
}

/// Runs every experiment of `plan` with a progress bar on stderr.
pub fn evaluate(plan: Plan) -> Result<Evaluation> {
    let started = Instant::now();
    let steps = [
        Step::Drives,
        Step::Carpet(SearchConfig::default().quadrant_rule),
        Step::Carpet(QuadrantRule::Off),
        Step::Indoor,
        Step::Outdoor,
        Step::Vehicles,
        Step::Days,
    ];
    let bar = ProgressBar::new(steps.iter().map(|s| s.weight(plan)).sum());
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {elapsed_precise} [{bar:30}] {percent:>3}% left {eta} — {msg}",
        )
        .map_err(|e| anyhow::anyhow!("the progress bar's template: {e}"))?
        .progress_chars("=> "),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let mut drives = Vec::new();
    let mut closed = Vec::new();
    let mut following = Vec::new();
    let mut days = Vec::new();
    let mut indoor_report = None;
    for step in &steps {
        bar.set_message(step.name(plan));
        match step {
            Step::Drives => drives = fundamental_test(plan, &bar)?,
            Step::Carpet(rule) => closed.push(experiments::carpet(*rule)?),
            Step::Indoor => {
                let indoor = experiments::indoor(plan.indoor_legs())?;
                indoor_report = Some(indoor.report.clone());
                closed.push(indoor);
            }
            Step::Outdoor => {
                let (periods, legs) = plan.outdoor();
                closed.push(experiments::outdoor(periods, legs)?);
            }
            Step::Days => {
                let (periods, repeats) = plan.days();
                days = experiments::days(periods, &repeats)?;
            }
            Step::Vehicles => {
                for seed in 1..=plan.vehicles() {
                    for law in experiments::laws() {
                        following.push(match &indoor_report {
                            // Vehicle 1 with the curve law is the indoor run, already done.
                            Some(report) if seed == 1 && law == ControlParams::default().law => {
                                Following {
                                    vehicle: 1,
                                    law: law.name(),
                                    report: report.clone(),
                                }
                            }
                            _ => experiments::following(seed, &law, plan.indoor_legs())?,
                        });
                    }
                }
            }
        }
        if !matches!(step, Step::Drives) {
            bar.inc(step.weight(plan));
        }
    }
    bar.finish_and_clear();
    let [carpet_on, carpet_off, indoor, outdoor]: [Closed; 4] = closed
        .try_into()
        .map_err(|_| anyhow::anyhow!("an experiment went missing"))?;
    Ok(Evaluation {
        plan,
        date: today(),
        machine: machine(),
        drives,
        carpet_on,
        carpet_off,
        indoor,
        outdoor,
        following,
        days,
        peak_rss_mb: peak_rss_mb(),
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// The fundamental test's drives, every floor, both steerings and speeds, on two threads
/// (each drive is one thread's work: rendering and tracking every frame).
fn fundamental_test(plan: Plan, bar: &ProgressBar) -> Result<Vec<Drive>> {
    // One thread a floor at a time: its tile made once, its four drives in turn.
    let next = AtomicUsize::new(0);
    let floor_drives = || -> Result<Vec<(usize, Drive)>> {
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            let Some(&material) = Material::ALL.get(i) else {
                return Ok(done);
            };
            let floor = experiments::floor_of(material)?;
            for (k, steering) in Steering::BOTH.into_iter().enumerate() {
                for (j, speed) in SPEEDS_MPS.into_iter().enumerate() {
                    let d = experiments::fundamental(
                        material,
                        &floor,
                        steering,
                        speed,
                        plan.drive_m(),
                    )?;
                    bar.inc(drive_weight(plan, speed));
                    done.push((i * 4 + k * 2 + j, d));
                }
            }
        }
    };
    let results = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..2).map(|_| scope.spawn(floor_drives)).collect();
        workers
            .into_iter()
            .map(|w| {
                w.join()
                    .unwrap_or_else(|_| bail!("a drive's thread panicked"))
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let mut all: Vec<(usize, Drive)> = results.into_iter().flatten().collect();
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, d)| d).collect())
}

/// Draws every figure of `e` into `dir`, staged in `outputs`; their files and captions.
fn draw_figures(
    e: &Evaluation,
    dir: &Path,
    outputs: &mut Staged,
    overwrite: Overwrite,
) -> Result<Vec<(String, String)>> {
    let legs = e.indoor.report.repeat.legs;
    let indoor = &e.indoor.trace;
    let outdoor = &e.outdoor.trace;
    let gaps = figures::correction_gaps(outdoor);
    let list = [
        (
            format!("Fig. 10: the {} points registered teaching the indoor course", indoor.registered.len()),
            figures::registered(indoor, "Points registered as the recording path (indoor)"),
        ),
        (
            format!("Fig. 11: the estimated trajectory over {legs} legs, with and without the correction"),
            figures::trajectories(indoor, "Estimated trajectory, with (red) and without (blue) correction"),
        ),
        (
            "Fig. 12: the deviation from the path before each absolute search, indoor".into(),
            figures::deviation(indoor, "Deviation in position, indoor"),
        ),
        (
            "Fig. 13: the localization error each absolute search found, indoor".into(),
            figures::found(indoor, "Position error of localization found by the absolute search"),
        ),
        (
            "The carpet test: the true deviation across the tile with the quadrant rule on (three-nearby) and off".into(),
            figures::true_deviation(
                &[("rule on", RED, &e.carpet_on.trace), ("rule off", BLUE, &e.carpet_off.trace)],
                "Carpet tile over the path (x 5.0 to 5.5 m)",
            ),
        ),
        (
            "Fig. 16: the estimated trajectories of the outdoor path, recording and repeating".into(),
            figures::stages(outdoor, "Estimated trajectories, outdoor"),
        ),
        (
            "Fig. 17: the deviation before each absolute search, outdoor the next day".into(),
            figures::deviation(outdoor, "Deviation in position, outdoor"),
        ),
        (
            format!(
                "Fig. 18: the interval between corrections, outdoor: mean {:.3} m, max {:.2} m (images registered every 0.05 m)",
                gaps.mean, gaps.max
            ),
            figures::intervals(outdoor, "Interval between corrections, outdoor"),
        ),
    ];
    FIGURES
        .into_iter()
        .zip(list)
        .map(|(file, (caption, chart))| {
            Ok((
                figures::save(&chart, dir, file, outputs, overwrite)?,
                caption,
            ))
        })
        .collect()
}

fn read_readme(file: &Path) -> Result<String> {
    crate::files::input_file::read_text(file, README_LIMIT, "--readme")
}

/// `text` with each `<!-- eval:NAME -->` … `<!-- /eval -->` block's inside replaced.
fn replace_tables(text: &str, blocks: &[(&str, String)], file: &Path) -> Result<String> {
    let mut out = text.to_string();
    for (name, content) in blocks {
        let open = format!("<!-- eval:{name} -->");
        let Some(start) = out.find(&open).map(|i| i + open.len()) else {
            bail!("--readme {}: no `{open}` marker", file.display());
        };
        let Some(len) = out[start..].find("<!-- /eval -->") else {
            bail!(
                "--readme {}: `{open}` is not closed by `<!-- /eval -->`",
                file.display()
            );
        };
        out.replace_range(start..start + len, &format!("\n{content}"));
    }
    Ok(out)
}

/// Today's date in UTC, `YYYY-MM-DD`.
fn today() -> String {
    let stamp = humantime::format_rfc3339_seconds(SystemTime::now()).to_string();
    stamp.split('T').next().unwrap_or_default().to_string()
}

/// "MODEL, N cores" from /proc/cpuinfo, or the core count alone.
fn machine() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines()
            .find(|l| l.starts_with("model name"))
            .and_then(|l| l.split(':').nth(1))
            .map(|m| m.trim().to_string())
    });
    match model {
        Some(m) => format!("{m}, {cores} cores"),
        None => format!("{cores} cores"),
    }
}

/// The process's peak resident memory (VmHWM), MB.
fn peak_rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1000.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn today_is_a_date() {
        let d = today();
        let parts: Vec<&str> = d.split('-').collect();
        assert_eq!(
            parts.iter().map(|p| p.len()).collect::<Vec<_>>(),
            [4, 2, 2],
            "{d}"
        );
        assert!(parts.iter().all(|p| p.parse::<u32>().is_ok()), "{d}");
    }

    #[test]
    fn every_table_is_marked_in_one_readme_exactly() {
        let dir = std::env::temp_dir().join(format!("groundtrack-readmes-{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let file = |name: &str, tables: &[&str]| {
            let text: String = tables
                .iter()
                .map(|t| format!("<!-- eval:{t} -->\nold\n<!-- /eval -->\n"))
                .collect();
            let path = dir.join(name);
            std::fs::write(&path, text).unwrap_or_default();
            path
        };
        let readme = file("README.md", &["teach-and-repeat"]);
        let measured = file(
            "measured.md",
            &["fundamental", "vehicles", "floor-days", "processing"],
        );
        let both = [readme.clone(), measured.clone()];
        let marked = marked_tables(&both).expect("one file each");
        assert_eq!(marked[0].1, ["teach-and-repeat"]);
        assert_eq!(
            marked[1].1,
            ["fundamental", "vehicles", "floor-days", "processing"]
        );
        let alone = marked_tables(std::slice::from_ref(&readme)).expect_err("two tables unmarked");
        assert!(alone.to_string().contains("eval:fundamental"), "{alone}");
        let twice = marked_tables(&[readme.clone(), measured, readme]).expect_err("twice");
        assert!(twice.to_string().contains("in 2 of the files"), "{twice}");
        let none = file("none.md", &[]);
        let err = marked_tables(&[none]).expect_err("no marker");
        assert!(
            err.to_string()
                .contains("none.md: no `<!-- eval:NAME -->` marker"),
            "{err}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn readme_blocks_are_replaced_and_markers_kept() {
        let text = "a\n<!-- eval:x -->\nold\n<!-- /eval -->\nb\n";
        let out = replace_tables(text, &[("x", "new\n".into())], Path::new("R")).unwrap();
        assert_eq!(out, "a\n<!-- eval:x -->\nnew\n<!-- /eval -->\nb\n");
        let missing = replace_tables(text, &[("y", String::new())], Path::new("R"));
        assert!(missing.unwrap_err().to_string().contains("eval:y"));
    }
}
