//! The script of a virtual microcontroller's inputs (`groundtrack mcu-sim --script FILE`):
//! timed button presses and RC channels, one event a line, as a person at the vehicle would
//! give them.
//!
//! ```text
//! # seconds  event
//! 0.5   rc 0 0 0        # the transmitter on: front, rear steering, throttle (−100..=100)
//! 1.0   press rec       # a button held 0.1 s (rec, stop or play)
//! 1.5   rc 10 -10 26
//! 9.0   rc off          # the transmitter off (no signal)
//! 10.0  hold play 2.5   # a button held 2.5 s
//! ```
//!
//! Times are seconds from the start and never go back. Before the first `rc` line the
//! transmitter is off.

use std::path::Path;

use anyhow::{Context, Result, bail};
use groundtrack_link::{Outputs, RawInputs};

/// How long `press` holds a button, seconds: past the MCU's 20 ms debouncing, shorter than
/// a person's deliberate hold.
const PRESS_S: f64 = 0.1;

/// A script can be at most this long, seconds (a day).
pub const MAX_TIME_S: f64 = *crate::bounds::DURATION_S.range.end();

/// A script file can be at most this big (a line a second for a day is 2 MB).
pub const MAX_BYTES: u64 = 4 << 20;

/// One of the three buttons.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Button {
    /// REC.
    Rec,
    /// STOP.
    Stop,
    /// PLAY.
    Play,
}

/// What happens at a moment of the script.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Action {
    /// The RC channels from now on (`None`: the transmitter is off).
    Rc(Option<Outputs>),
    /// A button held for this many seconds.
    Hold(Button, f64),
}

/// The events in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Script {
    events: Vec<(f64, Action)>,
}

impl Script {
    /// Reads and checks `path`: a regular file of at most [`MAX_BYTES`].
    pub fn load(path: &Path) -> Result<Script> {
        let text = crate::files::input_file::read_text(path, MAX_BYTES, "script")?;
        Script::parse(&text).with_context(|| format!("script {}", path.display()))
    }

    /// Parses a script's text; the error names the line.
    pub fn parse(text: &str) -> Result<Script> {
        let mut events: Vec<(f64, Action)> = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let event = parse_event(line).with_context(|| format!("line {}", i + 1))?;
            if let Some(&(before, _)) = events.last()
                && event.0 < before
            {
                bail!(
                    "line {}: time {} s is before the line above's {} s",
                    i + 1,
                    event.0,
                    before
                );
            }
            events.push(event);
        }
        Ok(Script { events })
    }

    /// The inputs the board reads `t` seconds after the start.
    pub fn inputs_at(&self, t: f64) -> RawInputs {
        let mut raw = RawInputs::default();
        for &(at, action) in self.events.iter().take_while(|(at, _)| *at <= t) {
            match action {
                Action::Rc(rc) => raw.rc = rc,
                Action::Hold(button, held) if t < at + held => match button {
                    Button::Rec => raw.buttons.rec = true,
                    Button::Stop => raw.buttons.stop = true,
                    Button::Play => raw.buttons.play = true,
                },
                Action::Hold(..) => {}
            }
        }
        raw
    }

    /// When the last event is over, seconds.
    pub fn end_s(&self) -> f64 {
        self.events
            .iter()
            .map(|&(at, action)| match action {
                Action::Hold(_, held) => at + held,
                Action::Rc(_) => at,
            })
            .fold(0.0, f64::max)
    }
}

/// `SECONDS EVENT ARGS…`.
fn parse_event(line: &str) -> Result<(f64, Action)> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let [time, event, args @ ..] = words.as_slice() else {
        bail!("expected `SECONDS EVENT …`, found `{line}`");
    };
    let at = seconds(time)?;
    let action = match (*event, args) {
        ("rc", ["off"]) => Action::Rc(None),
        ("rc", [front, rear, throttle]) => Action::Rc(Some(Outputs {
            steer_front: units(front)?,
            steer_rear: units(rear)?,
            throttle: units(throttle)?,
        })),
        ("rc", _) => bail!("expected `rc FRONT REAR THROTTLE` or `rc off`, found `{line}`"),
        ("press", [button]) => Action::Hold(button_named(button)?, PRESS_S),
        ("hold", [button, held]) => Action::Hold(button_named(button)?, seconds(held)?),
        ("press" | "hold", _) => {
            bail!("expected `press BUTTON` or `hold BUTTON SECONDS`, found `{line}`")
        }
        (other, _) => bail!("unknown event `{other}` (expected rc, press or hold)"),
    };
    Ok((at, action))
}

fn seconds(word: &str) -> Result<f64> {
    match word.parse::<f64>() {
        Ok(s) if (0.0..=MAX_TIME_S).contains(&s) => Ok(s),
        _ => bail!("expected seconds from 0 to {MAX_TIME_S}, found `{word}`"),
    }
}

fn units(word: &str) -> Result<i8> {
    match word.parse::<i8>() {
        Ok(v) if (-100..=100).contains(&v) => Ok(v),
        _ => bail!("expected servo units from -100 to 100, found `{word}`"),
    }
}

fn button_named(word: &str) -> Result<Button> {
    match word {
        "rec" => Ok(Button::Rec),
        "stop" => Ok(Button::Stop),
        "play" => Ok(Button::Play),
        _ => bail!("expected a button (rec, stop or play), found `{word}`"),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn the_example_script_parses_and_plays() {
        let s = Script::load(Path::new("assets/mcu-sim-teach-repeat.txt")).unwrap();
        assert!(s.end_s() > 10.0);
        assert_eq!(Script::default().inputs_at(5.0), RawInputs::default());
    }

    #[test]
    fn presses_hold_and_rc_follows_the_last_line() {
        let s =
            Script::parse("0.5 rc 1 -2 3\n1 press rec # REC\n2 hold play 1.5\n3 rc off\n").unwrap();
        assert_eq!(s.inputs_at(0.4), RawInputs::default());
        let at = |t| s.inputs_at(t);
        assert_eq!(at(0.6).rc.unwrap().steer_rear, -2);
        assert!(at(1.05).buttons.rec && !at(1.15).buttons.rec);
        assert!(at(3.4).buttons.play && !at(3.6).buttons.play);
        assert_eq!(at(3.0).rc, None);
        assert_eq!(s.end_s(), 3.5);
    }

    #[test]
    fn only_a_regular_file_of_a_sane_size_is_read() {
        let err = format!("{:#}", Script::load(Path::new("/dev/zero")).unwrap_err());
        assert_eq!(err, "script /dev/zero: not a regular file");
        let err = format!("{:#}", Script::load(Path::new("no/such.txt")).unwrap_err());
        assert!(err.starts_with("script no/such.txt: "), "{err}");
    }

    #[test]
    fn a_bad_line_is_named_with_what_was_expected() {
        for (text, says) in [
            ("1 rc 0 0", "line 1: expected `rc FRONT REAR THROTTLE`"),
            ("1 rc 0 0 101", "line 1: expected servo units"),
            ("\n1 press go", "line 2: expected a button"),
            ("1 hold rec", "line 1: expected `press BUTTON`"),
            ("2 press rec\n1 press stop", "line 2: time 1 s is before"),
            ("-1 press rec", "line 1: expected seconds"),
            ("NaN press rec", "line 1: expected seconds"),
            ("1 jump", "line 1: unknown event `jump`"),
            ("soon", "line 1: expected `SECONDS EVENT"),
        ] {
            let err = format!("{:#}", Script::parse(text).unwrap_err());
            assert!(err.starts_with(says), "{text:?}: {err}");
        }
    }
}
