//! What a hobby vehicle's steering servos and speed controller (ESC) do that an ideal one
//! does not, and the vehicle's imperfections drawn per vehicle seed (docs/vehicle.md gives
//! the ranges and where they come from).
//!
//! A servo takes a new pulse every 20 ms; it does not move for a change smaller than its
//! dead band; it turns towards the pulse's angle with a first-order response, no faster
//! than its top rate; its gears and the linkage have play (backlash), so the wheels lag the
//! horn when it reverses; it sits off centre by what trimming by eye left; and it throws
//! the wheels further one way than the other. The ESC ignores throttles inside its dead
//! zone, answers above it along a curve, slower in reverse, and the battery's sag takes a
//! little of its speed with every minute driven. [`Actuators::IDEAL`] does none of it.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// One steering servo and its linkage.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoParams {
    /// Wheel angle at the neutral pulse, degrees (positive: to the left).
    pub trim_deg: f64,
    /// A command closer than this to the one the servo settled on does not move it, servo
    /// units (1 unit = 5 µs of pulse).
    pub deadband_units: f64,
    /// Play between the horn and the wheels, degrees.
    pub backlash_deg: f64,
    /// Time constant of the servo's response; 0: none (it moves at its top rate).
    pub time_constant_s: f64,
    /// Top rate, degrees per second.
    pub rate_deg_per_s: f64,
    /// Wheel angle per unit to the left, relative to nominal.
    pub gain_left: f64,
    /// Wheel angle per unit to the right, relative to nominal.
    pub gain_right: f64,
}

impl ServoParams {
    /// A servo that does exactly what it is told, at 150°/s.
    pub const IDEAL: ServoParams = ServoParams {
        trim_deg: 0.0,
        deadband_units: 0.0,
        backlash_deg: 0.0,
        time_constant_s: 0.0,
        rate_deg_per_s: 150.0,
        gain_left: 1.0,
        gain_right: 1.0,
    };
}

/// The speed controller, the motor and the battery.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EscParams {
    /// Throttles up to this many units either side of neutral do not move the vehicle
    /// (the ESC's neutral range and the drive train's static friction): forward, reverse.
    pub dead_zone_units: [f64; 2],
    /// Speed at full throttle on a full battery, m/s: forward, reverse.
    pub top_speed_mps: [f64; 2],
    /// Shape of the response above the dead zone: speed ∝ (throttle share)^exponent.
    pub curve_exponent: f64,
    /// Time constant of the speed's response to the throttle.
    pub time_constant_s: f64,
    /// Share of the speed the battery's sag takes per minute driven.
    pub sag_per_min: f64,
}

impl EscParams {
    /// Speed proportional to the throttle, 1 m/s at 100, both ways, no sag.
    pub const IDEAL: EscParams = EscParams {
        dead_zone_units: [0.0, 0.0],
        top_speed_mps: [1.0, 1.0],
        curve_exponent: 1.0,
        time_constant_s: 0.25,
        sag_per_min: 0.0,
    };

    /// The speed `throttle` units drive at after `driven_s` seconds of driving (signed).
    pub fn speed_mps(&self, throttle: f64, driven_s: f64) -> f64 {
        let way = usize::from(throttle < 0.0);
        let dead = self.dead_zone_units[way];
        let units = throttle.abs().min(100.0);
        if units <= dead {
            return 0.0;
        }
        let share = (units - dead) / (100.0 - dead);
        let sag = 1.0 - self.sag_per_min * driven_s / 60.0;
        throttle.signum() * self.top_speed_mps[way] * share.powf(self.curve_exponent) * sag
    }

    /// The throttle that drives at `speed_mps` (signed) after `driven_s` seconds of
    /// driving: what a person who knows the car gives. 0 for 0.
    pub fn throttle_for(&self, speed_mps: f64, driven_s: f64) -> f64 {
        if speed_mps == 0.0 {
            return 0.0;
        }
        let way = usize::from(speed_mps < 0.0);
        let dead = self.dead_zone_units[way];
        let sag = 1.0 - self.sag_per_min * driven_s / 60.0;
        let share = (speed_mps.abs() / (self.top_speed_mps[way] * sag)).min(1.0);
        speed_mps.signum() * (dead + (100.0 - dead) * share.powf(1.0 / self.curve_exponent))
    }
}

