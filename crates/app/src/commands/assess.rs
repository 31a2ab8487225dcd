//! `groundtrack assess FLOOR.png --mm-per-px F`: will this floor work? From one photograph,
//! the simulator lays the floor, renders it as the camera would see it, drives the
//! fundamental test on it (straight at cruise speed, S-curves fast) and a short teach and
//! repeat (a metre straight, 30° of arc, half a metre, taught and driven again), and predicts the
//! odometry's drift, the share of absolute searches accepted and the deviation from the
//! path. The verdict — good, marginal or will not work — comes from those figures; what the
//! camera's view measures (its brightness and contrast, how much of its texture runs one
//! way, how strongly it repeats) says why.

use std::num::NonZeroU32;

use anyhow::Result;
use groundtrack_registry::SearchConfig;
use groundtrack_sim::{
    CameraRenderer, Floor, Phase, Route, Scenario, Segment, SimConfig, SimWorld, Texture,
    texture_stats,
};
use groundtrack_vehicle::{Frame, Pose2};
use serde::Serialize;

use crate::cli::AssessArgs;
use crate::files::output_file::{self, Overwrite, Staged};
use crate::harness::open_loop::{self, Odometry, Script};
use crate::harness::sim_run::{SimRun, simulate};
use crate::report::Report;
use crate::{bounds, console, files::input_file};

/// The verdict, from best to worst.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// Tracks and repeats within the paper's figures.
    Good,
    /// Works in simulation, but something is close to failing.
    Marginal,
    /// Loses the floor, drifts, or the absolute search cannot be trusted.
    WillNotWork,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Good => "good",
            Verdict::Marginal => "marginal",
            Verdict::WillNotWork => "will not work",
        })
    }
}

/// What the camera's view of the floor measures.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Look {
    /// The frame's mean, DN (0–255).
    pub mean_dn: f64,
    /// The spread of the frame smoothed 3×3 (texture, not sensor noise), DN.
    pub texture_dn: f64,
    /// How much of the gradient runs one way: 0 the same every way, 1 stripes.
    pub one_direction: f64,
    /// How far the texture's strongest spectral peak stands above its power law (a
    /// repeating pattern: tiles, a weave).
    pub repetition: f64,
}

/// The figures behind a verdict.
#[derive(Clone, Debug, Serialize)]
pub struct Assessment {
    /// The photograph.
    pub floor: String,
    /// Its scale.
    pub mm_per_px: f64,
    /// The verdict.
    pub verdict: Verdict,
    /// Why, one line each.
    pub reasons: Vec<String>,
    /// The photograph's size on the floor it tiles, mm (width, height).
    pub tile_mm: [f64; 2],
    /// The camera's view.
    pub look: Look,
    /// The fundamental test straight at 0.26 m/s: distance error, %.
    pub straight_error_pct: f64,
    /// Same drive: heading drift, °/m.
    pub straight_drift_deg_per_m: f64,
    /// S-curves at 0.9 m/s: distance error, %.
    pub curves_error_pct: f64,
    /// Same drive: heading drift, °/m.
    pub curves_drift_deg_per_m: f64,
    /// Frames on which the tracker lost the floor, both drives.
    pub lost_frames: usize,
    /// The short teach and repeat: share of absolute searches accepted.
    pub accepted_share: f64,
    /// Searches accepted that moved the estimate away from the truth.
    pub wrongly_accepted: u64,
    /// Deviation from the path, max, mm (none when the repeat did not get under way).
    pub deviation_max_mm: Option<f64>,
    /// Deviation from the path, mean, mm.
    pub deviation_mean_mm: Option<f64>,
    /// Why the vehicle stopped on its own, if it did.
    pub stopped: Option<String>,
}

/// The fundamental test's distance for an assessment, metres.
const DRIVE_M: f64 = 2.0;

