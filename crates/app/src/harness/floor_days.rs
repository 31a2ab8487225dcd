//! A path taught once and repeated on the days after, as its floor changes
//! (`groundtrack_sim::floor_change`), through its file as `sim --path` and `run` use it:
//! teaching writes the file, each repeat that learns appends its experiences, the next
//! repeat reads the file back. The eval's per-day tables and the tests run this.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use groundtrack_registry::{ExperienceMode, PathParams, SearchConfig};
use groundtrack_sim::{FloorChange, Scenario, SimConfig};

use crate::files::input_file::Budget;
use crate::files::path_store;
use crate::harness::sim_run::{Course, SimRun, simulate};
use crate::report::trace::Trace;
use crate::report::{Report, Taught};

/// One repeat of the series.
#[derive(Clone, Debug, PartialEq)]
pub struct Repeat {
    /// The floor as found.
    pub change: FloorChange,
    /// The absolute search's parameters (whether it learns among them).
    pub search: SearchConfig,
    /// A name for the tables ("day 3", "wet, search alone").
    pub name: String,
}

/// What one repeat gave.
#[derive(Clone, Debug)]
pub struct Repeated {
    /// Which.
    pub repeat: Repeat,
    /// Its report.
    pub report: Report,
    /// Its course (for the intervals between corrections).
    pub trace: Trace,
    /// The path file's size after it, bytes.
    pub file_bytes: u64,
    /// How long reading the file took before it, ms (0 for the first, taught in its run).
    pub load_ms: f64,
}

/// Teaches `scenario_on(first change)` into `file` (which must not exist) and repeats it
/// `legs` legs on each of `repeats` in turn, each on `scenario_on(its change)`, with
/// `config`'s world; `each` sees each as it ends.
pub fn repeat_days(
    scenario_on: impl Fn(&FloorChange) -> Result<Scenario>,
    config: &SimConfig,
    legs: std::num::NonZeroU32,
    repeats: &[Repeat],
    file: &Path,
    mut each: impl FnMut(&Repeated),
) -> Result<Vec<Repeated>> {
    let cam = &config.camera;
    let params = PathParams::new(cam.width, cam.height, cam.mm_per_px);
    let mut taught: Option<Taught> = None;
    let mut out = Vec::with_capacity(repeats.len());
    for repeat in repeats {
        let mut run = SimRun {
            legs,
            search: repeat.search.clone(),
            course: Course::Kept,
            ..SimRun::new(scenario_on(&repeat.change)?, config.clone())
        };
        let mut load_ms = 0.0;
        match &taught {
            None => run.save_path = Some(file.to_owned()),
            Some(known) => {
                let started = Instant::now();
                let kept = path_store::load_for(file, &params, &mut Budget::default())?;
                load_ms = started.elapsed().as_secs_f64() * 1000.0;
                if repeat.search.experiences == ExperienceMode::Learn {
                    run.learn = Some(kept.learner()?);
                }
                run.path = Some(kept.path);
                run.taught = Some(known.clone());
            }
        }
        let outcome = simulate(run).with_context(|| repeat.name.clone())?;
        if taught.is_none() {
            taught = outcome.taught;
        }
        let file_bytes = std::fs::metadata(file)
            .with_context(|| file.display().to_string())?
            .len();
        let repeated = Repeated {
            repeat: repeat.clone(),
            report: outcome.report,
            trace: outcome.trace.unwrap_or_default(),
            file_bytes,
            load_ms,
        };
        each(&repeated);
        out.push(repeated);
    }
    Ok(out)
}
