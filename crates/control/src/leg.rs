//! One leg of a repeat: the taught way points in the order they are driven, and the choice
//! of the way point to steer for (method.md §5): the closest of the way points ahead that is
//! more than 0.05 m from the current position.

use groundtrack_geometry::Pose2;

/// Which way a leg is driven: forward from start to goal, or backwards from goal to
/// start (the vehicle does not turn round).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Start to goal, driving forward.
    Forward,
    /// Goal to start, driving backwards.
    Reverse,
}

/// A leg: way points in driving order and how far along them the vehicle is.
#[derive(Clone, Debug)]
pub struct Leg {
    points: Vec<Pose2>,
    direction: Direction,
    /// The way point currently steered for (at least 1).
    target: usize,
    min_ahead_m: f64,
}

impl Leg {
    /// A leg over the taught way points `taught` (in teaching order), driven `direction`;
    /// the target is the first way point ahead more than `min_ahead_m` away. `None` for
    /// fewer than two way points.
    pub fn new(taught: &[Pose2], direction: Direction, min_ahead_m: f64) -> Option<Leg> {
        if taught.len() < 2 {
            return None;
        }
        let mut points = taught.to_vec();
        if direction == Direction::Reverse {
            points.reverse();
        }
        Some(Leg {
            points,
            direction,
            target: 1,
            min_ahead_m,
        })
    }

    /// How the leg is driven.
    pub fn direction(&self) -> Direction {
        self.direction
    }

    /// The way points in driving order.
    pub fn points(&self) -> &[Pose2] {
        &self.points
    }

    /// Where the leg ends.
    pub fn end(&self) -> Pose2 {
        self.points[self.points.len() - 1]
    }

    /// Moves the target on past the way points that are behind `current` or within
    /// `min_ahead_m` of it, and returns `(P_{m−1}, P_m)`, the segment to steer along.
    pub fn segment(&mut self, current: &Pose2) -> (Pose2, Pose2) {
        let last = self.points.len() - 1;
        while self.target < last {
            let (a, b) = (self.points[self.target - 1], self.points[self.target]);
            let (ux, uy) = (b.x_m - a.x_m, b.y_m - a.y_m);
            let ahead = (b.x_m - current.x_m) * ux + (b.y_m - current.y_m) * uy > 0.0;
            if ahead && b.distance(current) > self.min_ahead_m {
                break;
            }
            self.target += 1;
        }
        (self.points[self.target - 1], self.points[self.target])
    }

    /// Index of the way point steered for, in driving order.
    pub fn target_index(&self) -> usize {
        self.target
    }

    /// Distance left to drive: to the target, then along the way points to the end. Past
    /// the end it is negative (the distance beyond it along the last segment).
    pub fn remaining_m(&self, current: &Pose2) -> f64 {
        let last = self.points.len() - 1;
        if self.target == last {
            let (a, b) = (self.points[last - 1], self.points[last]);
            let len = a.distance(&b).max(1e-9);
            // Along the last segment: how far the end still lies ahead.
            return ((b.x_m - current.x_m) * (b.x_m - a.x_m)
                + (b.y_m - current.y_m) * (b.y_m - a.y_m))
                / len;
        }
        let rest: f64 = self.points[self.target..]
            .windows(2)
            .map(|w| w[0].distance(&w[1]))
            .sum();
        self.points[self.target].distance(current) + rest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize) -> Vec<Pose2> {
        (0..n)
            .map(|i| Pose2 {
                x_m: 0.05 * i as f64,
                ..Pose2::default()
            })
            .collect()
    }

    #[test]
    fn the_target_is_the_closest_way_point_ahead_beyond_5_cm() {
        let mut leg = Leg::new(&line(11), Direction::Forward, 0.05).unwrap();
        let at = |x: f64| Pose2 {
            x_m: x,
            y_m: 0.01,
            theta_rad: 0.0,
        };
        // From the start: way point 1 is 5.1 cm away, far enough.
        let (_, p) = leg.segment(&at(0.0));
        assert_eq!((leg.target_index(), p.x_m), (1, 0.05));
        // At 12 cm: 10 cm is behind, 15 cm too close, 20 cm it is.
        leg.segment(&at(0.12));
        assert_eq!(leg.target_index(), 4);
        assert!((leg.remaining_m(&at(0.12)) - 0.38).abs() < 1e-3);
        // Near the end the target stays on the last way point; past it the distance left
        // turns negative.
        leg.segment(&at(0.49));
        assert_eq!(leg.target_index(), 10);
        assert!((leg.remaining_m(&at(0.49)) - 0.01).abs() < 1e-9);
        assert!(leg.remaining_m(&at(0.52)) < 0.0);
        // Reverse legs run over the same way points from the goal.
        let mut back = Leg::new(&line(11), Direction::Reverse, 0.05).unwrap();
        back.segment(&at(0.5));
        assert_eq!(back.points()[back.target_index()].x_m, 0.45);
        assert_eq!(back.end().x_m, 0.0);
        assert!(Leg::new(&line(1), Direction::Forward, 0.05).is_none());
    }
}
