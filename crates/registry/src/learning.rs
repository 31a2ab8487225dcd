//! Whether a repeat learns the floor's new looks (its experiences: the `experience`
//! module), a choice of the config (`search.experiences`) and the log, carried in the
//! search's config as the heading's way is.

/// Whether the path learns from its repeats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExperienceMode {
    /// The taught images alone, as the paper.
    Off,
    /// Search the experiences with the taught images, and keep new ones.
    Learn,
}

impl ExperienceMode {
    /// Every mode, as named in the config and the log.
    pub const ALL: [ExperienceMode; 2] = [ExperienceMode::Off, ExperienceMode::Learn];

    /// Its name in the config (`search.experiences`) and the log.
    pub fn name(self) -> &'static str {
        match self {
            ExperienceMode::Off => "off",
            ExperienceMode::Learn => "learn",
        }
    }
}

impl std::str::FromStr for ExperienceMode {
    type Err = String;

    /// The mode of that name; the error lists the names.
    fn from_str(name: &str) -> Result<ExperienceMode, String> {
        crate::named::parse(
            &ExperienceMode::ALL,
            ExperienceMode::name,
            name,
            "experiences",
        )
    }
}
