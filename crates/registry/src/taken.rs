//! Which of the registered image's four quadrants an absolute search's pose was taken
//! from: all four, or fewer when the floor changed under the others (`crate::search`); the
//! heading filter trusts a turn from fewer less (`crate::heading`).

/// Which quadrants (top-left 0 … bottom-right 3) a search's pose was taken from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Taken {
    /// All four.
    #[default]
    Four,
    /// Three, the one `left_out` changed.
    Three {
        /// The quadrant left out.
        left_out: usize,
    },
    /// Two, the other two changed.
    Two {
        /// The two taken.
        kept: [usize; 2],
    },
}

impl Taken {
    /// How many quadrants were taken.
    pub fn count(self) -> usize {
        match self {
            Taken::Four => 4,
            Taken::Three { .. } => 3,
            Taken::Two { .. } => 2,
        }
    }

    /// Whether quadrant `q` was taken.
    pub fn uses(self, q: usize) -> bool {
        match self {
            Taken::Four => true,
            Taken::Three { left_out } => q != left_out,
            Taken::Two { kept } => kept.contains(&q),
        }
    }

    /// The quadrants taken, in order.
    pub fn quadrants(self) -> impl Iterator<Item = usize> {
        (0..4).filter(move |&q| self.uses(q))
    }
}