/// Everything about the vehicle's actuators and camera that an ideal vehicle gets exactly
/// right.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuators {
    /// The front and the rear steering servo.
    pub servos: [ServoParams; 2],
    /// The speed controller.
    pub esc: EscParams,
    /// The servo pulses' period (0: a command acts at once).
    pub pulse_period_s: f64,
    /// When the first pulse goes out, within the period.
    pub pulse_phase_s: f64,
    /// The camera's position in the vehicle frame (x forward, y left), metres.
    pub camera_offset_m: [f64; 2],
    /// How much later than the middle of its exposure a frame is stamped (the exposure's
    /// second half and the transfer), seconds.
    pub frame_latency_s: f64,
}

impl Actuators {
    /// The ideal vehicle.
    pub const IDEAL: Actuators = Actuators {
        servos: [ServoParams::IDEAL; 2],
        esc: EscParams::IDEAL,
        pulse_period_s: 0.0,
        pulse_phase_s: 0.0,
        camera_offset_m: [0.0, 0.0],
        frame_latency_s: 0.0,
    };

    /// How long the vehicle rolls on at its speed once the throttle is cut: its speed's
    /// time constant, and the delays before the cut acts (the frame's latency, half a
    /// pulse on average), seconds.
    pub fn roll_on_s(&self) -> f64 {
        self.esc.time_constant_s + self.frame_latency_s + self.pulse_period_s / 2.0
    }

    /// The imperfections of the vehicle `seed`, each drawn uniformly from the range of
    /// docs/vehicle.md.
    pub fn drawn(seed: u64) -> Actuators {
        let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x0076_6568_6963_6c65);
        let mut u = |lo: f64, hi: f64| rng.random_range(lo..=hi);
        let mut servo = || ServoParams {
            trim_deg: u(-0.6, 0.6),
            deadband_units: u(0.4, 1.6),
            backlash_deg: u(0.1, 0.6),
            time_constant_s: u(0.02, 0.05),
            rate_deg_per_s: u(120.0, 200.0),
            gain_left: u(0.93, 1.07),
            gain_right: u(0.93, 1.07),
        };
        let servos = [servo(), servo()];
        let forward_mps = u(0.9, 1.2);
        let esc = EscParams {
            dead_zone_units: [u(3.0, 8.0), u(3.0, 8.0)],
            top_speed_mps: [forward_mps, forward_mps * u(0.6, 1.0)],
            curve_exponent: u(0.85, 1.25),
            time_constant_s: u(0.2, 0.35),
            sag_per_min: u(0.002, 0.006),
        };
        let pulse_period_s = 0.020;
        Actuators {
            servos,
            esc,
            pulse_period_s,
            pulse_phase_s: u(0.0, pulse_period_s),
            camera_offset_m: [u(-0.015, 0.015), u(-0.005, 0.005)],
            frame_latency_s: u(0.004, 0.012),
        }
    }
}

/// One kind of imperfection of [`Actuators`], to switch off alone and so measure what it
/// costs (`sim --without`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Imperfection {
    /// The servos' trim offsets.
    Trim,
    /// The servos' dead bands.
    DeadBand,
    /// The play between the servos' horns and the wheels.
    Backlash,
    /// The servos' first-order response, their top rates and the 20 ms pulses.
    ServoLag,
    /// The servos' throw left and right off nominal.
    SteeringGain,
    /// The ESC's dead zone, its curve, the slower reverse and the top speed.
    Esc,
    /// The battery's sag.
    Sag,
    /// The camera off the axles' midpoint.
    CameraMount,
    /// The frames' late stamps.
    FrameLatency,
}

impl Imperfection {
    /// Every kind, in docs/vehicle.md's order.
    pub const ALL: [Imperfection; 9] = [
        Imperfection::Trim,
        Imperfection::DeadBand,
        Imperfection::Backlash,
        Imperfection::ServoLag,
        Imperfection::SteeringGain,
        Imperfection::Esc,
        Imperfection::Sag,
        Imperfection::CameraMount,
        Imperfection::FrameLatency,
    ];

    /// Its name on the command line and in the report.
    pub fn name(self) -> &'static str {
        match self {
            Imperfection::Trim => "trim",
            Imperfection::DeadBand => "dead-band",
            Imperfection::Backlash => "backlash",
            Imperfection::ServoLag => "servo-lag",
            Imperfection::SteeringGain => "steering-gain",
            Imperfection::Esc => "esc",
            Imperfection::Sag => "sag",
            Imperfection::CameraMount => "camera-mount",
            Imperfection::FrameLatency => "frame-latency",
        }
    }
}

