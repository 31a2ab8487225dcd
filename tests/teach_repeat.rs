//! Teach and repeat with every real piece (`groundtrack::teach_repeat`): the pilot teaches
//! the `indoor` route, then the vehicle drives one round trip by itself, localized by the
//! tracker and the absolute search. Bounds of issue 5 for this route (max 10 mm, mean
//! 2 mm; the paper over 10.5 round trips: 20.3 and 4.4 mm). Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack::teach_repeat::teach_and_repeat;
use groundtrack_vehicle::sim::{Scenario, SimConfig};

#[test]
fn indoor_one_round_trip() {
    let r = teach_and_repeat(
        Scenario::build("indoor", 1).unwrap(),
        SimConfig::default(),
        2,
    )
    .unwrap();
    println!("{r:?}");
    assert_eq!(r.stopped, None);
    assert_eq!(r.completed_legs, 2);
    // One search per registered image and leg, all agreeing: the floor did not change.
    assert_eq!((r.accepted, r.rejected), (2 * r.images as u32, 0));
    assert!(r.found_mm.1 <= 1.0, "search found {:.2} mm", r.found_mm.1);
    assert_eq!(r.pole_contacts, 0);
    assert!(r.deviation_mm.1 <= 10.0, "{:.2} mm", r.deviation_mm.1);
    assert!(r.deviation_mm.0 <= 2.0, "{:.2} mm", r.deviation_mm.0);
}
