//! The virtual pilot's teaching drive as a `groundtrack mcu-sim --script`
//! (`groundtrack sim --drive-only --mcu-script FILE`): the pilot drives the scenario's route
//! once in the simulated world, and every change of its RC channels and every button it
//! holds becomes a timed line; PLAY is pressed a while after STOP. Played by a virtual
//! microcontroller into `groundtrack run` with the simulated world as the camera, the
//! script teaches the route over the real serial code, then has it repeated.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Result, bail};
use groundtrack_sim::{PilotStage, SimWorld};
use groundtrack_vehicle::{InputState, Inputs, RcChannels};

use crate::files::mcu_script::Script;
use crate::files::output_file::{self, Overwrite};

/// Seconds before the first line: time for `run` to start and connect (the world stands
/// still until the RC moves it, so any lead will do).
const LEAD_S: f64 = 3.0;

/// Seconds from STOP let go to PLAY pressed.
const PLAY_AFTER_S: f64 = 2.0;

/// Drives `world`'s route with its pilot and writes the script to `file`; returns the
/// script's length, seconds.
pub fn write(world: &mut SimWorld, file: &Path, overwrite: Overwrite) -> Result<f64> {
    let text = script(world)?;
    // What is written must read back.
    let end = Script::parse(&text)?.end_s();
    output_file::write(file, "--mcu-script", overwrite, text.as_bytes())?;
    Ok(end)
}

/// The script of the pilot's drive.
fn script(world: &mut SimWorld) -> Result<String> {
    let period = world.config().camera.frame_period_s();
    let limit = (world.scenario().route.length_m() / 0.026 / period) as u64 + 1000;
    let mut text = format!(
        "# The virtual pilot teaching `{}` (seed {}), written by `groundtrack sim \
         --drive-only --mcu-script`:\n# REC, the drive by RC, STOP; then PLAY.\n",
        world.scenario().name,
        world.config().seed
    );
    let mut events: Vec<(f64, String)> = Vec::new();
    let mut last = InputState::default();
    let mut held_since = [None::<f64>; 3];
    let mut frames = 0;
    while world.pilot_stage() != PilotStage::Done {
        if frames == limit {
            bail!(
                "the pilot did not finish {} in {limit} frames",
                world.scenario().name
            );
        }
        world.advance_frame();
        let now = world.poll()?;
        let t = LEAD_S + frames as f64 * period;
        frames += 1;
        if now.rc != last.rc {
            events.push((t, rc_line(now.rc)));
        }
        let pressed = [now.buttons.rec, now.buttons.stop, now.buttons.play];
        for (i, name) in ["rec", "stop", "play"].into_iter().enumerate() {
            match (pressed[i], held_since[i]) {
                (true, None) => held_since[i] = Some(t),
                (false, Some(from)) => {
                    events.push((from, format!("hold {name} {:.3}", t - from)));
                    held_since[i] = None;
                }
                _ => {}
            }
        }
        last = now;
    }
    let t_end = LEAD_S + frames as f64 * period;
    for (i, name) in ["rec", "stop", "play"].into_iter().enumerate() {
        if let Some(from) = held_since[i] {
            events.push((from, format!("hold {name} {:.3}", t_end - from)));
        }
    }
    events.push((t_end + PLAY_AFTER_S, "press play".into()));
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, line) in events {
        writeln!(text, "{t:.3} {line}")?;
    }
    Ok(text)
}

fn rc_line(rc: Option<RcChannels>) -> String {
    match rc {
        Some(rc) => format!("rc {} {} {}", rc.steer_front, rc.steer_rear, rc.throttle),
        None => "rc off".into(),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use groundtrack_sim::{Scenario, SimConfig};

    use super::*;

    #[test]
    fn the_pilots_drive_reads_back_as_a_script_that_teaches_and_plays() {
        let scenario = Scenario::build("straight", 1).unwrap();
        let mut world = SimWorld::new(scenario, SimConfig::default());
        let text = script(&mut world).unwrap();
        let parsed = Script::parse(&text).unwrap();
        let at = |t: f64| parsed.inputs_at(t);
        // Standing with REC held at first, driving ahead once it is let go.
        assert!(at(LEAD_S + 0.1).buttons.rec);
        let driving = at(LEAD_S + 5.0).rc.unwrap();
        assert!(driving.throttle > 20, "{driving:?}");
        let last = text.lines().last().unwrap();
        assert!(last.ends_with("press play"), "{last}");
        assert_eq!(text.matches("hold stop").count(), 1);
    }
}
