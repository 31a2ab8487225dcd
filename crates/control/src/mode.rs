//! The mode state machine (method.md §5): REC starts recording and STOP ends it (start = where
//! REC was pressed, goal = where STOP was); PLAY at the start drives the path forward, at
//! the goal backwards, and the vehicle shuttles between them for the preset number of
//! legs, then stops. STOP or a failsafe stops it at any time.

use std::num::NonZeroU32;

use crate::failsafe::StopReason;
use crate::leg::Direction;

/// What the vehicle is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// Waiting for a button.
    Idle,
    /// A person drives; the path is being recorded.
    Recording,
    /// Driving leg `leg` (0-based) of the repeat, this way.
    Repeating {
        /// Leg number.
        leg: u32,
        /// Which way it is driven.
        direction: Direction,
    },
    /// Stopped before the repeat was done, and why.
    Stopped(StopReason),
}

/// What can happen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// The REC button.
    Rec,
    /// The STOP button.
    Stop,
    /// The PLAY button, with where the vehicle is.
    Play {
        /// Within reach of the start.
        at_start: bool,
        /// Within reach of the goal.
        at_goal: bool,
    },
    /// The leg being driven reached its end.
    LegDone,
    /// A failsafe tripped.
    Failsafe(StopReason),
}

/// An event that does nothing in the current mode, and why (for the operator).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// PLAY with no recorded path.
    NoPath,
    /// PLAY away from both ends of the path.
    NotAtAnEnd,
    /// Not meaningful now (REC while repeating, say).
    Ignored,
}

/// The state machine.
#[derive(Clone, Debug)]
pub struct Modes {
    mode: Mode,
    legs: NonZeroU32,
    has_path: bool,
}

impl Modes {
    /// Idle, to repeat `legs` legs (the paper's 10.5 round trips are 21).
    pub fn new(legs: NonZeroU32, has_path: bool) -> Modes {
        Modes {
            mode: Mode::Idle,
            legs,
            has_path,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Legs a repeat drives.
    pub fn legs(&self) -> NonZeroU32 {
        self.legs
    }

    /// Legs to repeat from the next PLAY (a repeat under way keeps its count).
    pub fn set_legs(&mut self, legs: NonZeroU32) {
        if !matches!(self.mode, Mode::Repeating { .. }) {
            self.legs = legs;
        }
    }

    /// Takes an event; returns why it was refused, if it was.
    pub fn handle(&mut self, event: Event) -> Result<(), Refusal> {
        use Mode::*;
        self.mode = match (self.mode, event) {
            (Idle | Stopped(_), Event::Rec) => Recording,
            (Recording, Event::Stop) => {
                self.has_path = true;
                Idle
            }
            (Idle | Stopped(_), Event::Play { at_start, at_goal }) => {
                if !self.has_path {
                    return Err(Refusal::NoPath);
                }
                let direction = match (at_start, at_goal) {
                    (true, _) => Direction::Forward,
                    (false, true) => Direction::Reverse,
                    (false, false) => return Err(Refusal::NotAtAnEnd),
                };
                Repeating { leg: 0, direction }
            }
            (Repeating { leg, direction }, Event::LegDone) => {
                if leg + 1 >= self.legs.get() {
                    Idle
                } else {
                    let direction = match direction {
                        Direction::Forward => Direction::Reverse,
                        Direction::Reverse => Direction::Forward,
                    };
                    Repeating {
                        leg: leg + 1,
                        direction,
                    }
                }
            }
            (Repeating { .. }, Event::Stop) => Stopped(StopReason::Operator),
            (Repeating { .. }, Event::Failsafe(reason)) => Stopped(reason),
            _ => return Err(Refusal::Ignored),
        };
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn teach_then_shuttle_for_the_legs_asked() {
        let mut m = Modes::new(NonZeroU32::new(3).unwrap(), false);
        let play_at_start = Event::Play {
            at_start: true,
            at_goal: false,
        };
        assert_eq!(m.handle(play_at_start), Err(Refusal::NoPath));
        m.handle(Event::Rec).unwrap();
        assert_eq!(m.mode(), Mode::Recording);
        assert_eq!(m.handle(Event::Rec), Err(Refusal::Ignored));
        m.handle(Event::Stop).unwrap();
        assert_eq!(m.mode(), Mode::Idle);
        let nowhere = Event::Play {
            at_start: false,
            at_goal: false,
        };
        assert_eq!(m.handle(nowhere), Err(Refusal::NotAtAnEnd));
        m.handle(play_at_start).unwrap();
        let legs: Vec<Mode> = (0..3)
            .map(|_| {
                let mode = m.mode();
                m.handle(Event::LegDone).unwrap();
                mode
            })
            .collect();
        use Direction::*;
        let expected = [(0, Forward), (1, Reverse), (2, Forward)]
            .map(|(leg, direction)| Mode::Repeating { leg, direction });
        assert_eq!(legs, expected);
        assert_eq!(m.mode(), Mode::Idle);
        // PLAY at the goal starts backwards; a failsafe stops with its reason.
        m.handle(Event::Play {
            at_start: false,
            at_goal: true,
        })
        .unwrap();
        assert_eq!(
            m.mode(),
            Mode::Repeating {
                leg: 0,
                direction: Reverse
            }
        );
        m.handle(Event::Failsafe(StopReason::TrackingLost)).unwrap();
        assert_eq!(m.mode(), Mode::Stopped(StopReason::TrackingLost));
        m.handle(Event::Play {
            at_start: true,
            at_goal: false,
        })
        .unwrap();
        m.handle(Event::Stop).unwrap();
        assert_eq!(m.mode(), Mode::Stopped(StopReason::Operator));
    }
}
