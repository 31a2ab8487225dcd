//! The paper's experiments (method.md §7), each run in the simulator as the tests run them: the
//! fundamental test (open-loop odometry over 10 m on every floor), the carpet test (the
//! four-quadrant rule on and off), the indoor course for 10.5 round trips and the outdoor
//! path repeated the next day — and, beyond the paper, both steering laws on five imperfect
//! vehicles indoors, and the outdoor path repeated over days as its floor changes, learning
//! and not. A quick plan runs each shorter, for CI.

use std::num::NonZeroU32;

use anyhow::{Context, Result};
use groundtrack_control::{ControlParams, Law};
use groundtrack_registry::{ExperienceMode, QuadrantRule, SearchConfig};
use groundtrack_sim::{
    Floor, FloorChange, Material, Scenario, SimConfig, SimWorld, VehicleModel, VehicleParams,
    Weather,
};

use crate::harness::floor_days::{Repeat, Repeated, repeat_days};
use crate::harness::open_loop::{self, Odometry, Script};
use crate::harness::sim_run::{Course, SimRun, simulate};
use crate::report::Report;
use crate::report::trace::Trace;

/// How long each experiment runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plan {
    /// As the paper: 10 m fundamental drives, 10.5 round trips indoor, the whole outdoor
    /// path there and back.
    Full,
    /// Each of them shorter (2 m drives, one leg indoor, 30 m outdoor one way): minutes.
    Quick,
}

impl Plan {
    /// The fundamental test's distance, metres.
    pub fn drive_m(self) -> f64 {
        match self {
            Plan::Full => 10.0,
            Plan::Quick => 2.0,
        }
    }

    /// Legs of the indoor repeat.
    pub fn indoor_legs(self) -> u32 {
        match self {
            Plan::Full => 21,
            Plan::Quick => 1,
        }
    }

    /// The imperfect vehicles (seeds 1 to this) that drive the indoor course with each law.
    pub fn vehicles(self) -> u64 {
        match self {
            Plan::Full => 5,
            Plan::Quick => 2,
        }
    }

    /// The outdoor path's days (`floor_days`): its periods, and the repeats, one leg each.
    pub fn days(self) -> (usize, Vec<Repeat>) {
        let learn = |change, name: &str| day_repeat(change, learning(), name);
        let alone = |change, name: &str| day_repeat(change, search_alone(), name);
        let wet = FloorChange {
            weather: Weather::Wet,
            ..day(6)
        };
        match self {
            Plan::Full => {
                let mut repeats: Vec<Repeat> = (1..=5)
                    .map(|n| learn(day(n), &format!("day {n}")))
                    .collect();
                repeats.push(learn(wet, "day 6, wet"));
                repeats.push(alone(day(3), "day 3, the search alone"));
                repeats.push(alone(day(5), "day 5, the search alone"));
                repeats.push(alone(wet, "day 6, wet, the search alone"));
                (groundtrack_sim::OUTDOOR_PERIODS, repeats)
            }
            Plan::Quick => (
                1,
                vec![
                    learn(day(1), "day 1"),
                    learn(day(2), "day 2"),
                    alone(day(2), "day 2, the search alone"),
                ],
            ),
        }
    }

    /// Periods of the outdoor route (30.4 m each) and legs repeated.
    pub fn outdoor(self) -> (usize, u32) {
        match self {
            Plan::Full => (groundtrack_sim::OUTDOOR_PERIODS, 2),
            Plan::Quick => (1, 1),
        }
    }
}

/// The speeds of the fundamental test, m/s (the paper's cruise, and fast).
pub const SPEEDS_MPS: [f64; 2] = [0.26, 0.9];

/// How the fundamental test steers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Steering {
    /// Straight ahead, as the paper.
    Straight,
    /// S-curves both ways (about 1.5 m radius).
    SCurves,
}

impl Steering {
    /// Both, in the report's order.
    pub const BOTH: [Steering; 2] = [Steering::Straight, Steering::SCurves];

    /// As the report names it.
    pub fn name(self) -> &'static str {
        match self {
            Steering::Straight => "straight",
            Steering::SCurves => "S-curves",
        }
    }
}

/// One drive of the fundamental test.
#[derive(Clone, Debug)]
pub struct Drive {
    /// The floor.
    pub material: Material,
    /// Straight or curving.
    pub steering: Steering,
    /// m/s.
    pub speed_mps: f64,
    /// What the odometry measured.
    pub odometry: Odometry,
}

/// `material`'s floor as the fundamental test lays it (seed 1, a 2048² tile).
pub fn floor_of(material: Material) -> Result<Floor> {
    Ok(Floor::uniform(material.generate(1, 2048)?))
}

