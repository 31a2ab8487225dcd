//! Routes: a start pose and a chain of straights and arcs, sampled into a dense polyline
//! that the virtual pilot follows and the tests measure against.

use glam::DVec2;

use groundtrack_vehicle::Pose2;

/// One piece of a route.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Segment {
    /// Straight ahead for this many metres.
    Straight(f64),
    /// A circular arc: positive angles turn left.
    Arc {
        /// Radius in metres.
        radius_m: f64,
        /// Turned angle in degrees (positive: left).
        angle_deg: f64,
    },
}

impl Segment {
    /// Its length along the route.
    pub fn length_m(&self) -> f64 {
        match *self {
            Segment::Straight(l) => l,
            Segment::Arc {
                radius_m,
                angle_deg,
            } => radius_m * angle_deg.to_radians().abs(),
        }
    }
}

/// Spacing of the sampled polyline.
const STEP_M: f64 = 0.005;

/// A route as a dense polyline with headings and arc length.
#[derive(Clone, Debug)]
pub struct Route {
    points: Vec<DVec2>,
    headings: Vec<f64>,
}

impl Route {
    /// Samples `segments` from `start` every 5 mm.
    pub fn from_segments(start: Pose2, segments: &[Segment]) -> Self {
        let mut pose = start;
        let mut points = vec![pose.position()];
        let mut headings = vec![pose.theta_rad];
        for seg in segments {
            let (length, curvature) = match *seg {
                Segment::Straight(l) => (l, 0.0),
                Segment::Arc {
                    radius_m,
                    angle_deg,
                } => (
                    radius_m * angle_deg.to_radians().abs(),
                    angle_deg.signum() / radius_m,
                ),
            };
            let steps = (length / STEP_M).round().max(1.0) as usize;
            let ds = length / steps as f64;
            for _ in 0..steps {
                pose = pose.advanced(ds, 0.0, curvature * ds, 1.0);
                points.push(pose.position());
                headings.push(pose.theta_rad);
            }
        }
        Route { points, headings }
    }

    /// Length in metres.
    pub fn length_m(&self) -> f64 {
        self.points.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// Number of polyline points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the route has no points (never true for a built route).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The pose at polyline index `i` (clamped).
    pub fn pose(&self, i: usize) -> Pose2 {
        let i = i.min(self.points.len() - 1);
        Pose2::new(self.points[i].x, self.points[i].y, self.headings[i])
    }

    /// Where it starts.
    pub fn start(&self) -> Pose2 {
        self.pose(0)
    }

    /// Where it ends.
    pub fn end(&self) -> Pose2 {
        self.pose(self.points.len() - 1)
    }

    /// The pose at arc length `s_m` from the start; beyond either end the route continues
    /// straight.
    pub fn at(&self, s_m: f64) -> Pose2 {
        let last = self.points.len() - 1;
        let f = s_m / STEP_M;
        if f <= 0.0 {
            return self.start().advanced(s_m, 0.0, 0.0, 1.0);
        }
        if f >= last as f64 {
            return self
                .end()
                .advanced(s_m - last as f64 * STEP_M, 0.0, 0.0, 1.0);
        }
        let i = f as usize;
        let a = f - i as f64;
        let p = self.points[i].lerp(self.points[i + 1], a);
        Pose2::new(
            p.x,
            p.y,
            self.headings[i] + a * (self.headings[i + 1] - self.headings[i]),
        )
    }

    /// The closest point to `p` among indices `hint − window ..= hint + window`:
    /// `(index, arc length, signed lateral offset, positive to the left of the route)`.
    pub fn project(&self, p: DVec2, hint: usize, window: usize) -> (usize, f64, f64) {
        let lo = hint.saturating_sub(window);
        let hi = (hint + window).min(self.points.len() - 1);
        let best = (lo..=hi)
            .min_by(|&a, &b| {
                self.points[a]
                    .distance_squared(p)
                    .total_cmp(&self.points[b].distance_squared(p))
            })
            .unwrap_or(lo);
        let pose = self.pose(best);
        let local = pose.inverse_transform_point(p);
        (best, best as f64 * STEP_M + local.x, local.y)
    }

    /// The closest point to `p` over the whole route (see [`Route::project`]).
    pub fn project_global(&self, p: DVec2) -> (usize, f64, f64) {
        self.project(p, self.points.len() / 2, self.points.len())
    }
}
