//! The report's figures, drawn with plotters into PNG files in the manner of the paper's:
//! the registered points (Fig. 10), the trajectories with and without correction (Fig. 11),
//! the deviation before each absolute search along each leg (Figs. 12 and 17), the
//! localization error found (Fig. 13), the outdoor trajectories (Fig. 16) and the interval
//! between corrections (Fig. 18). Text is drawn with a font compiled in (egui's Ubuntu
//! Light), so no system font library is needed.

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, Result, anyhow};
use groundtrack_control::{Direction, Pose2};
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::files::output_file::{Overwrite, Staged};
use crate::report::trace::{Stage, Trace};
use crate::stats::{MeanMax, Stats};

/// Every figure's size in pixels.
pub const SIZE: (u32, u32) = (960, 640);

/// The font plotters draws text with.
const FONT: &str = "sans-serif";

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A line through the points in order.
    Line,
    /// A dot at each point.
    Dots,
}

/// One series of a chart.
pub struct Series {
    /// Its name in the legend.
    pub name: String,
    /// Its colour.
    pub color: RGBColor,
    /// Line or dots.
    pub mark: Mark,
    /// The points (x, y) in the chart's units.
    pub points: Vec<(f64, f64)>,
}

/// A chart: title, axes, series.
pub struct Chart {
    /// Above the plot.
    pub title: String,
    /// The x axis' label.
    pub x_label: String,
    /// The y axis' label.
    pub y_label: String,
    /// Whether a metre on x is as long as one on y (a map).
    pub aspect: Aspect,
    /// What is drawn.
    pub series: Vec<Series>,
}

/// How the axes are scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aspect {
    /// Each axis fits its data.
    Free,
    /// One unit is as long on both axes (a map).
    Equal,
}

/// The paper's colours: red with the correction, blue without, grey the taught path.
pub const RED: RGBColor = RGBColor(220, 30, 30);
/// See [`RED`].
pub const BLUE: RGBColor = RGBColor(30, 80, 220);
/// See [`RED`].
pub const GREY: RGBColor = RGBColor(150, 150, 150);
/// A fourth colour (the reverse legs, the rule off).
pub const GREEN: RGBColor = RGBColor(20, 150, 60);

/// Draws `chart` as the PNG file `file`, [`SIZE`] pixels, staged in `outputs` (replacing a
/// file there only with [`Overwrite::Replace`]).
pub fn draw(chart: &Chart, file: &Path, outputs: &mut Staged, overwrite: Overwrite) -> Result<()> {
    let mut rgb = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    draw_into(chart, file, &mut rgb)?;
    let color = image::ColorType::Rgb8;
    outputs.write_png(file, "figure", overwrite, SIZE, color, &rgb)
}

/// Draws `chart` into `rgb`, [`SIZE`] pixels of 8-bit RGB; `file` names it in errors.
fn draw_into(chart: &Chart, file: &Path, rgb: &mut [u8]) -> Result<()> {
    register_font()?;
    let name = file.display().to_string();
    let backend = BitMapBackend::with_buffer(rgb, SIZE);
    let root = backend.into_drawing_area();
    let fail = |e: &dyn std::fmt::Display| anyhow!("figure {name}: {e}");
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let (x, y) = ranges(chart);
    let mut ctx = ChartBuilder::on(&root)
        .caption(&chart.title, (FONT, 24))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(|e| fail(&e))?;
    ctx.configure_mesh()
        .x_desc(&chart.x_label)
        .y_desc(&chart.y_label)
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| fail(&e))?;
    for s in &chart.series {
        let color = s.color;
        let legend = move |(x, y): (i32, i32)| PathElement::new([(x, y), (x + 18, y)], color);
        match s.mark {
            Mark::Line => ctx
                .draw_series(LineSeries::new(
                    s.points.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| fail(&e))?
                .label(&s.name)
                .legend(legend),
            Mark::Dots => ctx
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 2, color.filled())))
                .map_err(|e| fail(&e))?
                .label(&s.name)
                .legend(legend),
        };
    }
    ctx.configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 15))
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

/// Registers the compiled-in font once for the process.
fn register_font() -> Result<()> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .map_err(|_| anyhow!("the figures' font could not be read"));
    });
    result
}

