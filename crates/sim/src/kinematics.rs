//! The vehicle (method.md §6): four-wheel steering, servo rate limits, a first-order speed
//! response, forward and backward driving, and the body outline for collisions.
//!
//! Kinematics about the midpoint between the axles, wheelbase `L`, front and rear wheel
//! angles `φf`, `φr` (positive to the left): the body slip angle β has
//! `tan β = (tan φf + tan φr)/2`, the yaw rate is `ω = v·cos β·(tan φf − tan φr)/L`.
//! Same-phase steering (φf = φr) moves sideways without turning; opposite-phase steering
//! turns with radius `L/(2·tan φ)` (0.746 m at ±15° and 0.40 m).

use glam::DVec2;

use groundtrack_vehicle::Pose2;
use groundtrack_vehicle::{DriveCommand, SERVO_MAX};

/// The vehicle's dimensions and actuators.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleParams {
    /// Distance between the axles.
    pub wheelbase_m: f64,
    /// Body width (0.39 m: the paper's vehicle).
    pub width_m: f64,
    /// Body length.
    pub length_m: f64,
    /// Wheel angle at ±100 servo units.
    pub max_steer_deg: f64,
    /// How fast a steering servo turns its wheels.
    pub steer_rate_deg_per_s: f64,
    /// Speed at throttle 100.
    pub max_speed_mps: f64,
    /// Time constant of the speed's response to the throttle.
    pub speed_time_constant_s: f64,
    /// Camera position in the vehicle frame (x forward, y left), metres.
    pub camera_offset_m: DVec2,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            wheelbase_m: 0.40,
            width_m: 0.39,
            length_m: 0.50,
            max_steer_deg: 15.0,
            steer_rate_deg_per_s: 150.0,
            max_speed_mps: 1.0,
            speed_time_constant_s: 0.25,
            camera_offset_m: DVec2::ZERO,
        }
    }
}

impl VehicleParams {
    /// The wheel angle that `units` servo units command.
    pub fn steer_angle_rad(&self, units: f64) -> f64 {
        (units / f64::from(SERVO_MAX)).clamp(-1.0, 1.0) * self.max_steer_deg.to_radians()
    }

    /// The servo units for a wheel angle (unclamped).
    pub fn steer_units(&self, angle_rad: f64) -> f64 {
        angle_rad / self.max_steer_deg.to_radians() * f64::from(SERVO_MAX)
    }

    /// Turning radius of the axle midpoint with full opposite-phase steering.
    pub fn min_turning_radius_m(&self) -> f64 {
        self.wheelbase_m / (2.0 * self.max_steer_deg.to_radians().tan())
    }
}

/// The vehicle's state: where it is, how fast, where its wheels point.
#[derive(Clone, Debug, PartialEq)]
pub struct Vehicle {
    /// Dimensions and actuators.
    pub params: VehicleParams,
    /// Pose of the axle midpoint in the world.
    pub pose: Pose2,
    /// Signed speed of the axle midpoint along its heading of travel (negative: backwards).
    pub speed_mps: f64,
    /// Current front wheel angle.
    pub steer_front_rad: f64,
    /// Current rear wheel angle.
    pub steer_rear_rad: f64,
}

impl Vehicle {
    /// A vehicle standing at `pose`, wheels straight.
    pub fn new(params: VehicleParams, pose: Pose2) -> Self {
        Vehicle {
            params,
            pose,
            speed_mps: 0.0,
            steer_front_rad: 0.0,
            steer_rear_rad: 0.0,
        }
    }

    /// Body-frame velocity `(vx, vy)` and yaw rate of the axle midpoint.
    pub fn twist(&self) -> (f64, f64, f64) {
        let (tf, tr) = (self.steer_front_rad.tan(), self.steer_rear_rad.tan());
        let beta = ((tf + tr) / 2.0).atan();
        let vx = self.speed_mps * beta.cos();
        let vy = self.speed_mps * beta.sin();
        (vx, vy, vx * (tf - tr) / self.params.wheelbase_m)
    }

    /// The camera's pose in the world.
    pub fn camera_pose(&self) -> Pose2 {
        self.camera_pose_at(&self.pose)
    }

    /// The camera's pose for a given vehicle pose.
    pub fn camera_pose_at(&self, vehicle: &Pose2) -> Pose2 {
        let p = vehicle.transform_point(self.params.camera_offset_m);
        Pose2::new(p.x, p.y, vehicle.theta_rad)
    }

    /// The vehicle pose `dt_s` from now (negative: ago) at the current twist.
    pub fn extrapolated(&self, dt_s: f64) -> Pose2 {
        let (vx, vy, w) = self.twist();
        self.pose.advanced(vx, vy, w, dt_s)
    }

    /// Advances by `dt_s` under `command`: servos slew toward their targets, the speed
    /// approaches its target, the pose moves along the resulting twist.
    pub fn step(&mut self, command: &DriveCommand, dt_s: f64) {
        let p = &self.params;
        let max_step = p.steer_rate_deg_per_s.to_radians() * dt_s;
        let slew = |now: f64, target: f64| now + (target - now).clamp(-max_step, max_step);
        self.steer_front_rad = slew(
            self.steer_front_rad,
            p.steer_angle_rad(f64::from(command.steer_front)),
        );
        self.steer_rear_rad = slew(
            self.steer_rear_rad,
            p.steer_angle_rad(f64::from(command.steer_rear)),
        );
        let target = f64::from(command.throttle) / f64::from(SERVO_MAX) * p.max_speed_mps;
        let alpha = 1.0 - (-dt_s / p.speed_time_constant_s).exp();
        self.speed_mps += alpha * (target - self.speed_mps);
        let (vx, vy, w) = self.twist();
        self.pose = self.pose.advanced(vx, vy, w, dt_s);
    }

    /// Whether the body rectangle comes within `radius_m` of `point` (a pole touches it).
    pub fn body_touches(&self, point: DVec2, radius_m: f64) -> bool {
        let local = self.pose.inverse_transform_point(point);
        let half = DVec2::new(self.params.length_m / 2.0, self.params.width_m / 2.0);
        let outside = (local.abs() - half).max(DVec2::ZERO);
        outside.length() <= radius_m
    }
}
