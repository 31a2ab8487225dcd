//! Path following beyond the paper's law (docs/method.md §5b): the offset from the taught
//! path as a continuous curve ([`TaughtCurve`]), the curve's curvature fed forward, the
//! pose predicted to when the command acts, and an on-line estimate of the steering's
//! trim, for four-wheel steering.
//!
//! With the body slip angle β (same-phase steering) and the path curvature the motion
//! asks for, `ω/v` (opposite phase), the offset `e` and heading error `ψ` of the camera,
//! mounted `d` ahead of the axles' midpoint, change per metre driven (σ = ±1 forward or
//! backwards) as `e' = σ(ψ + β + d·(ω/v − κ))` and `ψ' = σ(ω/v − κ)`: the heading error is
//! against the heading as taught, which already holds the camera's slide on the path's own
//! turn `d·κ` (it was mounted as far ahead then). The law asks for `ω/v = κ − σ·k_ψ·ψ` and
//! `β = −ψ − σ·k_e·e − d·(ω/v − κ)`, so that both decay by `k` per metre, whichever way
//! and however fast the vehicle drives; then
//! `tan φf,r = tan β ± (ω/v)·L/(2 cos β)`. A constant steering offset (a servo's trim, a
//! wheel's toe) would leave a constant `e` and `ψ`; two integrators, per metre driven,
//! estimate it from them and take it off the wheel angles.

use groundtrack_geometry::Pose2;

use crate::curve::OnCurve;
use crate::leg::Direction;

/// The law's gains and what it must know of the vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct FollowParams {
    /// How fast the offset decays, per metre driven.
    pub k_lateral_per_m: f64,
    /// How fast the heading error decays, per metre driven.
    pub k_heading_per_m: f64,
    /// How fast the trim estimates follow, per metre driven (0: no estimate).
    pub trim_per_m: f64,
    /// How far ahead in time the pose is predicted: from the frame's exposure to the wheels
    /// turning (the frame's transfer, the command's way to the servos, their response).
    pub predict_s: f64,
    /// The most sideways acceleration a curve may ask for: slower where it is tight, m/s².
    pub max_lateral_mps2: f64,
    /// Distance between the axles, metres.
    pub wheelbase_m: f64,
    /// The wheel angle at full servo throw (100 units), degrees.
    pub max_steer_deg: f64,
    /// How far the camera sits ahead of the axles' midpoint, metres.
    pub camera_ahead_m: f64,
}

impl Default for FollowParams {
    fn default() -> Self {
        FollowParams {
            k_lateral_per_m: 30.0,
            k_heading_per_m: 20.0,
            trim_per_m: 5.0,
            predict_s: 0.04,
            max_lateral_mps2: 0.5,
            wheelbase_m: 0.40,
            max_steer_deg: 15.0,
            camera_ahead_m: 0.0,
        }
    }
}

/// The trim the law has learnt, kept from leg to leg (it is the vehicle's).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Trim {
    /// The mean of the two axles' offsets: a sideways drift, radians.
    pub same_phase_rad: f64,
    /// Front less rear: a turn, radians.
    pub opposite_phase_rad: f64,
}

/// Which law steers.
#[derive(Clone, Debug, PartialEq)]
pub enum Law {
    /// The paper's: towards the next way point, `K_p·L` and `K_r·dA` (method.md §5).
    Paper,
    /// Along the taught curve, with feed-forward, prediction and trim (this module).
    Curve(FollowParams),
}

impl Law {
    /// Its name in the config and a log: "paper" or "curve".
    pub fn name(&self) -> &'static str {
        match self {
            Law::Paper => "paper",
            Law::Curve(_) => "curve",
        }
    }
}

