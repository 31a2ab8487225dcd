//! The scenarios of the paper's experiments: a route, the floor along it (as taught and as
//! found when repeating), and the poles of the indoor gates.

use glam::DVec2;

use crate::SimError;
use crate::floor::{Appearance, Floor, Rect, Region, When};
use crate::floor_change::{ChangeFacts, FloorChange};
use crate::procedural::{Material, TILE_TEXELS};
use crate::route::{Route, Segment};
use crate::texture::Texture;
use groundtrack_vehicle::Pose2;

/// Names accepted by [`Scenario::build`].
pub const SCENARIOS: [&str; 4] = ["straight", "indoor", "outdoor", "carpet"];

/// Periods of the outdoor route's pattern in the scenario `outdoor` (243 m).
pub const OUTDOOR_PERIODS: usize = 8;

/// Radius of a gate pole.
pub const POLE_RADIUS_M: f64 = 0.01;

/// Clear gap between the two poles of a gate (the vehicle is 0.39 m wide).
pub const GATE_GAP_M: f64 = 0.50;

/// A route, its floor and its obstacles.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// One of [`SCENARIOS`].
    pub name: String,
    /// What the pilot drives.
    pub route: Route,
    /// What the camera sees.
    pub floor: Floor,
    /// How many of the floor's first textures lie along the route (and may be replaced by
    /// the user's own); the rest are changes made after teaching, such as a carpet tile.
    pub route_textures: usize,
    /// Centres of the gate poles, each [`POLE_RADIUS_M`] in radius.
    pub poles: Vec<DVec2>,
    /// How the floor changed since teaching, if it was changed by days ([`FloorChange`]:
    /// the outdoor scenario's is, to day 1).
    pub change: Option<ChangeFacts>,
}

impl Scenario {
    /// Whether `name` is a scenario's, without building its floor (which takes a while).
    pub fn check_name(name: &str) -> Result<(), SimError> {
        match SCENARIOS.contains(&name) {
            true => Ok(()),
            false => Err(SimError::UnknownScenario(name.into())),
        }
    }

    /// Builds scenario `name` with procedural textures from `seed`.
    pub fn build(name: &str, seed: u64) -> Result<Scenario, SimError> {
        let tex = |m: Material, k: u64| m.generate(seed.wrapping_add(k), TILE_TEXELS);
        let start = Pose2::default();
        match name {
            "straight" => Ok(Scenario {
                name: name.into(),
                route: Route::from_segments(start, &[Segment::Straight(10.0)]),
                floor: Floor::uniform(tex(Material::WoodGrain, 0)?),
                route_textures: 1,
                poles: Vec::new(),
                change: None,
            }),
            "carpet" => {
                let mut floor = Floor::uniform(tex(Material::WoodGrain, 0)?);
                floor.textures.push(tex(Material::CarpetTile, 1)?);
                floor.regions.push(Region {
                    area: Rect::new(5.0, -0.25, 5.5, 0.25),
                    texture: 1,
                    when: When::RepeatOnly,
                });
                Ok(Scenario {
                    name: name.into(),
                    route: Route::from_segments(start, &[Segment::Straight(10.0)]),
                    floor,
                    route_textures: 1,
                    poles: Vec::new(),
                    change: None,
                })
            }
            "indoor" => indoor(tex(Material::WoodGrain, 0)?),
            "outdoor" => Scenario::outdoor(seed, OUTDOOR_PERIODS),
            other => Err(SimError::UnknownScenario(other.into())),
        }
    }

    /// The outdoor scenario over `periods` of its 30.4 m pattern (two arcs each way between
    /// straights), its six floors in bands along it, at most [`OUTDOOR_PERIODS`] (243 m, the
    /// paper's campus path); fewer make a shorter run of the same kind.
    pub fn outdoor(seed: u64, periods: usize) -> Result<Scenario, SimError> {
        let materials = [
            Material::Asphalt,
            Material::BrickPavers,
            Material::Concrete,
            Material::Gravel,
            Material::GrassSoil,
            Material::WoodGrain,
        ];
        let textures = materials
            .iter()
            .enumerate()
            .map(|(k, &m)| m.generate(seed.wrapping_add(k as u64), TILE_TEXELS))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(outdoor(textures, seed, periods.clamp(1, OUTDOOR_PERIODS)))
    }

