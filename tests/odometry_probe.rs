//! Temporary probe.
#![allow(clippy::unwrap_used)]
mod common;
use common::*;
use groundtrack_vehicle::sim::{Floor, Material};

#[test]
fn probe() {
    let only = std::env::var("ONLY").ok();
    for m in Material::ALL {
        if only.as_deref().is_some_and(|o| o != m.name()) {
            continue;
        }
        let floor = Floor::uniform(m.generate(1, 2048).unwrap());
        for (speed, steer, name) in [
            (26, straight as fn(f64) -> f64, "straight"),
            (90, straight, "straight"),
            (26, s_curves, "curves"),
            (90, s_curves, "curves"),
        ] {
            let t = std::time::Instant::now();
            let o = run(
                floor_scenario(floor.clone()),
                &Script {
                    throttle: speed,
                    steer,
                    distance_m: 10.0,
                },
                1,
            );
            let unref: usize = o.steps.iter().map(|s| s.unrefined).sum();
            println!(
                "{:8} {speed} {name:8} length {:6.3}% end {:6.3}% heading {:6.3} deg/m lost {} unref {unref} minq {:.2} in {:.1}s",
                m.name(),
                o.length_error_pct,
                o.end_error_pct,
                o.heading_drift_deg_per_m,
                o.lost_frames,
                o.min_quality,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
