//! The status line and the controls: REC / STOP / PLAY as the vehicle's buttons are (a
//! click holds the button for a moment, so that frames see it), the repeat count, the
//! emergency stop (also the space bar), keyboard driving in simulation and pause / step /
//! speed in replay.

use std::time::{Duration, Instant};

use eframe::egui;
use groundtrack_control::Mode;
use groundtrack_vehicle::{Buttons, RcChannels};

use super::{Scene, Seen};
use crate::runtime::watch::{Controls, JobKind};
use crate::ui::scene::Teacher;

/// How long a click holds a button: many frames at 70 Hz, as a finger would.
const PRESS: Duration = Duration::from_millis(300);

/// Throttle while a driving key is held, servo units.
const HAND_THROTTLE: i8 = 45;

/// Steering while a steering key is held, servo units.
const HAND_STEER: i8 = 60;

/// Replay speeds offered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReplaySpeed {
    /// A quarter of real time.
    Quarter,
    /// Real time.
    Real,
    /// Four times real time.
    Four,
    /// As fast as it goes.
    Fastest,
}

impl ReplaySpeed {
    const ALL: [ReplaySpeed; 4] = [
        ReplaySpeed::Quarter,
        ReplaySpeed::Real,
        ReplaySpeed::Four,
        ReplaySpeed::Fastest,
    ];

    fn percent(self) -> u32 {
        match self {
            ReplaySpeed::Quarter => 25,
            ReplaySpeed::Real => 100,
            ReplaySpeed::Four => 400,
            ReplaySpeed::Fastest => 0,
        }
    }

    fn label(self) -> &'static str {
        match self {
            ReplaySpeed::Quarter => "0.25x",
            ReplaySpeed::Real => "1x",
            ReplaySpeed::Four => "4x",
            ReplaySpeed::Fastest => "max",
        }
    }
}

/// What the person has pressed.
#[derive(Clone, Debug)]
pub struct Keys {
    /// Legs the next PLAY repeats, once the person has chosen (else as set up).
    pub legs: Option<u32>,
    /// Until when each button is held: REC, STOP, PLAY.
    until: [Option<Instant>; 3],
    /// The emergency stop is engaged.
    pub emergency: bool,
    /// Replay: held.
    pub paused: bool,
    /// Replay: the speed.
    pub speed: ReplaySpeed,
}

impl Default for Keys {
    fn default() -> Keys {
        Keys {
            legs: None,
            until: [None; 3],
            emergency: false,
            paused: false,
            speed: ReplaySpeed::Real,
        }
    }
}

impl Keys {
    fn press(&mut self, button: usize) {
        self.until[button] = Some(Instant::now() + PRESS);
    }

    fn held(&self) -> Buttons {
        let now = Instant::now();
        let on = |i: usize| self.until[i].is_some_and(|t| now < t);
        Buttons {
            rec: on(0),
            stop: on(1),
            play: on(2),
        }
    }
}

/// The keyboard: space engages the emergency stop; in simulation by hand, the arrows
/// drive (up / down: throttle, left / right: turn with the wheels in opposite phase) and
/// Q / E move sideways (same phase).
pub fn keyboard(ctx: &egui::Context, scene: &Scene, keys: &mut Keys, controls: &Controls) {
    let (space, hand) = ctx.input(|i| {
        let axis = |plus: egui::Key, minus: egui::Key| {
            i8::from(i.key_down(plus)) - i8::from(i.key_down(minus))
        };
        let turn = axis(egui::Key::ArrowLeft, egui::Key::ArrowRight);
        let crab = axis(egui::Key::Q, egui::Key::E);
        let rc = RcChannels {
            steer_front: (turn + crab).clamp(-1, 1) * HAND_STEER,
            steer_rear: (crab - turn).clamp(-1, 1) * HAND_STEER,
            throttle: axis(egui::Key::ArrowUp, egui::Key::ArrowDown) * HAND_THROTTLE,
        };
        (i.key_pressed(egui::Key::Space), rc)
    });
    if space {
        keys.emergency = true;
    }
    if let Scene::Sim {
        teacher: Teacher::ByHand,
        ..
    } = scene
    {
        controls.set_hand(Some(hand));
    }
    controls.hold(keys.held());
    controls.set_emergency(keys.emergency);
    controls.set_legs(keys.legs.unwrap_or(0));
    controls.set_paused(keys.paused);
    controls.set_speed_percent(keys.speed.percent());
}