/// The steering for the curve law: (front, rear) servo units, and the trim updated for
/// the `ds_m` metres driven since the last frame, `direction`.
pub fn steer_on_curve(
    on: &OnCurve,
    ds_m: f64,
    direction: Direction,
    trim: &mut Trim,
    p: &FollowParams,
    limit: f64,
) -> (f64, f64) {
    let sigma = match direction {
        Direction::Forward => 1.0,
        Direction::Reverse => -1.0,
    };
    let (e, psi) = (on.lateral_m, on.heading_rad);
    // The offsets' estimates move by what the errors say they are.
    let ds = ds_m.abs();
    let k = p.trim_per_m;
    trim.same_phase_rad += k * k / 4.0 * sigma * e * ds;
    trim.opposite_phase_rad += k * k / 4.0 * p.wheelbase_m * sigma * psi * ds;
    // Far off, the wheels' reach bounds what is asked of them.
    let reach = p.max_steer_deg.to_radians();
    let turn = on.curvature_per_m - sigma * p.k_heading_per_m * psi;
    // The camera ahead of the axles' midpoint slides sideways as the body turns, but the
    // taught heading already holds the slide of the path's own turn (the camera was as far
    // ahead when it was taught): only the turn asked beyond the path's moves it off.
    let beta =
        (-psi - sigma * p.k_lateral_per_m * e - p.camera_ahead_m * (turn - on.curvature_per_m))
            .clamp(-reach, reach);
    let half = (turn * p.wheelbase_m / (2.0 * beta.cos())).clamp(-reach.tan(), reach.tan());
    let tb = beta.tan();
    let front = (tb + half).atan() - trim.same_phase_rad - trim.opposite_phase_rad / 2.0;
    let rear = (tb - half).atan() - trim.same_phase_rad + trim.opposite_phase_rad / 2.0;
    let units = |a: f64| (a / p.max_steer_deg.to_radians() * 100.0).clamp(-limit, limit);
    (units(front), units(rear))
}

