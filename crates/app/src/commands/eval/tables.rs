//! The evaluation's tables, our figures beside the paper's, as Markdown: the same tables go
//! into `report.md` and, between markers, into the README (`eval --readme`), so that no
//! figure there is copied by hand.

use std::fmt::Write as _;

use super::Evaluation;
use super::experiments::{Closed, SPEEDS_MPS, Steering};
use crate::stats::MeanMax;

/// A Markdown table.
#[derive(Clone, Debug, Default)]
pub struct Table {
    /// The header's cells.
    pub header: Vec<String>,
    /// Each row's cells, as many as the header's.
    pub rows: Vec<Vec<String>>,
}

impl Table {
    fn new(header: &[&str]) -> Table {
        Table {
            header: header.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// As Markdown, one line a row, ending in a newline.
    pub fn markdown(&self) -> String {
        let line = |cells: &[String]| format!("| {} |\n", cells.join(" | "));
        let mut out = line(&self.header);
        out += &line(&vec!["---".to_string(); self.header.len()]);
        for r in &self.rows {
            out += &line(r);
        }
        out
    }
}

/// "mean / max" to two decimals.
fn mean_max(m: Option<MeanMax>, unit: &str) -> String {
    match m {
        Some(m) => format!("{:.2} / {:.2} {unit}", m.mean, m.max),
        None => "–".into(),
    }
}

/// The fundamental test: distance error and heading drift on every floor, both ways of
/// steering at both speeds, with the paper's wood-grain figure.
pub fn fundamental(e: &Evaluation) -> Table {
    let mut header = vec!["floor".to_string()];
    for steering in Steering::BOTH {
        for speed in SPEEDS_MPS {
            header.push(format!("{} {speed} m/s", steering.name()));
        }
    }
    let mut t = Table {
        header,
        rows: Vec::new(),
    };
    let mut floors: Vec<_> = e.drives.iter().map(|d| d.material).collect();
    floors.dedup();
    for material in floors {
        let mut cells = vec![material.name().to_string()];
        for steering in Steering::BOTH {
            for speed in SPEEDS_MPS {
                let cell = e
                    .drives
                    .iter()
                    .find(|d| {
                        d.material == material && d.steering == steering && d.speed_mps == speed
                    })
                    .map_or("–".into(), |d| {
                        let o = &d.odometry;
                        let lost = match o.lost_frames {
                            0 => String::new(),
                            n => format!(" ({n} lost)"),
                        };
                        format!(
                            "{:.2} % / {:.2} °/m{lost}",
                            o.length_error_pct, o.heading_drift_deg_per_m
                        )
                    });
                cells.push(cell);
            }
        }
        t.row(cells);
    }
    let mut paper = vec![
        "paper, wood grain".to_string(),
        "0.99 % / 0.44 °/m".to_string(),
    ];
    paper.resize(t.header.len(), "".to_string());
    t.row(paper);
    t
}

/// One teach-and-repeat run as a row.
fn closed_row(name: String, c: &Closed) -> Vec<String> {
    let r = &c.report;
    let a = &r.absolute_search;
    let outcome = match &r.stopped {
        Some(why) => format!("stopped: {why}"),
        None => format!("{} of {}", r.repeat.completed_legs, r.repeat.legs),
    };
    vec![
        name,
        outcome,
        mean_max(r.repeat.deviation_mm, "mm"),
        mean_max(r.repeat.heading_deviation_deg, "°"),
        mean_max(Some(r.repeat.localization_error_mm), "mm"),
        format!("{} / {} / {}", a.accepted, a.rejected, a.false_accepted),
        r.repeat.gate_collisions.to_string(),
    ]
}

/// The closed-loop runs beside the paper's: carpet, indoor, outdoor.
pub fn teach_and_repeat(e: &Evaluation) -> Table {
    let mut t = Table::new(&[
        "run",
        "legs driven",
        "deviation mean / max",
        "heading mean / max",
        "correction found mean / max",
        "searches accepted / rejected / wrongly",
        "poles touched",
    ]);
    let blank = |cells: &[&str]| cells.iter().map(|c| c.to_string()).collect::<Vec<_>>();
    let legs = e.plan.indoor_legs();
    t.row(closed_row(
        format!(
            "indoor, {} round trips ({legs} legs)",
            f64::from(legs) / 2.0
        ),
        &e.indoor,
    ));
    t.row(blank(&[
        "paper, indoor, 10.5 round trips",
        "21 of 21",
        "4.4 / 20.3 mm",
        "0.69 / 3.1 °",
        "0.63 / 4.6 mm",
        "",
        "0",
    ]));
    let (periods, _) = e.plan.outdoor();
    let length = periods as f64 * 30.4;
    t.row(closed_row(
        format!("outdoor, {length:.0} m, the next day: duller light, leaves, dirt"),
        &e.outdoor,
    ));
    t.row(blank(&[
        "paper, outdoor, 243 m, the next day",
        "2 of 2",
        "4.1 / 25 mm",
        "0.49 / 3.2 °",
        "",
        "8.5 % rejected",
        "",
    ]));
    t.row(closed_row(
        "carpet tile laid after teaching, rule on".into(),
        &e.carpet_on,
    ));
    t.row(closed_row("carpet, rule off".into(), &e.carpet_off));
    t.row(blank(&[
        "paper, carpet",
        "",
        "rule on: stayed on the path; off: left it",
        "",
        "",
        "",
        "",
    ]));
    t
}

/// Both steering laws on each imperfect vehicle, indoors, forward and reverse legs apart.
pub fn vehicles(e: &Evaluation) -> Table {
    let mut t = Table::new(&[
        "vehicle",
        "law",
        "legs driven",
        "forward: deviation mean / max",
        "reverse: deviation mean / max",
        "heading mean / max",
        "searches accepted / rejected / wrongly",
    ]);
    for f in &e.following {
        let r = &f.report;
        let a = &r.absolute_search;
        let outcome = match &r.stopped {
            Some(why) => format!("stopped: {why}"),
            None => format!("{} of {}", r.repeat.completed_legs, r.repeat.legs),
        };
        t.row(vec![
            f.vehicle.to_string(),
            f.law.to_string(),
            outcome,
            mean_max(r.repeat.deviation_forward_mm, "mm"),
            mean_max(r.repeat.deviation_reverse_mm, "mm"),
            mean_max(r.repeat.heading_deviation_deg, "°"),
            format!("{} / {} / {}", a.accepted, a.rejected, a.false_accepted),
        ]);
    }
    t.row(
        [
            "the paper's",
            "paper",
            "21 of 21",
            "4.4 / 20.3 mm (both ways)",
            "",
            "0.69 / 3.1 °",
            "",
        ]
        .map(String::from)
        .to_vec(),
    );
    t
}

/// The outdoor path over days as its floor changes: each repeat's searches, deviation,
/// corrections' intervals, search time and path file.
pub fn days(e: &Evaluation) -> Table {
    let mut t = Table::new(&[
        "repeat (one leg)",
        "searches rejected / wrongly",
        "of experiences / kept",
        "deviation mean / max",
        "interval between corrections mean / max",
        "search mean / p99",
        "path file, read in",
    ]);
    for d in &e.days {
        let r = &d.report;
        let a = &r.absolute_search;
        let gaps = super::figures::correction_gaps(&d.trace);
        let share = 100.0 * a.rejected as f64 / a.attempted.max(1) as f64;
        let name = match &r.stopped {
            Some(why) => format!("{} (stopped: {why})", d.repeat.name),
            None => d.repeat.name.clone(),
        };
        t.row(vec![
            name,
            format!("{} ({share:.2} %) / {}", a.rejected, a.false_accepted),
            format!("{} / {}", a.accepted_experience, a.experiences_kept),
            mean_max(r.repeat.deviation_mm, "mm"),
            format!("{:.3} / {:.2} m", gaps.mean, gaps.max),
            format!("{:.2} / {:.2} ms", a.ms.mean, a.ms.p99),
            format!("{:.1} MB, {:.0} ms", d.file_bytes as f64 / 1e6, d.load_ms),
        ]);
    }
    t
}

/// The searches' times on this machine beside the paper's laptop, and the memory.
pub fn processing(e: &Evaluation) -> Table {
    let mut t = Table::new(&[
        "what",
        "groundtrack (mean / p99 / max)",
        "paper (mean / max)",
    ]);
    let r = &e.outdoor.report;
    let ms =
        |m: crate::stats::MeanP99Max| format!("{:.2} / {:.2} / {:.2} ms", m.mean, m.p99, m.max);
    t.row(vec![
        "relative search, a frame (outdoor run)".into(),
        ms(r.relative_search.ms),
        "3.5 / 6.3 ms".into(),
    ]);
    t.row(vec![
        "absolute search, a registered image (outdoor run)".into(),
        ms(r.absolute_search.ms),
        "196 / 360 ms".into(),
    ]);
    let images = r.teach.images;
    let bytes = r.teach.bytes_per_image;
    t.row(vec![
        format!("memory of the registered images ({images} images)"),
        format!(
            "{bytes} B an image, {:.2} MB",
            (images * bytes) as f64 / 1e6
        ),
        "1960 B an image; 4868 images, 9.54 MB".into(),
    ]);
    if let Some(mb) = e.peak_rss_mb {
        t.row(vec![
            "the evaluation's peak resident memory".into(),
            format!("{mb:.0} MB"),
            "".into(),
        ]);
    }
    t
}

/// The report: what ran, the tables, the figures.
pub fn report(e: &Evaluation, figures: &[(String, String)]) -> String {
    let mut md = String::new();
    let plan = match e.plan {
        super::experiments::Plan::Full => "the full plan",
        super::experiments::Plan::Quick => "the quick plan (every run shortened)",
    };
    let _ = writeln!(md, "# groundtrack: the paper's experiments in simulation\n");
    let _ = writeln!(
        md,
        "{}, {plan}, on {}; {:.0} s. Nagai and Watanabe's figures beside ours.\n",
        e.stamp(),
        e.machine,
        e.wall_s
    );
    let _ = writeln!(
        md,
        "## Fundamental test: odometry alone over {} m (distance error / heading drift)\n",
        e.plan.drive_m()
    );
    md += &fundamental(e).markdown();
    let _ = writeln!(md, "\n## Teach and repeat\n");
    md += &teach_and_repeat(e).markdown();
    let _ = writeln!(
        md,
        "\n## Path following: both laws on imperfect vehicles, indoor, {} legs\n",
        e.plan.indoor_legs()
    );
    md += &vehicles(e).markdown();
    let (periods, _) = e.plan.days();
    let _ = writeln!(
        md,
        "\n## Floors that change: the outdoor path ({:.0} m) over days\n",
        periods as f64 * 30.4
    );
    md += &days(e).markdown();
    let _ = writeln!(md, "\n## Processing time and memory\n");
    md += &processing(e).markdown();
    let _ = writeln!(md, "\n## Figures\n");
    for (file, caption) in figures {
        let _ = writeln!(md, "![{caption}]({file})\n\n*{caption}*\n");
    }
    md
}
