//! Every parameter of the relative search in one place; the defaults are method.md §2's.

use thiserror::Error;

/// How each group's motion is refined below a pixel and a rotation step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SubPixel {
    /// The paper: integer pixels and whole rotation steps.
    None,
    /// A parabola through the SAD minimum and its neighbours, per axis.
    Parabola,
    /// Gauss–Newton on the Catmull–Rom-interpolated frame, both groups as one motion
    /// (decision 0006).
    Gradient,
}

/// Which part of the search grid each frame is searched over.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchWindow {
    /// The paper: the whole ±`search_px` × ±`search_steps` window every frame.
    Full,
    /// After a measured frame, first ±2 px and ±1 rotation step about the predicted motion;
    /// the whole window when that minimum is not inside and distinct (decision 0017).
    NearFirst,
}

/// Which levels the reference pixels are compared at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Brightness {
    /// The paper: the levels they were selected with.
    AsSelected,
    /// The levels they show in each frame's light, the change of light measured on the
    /// same floor in the last frame and this one: flicker and drift do not count as a
    /// mismatch (decision 0018).
    Followed,
}

/// The relative search's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerConfig {
    /// Frame width the tracker expects.
    pub width: u32,
    /// Frame height the tracker expects.
    pub height: u32,
    /// Reference pixels per group (method.md: 768, two per column of a 384-wide area).
    pub pixels_per_group: usize,
    /// Tracking area width (method.md: 384 of 512, chosen).
    pub area_width: u32,
    /// Tracking area height.
    pub area_height: u32,
    /// Vertical distance D between the two areas' rotation centres.
    pub centre_distance: u32,
    /// Translation search half-range, pixels (method.md: 8).
    pub search_px: i32,
    /// Rotation search half-range, steps (method.md: 5).
    pub search_steps: i32,
    /// Rotation step, radians (method.md: atan(1/128)).
    pub step_rad: f64,
    /// Sub-pixel refinement.
    pub subpixel: SubPixel,
    /// The part of the window searched.
    pub window: SearchWindow,
    /// The levels the reference pixels are compared at.
    pub brightness: Brightness,
    /// Smooth each frame with a binomial 3×3 kernel before tracking (beyond the paper).
    /// The reference pixels are extremes, and their illuminance is kept until they wrap:
    /// unsmoothed, the sensor noise they were picked with pulls the fit the same way for
    /// every pixel selected on the same side, and the heading drifts (0.25 °/m on concrete
    /// at 0.9 m/s; decision 0001). Turn it off only for a camera without visible noise.
    pub smoothing: bool,
    /// Below this distinctness (1 − best SAD / mean SAD) a frame counts as lost.
    pub min_quality: f32,
    /// Above this mean absolute difference per pixel (DN) a frame counts as lost.
    pub max_sad_per_px: f32,
    /// A frame needs at least this mean column range (max − min, DN) in its tracking areas
    /// to start or resume tracking.
    pub min_texture_dn: f32,
}

impl TrackerConfig {
    /// The method's parameters (method.md) for a frame of `width × height`: the tracking areas keep their
    /// proportions (384 × 240 of 512 × 480, centres a quarter of the height apart) and the
    /// group size follows the area width (two pixels per column).
    pub fn for_frame(width: u32, height: u32) -> TrackerConfig {
        let area_width = width * 3 / 4;
        TrackerConfig {
            width,
            height,
            pixels_per_group: 2 * area_width as usize,
            area_width,
            area_height: height / 2,
            centre_distance: height / 4,
            search_px: 8,
            search_steps: 5,
            step_rad: (1.0f64 / 128.0).atan(),
            subpixel: SubPixel::Gradient,
            window: SearchWindow::NearFirst,
            brightness: Brightness::Followed,
            smoothing: true,
            min_quality: 0.12,
            max_sad_per_px: 40.0,
            min_texture_dn: 20.0,
        }
    }

    /// The paper's relative search as published, for comparison: the whole window every
    /// frame, whole pixels and rotation steps, levels as selected, no smoothing (the flat
    /// field, the `lost` rules and the acquisition on reduced frames stay).
    pub fn paper(width: u32, height: u32) -> TrackerConfig {
        TrackerConfig {
            subpixel: SubPixel::None,
            window: SearchWindow::Full,
            brightness: Brightness::AsSelected,
            smoothing: false,
            ..TrackerConfig::for_frame(width, height)
        }
    }

    /// Checks that the parameters fit together and fit the frame.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |what: String| Err(ConfigError(what));
        if self.width < 64 || self.height < 64 || self.width > 4096 || self.height > 4096 {
            return bad(format!(
                "frame {}x{} outside 64..4096",
                self.width, self.height
            ));
        }
        if self.area_width < 16 || self.area_width + 2 * 4 > self.width {
            return bad(format!(
                "area width {} does not fit the frame",
                self.area_width
            ));
        }
        if self.area_height < 16 || self.area_height + self.centre_distance > self.height {
            return bad(format!(
                "areas {} high with centres {} apart do not fit a frame {} high",
                self.area_height, self.centre_distance, self.height
            ));
        }
        if self.centre_distance == 0 {
            return bad("the two areas need distinct centres".into());
        }
        if self.pixels_per_group == 0 || self.pixels_per_group > 2 * self.area_width as usize {
            return bad(format!(
                "{} pixels per group: at most two per column of the area",
                self.pixels_per_group
            ));
        }
        if !(1..=16).contains(&self.search_px) || !(0..=15).contains(&self.search_steps) {
            return bad("search ranges: 1..=16 px and 0..=15 steps".into());
        }
        if !(self.step_rad > 0.0 && self.step_rad < 0.1) {
            return bad(format!("rotation step {} rad", self.step_rad));
        }
        Ok(())
    }

    /// The top-left corners of the two tracking areas (group 1 above, group 2 below).
    pub fn area_origins(&self) -> [(u32, u32); 2] {
        let x0 = (self.width - self.area_width) / 2;
        let cy = self.height / 2;
        let half = self.area_height / 2;
        let d = self.centre_distance / 2;
        [
            (x0, cy - d - half),
            (x0, cy + (self.centre_distance - d) - half),
        ]
    }
}

/// A configuration that cannot work, with the reason.
#[derive(Debug, Error, PartialEq)]
#[error("tracker configuration: {0}")]
pub struct ConfigError(pub String);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = TrackerConfig::for_frame(512, 480);
        assert_eq!(c.pixels_per_group, 768);
        assert_eq!(
            (c.area_width, c.area_height, c.centre_distance),
            (384, 240, 120)
        );
        assert_eq!((c.search_px, c.search_steps), (8, 5));
        assert!((c.step_rad.to_degrees() - 0.4476).abs() < 1e-4);
        assert_eq!(c.area_origins(), [(64, 60), (64, 180)]);
        c.validate().unwrap();
        TrackerConfig::for_frame(320, 240).validate().unwrap();
        assert!(
            TrackerConfig {
                pixels_per_group: 5000,
                ..c
            }
            .validate()
            .is_err()
        );
    }
}
