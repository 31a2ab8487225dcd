//! Our own messages in the log (JSON, each with its JSON Schema in the file): the relative
//! search's estimate, the absolute search's results, the commands and the inputs; in a
//! `run` session's log, each job as it begins. Every
//! pose is kept in image pixels and radians exactly as the pipeline holds it, so that a
//! replay can be compared with the log bit for bit; the times (`ms`) are wall-clock and
//! left out of that comparison.

use groundtrack_registry::Taken;
use groundtrack_tracker::ImagePose;
use groundtrack_vehicle::{DriveCommand, InputState, Link};
use serde::{Deserialize, Serialize};

use crate::record::FrameRecord;
use crate::vehicle_terms;

/// `/search/relative`: the estimate after the frame (and any correction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelativeMsg {
    /// Frame sequence number.
    pub seq: u64,
    /// The mode after the frame's buttons (`Idle`, `Recording`, `Repeating { .. }`, …).
    pub mode: String,
    /// The estimate: image x, y (full-resolution pixels) and heading (radians).
    pub pose: [f64; 3],
    /// Whether the tracker lost the floor.
    pub lost: bool,
    /// Distinctness of the SAD minimum (the lower group's), 0–1.
    #[serde(default)]
    pub quality: f32,
    /// Best SAD per pixel (the higher group's), DN.
    #[serde(default)]
    pub sad_per_px: f32,
    /// The sub-pixel refinement failed: the frame was taken to move as the last did.
    #[serde(default)]
    pub unrefined: bool,
    /// A ground image registered on this frame.
    pub registered: Option<usize>,
    /// An absolute search asked for on this frame, of this image.
    pub requested: Option<usize>,
    /// Wall-clock time of the search, ms.
    pub ms: f64,
}

/// `/search/absolute`: a search's result, on the frame it was collected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AbsoluteMsg {
    /// The frame it was collected on.
    pub seq: u64,
    /// The frame searched.
    pub searched_seq: u64,
    /// The registered image searched for.
    pub image_index: usize,
    /// `Accepted`, `Disagree`, `OutOfRange`, `NoTexture`; `null` when it could not run.
    pub verdict: Option<String>,
    /// The pose error found: x, y (pixels) and heading (radians); `None` when the search
    /// could not run or its registered image had no texture to look for (logs before
    /// 2026-12-20 wrote zeros for the first, before 2026-12-21 for the second).
    pub error: Option<[f64; 3]>,
    /// The quadrant left out (0 top-left … 3 bottom-right) when three were taken without
    /// it; absent in logs before 2026-12-21.
    #[serde(default)]
    pub left_out: Option<usize>,
    /// The quadrants its pose was taken from, when it ran (all four, three, or two);
    /// absent in logs before 2026-12-25.
    #[serde(default)]
    pub taken: Option<Vec<usize>>,
    /// Whether it was applied.
    pub applied: bool,
    /// The estimate at the searched frame, before and after the correction.
    pub before: [f64; 3],
    /// See `before`.
    pub after: [f64; 3],
    /// Wall-clock time of the search, ms.
    pub ms: f64,
}

/// `/control/command`: what control decided on a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CommandMsg {
    /// Frame sequence number.
    pub seq: u64,
    /// Front steering, rear steering, throttle (−100..=100); `null` while a person drives.
    pub drive: Option<[i8; 3]>,
    /// L (pixels) and dA (degrees) against the current segment, while repeating.
    pub deviation: Option<[f64; 2]>,
    /// A leg ended on this frame.
    pub leg_done: bool,
    /// The vehicle stopped on its own on this frame, and why.
    pub stopped: Option<String>,
}

/// `/vehicle/input`: the buttons and RC with a frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputMsg {
    /// Frame sequence number.
    pub seq: u64,
    /// Which run of the pipeline (0 teaching or the first repeat, 1 the repeat after it).
    pub run: u32,
    /// The frame's timestamp, ns.
    pub timestamp_ns: u64,
    /// REC, STOP, PLAY held.
    pub buttons: [bool; 3],
    /// RC front steering, rear steering, throttle; `null` without a transmitter.
    pub rc: Option<[i8; 3]>,
    /// The link to the microcontroller: `"held"` back after a loss until PLAY, `"lost"`;
    /// left out while it is up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkMsg>,
}

