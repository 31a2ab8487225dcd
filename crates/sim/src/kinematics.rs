//! The vehicle (method.md §6): four-wheel steering through servos, a speed controller,
//! forward and backward driving, and the body outline for collisions. Its servos, ESC and
//! camera mount are ideal or imperfect ([`Actuators`]).
//!
//! Kinematics about the midpoint between the axles, wheelbase `L`, front and rear wheel
//! angles `φf`, `φr` (positive to the left): the body slip angle β has
//! `tan β = (tan φf + tan φr)/2`, the yaw rate is `ω = v·cos β·(tan φf − tan φr)/L`.
//! Same-phase steering (φf = φr) moves sideways without turning; opposite-phase steering
//! turns with radius `L/(2·tan φ)` (0.746 m at ±15° and 0.40 m).

use glam::DVec2;

use crate::actuators::{Actuators, Imperfection, Servo};
use groundtrack_vehicle::Pose2;
use groundtrack_vehicle::{DriveCommand, SERVO_MAX};

/// Which simulated vehicle: the ideal one, or the imperfect one of a vehicle seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VehicleModel {
    /// Servos, ESC and camera mount that do exactly what they are told.
    Ideal,
    /// Imperfections drawn from the seed ([`Actuators::drawn`]).
    Imperfect {
        /// The vehicle seed.
        seed: u64,
    },
}

impl std::str::FromStr for VehicleModel {
    type Err = String;

    /// `ideal`, or a vehicle seed.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ideal" => Ok(VehicleModel::Ideal),
            _ => s
                .parse()
                .map(|seed| VehicleModel::Imperfect { seed })
                .map_err(|_| format!("'{s}' is neither \"ideal\" nor a vehicle seed")),
        }
    }
}

impl std::fmt::Display for VehicleModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VehicleModel::Ideal => f.write_str("ideal"),
            VehicleModel::Imperfect { seed } => write!(f, "{seed}"),
        }
    }
}

/// The vehicle's dimensions and actuators.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleParams {
    /// Which vehicle these are.
    pub model: VehicleModel,
    /// Distance between the axles.
    pub wheelbase_m: f64,
    /// Body width (0.39 m: the paper's vehicle).
    pub width_m: f64,
    /// Body length.
    pub length_m: f64,
    /// Nominal wheel angle at ±100 servo units.
    pub max_steer_deg: f64,
    /// The servos, the ESC and the camera's mount.
    pub actuators: Actuators,
    /// The model's imperfections switched off ([`VehicleParams::without`]).
    pub without: Vec<Imperfection>,
}

/// The ideal vehicle.
impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams::ideal()
    }
}

impl VehicleParams {
    /// The paper's vehicle with actuators that do exactly what they are told.
    pub fn ideal() -> VehicleParams {
        VehicleParams {
            model: VehicleModel::Ideal,
            wheelbase_m: 0.40,
            width_m: 0.39,
            length_m: 0.50,
            max_steer_deg: 15.0,
            actuators: Actuators::IDEAL,
            without: Vec::new(),
        }
    }

    /// The paper's vehicle with the servos, ESC and camera mount of `model`.
    pub fn of(model: VehicleModel) -> VehicleParams {
        match model {
            VehicleModel::Ideal => VehicleParams::ideal(),
            VehicleModel::Imperfect { seed } => VehicleParams {
                model,
                actuators: Actuators::drawn(seed),
                ..VehicleParams::ideal()
            },
        }
    }

    /// This vehicle with `imperfection` switched off.
    pub fn without(mut self, imperfection: Imperfection) -> VehicleParams {
        self.actuators = self.actuators.without(imperfection);
        if !self.without.contains(&imperfection) {
            self.without.push(imperfection);
        }
        self
    }

    /// Camera position in the vehicle frame (x forward, y left), metres.
    pub fn camera_offset_m(&self) -> DVec2 {
        DVec2::from(self.actuators.camera_offset_m)
    }

    /// Time constant of the speed's response to the throttle.
    pub fn speed_time_constant_s(&self) -> f64 {
        self.actuators.esc.time_constant_s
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
    /// The front and rear servos.
    servos: [Servo; 2],
    /// The command the servos and the ESC took with the last pulse.
    pulsed: DriveCommand,
    /// Time since the vehicle was placed, seconds.
    t_s: f64,
    /// Seconds driven with the throttle outside neutral (the battery's sag).
    driven_s: f64,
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
            servos: [Servo::default(); 2],
            pulsed: DriveCommand::STOP,
            t_s: 0.0,
            driven_s: 0.0,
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

    /// The camera's pose for a given vehicle pose.
    pub fn camera_pose_at(&self, vehicle: &Pose2) -> Pose2 {
        let p = vehicle.transform_point(self.params.camera_offset_m());
        Pose2::new(p.x, p.y, vehicle.theta_rad)
    }

    /// The vehicle pose `dt_s` from now (negative: ago) at the current twist.
    pub fn extrapolated(&self, dt_s: f64) -> Pose2 {
        let (vx, vy, w) = self.twist();
        self.pose.advanced(vx, vy, w, dt_s)
    }

    /// The throttle that drives at `speed_mps` now: what a person who knows the car gives.
    pub fn throttle_for(&self, speed_mps: f64) -> f64 {
        self.params
            .actuators
            .esc
            .throttle_for(speed_mps, self.driven_s)
    }

    /// Advances by `dt_s` under `command`: the servos and the ESC take it with their next
    /// pulse, the servos turn the wheels towards it, the speed approaches the ESC's, the
    /// pose moves along the resulting twist.
    pub fn step(&mut self, command: &DriveCommand, dt_s: f64) {
        let a = &self.params.actuators;
        let period = a.pulse_period_s;
        let pulses = |t: f64| ((t - a.pulse_phase_s) / period).floor();
        if period <= 0.0 || pulses(self.t_s + dt_s) > pulses(self.t_s) {
            self.pulsed = *command;
        }
        self.t_s += dt_s;
        let command = self.pulsed;
        let max_rad = self.params.max_steer_deg.to_radians();
        let units = [command.steer_front, command.steer_rear].map(f64::from);
        for ((servo, p), u) in self.servos.iter_mut().zip(&a.servos).zip(units) {
            servo.step(p, u, max_rad, dt_s);
        }
        self.steer_front_rad = self.servos[0].angle_rad();
        self.steer_rear_rad = self.servos[1].angle_rad();
        let target = a.esc.speed_mps(f64::from(command.throttle), self.driven_s);
        if command.throttle != 0 {
            self.driven_s += dt_s;
        }
        let alpha = 1.0 - (-dt_s / a.esc.time_constant_s).exp();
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
