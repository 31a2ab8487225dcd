//! The throttle map measured by driving (`groundtrack calibrate speed`, and the simulated
//! runs of an imperfect vehicle before they teach): wheels straight, a few throttles, each
//! forward and then backwards so that the vehicle ends near where it began; at each the
//! vehicle stops, speeds up and settles, then the relative search measures its speed over a
//! second. Where it starts to move is where the line through the two slowest speeds that
//! moved reaches 0, never below a throttle that did not move it. How far it rolls on once
//! the throttle is cut gives the time constant of its speed (`d = v·τ·(1 − e^(−T/τ))` over
//! the stop of T), which the speed profile brakes by.

use anyhow::{Result, bail};
use groundtrack_control::{ThrottleCurve, ThrottleMap};
use groundtrack_tracker::Tracker;
use groundtrack_vehicle::{DriveCommand, Frame};

use crate::frame_view::gray;

/// The throttles driven, each way.
pub const THROTTLES: [i8; 4] = [10, 20, 35, 55];

/// Standing before each throttle, seconds.
const STOP_S: f64 = 0.5;

/// From the throttle's start to its measurement: the ESC's time constant is at most
/// 0.35 s, so the speed is within 2 % of its end.
const SETTLE_S: f64 = 1.5;

/// The measurement's length, seconds.
const MEASURE_S: f64 = 1.0;

/// Slower than this counts as not moving, m/s.
const STILL_MPS: f64 = 0.002;

/// The speed measured at one throttle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// Throttle units, negative backwards.
    pub throttle: i8,
    /// Speed, m/s, as a magnitude.
    pub mps: f64,
    /// Frames on which the floor was lost while measuring.
    pub lost: u64,
}

/// What a speed drive gave.
#[derive(Clone, Debug, PartialEq)]
pub struct SpeedDrive {
    /// Every throttle's speed, in the order driven.
    pub measured: Vec<Measured>,
    /// The map they make.
    pub map: ThrottleMap,
    /// How long the vehicle rolls on at its speed once the throttle is cut: its speed's time
    /// constant and the delays before the cut acts, the mean of the stops from 0.1 m/s or
    /// more, seconds.
    pub time_constant_s: f64,
}

/// Slower than this, a stop's roll says too little of the time constant, m/s.
const COAST_FROM_MPS: f64 = 0.1;

/// Drives the [`THROTTLES`] and measures them. `step` sends a command and fills the next
/// frame (the frame period `period_s` later); `tracker` follows the floor, `mm_per_px` its
/// scale.
pub fn speed_drive(
    tracker: &mut Tracker,
    (width, height): (u32, u32),
    period_s: f64,
    mm_per_px: f64,
    mut step: impl FnMut(DriveCommand, &mut Frame) -> Result<()>,
) -> Result<SpeedDrive> {
    let frames = |s: f64| (s / period_s).round() as u64;
    let mut frame = Frame::new(width, height);
    let mut measured: Vec<Measured> = Vec::new();
    let mut time_constants = Vec::new();
    // Where the tracker had the vehicle at the last frame with the throttle on.
    let mut cut_at: Option<(f64, f64)> = None;
    for throttle in THROTTLES.iter().flat_map(|&u| [u, -u]) {
        let mut lost = 0;
        let mut from = None;
        let (stop, settle, measure) = (frames(STOP_S), frames(SETTLE_S), frames(MEASURE_S));
        for k in 0..stop + settle + measure + 1 {
            let command = DriveCommand {
                throttle: if k < stop { 0 } else { throttle },
                ..DriveCommand::STOP
            };
            step(command, &mut frame)?;
            let view = gray(&frame)?;
            let tracked = tracker.process(&view)?;
            let at = (tracked.pose.x_px, tracked.pose.y_px);
            if let (true, Some(cut), Some(last)) = (k + 1 == stop, cut_at, measured.last()) {
                let rolled_m = (at.0 - cut.0).hypot(at.1 - cut.1) * mm_per_px / 1000.0;
                if last.mps >= COAST_FROM_MPS {
                    time_constants.extend(time_constant(
                        rolled_m,
                        last.mps,
                        stop as f64 * period_s,
                    ));
                }
            }
            if k < stop + settle {
                continue;
            }
            lost += u64::from(tracked.lost.is_some());
            let start = *from.get_or_insert(at);
            cut_at = Some(at);
            if k == stop + settle + measure {
                let px = (at.0 - start.0).hypot(at.1 - start.1);
                let mps = px * mm_per_px / 1000.0 / (measure as f64 * period_s);
                measured.push(Measured {
                    throttle,
                    mps,
                    lost,
                });
            }
        }
    }
    let curve = |sign: i8| curve_of(&measured, sign);
    let map = ThrottleMap {
        forward: curve(1)?,
        reverse: curve(-1)?,
    };
    if time_constants.is_empty() {
        bail!("no stop from {COAST_FROM_MPS} m/s or more: the time constant is unknown");
    }
    let time_constant_s = time_constants.iter().sum::<f64>() / time_constants.len() as f64;
    Ok(SpeedDrive {
        measured,
        map,
        time_constant_s,
    })
}