impl std::str::FromStr for Imperfection {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Imperfection::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Imperfection::ALL.map(Imperfection::name).into();
                format!("'{s}' is not an imperfection (one of {})", names.join(", "))
            })
    }
}

impl Actuators {
    /// These actuators with `imperfection` as the ideal vehicle has it, the rest as they
    /// are.
    pub fn without(self, imperfection: Imperfection) -> Actuators {
        let ideal = Actuators::IDEAL;
        let servos = |f: fn(ServoParams) -> ServoParams| self.servos.map(f);
        match imperfection {
            Imperfection::Trim => Actuators {
                servos: servos(|s| ServoParams { trim_deg: 0.0, ..s }),
                ..self
            },
            Imperfection::DeadBand => Actuators {
                servos: servos(|s| ServoParams {
                    deadband_units: 0.0,
                    ..s
                }),
                ..self
            },
            Imperfection::Backlash => Actuators {
                servos: servos(|s| ServoParams {
                    backlash_deg: 0.0,
                    ..s
                }),
                ..self
            },
            Imperfection::ServoLag => Actuators {
                servos: servos(|s| ServoParams {
                    time_constant_s: ServoParams::IDEAL.time_constant_s,
                    rate_deg_per_s: ServoParams::IDEAL.rate_deg_per_s,
                    ..s
                }),
                pulse_period_s: ideal.pulse_period_s,
                pulse_phase_s: ideal.pulse_phase_s,
                ..self
            },
            Imperfection::SteeringGain => Actuators {
                servos: servos(|s| ServoParams {
                    gain_left: 1.0,
                    gain_right: 1.0,
                    ..s
                }),
                ..self
            },
            Imperfection::Esc => Actuators {
                esc: EscParams {
                    sag_per_min: self.esc.sag_per_min,
                    ..EscParams::IDEAL
                },
                ..self
            },
            Imperfection::Sag => Actuators {
                esc: EscParams {
                    sag_per_min: 0.0,
                    ..self.esc
                },
                ..self
            },
            Imperfection::CameraMount => Actuators {
                camera_offset_m: ideal.camera_offset_m,
                ..self
            },
            Imperfection::FrameLatency => Actuators {
                frame_latency_s: ideal.frame_latency_s,
                ..self
            },
        }
    }
}

/// A servo and its wheels as they are.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Servo {
    /// The command it last moved for (within the dead band it stays on it), units.
    settled_units: f64,
    /// The horn's angle, radians.
    horn_rad: f64,
    /// The wheels' angle, radians.
    wheel_rad: f64,
}

impl Servo {
    /// The wheels' angle, radians (positive: to the left).
    pub fn angle_rad(&self) -> f64 {
        self.wheel_rad
    }

