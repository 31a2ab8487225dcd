//! The taught path (method.md §3): the ground images registered every 0.05 m of estimated
//! travel while teaching, whose poses are also the path's way points, its start and its
//! goal; and the registrar that decides when to register.

use groundtrack_tracker::ImagePose;

use crate::experience::Experiences;
use crate::geometry::PATCH_PIXELS;
use crate::index::SpatialIndex;

/// One registered ground image: the 44 × 44 illuminances and the estimated pose (full-
/// resolution pixels in the `track` convention) of the frame they were taken from.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundImage {
    /// The pose when the image was registered.
    pub pose: ImagePose,
    /// The illuminances, row by row.
    pub pixels: [u8; PATCH_PIXELS],
}

/// What a path was taught with; the path file's header keeps it.
#[derive(Clone, Debug, PartialEq)]
pub struct PathParams {
    /// Full-resolution frame width and height.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// Ground size of a full-resolution pixel.
    pub mm_per_px: f64,
    /// Registration interval, metres of estimated travel.
    pub interval_m: f64,
    /// Rotation step of the searches, radians.
    pub step_rad: f64,
}

impl PathParams {
    /// The method's parameters (method.md) for a camera of `width × height` at `mm_per_px`.
    pub fn new(width: u32, height: u32, mm_per_px: f64) -> PathParams {
        PathParams {
            width,
            height,
            mm_per_px,
            interval_m: 0.05,
            step_rad: (1.0f64 / 128.0).atan(),
        }
    }

    /// The registration interval in full-resolution pixels.
    pub fn interval_px(&self) -> f64 {
        self.interval_m * 1000.0 / self.mm_per_px
    }

    /// Each parameter within the range this build works in (a file may hold anything);
    /// the error names the parameter and the range.
    pub fn check(&self) -> Result<(), String> {
        for (key, side) in [("width", self.width), ("height", self.height)] {
            if !FRAME_SIDE_PX.contains(&side) {
                return Err(format!(
                    "{key} {side}: expected {} to {} pixels",
                    FRAME_SIDE_PX.start(),
                    FRAME_SIDE_PX.end()
                ));
            }
        }
        for (key, value, range, unit) in [
            ("mm_per_px", self.mm_per_px, MM_PER_PX, "mm"),
            ("interval_m", self.interval_m, INTERVAL_M, "m"),
            ("step_rad", self.step_rad, STEP_RAD, "rad"),
        ] {
            if !range.contains(&value) {
                return Err(format!(
                    "{key} {value:?}: expected {} to {} {unit}",
                    range.start(),
                    range.end()
                ));
            }
        }
        Ok(())
    }
}

/// The frame sides this build takes, pixels (a camera's, a log's, a path's).
pub const FRAME_SIDE_PX: std::ops::RangeInclusive<u32> = 64..=4096;
/// The ground sizes of a pixel this build takes, mm.
pub const MM_PER_PX: std::ops::RangeInclusive<f64> = 0.01..=10.0;
/// Registration intervals, m.
const INTERVAL_M: std::ops::RangeInclusive<f64> = 0.001..=1.0;
/// The searches' rotation steps, rad.
const STEP_RAD: std::ops::RangeInclusive<f64> = 1e-4..=0.1;
/// How far from the path's start a registered pose may be, pixels: 400 km at 0.4 mm a
/// pixel. Farther is not a path but damage (and would defeat the spatial index).
pub const POSE_LIMIT_PX: f64 = 1e9;

/// A pose read from outside, checked: finite, within [`POSE_LIMIT_PX`] of the start and
/// a million radians of heading; the error says the pose and the limits.
pub fn check_pose(pose: &ImagePose) -> Result<(), String> {
    let ImagePose {
        x_px,
        y_px,
        theta_rad,
    } = *pose;
    if x_px.abs() <= POSE_LIMIT_PX && y_px.abs() <= POSE_LIMIT_PX && theta_rad.abs() <= 1e6 {
        Ok(())
    } else {
        Err(format!(
            "pose ({x_px}, {y_px}) px, {theta_rad} rad: expected within {POSE_LIMIT_PX} px \
             and 1e6 rad"
        ))
    }
}

/// A taught path in memory: every image's pose and pixels (in one block), the goal, and
/// a spatial index over the positions.
#[derive(Clone, Debug)]
pub struct TaughtPath {
    params: PathParams,
    poses: Vec<ImagePose>,
    pixels: Vec<u8>,
    goal: Option<ImagePose>,
    index: SpatialIndex,
    experiences: Experiences,
}

impl TaughtPath {
    /// An empty path taught with `params`.
    pub fn new(params: PathParams) -> TaughtPath {
        // Cells of four intervals: a query for the images within an interval or two of a
        // pose reads one to four cells, each of a few images.
        let cell = 4.0 * params.interval_px();
        TaughtPath {
            params,
            poses: Vec::new(),
            pixels: Vec::new(),
            goal: None,
            index: SpatialIndex::new(cell),
            experiences: Experiences::default(),
        }
    }

    /// The parameters it was taught with.
    pub fn params(&self) -> &PathParams {
        &self.params
    }

    /// Makes room for `additional` more images.
    pub fn reserve(&mut self, additional: usize) {
        self.poses.reserve(additional);
        self.pixels.reserve(additional * PATCH_PIXELS);
    }

    /// Appends a registered image.
    pub fn push(&mut self, image: &GroundImage) {
        let id = self.poses.len() as u32;
        self.index.insert(id, image.pose.x_px, image.pose.y_px);
        self.poses.push(image.pose);
        self.pixels.extend_from_slice(&image.pixels);
        self.experiences.grow_to(self.poses.len());
    }

