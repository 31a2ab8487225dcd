//! The absolute search on frames from the simulated camera (realistic defaults: noise,
//! LED fall-off with its flat field, distortion): a known pose error up to ±20 mm and ±6°
//! is found to within 0.3 mm and 0.25° (0.3° in the next day's duller light); a changed
//! floor is rejected by the quadrant rule and never accepted as a wrong correction; leaves
//! fallen since teaching cost fewer searches with each pixel's difference capped and when
//! three or two quadrants may do. Run in release.

#![allow(clippy::unwrap_used)] // tests may unwrap

use groundtrack_registry::{
    Geometry, HalfImage, QuadrantRule, Query, SearchConfig, Taken, Verdict, search,
};
use groundtrack_sim::floor::{Overlay, OverlayKind, When};
use groundtrack_sim::{
    Appearance, CameraConfig, CameraRenderer, Floor, Material, Phase, expected_image_motion,
};
use groundtrack_tracker::kernels::IN_FULL;
use groundtrack_tracker::{GrayImage, ImagePose};
use groundtrack_vehicle::Frame;
use groundtrack_vehicle::Pose2;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// Renders the floor at `camera` and loads it as a half-resolution image.
struct Camera {
    renderer: CameraRenderer,
    frame: Frame,
    half: HalfImage,
    seq: u64,
}

impl Camera {
    fn new() -> Camera {
        let config = CameraConfig::default();
        let geometry = Geometry::new(config.width, config.height).unwrap();
        let mut half = HalfImage::new(geometry);
        let ff = config.flat_field(200.0);
        half.set_flat_field(
            &GrayImage::new(ff.width, ff.height, ff.stride as usize, &ff.data).unwrap(),
        )
        .unwrap();
        Camera {
            frame: Frame::new(config.width, config.height),
            renderer: CameraRenderer::new(config, 7),
            half,
            seq: 0,
        }
    }

    /// The floor as it is now (its repeat look).
    fn look(&mut self, floor: &Floor, camera: Pose2) -> &HalfImage {
        self.look_in(floor, Phase::Repeat, camera)
    }

    /// The floor as it was when the route was taught.
    fn taught(&mut self, floor: &Floor, camera: Pose2) -> &HalfImage {
        self.look_in(floor, Phase::Teach, camera)
    }

    fn look_in(&mut self, floor: &Floor, phase: Phase, camera: Pose2) -> &HalfImage {
        self.seq += 1;
        self.renderer
            .render(floor, phase, &[camera], 1.0, self.seq, &mut self.frame);
        let f = &self.frame;
        self.half
            .load(&GrayImage::new(f.width, f.height, f.stride as usize, &f.data).unwrap())
            .unwrap();
        &self.half
    }
}

const MM_PER_PX: f64 = 0.390625;

fn image_pose(origin: &Pose2, camera: &Pose2) -> ImagePose {
    let (x_px, y_px, theta_rad) = expected_image_motion(origin, camera, MM_PER_PX);
    ImagePose {
        x_px,
        y_px,
        theta_rad,
    }
}

/// A camera pose anywhere on the floor's tile, heading any way.
fn somewhere(rng: &mut Pcg64) -> Pose2 {
    Pose2 {
        x_m: rng.random_range(0.2..0.6),
        y_m: rng.random_range(0.2..0.6),
        theta_rad: rng.random_range(-3.0..3.0),
    }
}

/// A camera pose near `origin`: up to `mm` away and `deg` turned.
fn near(rng: &mut Pcg64, origin: &Pose2, mm: f64, deg: f64) -> Pose2 {
    Pose2 {
        x_m: origin.x_m + rng.random_range(-mm..=mm) / 1000.0,
        y_m: origin.y_m + rng.random_range(-mm..=mm) / 1000.0,
        theta_rad: origin.theta_rad + rng.random_range(-deg..=deg).to_radians(),
    }
}

/// `material` with leaves (`leaves_per_m2`) and dirt (150 per m²) that came since teaching.
fn fallen_since_teaching(material: Material, leaves_per_m2: f64, seed: u64) -> Floor {
    let mut floor = Floor::uniform(material.generate(1, 2048).unwrap());
    floor.overlays = [
        (OverlayKind::Leaves, leaves_per_m2),
        (OverlayKind::Dirt, 150.0),
    ]
    .into_iter()
    .enumerate()
    .map(|(k, (kind, per_m2))| Overlay {
        kind,
        area: None,
        per_m2,
        when: When::RepeatOnly,
        seed: seed + k as u64,
        keep: 1.0,
    })
    .collect();
    floor
}