/// The axes' ranges: every point with a margin, a flat series given some height, and for a
/// map the shorter side widened so that a unit is as long on both.
fn ranges(chart: &Chart) -> ((f64, f64), (f64, f64)) {
    let points = chart.series.iter().flat_map(|s| s.points.iter());
    let finite = points.filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x, mut y) = (
        (f64::INFINITY, f64::NEG_INFINITY),
        (f64::INFINITY, f64::NEG_INFINITY),
    );
    for &(px, py) in finite {
        x = (x.0.min(px), x.1.max(px));
        y = (y.0.min(py), y.1.max(py));
    }
    let widen = |(lo, hi): (f64, f64)| {
        if !(lo.is_finite() && hi.is_finite()) {
            return (0.0, 1.0);
        }
        let pad = ((hi - lo) * 0.05).max(1e-3);
        (lo - pad, hi + pad)
    };
    let (mut x, mut y) = (widen(x), widen(y));
    if chart.aspect == Aspect::Equal {
        // The plot area is about 860 × 540 px.
        let per_px = ((x.1 - x.0) / 860.0).max((y.1 - y.0) / 540.0);
        let grow = |(lo, hi): (f64, f64), px: f64| {
            let mid = (lo + hi) / 2.0;
            (mid - per_px * px / 2.0, mid + per_px * px / 2.0)
        };
        (x, y) = (grow(x, 860.0), grow(y, 540.0));
    }
    (x, y)
}

fn xy(p: &Pose2) -> (f64, f64) {
    (p.x_m, p.y_m)
}

fn series(name: &str, color: RGBColor, mark: Mark, points: Vec<(f64, f64)>) -> Series {
    Series {
        name: name.into(),
        color,
        mark,
        points,
    }
}

/// A map: x and y in metres, to the same scale.
fn map(title: &str, series: Vec<Series>) -> Chart {
    Chart {
        title: title.into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        aspect: Aspect::Equal,
        series,
    }
}

/// Fig. 10: where the images were registered, as estimated (and truly).
pub fn registered(trace: &Trace, title: &str) -> Chart {
    let estimated = trace.registered.iter().map(|r| xy(&r.0)).collect();
    let truth = trace
        .registered
        .iter()
        .filter_map(|r| r.1.as_ref().map(xy))
        .collect();
    map(
        title,
        vec![
            series("registered, truly", GREY, Mark::Dots, truth),
            series("registered, as estimated", RED, Mark::Dots, estimated),
        ],
    )
}

/// Fig. 11: the repeat's estimated trajectory with the corrections and without them (the
/// odometry alone), beside the taught path.
pub fn trajectories(trace: &Trace, title: &str) -> Chart {
    let repeating = || {
        trace
            .frames
            .iter()
            .filter(|f| matches!(f.stage, Stage::Leg(..)))
            .step_by(4)
    };
    let taught = trace.registered.iter().map(|r| xy(&r.0)).collect();
    map(
        title,
        vec![
            series("taught path", GREY, Mark::Line, taught),
            series(
                "without correction",
                BLUE,
                Mark::Line,
                repeating().map(|f| xy(&f.uncorrected)).collect(),
            ),
            series(
                "with correction",
                RED,
                Mark::Line,
                repeating().map(|f| xy(&f.estimate)).collect(),
            ),
        ],
    )
}

/// Fig. 16: the trajectories estimated while teaching and on the forward and reverse legs.
pub fn stages(trace: &Trace, title: &str) -> Chart {
    let of = |want: fn(&Stage) -> bool| -> Vec<(f64, f64)> {
        trace
            .frames
            .iter()
            .filter(|f| want(&f.stage))
            .step_by(8)
            .map(|f| xy(&f.estimate))
            .collect()
    };
    map(
        title,
        vec![
            series("recording", GREY, Mark::Line, of(|s| *s == Stage::Teaching)),
            series(
                "forward",
                RED,
                Mark::Line,
                of(|s| matches!(s, Stage::Leg(_, Direction::Forward))),
            ),
            series(
                "reverse",
                BLUE,
                Mark::Line,
                of(|s| matches!(s, Stage::Leg(_, Direction::Reverse))),
            ),
        ],
    )
}

/// The distance along its leg of each search, metres, from the leg's first search.
fn along_leg(trace: &Trace) -> Vec<f64> {
    let mut start: Option<((u32, Direction), f64)> = None;
    trace
        .searches
        .iter()
        .map(|s| {
            let d = s.distance_m.unwrap_or(0.0);
            let (leg, d0) = *start.get_or_insert((s.leg, d));
            if leg != s.leg {
                start = Some((s.leg, d));
                return 0.0;
            }
            d - d0
        })
        .collect()
}