/// The time constant τ of a first-order speed that rolls `rolled_m` in `over_s` from
/// `speed_mps` with the throttle cut: `d = v·τ·(1 − e^(−T/τ))`, solved by bisection;
/// `None` if no τ up to 5 s gives it (it rolled too far, or not at all).
fn time_constant(rolled_m: f64, speed_mps: f64, over_s: f64) -> Option<f64> {
    let rolled = |tau: f64| speed_mps * tau * (1.0 - (-over_s / tau).exp());
    let (mut lo, mut hi) = (1e-3, 5.0);
    if !(rolled(lo)..=rolled(hi)).contains(&rolled_m) {
        return None;
    }
    for _ in 0..60 {
        let mid = (lo + hi) / 2.0;
        if rolled(mid) < rolled_m {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some((lo + hi) / 2.0)
}

/// The curve of one direction (`sign` 1 forward, −1 backwards) from the speeds measured.
fn curve_of(measured: &[Measured], sign: i8) -> Result<ThrottleCurve> {
    let way = if sign > 0 { "forward" } else { "backwards" };
    let mut still = 0.0;
    let mut moving: Vec<(f64, f64)> = Vec::new();
    for m in measured.iter().filter(|m| m.throttle.signum() == sign) {
        let u = f64::from(m.throttle.unsigned_abs());
        if m.mps < STILL_MPS {
            still = u;
        } else if moving.last().is_none_or(|&(_, v)| m.mps > v) {
            moving.push((u, m.mps));
        }
    }
    let [(u0, v0), (u1, v1), ..] = moving[..] else {
        bail!(
            "driving {way}, {} of the throttles {THROTTLES:?} moved the vehicle faster than \
             the one before; at least two must",
            moving.len()
        );
    };
    let edge = (u0 - v0 * (u1 - u0) / (v1 - v0)).max(still).min(u0 - 0.5);
    let mut points = vec![(edge, 0.0)];
    points.extend(moving);
    ThrottleCurve::new(points).map_err(|e| anyhow::anyhow!("driving {way}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(throttle: i8, mps: f64) -> Measured {
        Measured {
            throttle,
            mps,
            lost: 0,
        }
    }

    #[test]
    fn the_edge_is_where_the_two_slowest_speeds_reach_zero() {
        let measured = [
            m(10, 0.05),
            m(-10, 0.0),
            m(20, 0.15),
            m(-20, 0.10),
            m(35, 0.30),
            m(-35, 0.20),
        ];
        let forward = curve_of(&measured, 1).unwrap();
        assert_eq!(
            forward.points(),
            &[(5.0, 0.0), (10.0, 0.05), (20.0, 0.15), (35.0, 0.30)]
        );
        // Backwards 10 did not move it: the edge is not below 10, whatever the line says
        // (here 5).
        let reverse = curve_of(&measured, -1).unwrap();
        assert_eq!(reverse.points()[0], (10.0, 0.0));
        assert_eq!(reverse.points()[1], (20.0, 0.10));
    }

    #[test]
    fn the_time_constant_is_found_from_the_roll() {
        for tau in [0.2, 0.25, 0.35] {
            let rolled = 0.3 * tau * (1.0 - (-0.5f64 / tau).exp());
            let found = time_constant(rolled, 0.3, 0.5).unwrap();
            assert!((found - tau).abs() < 1e-9, "{tau}: {found}");
        }
        // Farther than any first-order roll could go, or backwards: unknown.
        assert_eq!(time_constant(0.2, 0.3, 0.5), None);
        assert_eq!(time_constant(-0.01, 0.3, 0.5), None);
    }

    #[test]
    fn fewer_than_two_moving_throttles_is_an_error_naming_the_direction() {
        let measured = [m(10, 0.0), m(20, 0.0), m(35, 0.1), m(-35, 0.1), m(-55, 0.2)];
        let e = curve_of(&measured, 1).unwrap_err().to_string();
        assert!(
            e.contains("forward") && e.contains("1 of the throttles"),
            "{e}"
        );
        assert!(curve_of(&measured, -1).is_ok());
    }
}