/// The estimate `(ex, ey)` pixels short of `truth`, its heading true.
fn off_by(truth: &ImagePose, ex: f64, ey: f64) -> ImagePose {
    ImagePose {
        x_px: truth.x_px - ex,
        y_px: truth.y_px - ey,
        theta_rad: truth.theta_rad,
    }
}

#[test]
fn a_known_pose_error_is_found() {
    let mut rng = Pcg64::seed_from_u64(3);
    for material in Material::ALL {
        let floor = Floor::uniform(material.generate(1, 2048).unwrap());
        let (worst_mm, worst_deg) = find_known_errors(&floor, material.name(), &mut rng);
        // Worst measured: 0.103 mm (wood), 0.185° (concrete); 0.076 mm and 0.164° before
        // decision 0017 changed the flat field's rounding.
        assert!(worst_mm <= 0.12, "{}: {worst_mm:.3} mm", material.name());
        assert!(worst_deg <= 0.25, "{}: {worst_deg:.3}°", material.name());
    }
}

/// The next day's duller light (the outdoor scenario's: gain 0.85, offset 6): the pose
/// error is still found, as closely in position; the heading to 0.3° (15 % less signal
/// over the same sensor noise; brick's smooth faces show it most).
#[test]
fn a_known_pose_error_is_found_in_duller_light() {
    let mut rng = Pcg64::seed_from_u64(4);
    for material in Material::ALL {
        let mut floor = Floor::uniform(material.generate(1, 2048).unwrap());
        floor.repeat_look = Appearance {
            gain: 0.85,
            offset: 6.0,
        };
        let (worst_mm, worst_deg) = find_known_errors(&floor, material.name(), &mut rng);
        // Worst measured: 0.108 mm, 0.279° (brick); 0.110 mm and 0.268° before decision
        // 0017 changed the flat field's rounding.
        assert!(worst_mm <= 0.17, "{}: {worst_mm:.3} mm", material.name());
        assert!(worst_deg <= 0.3, "{}: {worst_deg:.3}°", material.name());
    }
}

/// Registers images of `floor` as taught, searches them from known pose errors in the
/// floor as it is now, asserts each is accepted and returns the worst position (mm) and
/// heading (°) errors of the corrections.
fn find_known_errors(floor: &Floor, name: &str, rng: &mut Pcg64) -> (f64, f64) {
    let mut camera = Camera::new();
    let config = SearchConfig::default();
    let (mut worst_mm, mut worst_deg, mut sum_mm, mut sum_deg) = (0.0f64, 0.0f64, 0.0, 0.0);
    let trials = 30;
    for _ in 0..trials {
        let registered_at = somewhere(rng);
        let reference = camera.taught(floor, registered_at).patch();
        // The vehicle within 10 mm and 3° of the registered place; its estimate off by up
        // to ±20 mm (±14 along each axis) and ±6°.
        let truth_cam = near(rng, &registered_at, 7.0, 3.0);
        let truth = image_pose(&registered_at, &truth_cam);
        let (ex, ey, et) = (
            rng.random_range(-14.0..=14.0) / MM_PER_PX,
            rng.random_range(-14.0..=14.0) / MM_PER_PX,
            rng.random_range(-6.0f64..=6.0).to_radians(),
        );
        let estimate = ImagePose {
            x_px: truth.x_px - ex,
            y_px: truth.y_px - ey,
            theta_rad: truth.theta_rad - et,
        };
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate,
        };
        let result = search(camera.look(floor, truth_cam), &query, &config).unwrap();
        assert_eq!(result.verdict, Verdict::Accepted, "{name} {result:?}");
        let found = result.offset.unwrap();
        let mm = (found.t_px.x - ex).hypot(found.t_px.y - ey) * MM_PER_PX;
        let deg = (found.theta_rad - et).to_degrees().abs();
        worst_mm = worst_mm.max(mm);
        worst_deg = worst_deg.max(deg);
        sum_mm += mm;
        sum_deg += deg;
    }
    println!(
        "{name:8}: position error mean {:.3} mm max {:.3} mm, heading error mean {:.3}° max {:.3}°",
        sum_mm / f64::from(trials),
        worst_mm,
        sum_deg / f64::from(trials),
        worst_deg
    );
    (worst_mm, worst_deg)
}