/// Figs. 12 and 17: the deviation measured before each absolute search, along each leg
/// (forward legs red, reverse blue).
pub fn deviation(trace: &Trace, title: &str) -> Chart {
    let along = along_leg(trace);
    let of = |direction: Direction| -> Vec<(f64, f64)> {
        trace
            .searches
            .iter()
            .zip(&along)
            .filter(|(s, _)| s.leg.1 == direction)
            .filter_map(|(s, &d)| s.measured_mm.map(|m| (d, m)))
            .collect()
    };
    Chart {
        title: title.into(),
        x_label: "distance along the leg (m)".into(),
        y_label: "deviation before the search (mm)".into(),
        aspect: Aspect::Free,
        series: vec![
            series("forward legs", RED, Mark::Dots, of(Direction::Forward)),
            series("reverse legs", BLUE, Mark::Dots, of(Direction::Reverse)),
        ],
    }
}

/// Fig. 13: the localization error each accepted absolute search found, in order.
pub fn found(trace: &Trace, title: &str) -> Chart {
    let points = trace
        .searches
        .iter()
        .filter_map(|s| s.found_mm)
        .enumerate()
        .map(|(i, mm)| (i as f64, mm))
        .collect();
    Chart {
        title: title.into(),
        x_label: "absolute search".into(),
        y_label: "error found (mm)".into(),
        aspect: Aspect::Free,
        series: vec![series("correction found", RED, Mark::Dots, points)],
    }
}

/// Fig. 18: the distance travelled between one accepted correction and the next, against
/// the distance travelled.
pub fn intervals(trace: &Trace, title: &str) -> Chart {
    Chart {
        title: title.into(),
        x_label: "distance travelled while repeating (m)".into(),
        y_label: "interval between corrections (m)".into(),
        aspect: Aspect::Free,
        series: vec![series(
            "interval",
            RED,
            Mark::Dots,
            correction_intervals(trace),
        )],
    }
}

/// The mean and longest interval between corrections, metres.
pub fn correction_gaps(trace: &Trace) -> MeanMax {
    let mut gaps = Stats::default();
    for (_, gap) in correction_intervals(trace) {
        gaps.add(gap);
    }
    gaps.mean_max()
}

/// Each accepted correction after the first: (distance since the repeat began, distance
/// since the last correction), metres.
pub fn correction_intervals(trace: &Trace) -> Vec<(f64, f64)> {
    let applied: Vec<f64> = trace
        .searches
        .iter()
        .filter(|s| s.found_mm.is_some())
        .filter_map(|s| s.distance_m)
        .collect();
    let Some(&first) = applied.first() else {
        return Vec::new();
    };
    applied
        .windows(2)
        .map(|w| (w[1] - first, w[1] - w[0]))
        .collect()
}

/// The true deviation from the taught path along the repeat, frame by frame, against the
/// distance travelled (the carpet test, rule on and off side by side).
pub fn true_deviation(runs: &[(&str, RGBColor, &Trace)], title: &str) -> Chart {
    let series_of = |(name, color, trace): &(&str, RGBColor, &Trace)| {
        let taught: Vec<Pose2> = trace.registered.iter().filter_map(|r| r.1).collect();
        let points = trace
            .frames
            .iter()
            .filter(|f| matches!(f.stage, Stage::Leg(..)) && f.measured)
            .step_by(4)
            .filter_map(|f| {
                let truth = f.truth?;
                let (off_m, _) = crate::report::path_offset(&taught, &truth);
                Some((truth.x_m, off_m * 1000.0))
            })
            .collect();
        series(name, *color, Mark::Line, points)
    };
    Chart {
        title: title.into(),
        x_label: "x (m)".into(),
        y_label: "true deviation from the taught path (mm)".into(),
        aspect: Aspect::Free,
        series: runs.iter().map(series_of).collect(),
    }
}

/// Draws `chart` as `dir/name` (see [`draw`]), returning the file name.
pub fn save(
    chart: &Chart,
    dir: &Path,
    name: &str,
    outputs: &mut Staged,
    overwrite: Overwrite,
) -> Result<String> {
    draw(chart, &dir.join(name), outputs, overwrite).with_context(|| format!("drawing {name}"))?;
    Ok(name.to_string())
}