fn pose(p: &ImagePose) -> [f64; 3] {
    [p.x_px, p.y_px, p.theta_rad]
}

fn drive(d: &DriveCommand) -> [i8; 3] {
    [d.steer_front, d.steer_rear, d.throttle]
}

impl RelativeMsg {
    /// The message of a frame record.
    pub fn of(r: &FrameRecord) -> RelativeMsg {
        RelativeMsg {
            seq: r.seq,
            mode: format!("{:?}", r.mode),
            pose: pose(&r.estimate),
            lost: r.lost,
            quality: r.quality,
            sad_per_px: r.sad_per_px,
            unrefined: r.unrefined,
            registered: r.registered,
            requested: r.requested,
            ms: r.relative_ms,
        }
    }
}

impl AbsoluteMsg {
    /// The message of a frame record's collected search, if it has one.
    pub fn of(r: &FrameRecord) -> Option<AbsoluteMsg> {
        let s = r.search.as_ref()?;
        Some(AbsoluteMsg {
            seq: r.seq,
            searched_seq: s.searched_seq,
            image_index: s.image_index,
            verdict: s.found.map(|f| format!("{:?}", f.verdict)),
            error: (s.found)
                .and_then(|f| f.offset)
                .map(|o| [o.t_px.x, o.t_px.y, o.theta_rad]),
            left_out: s.found.and_then(|f| match f.taken {
                Taken::Three { left_out } => Some(left_out),
                _ => None,
            }),
            taken: s.found.map(|f| f.taken.quadrants().collect()),
            applied: s.applied,
            before: pose(&s.before),
            after: pose(&s.after),
            ms: s.ms,
        })
    }
}

impl CommandMsg {
    /// The message of a frame record's decision.
    pub fn of(r: &FrameRecord) -> CommandMsg {
        let d = &r.decision;
        CommandMsg {
            seq: r.seq,
            drive: d.drive.map(|c| drive(&vehicle_terms::command(c))),
            deviation: d.deviation.map(|v| [v.lateral_px, v.heading_deg]),
            leg_done: d.leg_done,
            stopped: d.stopped.map(|s| s.to_string()),
        }
    }
}

impl InputMsg {
    /// The message of a frame record's inputs, in pipeline run `run`.
    pub fn of(r: &FrameRecord, run: u32) -> InputMsg {
        InputMsg {
            seq: r.seq,
            run,
            timestamp_ns: r.timestamp_ns,
            buttons: [
                r.inputs.buttons.rec,
                r.inputs.buttons.stop,
                r.inputs.buttons.play,
            ],
            rc: r
                .inputs
                .rc
                .map(|c| [c.steer_front, c.steer_rear, c.throttle]),
            link: match r.inputs.link {
                Link::Up => None,
                Link::Held => Some(LinkMsg::Held),
                Link::Lost => Some(LinkMsg::Lost),
            },
        }
    }

    /// The inputs it holds.
    pub fn inputs(&self) -> InputState {
        use groundtrack_vehicle::{Buttons, RcChannels};
        InputState {
            buttons: Buttons {
                rec: self.buttons[0],
                stop: self.buttons[1],
                play: self.buttons[2],
            },
            rc: self
                .rc
                .map(|[steer_front, steer_rear, throttle]| RcChannels {
                    steer_front,
                    steer_rear,
                    throttle,
                }),
            link: match self.link {
                None => Link::Up,
                Some(LinkMsg::Held) => Link::Held,
                Some(LinkMsg::Lost) => Link::Lost,
            },
        }
    }
}

/// The link to the microcontroller when it is not up, as `/vehicle/input` writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LinkMsg {
    /// Back after a loss, held stopped until PLAY.
    Held,
    /// No status arrives.
    Lost,
}