    /// Lays `change` over the repeat's floor in place of any change there (the outdoor
    /// scenario's repeat is day 1 already; the others' floors are unchanged until
    /// changed), objects placed from `seed`; what it laid, for the report.
    pub fn change_floor(&mut self, change: &FloorChange, seed: u64) -> ChangeFacts {
        let facts = change.apply(&mut self.floor, &self.route, seed);
        self.change = Some(facts.clone());
        facts
    }

    /// Replaces the textures along the route with `textures`, in order; a single texture
    /// covers the whole route.
    pub fn replace_textures(&mut self, textures: Vec<Texture>) {
        if textures.len() == 1 && self.route_textures > 1 {
            let keep = self.route_textures;
            self.floor.regions.retain(|r| r.texture >= keep);
            for r in &mut self.floor.regions {
                r.texture = r.texture + 1 - keep;
            }
            self.floor.textures.drain(1..keep);
            self.route_textures = 1;
        }
        for (slot, texture) in self
            .floor
            .textures
            .iter_mut()
            .zip(textures)
            .take(self.route_textures)
        {
            *slot = texture;
        }
    }
}

fn indoor(wood: Texture) -> Result<Scenario, SimError> {
    let arc = |radius_m, angle_deg| Segment::Arc {
        radius_m,
        angle_deg,
    };
    let segments = [
        Segment::Straight(1.5),
        arc(1.2, 90.0),
        Segment::Straight(1.5),
        arc(1.5, -90.0),
        Segment::Straight(1.6),
        arc(1.2, -60.0),
        arc(1.5, 60.0),
        Segment::Straight(1.7),
    ];
    let route = Route::from_segments(Pose2::default(), &segments);
    // Gates on the straights: 0.9 m after the start, half-way along the second and third
    // straights, and 0.85 m before the goal.
    let starts: Vec<f64> = segments
        .iter()
        .scan(0.0, |s, seg| {
            let start = *s;
            *s += seg.length_m();
            Some(start)
        })
        .collect();
    let gates = [
        0.9,
        starts[2] + 0.75,
        starts[4] + 0.8,
        route.length_m() - 0.85,
    ];
    let offset = GATE_GAP_M / 2.0 + POLE_RADIUS_M;
    let poles = gates
        .iter()
        .flat_map(|&s| {
            let p = route.at(s);
            [
                p.transform_point(DVec2::new(0.0, offset)),
                p.transform_point(DVec2::new(0.0, -offset)),
            ]
        })
        .collect();
    Ok(Scenario {
        name: "indoor".into(),
        route,
        floor: Floor::uniform(wood),
        route_textures: 1,
        poles,
        change: None,
    })
}

fn outdoor(textures: Vec<Texture>, seed: u64, periods: usize) -> Scenario {
    let arc = |radius_m, angle_deg| Segment::Arc {
        radius_m,
        angle_deg,
    };
    let pattern = [
        Segment::Straight(11.0),
        arc(4.0, 25.0),
        Segment::Straight(6.0),
        arc(4.0, -50.0),
        Segment::Straight(6.0),
        arc(4.0, 25.0),
    ];
    let segments: Vec<Segment> = pattern
        .iter()
        .cycle()
        .take(pattern.len() * periods)
        .copied()
        .collect();
    let route = Route::from_segments(Pose2::default(), &segments);
    // The route runs along +x: each texture takes one band of x, in sequence.
    let x_end = route.end().x_m;
    let band = x_end / textures.len() as f64;
    let regions = (1..textures.len())
        .map(|k| Region {
            area: Rect::new(
                k as f64 * band,
                -1e3,
                if k + 1 == textures.len() {
                    1e4
                } else {
                    (k + 1) as f64 * band
                },
                1e3,
            ),
            texture: k,
            when: When::Always,
        })
        .collect();
    let route_textures = textures.len();
    let mut floor = Floor {
        textures,
        regions,
        overlays: Vec::new(),
        patches: Vec::new(),
        teach_look: Appearance::default(),
        repeat_look: Appearance::default(),
    };
    // The next day: duller light, leaves and dirt blown across the path.
    let change = FloorChange::default().apply(&mut floor, &route, seed);
    Scenario {
        name: "outdoor".into(),
        route,
        floor,
        route_textures,
        poles: Vec::new(),
        change: Some(change),
    }
}