/// Runs `assess`: prints the verdict and its figures, writes the camera's view.
pub fn run(args: &AssessArgs) -> Result<()> {
    bounds::MM_PER_PX.check_named("--mm-per-px", args.mm_per_px)?;
    let overwrite = Overwrite::from_flag(args.overwrite);
    let outputs = output_file::given(&[("--view", &args.view), ("--json", &args.json)]);
    output_file::check(&outputs, &[&args.floor], overwrite)?;
    let what = "floor photograph";
    input_file::reserve_texture(&args.floor, what, &mut input_file::Budget::default())?;
    let texture = input_file::texture(&args.floor, what, args.mm_per_px)?;
    let (a, view) = assess(texture)?;
    // The view and the figures are one result: both written, or neither.
    let mut outputs = Staged::default();
    if let Some(file) = &args.view {
        let size = (view.width, view.height);
        let color = image::ColorType::L8;
        outputs.write_png(file, "--view", overwrite, size, color, &view.data)?;
    }
    if let Some(json) = &args.json {
        let text = serde_json::to_string_pretty(&a)? + "\n";
        outputs.write(json, "--json", overwrite, text.as_bytes())?;
    }
    outputs.commit()?;
    outln!("{}", summary(&a).trim_end());
    if let Some(view) = &args.view {
        outln!("the camera's view: {}", view.display());
    }
    console::check_stdout()
}

/// Assesses `texture`; with the camera's view of it (one frame, standing).
pub fn assess(texture: Texture) -> Result<(Assessment, Frame)> {
    let floor = Floor::uniform(texture.clone());
    let config = SimConfig::default();
    let frame = camera_view(&floor, &config);
    let stats = texture_stats(&texture.crop(STATS_SIDE, STATS_SIDE)?);
    let look = Look {
        repetition: stats.peak_prominence,
        ..look_of(&frame, &config.camera.flat_field(FLAT_LEVEL))
    };
    let straight = drive(&floor, 26, open_loop::straight)?;
    let curves = drive(&floor, 90, open_loop::s_curves)?;
    // A floor the run cannot even teach on is a finding, not an error of the command.
    let (report, failed) = match teach_and_repeat(floor) {
        Ok(report) => (report, None),
        Err(e) => (Report::default(), Some(format!("{e:#}"))),
    };
    let a = &report.absolute_search;
    let searched = a.accepted + a.rejected;
    let mut assessment = Assessment {
        floor: texture.name().to_string(),
        mm_per_px: texture.mm_per_texel(),
        verdict: Verdict::Good,
        reasons: Vec::new(),
        tile_mm: [texture.width(), texture.height()].map(|n| n as f64 * texture.mm_per_texel()),
        look,
        straight_error_pct: straight.length_error_pct,
        straight_drift_deg_per_m: straight.heading_drift_deg_per_m,
        curves_error_pct: curves.length_error_pct,
        curves_drift_deg_per_m: curves.heading_drift_deg_per_m,
        lost_frames: straight.lost_frames + curves.lost_frames,
        accepted_share: if searched == 0 {
            0.0
        } else {
            a.accepted as f64 / searched as f64
        },
        wrongly_accepted: a.false_accepted,
        deviation_max_mm: report.repeat.deviation_mm.map(|d| d.max),
        deviation_mean_mm: report.repeat.deviation_mm.map(|d| d.mean),
        stopped: failed.or_else(|| report.stopped.clone()),
    };
    (assessment.verdict, assessment.reasons) = judge(&assessment);
    Ok((assessment, frame))
}

/// One frame of the floor through the realistic camera, standing.
fn camera_view(floor: &Floor, config: &SimConfig) -> Frame {
    let mut renderer = CameraRenderer::new(config.camera.clone(), config.seed);
    let mut frame = Frame::new(config.camera.width, config.camera.height);
    renderer.render(floor, Phase::Teach, &[Pose2::default()], 1.0, 0, &mut frame);
    frame
}

/// The largest square the spectrum is measured on, texels (the whole of a 2048² tile takes
/// seconds and says no more).
const STATS_SIDE: usize = 1024;

/// The level of the flat field the frame is evened out by.
const FLAT_LEVEL: f32 = 200.0;