/// `/run/job` (a `run` session's log only): a job of the session as it begins, for replay.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobMsg {
    /// Its run number: the `run` of its frames' `/vehicle/input`.
    pub run: u32,
    /// `teach` or `repeat`.
    pub kind: String,
    /// Legs to repeat (0 when teaching).
    pub legs: u32,
    /// `start` or `goal`: where the vehicle stood when a repeat began.
    pub from: String,
    /// The path taught or repeated, by name.
    pub path: String,
    /// A repeat of a path taught in this log: that teaching's run; `null` when the path
    /// was kept before (it is then the `path.gtpath` attachment).
    pub taught_in_run: Option<u32>,
}

/// The JSON Schemas of our own messages, by schema name.
pub const SCHEMAS: [(&str, &str); 5] = [
    ("groundtrack.RelativeSearch", RELATIVE_SCHEMA),
    ("groundtrack.AbsoluteSearch", ABSOLUTE_SCHEMA),
    ("groundtrack.Command", COMMAND_SCHEMA),
    ("groundtrack.Input", INPUT_SCHEMA),
    ("groundtrack.Job", JOB_SCHEMA),
];

const JOB_SCHEMA: &str = r#"{
  "title": "groundtrack.Job",
  "description": "A job of a run session (teach or repeat) as it begins",
  "type": "object",
  "properties": {
    "run": {"type": "integer"},
    "kind": {"type": "string", "enum": ["teach", "repeat"]},
    "legs": {"type": "integer"},
    "from": {"type": "string", "enum": ["start", "goal"]},
    "path": {"type": "string"},
    "taught_in_run": {"type": ["integer", "null"]}
  }
}"#;

const RELATIVE_SCHEMA: &str = r#"{
  "title": "groundtrack.RelativeSearch",
  "description": "The pose estimate after a frame: image x, y (px) and heading (rad)",
  "type": "object",
  "properties": {
    "seq": {"type": "integer"},
    "mode": {"type": "string"},
    "pose": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3},
    "lost": {"type": "boolean"},
    "quality": {"type": "number"},
    "sad_per_px": {"type": "number"},
    "unrefined": {"type": "boolean"},
    "registered": {"type": ["integer", "null"]},
    "requested": {"type": ["integer", "null"]},
    "ms": {"type": "number"}
  }
}"#;

const ABSOLUTE_SCHEMA: &str = r#"{
  "title": "groundtrack.AbsoluteSearch",
  "description": "An absolute search's result on the frame it was collected",
  "type": "object",
  "properties": {
    "seq": {"type": "integer"},
    "searched_seq": {"type": "integer"},
    "image_index": {"type": "integer"},
    "verdict": {"type": ["string", "null"]},
    "error": {"type": ["array", "null"], "items": {"type": "number"}},
    "left_out": {"type": ["integer", "null"]},
    "taken": {"type": ["array", "null"], "items": {"type": "integer"}},
    "applied": {"type": "boolean"},
    "before": {"type": "array", "items": {"type": "number"}},
    "after": {"type": "array", "items": {"type": "number"}},
    "ms": {"type": "number"}
  }
}"#;

const COMMAND_SCHEMA: &str = r#"{
  "title": "groundtrack.Command",
  "description": "Steering front, rear and throttle (-100..100), or null while a person drives",
  "type": "object",
  "properties": {
    "seq": {"type": "integer"},
    "drive": {"type": ["array", "null"], "items": {"type": "integer"}},
    "deviation": {"type": ["array", "null"], "items": {"type": "number"}},
    "leg_done": {"type": "boolean"},
    "stopped": {"type": ["string", "null"]}
  }
}"#;

const INPUT_SCHEMA: &str = r#"{
  "title": "groundtrack.Input",
  "description": "Buttons REC, STOP, PLAY and the RC channels with a frame",
  "type": "object",
  "properties": {
    "seq": {"type": "integer"},
    "run": {"type": "integer"},
    "timestamp_ns": {"type": "integer"},
    "buttons": {"type": "array", "items": {"type": "boolean"}},
    "rc": {"type": ["array", "null"], "items": {"type": "integer"}},
    "link": {"enum": ["held", "lost"]}
  }
}"#;
