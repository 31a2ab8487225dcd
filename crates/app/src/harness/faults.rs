//! Faults injected into a simulated run (`SimRun::faults`), to show what survives them: a
//! camera that drops frames — at random or in bursts —, an exposure that jumps, as an
//! auto-exposure stepping or a light switched on would make it, and frames that show no
//! floor (black, saturated, frozen). Frames are counted from the start of each job
//! (teaching, repeating). A dropped frame is one the
//! world lives through but the pipeline never sees: the vehicle moves on under its last
//! command, and the next frame's sequence number tells the gap, as a real camera's does.
//! (The absolute search's results arriving late are the pipeline's
//! [`Results::Late`](crate::runtime::pipeline::Results::Late).) A leaf module: the simulated run
//! uses it.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// At most this many frames in a row are dropped, whatever the plan says: a camera that
/// drops every frame is a camera that has stopped, and the run would never take another.
pub const MOST_IN_A_ROW: u32 = 255;

/// What goes wrong in a simulated run. The default: nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Frames the camera drops.
    pub drops: Drops,
    /// How the exposure changes.
    pub exposure: Exposure,
    /// Frames that show no floor.
    pub blind: Option<Blind>,
    /// Which jobs they happen in.
    pub during: During,
}

impl Faults {
    /// The faults that happen while teaching.
    pub fn in_teaching(&self) -> Faults {
        match self.during {
            During::Both => self.clone(),
            During::Repeating => Faults::default(),
        }
    }
}

/// The jobs faults happen in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum During {
    /// Teaching and repeating.
    #[default]
    Both,
    /// Repeating only.
    Repeating,
}

/// Frames that show no floor, from frame `from` of a job on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Blind {
    /// The first such frame.
    pub from: u64,
    /// How many.
    pub frames: u64,
    /// What they show.
    pub shows: Shows,
}

/// What a frame without floor shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shows {
    /// Nothing: the lens covered.
    Black,
    /// Every pixel at 255: the sensor saturated (the sun under the shield).
    Saturated,
    /// The frame before, again: the camera frozen.
    Frozen,
}

/// Which frames the camera drops, counted over every frame the world lives through.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Drops {
    /// None.
    #[default]
    None,
    /// Each frame with this probability, drawn from `seed`.
    AtRandom {
        /// The share of frames dropped, 0–1.
        share: f64,
        /// The draws' seed.
        seed: u64,
    },
    /// `length` frames in a row, once every `every` frames (the first burst ends at frame
    /// `every`).
    InBursts {
        /// Frames in a burst.
        length: u64,
        /// Frames from one burst's start to the next's.
        every: u64,
    },
}

/// The exposure as the frames see it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Exposure {
    /// As the camera's configuration gives it.
    #[default]
    Steady,
    /// Every `every` frames it jumps: from 1 to `gain` (every pixel times `gain`, clipped
    /// at 255) and back.
    Jumps {
        /// The exposure after a jump, relative to the one before.
        gain: f32,
        /// Frames between jumps.
        every: u64,
    },
}

/// The faults as a job goes: which frame of the world comes next, the draws.
pub(crate) struct FaultState {
    faults: Faults,
    /// Frames of the world so far, dropped or not.
    frame: u64,
    rng: Pcg64Mcg,
    /// `levels[p]`: level `p` after the jump.
    levels: [u8; 256],
    /// The last frame that showed the floor, for a frozen camera.
    last: Vec<u8>,
}

impl FaultState {
    pub fn new(faults: Faults) -> FaultState {
        let seed = match faults.drops {
            Drops::AtRandom { seed, .. } => seed,
            _ => 0,
        };
        let gain = match faults.exposure {
            Exposure::Jumps { gain, .. } => gain,
            Exposure::Steady => 1.0,
        };
        let levels = std::array::from_fn(|p| (p as f32 * gain + 0.5).clamp(0.0, 255.0) as u8);
        FaultState {
            faults,
            frame: 0,
            rng: Pcg64Mcg::seed_from_u64(seed),
            levels,
            last: Vec::new(),
        }
    }

    /// How many of the world's next frames the camera drops before it delivers one (at
    /// most [`MOST_IN_A_ROW`]); they count as lived through.
    pub fn drop_next(&mut self) -> u32 {
        let mut dropped = 0;
        while dropped < MOST_IN_A_ROW && self.drops(self.frame) {
            dropped += 1;
            self.frame += 1;
        }
        self.frame += 1;
        dropped
    }

