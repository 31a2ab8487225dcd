//! The pipeline's controller in a closed loop on the simulated vehicle, localized by the
//! truth (`groundtrack::harness::truth_loop`; the pipeline puts the tracker and the
//! absolute search in its place): taught by the virtual pilot on the `indoor` route, one
//! way point every 5 cm, then driven forward and back from a start 8 mm and 2° off. It
//! checks the signs of each law in both directions, the way-point selection and the stop
//! at each end, and sets the curve law beside the paper's on five imperfect vehicles.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;

use groundtrack::harness::sim_run::{Throttle, control_params};
use groundtrack::harness::truth_loop::{Followed, Taught, TruthLoop, follow};
use groundtrack_control::{ControlParams, Law};
use groundtrack_sim::{Imperfection, Scenario, SimConfig, VehicleModel, VehicleParams};

/// The indoor route taught and driven forward and back by `law` on `vehicle`.
fn drive(vehicle: VehicleModel, law: &Law) -> Followed {
    drive_vehicle(VehicleParams::of(vehicle), law)
}

/// The same on a vehicle with some of its imperfections switched off.
fn drive_vehicle(vehicle: VehicleParams, law: &Law) -> Followed {
    let model = vehicle.model;
    let scenario = Scenario::build("indoor", 1).unwrap();
    let config = SimConfig {
        vehicle,
        ..SimConfig::default()
    };
    let control = control_params(&scenario, &config, &Throttle::of(&config), law).unwrap();
    let f = follow(TruthLoop {
        scenario,
        config,
        control,
        legs: NonZeroU32::new(2).unwrap(),
        start_offset: (0.008, 2f64.to_radians()),
        taught: Taught::ByPilot,
    })
    .unwrap();
    println!(
        "vehicle {model}, {} law: forward {:.2} / {:.2} mm, {:.3}°; reverse {:.2} / {:.2} mm, \
         {:.3}°; stopped {:.1?} mm short of the ends; steering power at the images' {:.1}/m \
         {:.4} units²",
        law.name(),
        f.deviation_mm[0].mean,
        f.deviation_mm[0].max,
        f.heading_deg[0].mean,
        f.deviation_mm[1].mean,
        f.deviation_mm[1].max,
        f.heading_deg[1].mean,
        f.end_mm,
        1.0 / f.spacing_m,
        f.steering_power_at_images(),
    );
    assert_eq!(f.end_mm.len(), 2, "both legs ended");
    assert_eq!(f.pole_contacts, 0, "a pole was touched");
    f
}

#[test]
fn the_papers_law_follows_the_taught_path_both_ways() {
    // With perfect localization the paper's law alone stays within 5 mm (3.2 measured),
    // leaving most of the 10 mm the whole system may use to the localization. With the
    // turn's sign not flipped for reverse legs, the reverse leg leaves the path for good.
    let f = drive(VehicleModel::Ideal, &Law::Paper);
    for d in f.deviation_mm {
        assert!(d.max <= 5.0, "{d:?}");
    }
    // 0.5–0.9 mm short (measured): the throttle cut where the vehicle rolls on to the end.
    for end in &f.end_mm {
        assert!(end.abs() <= 1.4, "stopped {end:.1} mm short of the end");
    }
}

#[test]
fn the_curve_law_follows_closer_and_smoother_on_five_imperfect_vehicles() {
    let curve = ControlParams::default().law;
    for seed in 1..=5 {
        let vehicle = VehicleModel::Imperfect { seed };
        let ours = drive(vehicle, &curve);
        let paper = drive(vehicle, &Law::Paper);
        for end in &ours.end_mm {
            // 0.9–1.7 mm short (measured; with a profile that braked as if the drive
            // were only delayed, 10–20 mm past).
            assert!(end.abs() <= 2.5, "stopped {end:.1} mm short of the end");
        }
        for way in 0..2 {
            let (o, p) = (ours.deviation_mm[way], paper.deviation_mm[way]);
            // Measured: 0.04–0.06 mean, 0.16–0.24 max mm, 0.03–0.06° (issue 31's ceilings
            // 0.5 mm, 2.0 mm, 0.1°), the paper's law 16–32 times the mean. (With the
            // camera's slide on the path's own turn steered off a second time, 0.05–0.23
            // and 0.18–0.58 mm.)
            assert!(o.mean <= 0.09 && o.max <= 0.36, "vehicle {seed}: {o:?}");
            assert!(
                o.mean * 10.0 <= p.mean,
                "vehicle {seed}: {o:?} against {p:?}"
            );
            assert!(ours.heading_deg[way].mean <= 0.09, "{:?}", ours.heading_deg);
        }
        // No tooth every 5 cm: the steering's power at the images' spatial frequency at
        // most a tenth of the paper's law's (issue 31); measured a 30th to a 41st.
        let (o, p) = (
            ours.steering_power_at_images(),
            paper.steering_power_at_images(),
        );
        assert!(o <= p / 20.0, "vehicle {seed}: {o:.4} against {p:.4}");
    }
}

