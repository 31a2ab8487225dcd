//! The simulated vehicle as a report states it: which one, its actuators' imperfections
//! (front and rear servo; forward and reverse ESC) and the throttle map it was driven by.

use groundtrack_control::ThrottleMap;
use groundtrack_sim::VehicleParams;
use serde::Serialize;

/// The vehicle of a simulated run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VehicleFacts {
    /// "ideal", or the vehicle seed.
    pub model: String,
    /// The model's imperfections switched off (`sim --without`).
    pub without: Vec<&'static str>,
    /// Wheel angle at the neutral pulse, front and rear servo, degrees.
    pub servo_trim_deg: [f64; 2],
    /// The servos' dead bands, servo units.
    pub servo_deadband_units: [f64; 2],
    /// The play between horn and wheels, degrees.
    pub servo_backlash_deg: [f64; 2],
    /// The servos' time constants, seconds.
    pub servo_time_constant_s: [f64; 2],
    /// The servos' top rates, degrees per second.
    pub servo_rate_deg_per_s: [f64; 2],
    /// Throw to the left relative to nominal, front and rear.
    pub servo_gain_left: [f64; 2],
    /// Throw to the right relative to nominal, front and rear.
    pub servo_gain_right: [f64; 2],
    /// The servo pulses' period, ms (0: commands act at once).
    pub pulse_period_ms: f64,
    /// The ESC's dead zone, forward and reverse, throttle units.
    pub esc_dead_zone_units: [f64; 2],
    /// Speed at full throttle on a full battery, forward and reverse, m/s.
    pub top_speed_mps: [f64; 2],
    /// The ESC's response curve's exponent (1: linear).
    pub esc_curve_exponent: f64,
    /// The speed's time constant, seconds.
    pub speed_time_constant_s: f64,
    /// Speed the battery's sag takes per minute driven, percent.
    pub battery_sag_pct_per_min: f64,
    /// The camera off the axles' midpoint, forward and left, mm.
    pub camera_offset_mm: [f64; 2],
    /// How late a frame is stamped after the middle of its exposure, ms.
    pub frame_latency_ms: f64,
    /// The throttle map driven by, forward (`throttle:m/s` pairs).
    pub throttle_forward: String,
    /// The same, in reverse.
    pub throttle_reverse: String,
}

impl VehicleFacts {
    /// The facts of `vehicle`, driven by `map`.
    pub fn of(vehicle: &VehicleParams, map: &ThrottleMap) -> VehicleFacts {
        let a = &vehicle.actuators;
        let servos = |f: fn(&groundtrack_sim::ServoParams) -> f64| a.servos.each_ref().map(f);
        VehicleFacts {
            model: vehicle.model.to_string(),
            without: vehicle.without.iter().map(|i| i.name()).collect(),
            servo_trim_deg: servos(|s| s.trim_deg),
            servo_deadband_units: servos(|s| s.deadband_units),
            servo_backlash_deg: servos(|s| s.backlash_deg),
            servo_time_constant_s: servos(|s| s.time_constant_s),
            servo_rate_deg_per_s: servos(|s| s.rate_deg_per_s),
            servo_gain_left: servos(|s| s.gain_left),
            servo_gain_right: servos(|s| s.gain_right),
            pulse_period_ms: a.pulse_period_s * 1000.0,
            esc_dead_zone_units: a.esc.dead_zone_units,
            top_speed_mps: a.esc.top_speed_mps,
            esc_curve_exponent: a.esc.curve_exponent,
            speed_time_constant_s: a.esc.time_constant_s,
            battery_sag_pct_per_min: a.esc.sag_per_min * 100.0,
            camera_offset_mm: a.camera_offset_m.map(|m| m * 1000.0),
            frame_latency_ms: a.frame_latency_s * 1000.0,
            throttle_forward: map.forward.to_string(),
            throttle_reverse: map.reverse.to_string(),
        }
    }
}