    fn drops(&mut self, frame: u64) -> bool {
        match self.faults.drops {
            Drops::None => false,
            // NaN or below 0 drops none.
            Drops::AtRandom { share, .. } => {
                let p = if share > 0.0 { share.min(1.0) } else { 0.0 };
                self.rng.random_bool(p)
            }
            Drops::InBursts { length, every } => {
                every > 0 && frame % every >= every.saturating_sub(length)
            }
        }
    }

    /// The frame delivered last, as the exposure and a blind camera make it.
    pub fn expose(&mut self, pixels: &mut [u8]) {
        let delivered = self.frame.saturating_sub(1);
        if let Exposure::Jumps { every, .. } = self.faults.exposure
            && every > 0
            && (delivered / every) % 2 == 1
        {
            for p in pixels.iter_mut() {
                *p = self.levels[usize::from(*p)];
            }
        }
        let Some(blind) = self.faults.blind else {
            return;
        };
        if !(blind.from..blind.from.saturating_add(blind.frames)).contains(&delivered) {
            if blind.shows == Shows::Frozen {
                self.last.clear();
                self.last.extend_from_slice(pixels);
            }
            return;
        }
        match blind.shows {
            Shows::Black => pixels.fill(0),
            Shows::Saturated => pixels.fill(255),
            Shows::Frozen if self.last.len() == pixels.len() => pixels.copy_from_slice(&self.last),
            Shows::Frozen => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dropped_of(drops: Drops, frames: u64) -> Vec<u64> {
        let mut state = FaultState::new(Faults {
            drops,
            ..Faults::default()
        });
        let mut gone = Vec::new();
        while state.frame < frames {
            let n = state.drop_next();
            let delivered = state.frame - 1;
            gone.extend(delivered - u64::from(n)..delivered);
        }
        gone
    }

    #[test]
    fn bursts_drop_their_length_once_a_period() {
        let gone = dropped_of(
            Drops::InBursts {
                length: 10,
                every: 140,
            },
            420,
        );
        let expected: Vec<u64> = (130..140).chain(270..280).chain(410..420).collect();
        assert_eq!(gone, expected);
    }

    #[test]
    fn random_drops_take_their_share() {
        let gone = dropped_of(
            Drops::AtRandom {
                share: 0.1,
                seed: 7,
            },
            100_000,
        );
        let share = gone.len() as f64 / 100_000.0;
        assert!((0.097..0.103).contains(&share), "{share}");
    }

    #[test]
    fn a_camera_that_drops_everything_still_delivers_now_and_then() {
        let mut state = FaultState::new(Faults {
            drops: Drops::AtRandom {
                share: 1.0,
                seed: 1,
            },
            ..Faults::default()
        });
        assert_eq!(state.drop_next(), MOST_IN_A_ROW);
        assert_eq!(state.frame, u64::from(MOST_IN_A_ROW) + 1);
        // Nonsense shares drop nothing, and never panic.
        for share in [f64::NAN, -1.0] {
            assert!(dropped_of(Drops::AtRandom { share, seed: 1 }, 100).is_empty());
        }
    }

    #[test]
    fn the_exposure_jumps_and_comes_back() {
        let mut state = FaultState::new(Faults {
            exposure: Exposure::Jumps {
                gain: 1.5,
                every: 2,
            },
            ..Faults::default()
        });
        let seen: Vec<u8> = (0..6)
            .map(|_| {
                state.drop_next();
                let mut px = [100, 200];
                state.expose(&mut px);
                px[0]
            })
            .collect();
        assert_eq!(seen, [100, 100, 150, 150, 100, 100]);
        let mut bright = [200];
        state.drop_next();
        state.drop_next();
        state.expose(&mut bright);
        assert_eq!(bright, [255], "clipped");
    }

    #[test]
    fn a_frozen_camera_shows_the_last_frame_with_floor() {
        let mut state = FaultState::new(Faults {
            blind: Some(Blind {
                from: 1,
                frames: 2,
                shows: Shows::Frozen,
            }),
            during: During::Repeating,
            ..Faults::default()
        });
        let seen: Vec<u8> = (0..4u8)
            .map(|k| {
                state.drop_next();
                let mut px = [k];
                state.expose(&mut px);
                px[0]
            })
            .collect();
        assert_eq!(seen, [0, 0, 0, 3]);
    }
}