/// The steering's strongest oscillation along the settled part of the legs (from 0.5 to
/// 20 cycles per metre, below which is the trim's slow settling): its power, units², and
/// where.
fn hunting(f: &Followed) -> (f64, f64) {
    (5..=200)
        .map(|k| f64::from(k) * 0.1)
        .map(|per_m| (f.steering_power(per_m), per_m))
        .fold((0.0, 0.0), |best, p| if p.0 > best.0 { p } else { best })
}

/// An exactly straight path (no teacher's wobble), started on it: the steering on the
/// ideal vehicle holds perfectly still; on the five imperfect ones the servos' backlash
/// leaves a small limit cycle, which is gone with the backlash switched off (the dead band
/// alone leaves none).
#[test]
fn on_a_straight_path_the_steering_hunts_only_in_the_backlash() {
    let drive = |model: VehicleModel, without: &[Imperfection]| {
        let scenario = Scenario::build("straight", 1).unwrap();
        let vehicle = (without.iter()).fold(VehicleParams::of(model), |v, &i| v.without(i));
        let config = SimConfig {
            vehicle,
            ..SimConfig::default()
        };
        let law = ControlParams::default().law;
        let control = control_params(&scenario, &config, &Throttle::of(&config), &law).unwrap();
        let f = follow(TruthLoop {
            scenario,
            config,
            control,
            legs: NonZeroU32::new(2).unwrap(),
            start_offset: (0.0, 0.0),
            taught: Taught::Exactly,
        })
        .unwrap();
        let (power, per_m) = hunting(&f);
        let max_mm = f
            .deviation_mm
            .map(|d| d.max)
            .into_iter()
            .fold(0.0, f64::max);
        println!(
            "vehicle {model} without {without:?}: the steering's strongest oscillation \
             {power:.4} units² at {per_m:.1}/m; deviation at most {max_mm:.3} mm"
        );
        (power, max_mm)
    };
    assert_eq!(drive(VehicleModel::Ideal, &[]), (0.0, 0.0));
    for seed in 1..=5 {
        let vehicle = VehicleModel::Imperfect { seed };
        // Measured: 0.03–0.23 units² at 0.8–2.3 cycles/m (an amplitude 2√P of 0.3–1
        // unit, 0.05–0.15°), 0.13–0.29 mm at most.
        let (hunting, max_mm) = drive(vehicle, &[]);
        assert!(hunting <= 0.35 && max_mm <= 0.45, "vehicle {seed}");
        // Without the backlash: 0.008–0.035 units², at the band's lower edge (the trim's
        // settling) but for one; 2.3–13 times less.
        let (still, _) = drive(vehicle, &[Imperfection::Backlash]);
        assert!(still <= 0.053, "vehicle {seed}, no backlash: {still:.4}");
        assert!(
            hunting >= 2.0 * still,
            "vehicle {seed}: {hunting:.4} against {still:.4}"
        );
    }
}

/// What each imperfection costs the curve law: each switched off in turn on the five
/// vehicles (`--ignored`, 67 s; docs/measured.md has the table). Measured: the servos'
/// backlash is what limits it — off, the worst max falls from 0.16–0.24 to 0.09–0.19 mm
/// (the ideal vehicle 0.09) — and switching any other off moves the max by no more than
/// the runs differ anyway (−0.06 to +0.09 mm).
#[test]
#[ignore = "a table for docs/measured.md, 67 s: run with --ignored"]
fn what_each_imperfection_costs_the_curve_law() {
    let curve = ControlParams::default().law;
    let worst = |f: &Followed| f.deviation_mm.iter().map(|d| d.max).fold(0.0, f64::max);
    for seed in 1..=5 {
        let all = drive_vehicle(VehicleParams::of(VehicleModel::Imperfect { seed }), &curve);
        let mut row = format!("vehicle {seed}: all {:.2}", worst(&all));
        let mut gains = Vec::new();
        for i in Imperfection::ALL {
            let without = VehicleParams::of(VehicleModel::Imperfect { seed }).without(i);
            let f = drive_vehicle(without, &curve);
            row += &format!(", {} {:.2}", i.name(), worst(&f));
            gains.push((worst(&all) - worst(&f), i));
        }
        println!("{row} (max mm, either way)");
        let (most, which) = gains
            .iter()
            .copied()
            .fold((f64::MIN, Imperfection::Trim), |a, b| {
                if b.0 > a.0 { b } else { a }
            });
        // On vehicles 2 and 5 the backlash is one of several within the runs' spread.
        assert!(
            which == Imperfection::Backlash || most <= 0.1,
            "vehicle {seed}: {which:?} costs {most:.2} mm"
        );
    }
}
