//! Which relative search a run uses: ours, or the paper's as published (`--search paper`),
//! so that the comparison with it is one command away. A leaf module: the CLI, the
//! pipeline, the log's metadata and `track` all name it.

use std::fmt;
use std::str::FromStr;

use groundtrack_tracker::TrackerConfig;

/// The relative search's method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RelativeSearch {
    /// Ours: the small window first, the sub-pixel fit, smoothed frames, levels following
    /// the light (decisions 0001, 0006, 0017, 0018).
    #[default]
    Ours,
    /// The paper's: the ±8 px × ±5 step window every frame, whole pixels and steps, levels
    /// as selected.
    Paper,
}

impl RelativeSearch {
    /// The tracker's parameters for frames of `width × height`.
    pub fn tracker_config(self, width: u32, height: u32) -> TrackerConfig {
        match self {
            RelativeSearch::Ours => TrackerConfig::for_frame(width, height),
            RelativeSearch::Paper => TrackerConfig::paper(width, height),
        }
    }
}

impl fmt::Display for RelativeSearch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            RelativeSearch::Ours => "ours",
            RelativeSearch::Paper => "paper",
        })
    }
}

impl FromStr for RelativeSearch {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ours" => Ok(RelativeSearch::Ours),
            "paper" => Ok(RelativeSearch::Paper),
            other => Err(format!("'{other}' is not a relative search: ours or paper")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_go_both_ways_and_choose_the_tracker() {
        for r in [RelativeSearch::Ours, RelativeSearch::Paper] {
            assert_eq!(r.to_string().parse::<RelativeSearch>(), Ok(r));
        }
        assert!("fast".parse::<RelativeSearch>().is_err());
        let paper = RelativeSearch::Paper.tracker_config(512, 480);
        assert_eq!(paper.subpixel, groundtrack_tracker::SubPixel::None);
        assert_eq!(
            RelativeSearch::default().tracker_config(512, 480),
            TrackerConfig::for_frame(512, 480)
        );
    }
}