#[test]
fn a_changed_floor_is_rejected() {
    let mut camera = Camera::new();
    let mut rng = Pcg64::seed_from_u64(5);
    // The default, and the search for changing floors (two quadrants may do: decision
    // 0036 ran this 3 000 times, none accepted; in full, one of 3 000 was, wrongly).
    let configs = [SearchConfig::default(), SearchConfig::for_changing_floors()];
    let taught = Floor::uniform(Material::WoodGrain.generate(1, 2048).unwrap());
    let changed = [
        Floor::uniform(Material::CarpetTile.generate(2, 2048).unwrap()),
        Floor::uniform(Material::WoodGrain.generate(9, 2048).unwrap()),
        Floor::uniform(Material::Asphalt.generate(3, 2048).unwrap()),
    ];
    let (mut trials, mut rejected, mut wrong) = (0, [0; 2], 0);
    for round in 0..150 {
        let at = somewhere(&mut rng);
        let reference = camera.taught(&taught, at).patch();
        let now = near(&mut rng, &at, 7.0, 3.0);
        let query = Query {
            reference: &reference,
            registered: ImagePose::default(),
            estimate: image_pose(&at, &now),
        };
        let floor = &changed[round % changed.len()];
        let image = camera.look(floor, now);
        trials += 1;
        for (config, rejected) in configs.iter().zip(&mut rejected) {
            let result = search(image, &query, config).unwrap();
            if result.verdict != Verdict::Accepted {
                *rejected += 1;
            } else if result.offset.unwrap().t_px.length() * MM_PER_PX > 2.0 {
                wrong += 1;
            }
        }
    }
    println!(
        "changed floor: {} and {} (for changing floors) of {trials} rejected, {wrong} \
         accepted wrongly",
        rejected[0], rejected[1]
    );
    for rejected in rejected {
        assert!(f64::from(rejected) >= 0.99 * f64::from(trials));
    }
    assert_eq!(wrong, 0);
}

/// Leaves (40 per m², the outdoor scenario's 12 made denser) and dirt over each floor
/// since teaching, duller light, the estimate up to 5 mm off on each axis: the paper's rule
/// (all four quadrants) rejects every search whose four quadrants do not all agree;
/// three-nearby (the default) takes those whose other three agree near the estimate; the
/// search for changing floors (differences capped, two-nearby) fewer still; each within
/// 1.1 mm, none wrongly.
#[test]
fn leaves_since_teaching_cost_fewer_searches_with_capped_differences_and_fewer_quadrants() {
    let mut camera = Camera::new();
    let mut rng = Pcg64::seed_from_u64(6);
    let rules = [
        SearchConfig {
            quadrant_rule: QuadrantRule::AllFour,
            ..SearchConfig::default()
        },
        SearchConfig::default(),
        SearchConfig::for_changing_floors(),
    ];
    assert_eq!(rules[1].cap_dn, IN_FULL);
    let names = ["the paper's rule", "three-nearby", "for changing floors"];
    let (mut trials, mut rejected, mut wrong) = (0u32, [0u32; 3], 0);
    let mut worst_mm = 0.0f64;
    for material in Material::ALL {
        let mut floor = fallen_since_teaching(material, 40.0, 3);
        floor.repeat_look = Appearance {
            gain: 0.85,
            offset: 6.0,
        };
        let mut by = [0u32; 3];
        for _ in 0..80 {
            let at = somewhere(&mut rng);
            let reference = camera.taught(&floor, at).patch();
            let now = near(&mut rng, &at, 7.0, 3.0);
            let truth = image_pose(&at, &now);
            let (ex, ey) = (
                rng.random_range(-5.0..=5.0) / MM_PER_PX,
                rng.random_range(-5.0..=5.0) / MM_PER_PX,
            );
            let query = Query {
                reference: &reference,
                registered: ImagePose::default(),
                estimate: off_by(&truth, ex, ey),
            };
            let image = camera.look(&floor, now);
            trials += 1;
            for (config, count) in rules.iter().zip(&mut by) {
                let r = search(image, &query, config).unwrap();
                if r.verdict != Verdict::Accepted {
                    *count += 1;
                    continue;
                }
                let found = r.offset.unwrap();
                let mm = (found.t_px.x - ex).hypot(found.t_px.y - ey) * MM_PER_PX;
                if mm > 2.0 {
                    wrong += 1;
                } else if r.taken != Taken::Four {
                    worst_mm = worst_mm.max(mm);
                }
            }
        }
        println!(
            "{:8}: rejected {} of 80 by the paper's rule, {} by three-nearby, {} capped by two",
            material.name(),
            by[0],
            by[1],
            by[2]
        );
        for (total, n) in rejected.iter_mut().zip(by) {
            *total += n;
        }
    }
    for (name, n) in names.iter().zip(rejected) {
        println!("{name}: {n} of {trials} rejected");
    }
    println!(
        "{wrong} accepted wrongly; the worst correction from fewer than four quadrants \
         {worst_mm:.2} mm"
    );
    let [paper, three, changing] = rejected;
    assert_eq!(wrong, 0);
    assert!(
        paper >= 5 * trials / 100,
        "the floor changed too little to tell"
    );
    // Measured (2026-12-25): 96 of 560 rejected by the paper's rule, 42 by three-nearby,
    // 23 capped by two-nearby; the worst correction from fewer than four quadrants 0.72 mm
    // (one quadrant's fewer pixels, the leaf's edge in them).
    assert!(
        f64::from(three) <= 0.65 * f64::from(paper),
        "{three} rejected by three-nearby, {paper} by the paper's rule"
    );
    assert!(changing <= 34, "{changing} rejected capped by two-nearby");
    assert!(worst_mm <= 1.1, "{worst_mm:.2} mm");
}