    /// Advances by `dt_s` towards the pulse of `units` (servo units), `max_rad` the wheel
    /// angle of a full nominal throw.
    pub fn step(&mut self, p: &ServoParams, units: f64, max_rad: f64, dt_s: f64) {
        if (units - self.settled_units).abs() > p.deadband_units {
            self.settled_units = units;
        }
        let u = self.settled_units.clamp(-100.0, 100.0);
        let gain = if u >= 0.0 { p.gain_left } else { p.gain_right };
        let target = p.trim_deg.to_radians() + u / 100.0 * gain * max_rad;
        let wanted = if p.time_constant_s > 0.0 {
            (target - self.horn_rad) * (1.0 - (-dt_s / p.time_constant_s).exp())
        } else {
            target - self.horn_rad
        };
        let max_step = p.rate_deg_per_s.to_radians() * dt_s;
        self.horn_rad += wanted.clamp(-max_step, max_step);
        // The wheels follow the horn once the play is taken up.
        let half_play = p.backlash_deg.to_radians() / 2.0;
        self.wheel_rad = self
            .wheel_rad
            .clamp(self.horn_rad - half_play, self.horn_rad + half_play);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ideal_esc_is_a_hundred_units_a_metre_per_second() {
        let esc = EscParams::IDEAL;
        for u in [-100.0, -26.0, -2.0, 0.0, 2.0, 26.0, 100.0] {
            assert!((esc.speed_mps(u, 600.0) - u / 100.0).abs() < 1e-15, "{u}");
            assert!((esc.throttle_for(u / 100.0, 0.0) - u).abs() < 1e-12, "{u}");
        }
    }

    #[test]
    fn an_imperfect_esc_has_a_dead_zone_a_slower_reverse_and_sags() {
        let esc = Actuators::drawn(1).esc;
        let [fwd, rev] = esc.dead_zone_units;
        assert_eq!(esc.speed_mps(fwd, 0.0), 0.0);
        assert_eq!(esc.speed_mps(-rev, 0.0), 0.0);
        assert!(esc.speed_mps(fwd + 1.0, 0.0) > 0.0);
        assert!(esc.speed_mps(-50.0, 0.0).abs() <= esc.speed_mps(50.0, 0.0) * 1.1);
        assert!(esc.speed_mps(50.0, 600.0) < esc.speed_mps(50.0, 0.0));
        // The inverse drives at the speed asked, forward and in reverse, fresh or sagged.
        for (v, t) in [(0.26, 0.0), (0.02, 0.0), (-0.26, 300.0), (-0.05, 900.0)] {
            let back = esc.speed_mps(esc.throttle_for(v, t), t);
            assert!((back - v).abs() < 1e-9, "{v} at {t} s: {back}");
        }
    }

    #[test]
    fn a_servo_has_a_dead_band_play_and_trim() {
        let p = ServoParams {
            trim_deg: 0.5,
            deadband_units: 1.0,
            backlash_deg: 0.4,
            time_constant_s: 0.03,
            rate_deg_per_s: 150.0,
            gain_left: 1.05,
            gain_right: 0.95,
        };
        let max = 15f64.to_radians();
        let settle = |s: &mut Servo, units: f64| {
            for _ in 0..1000 {
                s.step(&p, units, max, 0.001);
            }
            s.angle_rad().to_degrees()
        };
        let mut s = Servo::default();
        // At neutral the wheels stand at the trim, less half the play they came from.
        assert!((settle(&mut s, 0.0) - 0.3).abs() < 1e-6);
        // Half a unit is inside the dead band: nothing moves.
        assert!((settle(&mut s, 0.5) - 0.3).abs() < 1e-6);
        // 20 units left: 3° × 1.05 past the trim, the play taken up from the other side.
        assert!((settle(&mut s, 20.0) - (0.5 + 3.15 - 0.2)).abs() < 1e-6);
        // 20 units right: 3° × 0.95.
        assert!((settle(&mut s, -20.0) - (0.5 - 2.85 + 0.2)).abs() < 1e-6);
        // The ideal servo goes where it is told at its top rate.
        let mut ideal = Servo::default();
        ideal.step(&ServoParams::IDEAL, 100.0, max, 0.01);
        assert!((ideal.angle_rad().to_degrees() - 1.5).abs() < 1e-9);
    }

    #[test]
    fn without_all_its_imperfections_a_vehicle_is_the_ideal_one() {
        let drawn = Actuators::drawn(3);
        let all = Imperfection::ALL
            .into_iter()
            .fold(drawn, Actuators::without);
        assert_eq!(all, Actuators::IDEAL);
        // Each switches off something of its own, and names itself.
        for i in Imperfection::ALL {
            assert_ne!(drawn.without(i), drawn, "{i:?}");
            assert_eq!(i.name().parse(), Ok(i));
        }
        assert!(
            "play"
                .parse::<Imperfection>()
                .unwrap_err()
                .contains("backlash")
        );
    }

    #[test]
    fn vehicles_differ_by_seed_and_stay_in_their_ranges() {
        let (a, b) = (Actuators::drawn(1), Actuators::drawn(2));
        assert_ne!(a, b);
        assert_eq!(a, Actuators::drawn(1));
        for v in (1..50).map(Actuators::drawn) {
            for s in v.servos {
                assert!(s.trim_deg.abs() <= 0.6 && (0.4..=1.6).contains(&s.deadband_units));
                assert!((0.93..=1.07).contains(&s.gain_left));
            }
            assert!(v.esc.top_speed_mps[1] <= v.esc.top_speed_mps[0]);
            assert!((0.004..=0.012).contains(&v.frame_latency_s));
        }
    }
}
