//! A path that learns the floor's new looks: taught once, repeated on the days after as
//! leaves move and come, dirt shifts and spots get scuffed (`groundtrack_sim::floor_change`),
//! keeping an experience of each registered image it finds clearly and searching with
//! those the next time — through the path file as `sim --path` and `run` use it
//! (`groundtrack::harness::floor_days`). On the 10 m straight (leaves on wood, to be
//! quick); the outdoor path's days are `#[ignore]`d (about 20 minutes), run by hand.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;

use crate::common::temp_dir;
use groundtrack::harness::floor_days::{Repeat, Repeated, repeat_days};
use groundtrack_registry::experience::MAX_PER_IMAGE;
use groundtrack_registry::{ExperienceMode, SearchConfig, path_file};
use groundtrack_sim::{FloorChange, Scenario, SimConfig, VehicleModel, VehicleParams, Weather};

fn day(n: u32) -> FloorChange {
    FloorChange {
        day: NonZeroU32::new(n).unwrap(),
        ..FloorChange::default()
    }
}

fn repeat(change: FloorChange, experiences: ExperienceMode, name: &str) -> Repeat {
    Repeat {
        change,
        search: SearchConfig {
            experiences,
            ..SearchConfig::default()
        },
        name: name.into(),
    }
}

fn vehicle_1() -> SimConfig {
    SimConfig {
        vehicle: VehicleParams::of(VehicleModel::Imperfect { seed: 1 }),
        ..SimConfig::default()
    }
}

/// One line a repeat.
fn print(r: &Repeated) {
    let a = &r.report.absolute_search;
    let dev = r.report.repeat.deviation_mm.unwrap_or_default();
    println!(
        "{}: {} searched, {} rejected, {} wrongly, {} of experiences ({} kept, {} before), \
         looks {:.2} mean, {:.1} / {:.1} ms; deviation {:.3} / {:.2} mm; file {} bytes, \
         read in {:.1} ms",
        r.repeat.name,
        a.attempted,
        a.rejected,
        a.false_accepted,
        a.accepted_experience,
        a.experiences_kept,
        a.experiences_before,
        a.looks.mean,
        a.ms.mean,
        a.ms.p99,
        dev.mean,
        dev.max,
        r.file_bytes,
        r.load_ms
    );
}

#[test]
fn the_path_learns_the_floor_of_the_days_after() {
    let dir = temp_dir("floor-days");
    let file = dir.join("straight.gtpath");
    let straight = |change: &FloorChange| {
        let mut s = Scenario::build("straight", 1)?;
        s.change_floor(change, 1);
        Ok(s)
    };
    let repeats = [
        repeat(day(1), ExperienceMode::Learn, "day 1"),
        repeat(day(2), ExperienceMode::Learn, "day 2"),
        repeat(day(2), ExperienceMode::Off, "day 2, search alone"),
    ];
    let one_leg = NonZeroU32::MIN;
    let days = repeat_days(straight, &vehicle_1(), one_leg, &repeats, &file, print).unwrap();
    let [day1, day2, alone] = [&days[0], &days[1], &days[2]].map(|r| &r.report);
    let images = path_file::load(&file).unwrap().path.len();
    // Nearly every image found clearly the next day keeps its look.
    let kept1 = day1.absolute_search.experiences_kept as usize;
    assert!(kept1 * 10 >= images * 7, "{kept1} of {images} images");
    // The file grew by one record of 1 988 bytes for each experience kept.
    let kept2 = day2.absolute_search.experiences_kept;
    assert_eq!(days[1].file_bytes - days[0].file_bytes, kept2 * 1988);
    assert_eq!(
        days[2].file_bytes, days[1].file_bytes,
        "the search alone keeps none"
    );
    let path = path_file::load(&file).unwrap().path;
    assert!((0..images).all(|i| path.experiences().count(i) <= MAX_PER_IMAGE));
    assert_eq!(path.experiences().total(), kept1 + kept2 as usize);
    // Day 2 searched each image with day 1's look beside it and took quadrants of it in 116
    // of 194 accepted searches (measured).
    let (learnt, search_alone) = (&day2.absolute_search, &alone.absolute_search);
    assert_eq!(learnt.experiences_before, kept1);
    assert!(
        learnt.accepted_experience * 10 >= learnt.accepted * 4,
        "{learnt:?}"
    );
    assert!(
        learnt.rejected <= search_alone.rejected,
        "{learnt:?} against {search_alone:?}"
    );
    for r in [day1, day2, alone] {
        assert_eq!(r.absolute_search.false_accepted, 0);
        assert_eq!(r.stopped, None);
        let dev = r.repeat.deviation_mm.unwrap();
        assert!(dev.max < 0.5, "{dev:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The outdoor path (243 m) taught, then one leg a day for five days, learning with the
/// search for changing floors, then in the wet (the sixth day); printed a line a day.
#[test]
#[ignore = "about 20 minutes; run by hand"]
fn outdoor_over_five_days_and_in_the_wet() {
    let dir = temp_dir("floor-days-outdoor");
    let file = dir.join("outdoor.gtpath");
    let outdoor = |change: &FloorChange| {
        let mut s = Scenario::build("outdoor", 1)?;
        s.change_floor(change, 1);
        Ok(s)
    };
    let mut repeats: Vec<Repeat> = (1..=5)
        .map(|n| repeat(day(n), ExperienceMode::Learn, &format!("day {n}")))
        .collect();
    let wet = FloorChange {
        weather: Weather::Wet,
        ..day(6)
    };
    repeats.push(repeat(wet, ExperienceMode::Learn, "day 6, wet"));
    let one_leg = NonZeroU32::MIN;
    // The search for changing floors (decision 0036), learning.
    for r in &mut repeats {
        r.search = SearchConfig {
            experiences: ExperienceMode::Learn,
            ..SearchConfig::for_changing_floors()
        };
    }
    let days = repeat_days(outdoor, &vehicle_1(), one_leg, &repeats, &file, print).unwrap();
    // Measured on 2026-12-25 (differences capped, two-nearby): 22, 22, 33, 26 and 33 of
    // 4 791 searches rejected on days 1 to 5, 81 in the wet, none wrongly; deviation at
    // most 0.41–0.61 mm dry, 0.87 mm wet.
    for r in &days {
        let a = &r.report.absolute_search;
        assert_eq!(a.false_accepted, 0, "{}", r.repeat.name);
        let dev = r.report.repeat.deviation_mm.unwrap();
        let (rejected, dev_mm) = match r.repeat.change.weather {
            Weather::Dry => (50, 0.92),
            Weather::Wet => (122, 1.3),
        };
        assert!(a.rejected <= rejected, "{}: {a:?}", r.repeat.name);
        assert!(dev.max <= dev_mm, "{}: {dev:?}", r.repeat.name);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