/// The side panel's controls.
pub fn controls(
    ui: &mut egui::Ui,
    scene: &Scene,
    seen: &Seen,
    keys: &mut Keys,
    controls: &Controls,
) {
    ui.heading("Buttons");
    ui.horizontal(|ui| {
        for (i, name) in ["REC", "STOP", "PLAY"].into_iter().enumerate() {
            if ui.button(name).clicked() {
                keys.press(i);
            }
        }
    });
    // Until the person chooses, the count the repeat was set up with (teaching has none).
    let set_up = seen
        .latest
        .as_ref()
        .filter(|s| s.job == JobKind::Repeat)
        .map(|s| s.legs);
    let mut legs = keys.legs.or(set_up).unwrap_or(2);
    ui.horizontal(|ui| {
        ui.label("legs");
        let drag = egui::DragValue::new(&mut legs).range(1..=999);
        if ui.add(drag).changed() {
            keys.legs = Some(legs);
        }
    });
    let whose = match (keys.legs, set_up) {
        (Some(_), _) => "chosen here",
        (None, Some(_)) => "as set up",
        (None, None) => "as set up when PLAY is pressed",
    };
    ui.label(format!("= {} round trips ({whose})", f64::from(legs) / 2.0));
    ui.separator();
    let estop = egui::Button::new(
        egui::RichText::new("EMERGENCY STOP")
            .strong()
            .color(egui::Color32::WHITE),
    )
    .fill(egui::Color32::from_rgb(190, 20, 20));
    if ui.add(estop).clicked() {
        keys.emergency = true;
    }
    if keys.emergency {
        ui.colored_label(egui::Color32::RED, "engaged: the vehicle is held stopped");
        if ui.button("release").clicked() {
            keys.emergency = false;
        }
    } else {
        ui.label("(space bar)");
    }
    match scene {
        Scene::Sim {
            teacher: Teacher::ByHand,
            ..
        } => {
            ui.separator();
            ui.heading("Driving");
            ui.label("Up / Down: throttle\nLeft / Right: turn (opposite phase)\nQ / E: sideways (same phase)");
            if let Some(rc) = controls.hand() {
                ui.monospace(format!(
                    "front {:+4}  rear {:+4}\nthrottle {:+4}",
                    rc.steer_front, rc.steer_rear, rc.throttle
                ));
            }
        }
        Scene::Replay => {
            ui.separator();
            ui.heading("Replay");
            ui.horizontal(|ui| {
                let label = if keys.paused { "resume" } else { "pause" };
                if ui.button(label).clicked() {
                    keys.paused = !keys.paused;
                }
                if ui
                    .add_enabled(keys.paused, egui::Button::new("step"))
                    .clicked()
                {
                    controls.step();
                }
            });
            ui.horizontal(|ui| {
                for speed in ReplaySpeed::ALL {
                    ui.selectable_value(&mut keys.speed, speed, speed.label());
                }
            });
        }
        Scene::Sim { .. } | Scene::Vehicle => {}
    }
}

/// The status line: mode, leg, trips left, why the vehicle stopped, frames dropped; why
/// the run failed, if it did.
pub fn status(ui: &mut egui::Ui, seen: &Seen, ended: bool, failed: Option<&str>) {
    if let Some(why) = failed {
        ui.colored_label(egui::Color32::RED, format!("the run failed: {why}"));
    }
    let Some(s) = &seen.latest else {
        ui.label(if ended {
            "the run has ended"
        } else {
            "waiting for the first frame"
        });
        return;
    };
    let r = &s.record;
    let mode = match r.mode {
        Mode::Idle => "idle".to_owned(),
        Mode::Recording => format!("recording: {} images", seen.path.len()),
        Mode::Repeating { leg, direction } => {
            let legs = s.legs;
            format!(
                "repeating leg {} of {legs} ({direction:?}), {:.1} round trips left",
                leg + 1,
                f64::from(legs.saturating_sub(leg)) / 2.0
            )
        }
        Mode::Stopped(reason) => format!("stopped: {reason}"),
    };
    ui.horizontal_wrapped(|ui| {
        ui.strong(mode);
        ui.separator();
        ui.label(format!("frame {}", r.seq));
        ui.label(format!("quality {:.2}", r.quality));
        if r.lost {
            ui.colored_label(egui::Color32::RED, "LOST");
        }
        ui.separator();
        ui.label(format!(
            "dropped {}  late {}  not shown {}",
            s.dropped, s.late, s.skipped
        ));
        if ended {
            ui.separator();
            ui.strong("the run has ended");
        }
    });
}
