//! A path that learns the floor's new looks: taught once, repeated on the days after as
//! leaves move and come, dirt shifts and spots get scuffed (`groundtrack_sim::floor_change`),
//! keeping an experience of each registered image it finds clearly and trying those first
//! the next time. On the 10 m straight (leaves on wood, to be quick), through the path
//! file as `sim --path` and `run` use it: each day's experiences appended to the file,
//! the file read back the next day.

#![allow(clippy::unwrap_used)] // tests may unwrap

use std::num::NonZeroU32;
use std::path::Path;

use crate::common::temp_dir;
use groundtrack::files::input_file::Budget;
use groundtrack::files::path_store;
use groundtrack::harness::sim_run::{SimRun, simulate};
use groundtrack::report::{Report, Taught};
use groundtrack_registry::experience::MAX_PER_IMAGE;
use groundtrack_registry::{ExperienceMode, PathParams, SearchConfig, TaughtPath, path_file};
use groundtrack_sim::{FloorChange, Scenario, SimConfig, VehicleModel, VehicleParams};

fn on_day(day: u32) -> Scenario {
    let mut scenario = Scenario::build("straight", 1).unwrap();
    let change = FloorChange {
        day: NonZeroU32::new(day).unwrap(),
        ..FloorChange::default()
    };
    scenario.change_floor(&change, 1);
    scenario
}

/// One leg on `day`, of the path in `file` (taught now when there is none yet, and what
/// the simulator knew of it kept in `taught`).
fn repeat(file: &Path, taught: &mut Option<Taught>, day: u32, experiences: ExperienceMode) -> Report {
    let config = SimConfig {
        vehicle: VehicleParams::of(VehicleModel::Imperfect { seed: 1 }),
        ..SimConfig::default()
    };
    let search = SearchConfig {
        experiences,
        ..SearchConfig::default()
    };
    let mut run = SimRun {
        search,
        ..SimRun::new(on_day(day), config.clone())
    };
    if file.exists() {
        let cam = &config.camera;
        let params = PathParams::new(cam.width, cam.height, cam.mm_per_px);
        let kept = path_store::load_for(file, &params, &mut Budget::default()).unwrap();
        if experiences == ExperienceMode::Learn {
            run.learn = Some(kept.learner().unwrap());
        }
        run.path = Some(kept.path);
        run.taught = taught.clone();
    } else {
        run.save_path = Some(file.to_owned());
    }
    let outcome = simulate(run).unwrap();
    if taught.is_none() {
        *taught = outcome.taught;
    }
    let report = outcome.report;
    let a = &report.absolute_search;
    println!(
        "day {day} {}: {} accepted ({} of experiences), {} rejected, {} wrongly, {} kept, \
         tries {:.2} mean; deviation {:?}",
        experiences.name(),
        a.accepted,
        a.accepted_experience,
        a.rejected,
        a.false_accepted,
        a.experiences_kept,
        a.tries.mean,
        report.repeat.deviation_mm
    );
    report
}

fn loaded(file: &Path) -> TaughtPath {
    path_file::load(file).unwrap().path
}

#[test]
fn the_path_learns_the_floor_of_the_days_after() {
    let dir = temp_dir("floor-days");
    let file = dir.join("straight.gtpath");
    let bytes = || std::fs::metadata(&file).unwrap().len();
    let mut taught = None;
    let day1 = repeat(&file, &mut taught, 1, ExperienceMode::Learn);
    let after_day1 = loaded(&file);
    let images = after_day1.len();
    let kept1 = after_day1.experiences().total();
    assert_eq!(kept1 as u64, day1.absolute_search.experiences_kept);
    // Nearly every image found clearly the next day keeps its look.
    assert!(kept1 * 10 >= images * 7, "{kept1} of {images} images");
    let size1 = bytes();

    let day2 = repeat(&file, &mut taught, 2, ExperienceMode::Learn);
    let day3 = repeat(&file, &mut taught, 3, ExperienceMode::Learn);
    let day3_alone = repeat(&file, &mut taught, 3, ExperienceMode::Off);
    let after_day3 = loaded(&file);
    // The file grew by one record of 1 988 bytes for each experience kept.
    let grown = bytes() - size1;
    let kept = day2.absolute_search.experiences_kept + day3.absolute_search.experiences_kept;
    assert_eq!(grown, kept * 1988);
    assert!((0..images).all(|i| after_day3.experiences().count(i) <= MAX_PER_IMAGE));
    // Day 3 tried the experiences of days 1 and 2 first and found most images in them.
    let (learnt, alone) = (&day3.absolute_search, &day3_alone.absolute_search);
    let before_day3 = kept1 + day2.absolute_search.experiences_kept as usize;
    assert_eq!(learnt.experiences_before, before_day3.min(images * MAX_PER_IMAGE));
    assert!(learnt.accepted_experience * 10 >= learnt.accepted * 8, "{learnt:?}");
    assert!(learnt.rejected <= alone.rejected, "{learnt:?} against {alone:?}");
    for r in [&day1, &day2, &day3, &day3_alone] {
        assert_eq!(r.absolute_search.false_accepted, 0);
        assert_eq!(r.stopped, None);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