/// `pose` carried on `ahead` frames at the motion `per_frame` (the last frame's).
pub fn predicted(pose: &Pose2, per_frame: &Pose2, ahead: f64) -> Pose2 {
    Pose2 {
        x_m: pose.x_m + per_frame.x_m * ahead,
        y_m: pose.y_m + per_frame.y_m * ahead,
        theta_rad: pose.theta_rad + per_frame.theta_rad * ahead,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on(lateral_m: f64, heading_deg: f64, curvature_per_m: f64) -> OnCurve {
        OnCurve {
            segment: 0,
            along: 0.5,
            lateral_m,
            heading_rad: heading_deg.to_radians(),
            curvature_per_m,
        }
    }

    fn no_trim() -> FollowParams {
        FollowParams {
            trim_per_m: 0.0,
            ..FollowParams::default()
        }
    }

    #[test]
    fn on_the_path_it_steers_the_curvature_and_nothing_else() {
        let p = no_trim();
        let mut trim = Trim::default();
        assert_eq!(
            steer_on_curve(
                &on(0.0, 0.0, 0.0),
                0.01,
                Direction::Forward,
                &mut trim,
                &p,
                100.0
            ),
            (0.0, 0.0)
        );
        // A left turn of radius 1.2 m: opposite phase, front left, tan φ = L/(2R).
        let (f, r) = steer_on_curve(
            &on(0.0, 0.0, 1.0 / 1.2),
            0.01,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        let want = (0.4f64 / 2.4).atan().to_degrees() / 15.0 * 100.0;
        assert!(
            (f - want).abs() < 1e-9 && (r + want).abs() < 1e-9,
            "{f} {r}"
        );
        // The same in reverse: the curve's turn is the same wheels'.
        let back = steer_on_curve(
            &on(0.0, 0.0, 1.0 / 1.2),
            0.01,
            Direction::Reverse,
            &mut trim,
            &p,
            100.0,
        );
        assert_eq!(back, (f, r));
    }

    #[test]
    fn off_the_path_it_steers_back_sideways_and_turns_straight() {
        let p = no_trim();
        let mut trim = Trim::default();
        // 1 mm left: both axles right by k_e·e (0.03 rad).
        let (f, r) = steer_on_curve(
            &on(0.001, 0.0, 0.0),
            0.01,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        let want = -(p.k_lateral_per_m * 0.001).to_degrees() / 15.0 * 100.0;
        assert!(
            (f - want).abs() < 1e-6 && (r - want).abs() < 1e-6,
            "{f} {r}"
        );
        // Backwards the sideways correction is the other way round (the wheels push it).
        let (fb, rb) = steer_on_curve(
            &on(0.001, 0.0, 0.0),
            0.01,
            Direction::Reverse,
            &mut trim,
            &p,
            100.0,
        );
        assert!(
            (fb + want).abs() < 1e-6 && (rb + want).abs() < 1e-6,
            "{fb} {rb}"
        );
        // Turned 1° left: it turns right, and crabs left by the same degree so as not to
        // leave the path while it turns.
        let (f, r) = steer_on_curve(
            &on(0.0, 1.0, 0.0),
            0.01,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        assert!(f < 0.0 && r > 0.0 && f + r < 0.0, "{f} {r}");
        // Far off, the limit holds.
        let far = steer_on_curve(
            &on(0.5, 30.0, 0.0),
            0.01,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        assert!(far.0 == -100.0 && far.1.abs() <= 100.0, "{far:?}");
    }

    #[test]
    fn a_camera_ahead_slides_only_with_the_turn_beyond_the_paths() {
        let ahead = FollowParams {
            camera_ahead_m: 0.014,
            ..no_trim()
        };
        let steer = |on: &OnCurve, p: &FollowParams| {
            steer_on_curve(on, 0.01, Direction::Forward, &mut Trim::default(), p, 100.0)
        };
        // On a taught arc the heading as taught holds the camera's slide: the same steering
        // as a camera over the midpoint (pure opposite phase).
        let arc = on(0.0, 0.0, 1.0 / 1.2);
        assert_eq!(steer(&arc, &ahead), steer(&arc, &no_trim()));
        // Turned 1° left, the turn back swings the camera right by d·k_ψ·ψ: the sideways
        // part asks for that much less to the right.
        let turned = on(0.0, 1.0, 1.0 / 1.2);
        let (f, r) = steer(&turned, &ahead);
        let (f0, r0) = steer(&turned, &no_trim());
        let units = |rad: f64| rad.to_degrees() / 15.0 * 100.0;
        let slide = units(0.014 * 20.0 * 1f64.to_radians());
        assert!(
            ((f + r) / 2.0 - (f0 + r0) / 2.0 - slide).abs() < 0.01 * slide,
            "{f} {r}"
        );
    }

    #[test]
    fn a_steady_offset_is_learnt_and_taken_off() {
        let p = FollowParams::default();
        let mut trim = Trim::default();
        // Left of the path and turned left for a metre: the trim estimates go the way
        // that steers right, and the commands follow. Backwards the same errors say the
        // opposite.
        let first = steer_on_curve(
            &on(0.001, 0.1, 0.0),
            0.001,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        for _ in 0..1000 {
            steer_on_curve(
                &on(0.001, 0.1, 0.0),
                0.001,
                Direction::Forward,
                &mut trim,
                &p,
                100.0,
            );
        }
        assert!(
            trim.same_phase_rad > 0.0 && trim.opposite_phase_rad > 0.0,
            "{trim:?}"
        );
        let after = steer_on_curve(
            &on(0.001, 0.1, 0.0),
            0.001,
            Direction::Forward,
            &mut trim,
            &p,
            100.0,
        );
        assert!(
            after.0 < first.0 && after.1 < first.1,
            "{first:?} {after:?}"
        );
        let mut back = Trim::default();
        steer_on_curve(
            &on(0.001, 0.1, 0.0),
            0.001,
            Direction::Reverse,
            &mut back,
            &p,
            100.0,
        );
        assert!(
            back.same_phase_rad < 0.0 && back.opposite_phase_rad < 0.0,
            "{back:?}"
        );
    }

    #[test]
    fn the_pose_is_carried_on_at_its_motion() {
        let pose = Pose2 {
            x_m: 1.0,
            y_m: 2.0,
            theta_rad: 0.1,
        };
        let step = Pose2 {
            x_m: 0.004,
            y_m: -0.001,
            theta_rad: 0.002,
        };
        let p = predicted(&pose, &step, 2.5);
        assert!((p.x_m - 1.01).abs() < 1e-12 && (p.y_m - 1.9975).abs() < 1e-12);
        assert!((p.theta_rad - 0.105).abs() < 1e-12);
    }
}