/// Brightness, texture and direction of a frame, evened out by the flat field (the LEDs'
/// fall-off is not texture) and smoothed 3×3 (nor is the sensor's noise).
fn look_of(frame: &Frame, flat: &Frame) -> Look {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let px = |x: usize, y: usize| {
        let at = |f: &Frame| f64::from(f.data[y * f.stride as usize + x]);
        at(frame) * f64::from(FLAT_LEVEL) / at(flat).max(1.0)
    };
    let smooth = |x: usize, y: usize| {
        let mut s = 0.0;
        for dy in 0..3 {
            for dx in 0..3 {
                s += px(x + dx - 1, y + dy - 1);
            }
        }
        s / 9.0
    };
    let mut s = Vec::with_capacity(w * h);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            s.push(smooth(x, y));
        }
    }
    let (sw, sh) = (w - 2, h - 2);
    let n = s.len() as f64;
    let mean = s.iter().sum::<f64>() / n;
    let spread = (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    // The structure tensor's coherence: ((Jxx − Jyy)² + 4 Jxy²) / (Jxx + Jyy)².
    let (mut jxx, mut jyy, mut jxy) = (0.0, 0.0, 0.0);
    for y in 1..sh - 1 {
        for x in 1..sw - 1 {
            let gx = (s[y * sw + x + 1] - s[y * sw + x - 1]) / 2.0;
            let gy = (s[(y + 1) * sw + x] - s[(y - 1) * sw + x]) / 2.0;
            (jxx, jyy, jxy) = (jxx + gx * gx, jyy + gy * gy, jxy + gx * gy);
        }
    }
    let trace = jxx + jyy;
    let one_direction = if trace > 0.0 {
        ((jxx - jyy).powi(2) + 4.0 * jxy * jxy) / (trace * trace)
    } else {
        0.0
    };
    Look {
        mean_dn: mean,
        texture_dn: spread,
        one_direction,
        repetition: 0.0,
    }
}

/// The fundamental test on `floor`: [`DRIVE_M`] at `throttle` (0.01 m/s units), steered
/// by `steer`.
fn drive(floor: &Floor, throttle: i8, steer: fn(f64) -> f64) -> Result<Odometry> {
    let mut world = SimWorld::new(open_loop::straight_on(floor.clone()), SimConfig::default());
    let mut tracker = open_loop::tracker_for(&world)?;
    let script = Script {
        throttle,
        steer,
        distance_m: DRIVE_M,
    };
    open_loop::drive(&mut world, &mut tracker, &script, |_, _| ())
}

/// A metre straight, 30° of arc (radius 1.2 m), half a metre: taught by the pilot and
/// repeated the next day.
fn teach_and_repeat(floor: Floor) -> Result<Report> {
    let scenario = Scenario {
        name: "assess".into(),
        route: short_curve(),
        ..open_loop::straight_on(floor)
    };
    let outcome = simulate(SimRun {
        legs: NonZeroU32::MIN,
        search: SearchConfig::default(),
        ..SimRun::new(scenario, SimConfig::default())
    })?;
    Ok(outcome.report)
}

/// The route an assessment teaches and repeats: a metre straight, 30° of arc to the left
/// (radius 1.2 m), half a metre straight — 2.1 m, about 8 s at cruise speed.
pub fn short_curve() -> Route {
    Route::from_segments(
        Pose2::default(),
        &[
            Segment::Straight(1.0),
            Segment::Arc {
                radius_m: 1.2,
                angle_deg: 30.0,
            },
            Segment::Straight(0.5),
        ],
    )
}