/// Drives `distance_m` on `floor` (of `material`) and tracks every frame.
pub fn fundamental(
    material: Material,
    floor: &Floor,
    steering: Steering,
    speed_mps: f64,
    distance_m: f64,
) -> Result<Drive> {
    let config = SimConfig {
        seed: 1,
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(open_loop::straight_on(floor.clone()), config);
    let mut tracker = open_loop::tracker_for(&world)?;
    let script = Script {
        throttle: (speed_mps * 100.0).round() as i8,
        steer: match steering {
            Steering::Straight => open_loop::straight,
            Steering::SCurves => open_loop::s_curves,
        },
        distance_m,
    };
    let mut odometry = open_loop::drive(&mut world, &mut tracker, &script, |_, _| ())
        .with_context(|| format!("the fundamental test on {}", material.name()))?;
    // The figures are kept; the per-frame steps are not needed any more.
    odometry.steps = Vec::new();
    odometry.truth = Vec::new();
    Ok(Drive {
        material,
        steering,
        speed_mps,
        odometry,
    })
}

/// A teach-and-repeat run: its report and course.
#[derive(Clone, Debug)]
pub struct Closed {
    /// The report.
    pub report: Report,
    /// Every frame and search.
    pub trace: Trace,
}

/// The world of `seed`'s imperfect vehicle (docs/vehicle.md).
fn vehicle(seed: u64) -> SimConfig {
    SimConfig {
        vehicle: VehicleParams::of(VehicleModel::Imperfect { seed }),
        ..SimConfig::default()
    }
}

/// Teaches `scenario` (seed 1) with the virtual pilot on vehicle 1 (as `sim` does) and
/// repeats it for `legs` legs in lock-step, keeping the course.
pub fn teach_and_repeat(scenario: Scenario, legs: u32, search: SearchConfig) -> Result<Closed> {
    let name = scenario.name.clone();
    let outcome = simulate(SimRun {
        legs: NonZeroU32::new(legs).unwrap_or(NonZeroU32::MIN),
        search,
        course: Course::Kept,
        ..SimRun::new(scenario, vehicle(1))
    })
    .with_context(|| format!("the {name} run"))?;
    Ok(Closed {
        report: outcome.report,
        trace: outcome.trace.unwrap_or_default(),
    })
}

/// The carpet test: the path taught on wood, a carpet tile laid across it, repeated once
/// with the quadrant rule `rule` (method.md §4).
pub fn carpet(rule: QuadrantRule) -> Result<Closed> {
    let search = SearchConfig {
        quadrant_rule: rule,
        ..SearchConfig::default()
    };
    teach_and_repeat(Scenario::build("carpet", 1)?, 1, search)
}

/// The indoor course: 13.4 m through four gates, repeated for `legs` legs by vehicle 1
/// with the curve law.
pub fn indoor(legs: u32) -> Result<Closed> {
    teach_and_repeat(Scenario::build("indoor", 1)?, legs, SearchConfig::default())
}

/// The outdoor path over `periods` of its pattern, repeated the next day (duller light,
/// leaves and dirt) for `legs` legs.
pub fn outdoor(periods: usize, legs: u32) -> Result<Closed> {
    teach_and_repeat(
        Scenario::outdoor(1, periods)?,
        legs,
        SearchConfig::default(),
    )
}

/// The floor on day `n` after teaching.
fn day(n: u32) -> FloorChange {
    FloorChange {
        day: NonZeroU32::new(n).unwrap_or(NonZeroU32::MIN),
        ..FloorChange::default()
    }
}

fn day_repeat(change: FloorChange, search: SearchConfig, name: &str) -> Repeat {
    Repeat {
        change,
        search,
        name: name.into(),
    }
}

/// Ours, learning.
fn learning() -> SearchConfig {
    SearchConfig {
        experiences: ExperienceMode::Learn,
        ..SearchConfig::default()
    }
}

/// Ours, the taught images alone (the default).
fn search_alone() -> SearchConfig {
    SearchConfig::default()
}

/// The outdoor path over `periods` taught once by vehicle 1 into a path file of its own
/// (in a directory of this process's under the system's temporary one, removed after),
/// then repeated one leg on each of `repeats` in turn, through the file (`floor_days`).
pub fn days(periods: usize, repeats: &[Repeat]) -> Result<Vec<Repeated>> {
    let dir = std::env::temp_dir().join(format!("groundtrack-eval-days-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| dir.display().to_string())?;
    let file = dir.join("outdoor.gtpath");
    // Left by an earlier process of the same number: nobody's but an eval's.
    if file.exists() {
        std::fs::remove_file(&file).with_context(|| file.display().to_string())?;
    }
    let outdoor = |change: &FloorChange| {
        let mut s = Scenario::outdoor(1, periods)?;
        s.change_floor(change, 1);
        Ok(s)
    };
    let days = repeat_days(
        outdoor,
        &vehicle(1),
        NonZeroU32::MIN,
        repeats,
        &file,
        |_| {},
    )
    .context("the outdoor path's days");
    // Removed whatever became of the run.
    let _ = std::fs::remove_dir_all(&dir);
    days
}

/// The two steering laws, in the tables' order: ours, then the paper's.
pub fn laws() -> [Law; 2] {
    [ControlParams::default().law, Law::Paper]
}

/// One vehicle's indoor run with one law.
#[derive(Clone, Debug)]
pub struct Following {
    /// The vehicle's seed (docs/vehicle.md).
    pub vehicle: u64,
    /// "curve" or "paper".
    pub law: &'static str,
    /// The run's report (no course kept).
    pub report: Report,
}

/// The indoor course taught and repeated for `legs` legs by the imperfect vehicle `seed`,
/// steered by `law`.
pub fn following(seed: u64, law: &Law, legs: u32) -> Result<Following> {
    let config = vehicle(seed);
    let outcome = simulate(SimRun {
        legs: NonZeroU32::new(legs).unwrap_or(NonZeroU32::MIN),
        law: law.clone(),
        ..SimRun::new(Scenario::build("indoor", 1)?, config)
    })
    .with_context(|| format!("vehicle {seed} indoor, the {} law", law.name()))?;
    Ok(Following {
        vehicle: seed,
        law: law.name(),
        report: outcome.report,
    })
}