    /// How the ground at its images looked on later repeats.
    pub fn experiences(&self) -> &Experiences {
        &self.experiences
    }

    /// See [`TaughtPath::experiences`].
    pub fn experiences_mut(&mut self) -> &mut Experiences {
        &mut self.experiences
    }

    /// Sets where the teaching ended (STOP).
    pub fn set_goal(&mut self, goal: ImagePose) {
        self.goal = Some(goal);
    }

    /// Number of registered images.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether nothing was registered.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// The way points: every registered image's pose, in order.
    pub fn poses(&self) -> &[ImagePose] {
        &self.poses
    }

    /// Image `i`'s illuminances.
    ///
    /// # Panics
    /// If `i >= len()`.
    pub fn pixels(&self, i: usize) -> &[u8; PATCH_PIXELS] {
        self.pixels[i * PATCH_PIXELS..(i + 1) * PATCH_PIXELS]
            .try_into()
            .expect("slices of the pixel block are PATCH_PIXELS long")
    }

    /// Where teaching started: the first image's pose.
    pub fn start(&self) -> Option<ImagePose> {
        self.poses.first().copied()
    }

    /// Where teaching ended: the goal if STOP was recorded, else the last image's pose.
    pub fn goal(&self) -> Option<ImagePose> {
        self.goal.or_else(|| self.poses.last().copied())
    }

    /// Whether the goal was recorded (a path cut short by a crash has none).
    pub fn has_goal(&self) -> bool {
        self.goal.is_some()
    }

    /// Length along the way points (and on to the goal), full-resolution pixels.
    pub fn length_px(&self) -> f64 {
        let points = self.poses.iter().chain(self.goal.iter());
        points
            .clone()
            .zip(points.skip(1))
            .map(|(a, b)| (b.x_px - a.x_px).hypot(b.y_px - a.y_px))
            .sum()
    }

    /// The image registered nearest `(x, y)` within `radius` pixels, and its distance;
    /// the lower index on a tie. Allocates nothing (it runs every frame while repeating).
    pub fn nearest(&self, x: f64, y: f64, radius: f64) -> Option<(usize, f64)> {
        self.index
            .within(x, y, radius)
            .map(|(i, d)| (i as usize, d))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
    }

    /// The images registered within `radius` pixels of `(x, y)`, nearest first.
    pub fn near(&self, x: f64, y: f64, radius: f64) -> Vec<(usize, f64)> {
        let mut found: Vec<(usize, f64)> = self
            .index
            .within(x, y, radius)
            .map(|(i, d)| (i as usize, d))
            .collect();
        found.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        found
    }
}

/// Decides, frame by frame while teaching, when to register: on the first frame and then
/// every `interval` pixels of estimated travel (the distance along the poses, not the
/// straight line, so a tight curve is sampled as densely as a straight).
#[derive(Clone, Debug)]
pub struct Registrar {
    interval_px: f64,
    last: Option<ImagePose>,
    travelled_px: f64,
}

impl Registrar {
    /// A registrar for `params`' interval.
    pub fn new(params: &PathParams) -> Registrar {
        Registrar {
            interval_px: params.interval_px(),
            last: None,
            travelled_px: 0.0,
        }
    }

    /// Tells it the frame's estimated pose; true when this frame is to be registered.
    pub fn due(&mut self, pose: &ImagePose) -> bool {
        let Some(last) = self.last.replace(*pose) else {
            return true;
        };
        self.travelled_px += (pose.x_px - last.x_px).hypot(pose.y_px - last.y_px);
        if self.travelled_px + 1e-9 >= self.interval_px {
            self.travelled_px -= self.interval_px;
            // A frame covers at most a fraction of the interval; should it not, do not
            // register a burst of images from one frame.
            self.travelled_px = self.travelled_px.min(self.interval_px);
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64) -> ImagePose {
        ImagePose {
            x_px: x,
            y_px: y,
            theta_rad: 0.0,
        }
    }

    #[test]
    fn registers_every_interval_of_travel() {
        let params = PathParams::new(512, 480, 0.390625);
        assert_eq!(params.interval_px(), 128.0);
        let mut registrar = Registrar::new(&params);
        // 10 px a frame for 1000 frames: 10 000 px, one image each 128 px and the first.
        let due = (0..1000)
            .filter(|&i| registrar.due(&pose(-10.0 * f64::from(i), 0.0)))
            .count();
        assert_eq!(due, 1 + 9990 / 128);
    }

    #[test]
    fn a_path_knows_its_ends_length_and_neighbours() {
        let mut path = TaughtPath::new(PathParams::new(512, 480, 0.390625));
        for i in 0..10 {
            path.push(&GroundImage {
                pose: pose(128.0 * f64::from(i), 0.0),
                pixels: [i as u8; PATCH_PIXELS],
            });
        }
        assert_eq!(path.len(), 10);
        assert_eq!(path.pixels(3)[100], 3);
        assert_eq!(path.goal(), Some(pose(1152.0, 0.0)));
        assert!(!path.has_goal());
        path.set_goal(pose(1200.0, 0.0));
        assert_eq!(path.length_px(), 1200.0);
        let near: Vec<usize> = path.near(260.0, 10.0, 140.0).iter().map(|n| n.0).collect();
        assert_eq!(near, [2, 3, 1]);
        assert_eq!(path.nearest(260.0, 10.0, 140.0).map(|n| n.0), Some(2));
        assert_eq!(path.nearest(260.0, 300.0, 140.0), None);
    }
}