/// The verdict and its reasons: the simulated figures decide; what the camera sees
/// explains.
fn judge(a: &Assessment) -> (Verdict, Vec<String>) {
    use Verdict::{Good, Marginal, WillNotWork};
    let mut verdict = Good;
    let mut reasons = Vec::new();
    let mut because = |v: Verdict, why: String| {
        verdict = verdict.max(v);
        reasons.push(why);
    };
    let l = &a.look;
    // What the camera sees.
    if l.texture_dn < 3.0 {
        because(
            WillNotWork,
            format!(
                "too little texture: it varies by {:.1} DN across the frame",
                l.texture_dn
            ),
        );
    }
    if l.one_direction > 0.9 {
        because(
            WillNotWork,
            format!(
                "texture along one direction: {:.0} % of its gradient runs one way, so motion along it cannot be seen",
                l.one_direction * 100.0
            ),
        );
    }
    if l.repetition > 50.0 {
        because(
            Marginal,
            format!(
                "a repeating pattern: a spectral peak {:.0}× its surroundings; a search may match the next repeat",
                l.repetition
            ),
        );
    }
    // A photograph smaller than the absolute search's span tiles a floor that repeats
    // within it: the search may match the next copy.
    let reach = absolute_search_reach_mm();
    let [tw, th] = a.tile_mm;
    if tw.min(th) < 2.0 * reach {
        because(
            Marginal,
            format!(
                "a repeating pattern: the photograph covers {tw:.0} × {th:.0} mm, and the floor it tiles repeats within the absolute search's ±{reach:.0} mm"
            ),
        );
    }
    if l.mean_dn < 40.0 {
        because(
            Marginal,
            format!(
                "too dark: the frame's mean is {:.0} DN of 255; the sensor's noise counts for more",
                l.mean_dn
            ),
        );
    }
    // What the simulated drives measured.
    let error = a.straight_error_pct.max(a.curves_error_pct);
    let drift = a.straight_drift_deg_per_m.max(a.curves_drift_deg_per_m);
    if a.lost_frames > 0 {
        because(
            WillNotWork,
            format!("the tracker lost the floor on {} frames", a.lost_frames),
        );
    }
    match (error, drift) {
        (e, d) if e > 1.0 || d > 0.5 || !(e.is_finite() && d.is_finite()) => because(
            WillNotWork,
            format!(
                "the odometry drifts: {e:.2} % of distance, {d:.2} °/m (paper on wood: 0.99 %, 0.44 °/m)"
            ),
        ),
        (e, d) if e > 0.5 || d > 0.3 => because(
            Marginal,
            format!("the odometry drifts more than on the procedural floors: {e:.2} %, {d:.2} °/m"),
        ),
        _ => {}
    }
    if let Some(why) = &a.stopped {
        because(WillNotWork, format!("the repeat stopped: {why}"));
    }
    if a.wrongly_accepted > 0 {
        because(
            WillNotWork,
            format!(
                "{} absolute searches matched the wrong place and were accepted",
                a.wrongly_accepted
            ),
        );
    }
    match a.accepted_share {
        s if s < 0.5 => because(
            WillNotWork,
            format!(
                "only {:.0} % of the absolute searches were accepted",
                s * 100.0
            ),
        ),
        s if s < 0.9 => because(
            Marginal,
            format!(
                "{:.0} % of the absolute searches were accepted (the rest drive on odometry)",
                s * 100.0
            ),
        ),
        _ => {}
    }
    match a.deviation_max_mm {
        Some(d) if d > 10.0 => because(
            WillNotWork,
            format!("the repeat went {d:.1} mm off the path"),
        ),
        Some(d) if d > 5.0 => because(Marginal, format!("the repeat went {d:.1} mm off the path")),
        None => because(WillNotWork, "the repeat did not get under way".into()),
        _ => {}
    }
    (verdict, reasons)
}

/// How far the absolute search looks each way, mm (its range is in half-resolution pixels).
fn absolute_search_reach_mm() -> f64 {
    f64::from(SearchConfig::default().range_px) * 2.0 * SimConfig::default().camera.mm_per_px
}

/// The verdict and the figures behind it, as printed.
pub fn summary(a: &Assessment) -> String {
    let mut s = format!("{} at {} mm a pixel: {}\n", a.floor, a.mm_per_px, a.verdict);
    for r in &a.reasons {
        s += &format!("  - {r}\n");
    }
    let l = &a.look;
    let dev = |d: Option<f64>| d.map_or("–".into(), |d| format!("{d:.2} mm"));
    s += &format!(
        "camera's view: mean {:.0} DN, texture {:.1} DN, {:.0} % one way, repetition {:.1}\n\
         odometry over {DRIVE_M} m: straight 0.26 m/s {:.2} % / {:.3} °/m, S-curves 0.9 m/s {:.2} % / {:.3} °/m, {} frames lost\n\
         teach and repeat (2.1 m): {:.0} % of searches accepted, {} wrongly; deviation mean {} max {}{}\n",
        l.mean_dn,
        l.texture_dn,
        l.one_direction * 100.0,
        l.repetition,
        a.straight_error_pct,
        a.straight_drift_deg_per_m,
        a.curves_error_pct,
        a.curves_drift_deg_per_m,
        a.lost_frames,
        a.accepted_share * 100.0,
        a.wrongly_accepted,
        dev(a.deviation_mean_mm),
        dev(a.deviation_max_mm),
        a.stopped
            .as_ref()
            .map_or(String::new(), |w| format!("; stopped: {w}")),
    );
    s
}