/// Leaves and dirt dense enough to cover two quadrants now and then (80 leaves per m², the
/// outdoor scenario's 12 made denser still), the estimate within 1.5 mm as between two
/// searches outdoors: with the search for changing floors, a search taken from two
/// quadrants finds the pose about as well as one from three, and none is wrong.
#[test]
fn two_quadrants_find_the_pose_over_leaves_near_the_estimate() {
    let mut camera = Camera::new();
    let mut rng = Pcg64::seed_from_u64(8);
    let config = SearchConfig::for_changing_floors();
    let (mut trials, mut rejected, mut wrong) = (0u32, 0u32, 0u32);
    let mut by_taken: [Vec<(f64, f64)>; 3] = Default::default();
    for material in Material::ALL {
        let floor = fallen_since_teaching(material, 80.0, 11);
        for _ in 0..120 {
            let at = somewhere(&mut rng);
            let reference = camera.taught(&floor, at).patch();
            let now = near(&mut rng, &at, 7.0, 3.0);
            let truth = image_pose(&at, &now);
            let (ex, ey) = (
                rng.random_range(-1.5..=1.5) / MM_PER_PX,
                rng.random_range(-1.5..=1.5) / MM_PER_PX,
            );
            let query = Query {
                reference: &reference,
                registered: ImagePose::default(),
                estimate: off_by(&truth, ex, ey),
            };
            trials += 1;
            let r = search(camera.look(&floor, now), &query, &config).unwrap();
            if r.verdict != Verdict::Accepted {
                rejected += 1;
                continue;
            }
            let found = r.offset.unwrap();
            let mm = (found.t_px.x - ex).hypot(found.t_px.y - ey) * MM_PER_PX;
            if mm > 2.0 {
                wrong += 1;
                continue;
            }
            by_taken[4 - r.taken.count()].push((mm, found.theta_rad.to_degrees().abs()));
        }
    }
    let mut summary = Vec::new();
    for (n, errors) in by_taken.iter_mut().enumerate() {
        let mut mm: Vec<f64> = errors.iter().map(|e| e.0).collect();
        let mut deg: Vec<f64> = errors.iter().map(|e| e.1).collect();
        mm.sort_by(f64::total_cmp);
        deg.sort_by(f64::total_cmp);
        let at = |v: &[f64], p: f64| v.get(((v.len() as f64 - 1.0) * p) as usize).copied();
        let rms = (deg.iter().map(|d| d * d).sum::<f64>() / deg.len().max(1) as f64).sqrt();
        println!(
            "from {} quadrants: {} searches, position error median {:.3} max {:.3} mm, \
             heading error rms {rms:.3}° median {:.3}° 90th percentile {:.3}°",
            4 - n,
            errors.len(),
            at(&mm, 0.5).unwrap_or(0.0),
            at(&mm, 1.0).unwrap_or(0.0),
            at(&deg, 0.5).unwrap_or(0.0),
            at(&deg, 0.9).unwrap_or(0.0),
        );
        summary.push((errors.len(), at(&mm, 1.0).unwrap_or(0.0), rms));
    }
    println!("{rejected} of {trials} rejected, {wrong} accepted wrongly");
    assert_eq!(wrong, 0);
    // Measured (2026-12-25): 29 of 840 rejected; from two quadrants 38 searches, position
    // error at most 0.92 mm, heading 0.94° rms (from three: 59, 0.90 mm, 0.49°).
    let (two, two_worst_mm, two_rms_deg) = summary[2];
    assert!(two >= 25, "the rule took {two} searches from two quadrants");
    assert!(two_worst_mm <= 1.4, "{two_worst_mm:.2} mm");
    assert!(two_rms_deg <= 1.4, "{two_rms_deg:.2}°");
    assert!(rejected <= 44, "{rejected} rejected");
}
