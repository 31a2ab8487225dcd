//! `groundtrack track`: the relative search on a directory of frames, written as the
//! `track` CSV of ARCHITECTURE.md (`frame,x_px,y_px,theta_deg,x_mm,y_mm,quality,micros`), so that
//! anyone can run it on frames they recorded and put it beside other trackers.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use groundtrack_tracker::{GrayImage, Lost, Tracker};

use crate::cli::TrackArgs;
use crate::files::frames::{frame_files, load_gray};
use crate::files::output_file::{self, Named, Overwrite, Pending, Unfinished};
use crate::{bounds, console};

/// The CSV header.
pub const HEADER: &str = "frame,x_px,y_px,theta_deg,x_mm,y_mm,quality,micros";

/// `groundtrack track`.
pub fn run(args: &TrackArgs) -> Result<()> {
    bounds::MM_PER_PX.check_named("--mm-per-px", args.mm_per_px)?;
    let files = frame_files(&args.frames)?;
    let overwrite = Overwrite::from_flag(args.overwrite);
    let mut out = match &args.out {
        Some(file) => {
            let mut inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
            inputs.extend(args.flat_field.as_deref());
            output_file::check(
                &[Named {
                    what: "--out",
                    file,
                }],
                &inputs,
                overwrite,
            )?;
            let (out, pending) =
                output_file::create(file, "--out", overwrite, Unfinished::Removed)?;
            Csv::File(BufWriter::new(out), pending)
        }
        None => Csv::Stdout(BufWriter::new(console::Stdout)),
    };
    let flat = match &args.flat_field {
        Some(path) => {
            let flat = load_gray(path)?;
            let what = format!("--flat-field {}", path.display());
            bounds::check_flat_field(&what, flat.as_raw())?;
            Some(flat)
        }
        None => None,
    };
    writeln!(out.writer(), "{HEADER}").with_context(|| out.name())?;
    let mut tracker: Option<Tracker> = None;
    let mut gaps = Gaps::default();
    for (k, path) in files.iter().enumerate() {
        let img = load_gray(path)?;
        let (w, h) = img.dimensions();
        let t = match tracker.as_mut() {
            Some(t) => t,
            None => {
                let mut t = Tracker::new(args.search.tracker_config(w, h))
                    .with_context(|| format!("{}: frame size {w}x{h}", path.display()))?;
                if let Some(f) = &flat {
                    let view =
                        GrayImage::new(f.width(), f.height(), f.width() as usize, f.as_raw())?;
                    t.set_flat_field(&view)
                        .with_context(|| "flat-field image")?;
                }
                tracker.insert(t)
            }
        };
        let view = GrayImage::new(w, h, w as usize, img.as_raw())?;
        let start = Instant::now();
        let step = t
            .process(&view)
            .with_context(|| format!("{}", path.display()))?;
        let micros = start.elapsed().as_micros();
        gaps.frame(k, step.lost, step.carried);
        let p = step.pose;
        writeln!(
            out.writer(),
            "{k},{:.4},{:.4},{:.5},{:.4},{:.4},{:.3},{micros}",
            p.x_px,
            p.y_px,
            p.theta_rad.to_degrees(),
            p.x_px * args.mm_per_px,
            p.y_px * args.mm_per_px,
            step.quality
        )
        .with_context(|| out.name())?;
    }
    out.finish()?;
    gaps.report(files.len());
    Ok(())
}

/// Where the CSV goes.
enum Csv {
    /// Standard output (an error writing it ends the command quietly: `console::Gone`).
    Stdout(BufWriter<console::Stdout>),
    /// `--out`, as its partial file until it is whole.
    File(BufWriter<File>, Pending),
}

impl Csv {
    fn writer(&mut self) -> &mut dyn Write {
        match self {
            Csv::Stdout(w) => w,
            Csv::File(w, _) => w,
        }
    }

    /// What a write error names.
    fn name(&self) -> String {
        match self {
            Csv::Stdout(_) => "writing the CSV to standard output".into(),
            Csv::File(_, pending) => pending.writing(),
        }
    }

    fn finish(self) -> Result<()> {
        let name = self.name();
        match self {
            Csv::Stdout(mut w) => w.flush().context(name),
            Csv::File(w, pending) => {
                let file = w.into_inner().map_err(|e| e.into_error()).context(name)?;
                pending.commit(file)
            }
        }
    }
}

/// Runs of frames on which the tracker measured no motion, for the operator.
#[derive(Default)]
struct Gaps {
    runs: Vec<Gap>,
}

/// One run of lost frames.
struct Gap {
    first: usize,
    last: usize,
    /// Why, each reason once, in the order they came.
    reasons: Vec<Lost>,
    /// Frames whose pose carried on at the last motion.
    carried: usize,
}

/// Gaps told one by one; more are summed up.
const GAPS_TOLD: usize = 10;

impl Gaps {
    fn frame(&mut self, k: usize, lost: Option<Lost>, carried: bool) {
        let Some(reason) = lost else { return };
        match self.runs.last_mut() {
            Some(gap) if gap.last + 1 == k => {
                gap.last = k;
                gap.carried += usize::from(carried);
                if !gap.reasons.contains(&reason) {
                    gap.reasons.push(reason);
                }
            }
            _ => self.runs.push(Gap {
                first: k,
                last: k,
                reasons: vec![reason],
                carried: usize::from(carried),
            }),
        }
    }

    /// On stderr: each gap, what the pose did across it, and the total.
    fn report(&self, frames: usize) {
        for gap in self.runs.iter().take(GAPS_TOLD) {
            let pose = match gap.carried {
                0 => "the pose held".to_string(),
                n if n == gap.last - gap.first + 1 => {
                    "the pose carried on at the last motion".into()
                }
                n => format!("the pose carried on at the last motion for {n}, then held"),
            };
            let why: Vec<String> = gap.reasons.iter().map(|r| format!("{r:?}")).collect();
            tracing::warn!(
                "frames {}-{} lost ({}): {pose}",
                gap.first,
                gap.last,
                why.join(", ")
            );
        }
        if self.runs.len() > GAPS_TOLD {
            tracing::warn!("and {} gaps more", self.runs.len() - GAPS_TOLD);
        }
        let lost: usize = self.runs.iter().map(|g| g.last - g.first + 1).sum();
        if lost > 0 {
            tracing::warn!("tracking was lost on {lost} of {frames} frames");
        }
    }
}
