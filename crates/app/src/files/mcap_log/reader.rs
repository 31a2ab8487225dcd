//! Reading a log back: its description and attachments, its frames with their inputs
//! (for replay), and the outputs it holds (for `replay --check`). A log cut short by a
//! crash is read up to its last complete chunk; what stopped the reading is returned
//! beside what was read, for the caller to warn about.

use std::collections::BTreeMap;

use anyhow::{Context, Result, anyhow, bail};
use foxglove::Decode;
use foxglove::schemas::RawImage;
use groundtrack_vehicle::{Frame, InputState};
use mcap::records::Record;

use crate::bounds::Bound;

use super::messages::{AbsoluteMsg, CommandMsg, InputMsg, JobMsg, RelativeMsg};
use super::records::{LogSource, Message, messages};

/// A log's description and attachments.
#[derive(Clone, Debug, Default)]
pub struct LogHead {
    /// The `groundtrack` metadata.
    pub info: BTreeMap<String, String>,
    /// Attachments by name.
    pub attachments: BTreeMap<String, Vec<u8>>,
}

impl LogHead {
    /// A metadata value, parsed; the error names the key.
    pub fn get<T: std::str::FromStr>(&self, key: &str) -> Result<T> {
        let text = self
            .info
            .get(key)
            .with_context(|| format!("no '{key}' in its groundtrack metadata"))?;
        text.parse()
            .ok()
            .with_context(|| format!("'{key}' = '{text}' in its groundtrack metadata"))
    }

    /// A number in the metadata, parsed and within `bound`; the error names the key.
    pub fn get_within<T>(&self, key: &str, bound: Bound<T>) -> Result<T>
    where
        T: std::str::FromStr + PartialOrd + std::fmt::Display + Copy,
    {
        let value = self.get(key)?;
        bound
            .check(value)
            .map_err(|e| anyhow!("'{key}' in its groundtrack metadata: {e}"))
    }
}

/// Reads the description and attachments (written before any message).
pub fn read_head<L: LogSource + ?Sized>(log: &L) -> Result<LogHead> {
    let mut head = LogHead::default();
    for record in log.records() {
        // The head ends at the first chunk or message: a damaged record before that is a
        // log with nothing to replay.
        let record = record.map_err(|e| anyhow!("{e}"))?;
        match record {
            Record::Metadata(m) if m.name == "groundtrack" => head.info = m.metadata,
            Record::Attachment { header, data, .. } => {
                head.attachments.insert(header.name, data.into_owned());
            }
            Record::Chunk { .. } | Record::Message { .. } => break,
            _ => {}
        }
    }
    if head.info.is_empty() {
        bail!("no groundtrack metadata: not a groundtrack log");
    }
    Ok(head)
}

/// One logged frame with its inputs.
#[derive(Debug)]
pub struct LoggedFrame {
    /// Which run of the pipeline.
    pub run: u32,
    /// The image (sequence number and timestamp set).
    pub frame: Frame,
    /// The buttons and RC.
    pub inputs: InputState,
}

/// Calls `each` with every frame that has both its image and its inputs, in order;
/// returns why the reading stopped early (a truncated or damaged log), if it did.
/// Frames without an image (logged with `--log-images` other than 1) are an error.
pub fn stream_frames<L: LogSource + ?Sized>(
    log: &L,
    mut each: impl FnMut(LoggedFrame) -> bool,
) -> Result<Option<String>> {
    let mut image: Option<Frame> = None;
    for message in messages(log) {
        let message = match message {
            Ok(m) => m,
            Err(e) => return Ok(Some(e)),
        };
        match message.topic.as_str() {
            "/camera/image" => {
                let raw = RawImage::decode(&message.data[..]).context("a /camera/image message")?;
                let bytes = u64::from(raw.step) * u64::from(raw.height);
                if raw.encoding != "mono8" || raw.step < raw.width || raw.data.len() as u64 != bytes
                {
                    bail!("a /camera/image message is not a whole mono8 image");
                }
                image = Some(Frame {
                    width: raw.width,
                    height: raw.height,
                    stride: raw.step,
                    seq: 0,
                    timestamp_ns: 0,
                    data: raw.data.to_vec(),
                });
            }
            "/vehicle/input" => {
                let input: InputMsg =
                    serde_json::from_slice(&message.data).context("a /vehicle/input message")?;
                let Some(mut frame) = image.take() else {
                    bail!(
                        "frame {} has no image: replay needs a log with every frame's image \
                         (--log-images 1)",
                        input.seq
                    );
                };
                (frame.seq, frame.timestamp_ns) = (input.seq, input.timestamp_ns);
                let go_on = each(LoggedFrame {
                    run: input.run,
                    frame,
                    inputs: input.inputs(),
                });
                if !go_on {
                    return Ok(None);
                }
            }
            _ => {}
        }
    }
    Ok(None)
}

/// What the pipeline put out on one frame, as logged (or as replayed).
#[derive(Clone, Debug, PartialEq)]
pub struct Outputs {
    /// `/search/relative`.
    pub relative: RelativeMsg,
    /// `/search/absolute`, when a search was collected on the frame.
    pub absolute: Option<AbsoluteMsg>,
    /// `/control/command`.
    pub command: CommandMsg,
}

impl Outputs {
    /// The first topic on which `other` differs from this, wall-clock times aside.
    pub fn differs(&self, other: &Outputs) -> Option<&'static str> {
        let mut a = self.clone();
        let mut b = other.clone();
        for o in [&mut a, &mut b] {
            o.relative.ms = 0.0;
            if let Some(s) = &mut o.absolute {
                s.ms = 0.0;
            }
        }
        // Logs before 2026-12-25 did not say which quadrants a search was taken from.
        if let (Some(logged), Some(replayed)) = (&a.absolute, &mut b.absolute)
            && logged.taken.is_none()
        {
            replayed.taken = None;
        }
        if a.relative != b.relative {
            Some("/search/relative")
        } else if a.absolute != b.absolute {
            Some("/search/absolute")
        } else if a.command != b.command {
            Some("/control/command")
        } else {
            None
        }
    }
}

/// Every frame's outputs in a log, in order, and why the reading stopped early.
pub struct LoggedOutputs {
    /// Per frame.
    pub frames: Vec<Outputs>,
    /// A truncated or damaged log.
    pub stopped: Option<String>,
}

/// The jobs of a `run` session's log, in order (none in other logs); a damaged log's
/// jobs up to the damage.
pub fn read_jobs<L: LogSource + ?Sized>(log: &L) -> Result<Vec<JobMsg>> {
    let mut jobs = Vec::new();
    for message in messages(log) {
        let Ok(message) = message else { break };
        if message.topic == "/run/job" {
            let job: JobMsg =
                serde_json::from_slice(&message.data).context("a /run/job message")?;
            jobs.push(job);
        }
    }
    Ok(jobs)
}

/// Reads every frame's outputs.
pub fn read_outputs<L: LogSource + ?Sized>(log: &L) -> Result<LoggedOutputs> {
    let mut frames = Vec::new();
    let mut reader = OutputsReader::new(messages(log));
    for outputs in reader.by_ref() {
        frames.push(outputs?);
    }
    Ok(LoggedOutputs {
        frames,
        stopped: reader.stopped,
    })
}

/// A log's outputs frame by frame, read as they come (for `replay --check` on a log of
/// any length); a damaged log ends them early, saying why in [`OutputsReader::stopped`].
pub struct OutputsReader<I> {
    messages: I,
    relative: Option<RelativeMsg>,
    /// The last frame read, held until the next one begins: its absolute search's result
    /// comes after its command.
    held: Option<Outputs>,
    /// Why the reading stopped early, once it has.
    pub stopped: Option<String>,
}

impl<I: Iterator<Item = Result<Message, String>>> OutputsReader<I> {
    /// The outputs of `messages` (a log's, from `messages`).
    pub fn new(messages: I) -> OutputsReader<I> {
        OutputsReader {
            messages,
            relative: None,
            held: None,
            stopped: None,
        }
    }

    fn step(&mut self) -> Result<Option<Outputs>> {
        loop {
            let message = match self.messages.next() {
                Some(Ok(m)) => m,
                Some(Err(e)) => {
                    self.stopped = Some(e);
                    return Ok(self.held.take());
                }
                None => return Ok(self.held.take()),
            };
            let data = &message.data[..];
            match message.topic.as_str() {
                "/search/relative" => self.relative = Some(serde_json::from_slice(data)?),
                "/search/absolute" => {
                    let mut a: AbsoluteMsg = serde_json::from_slice(data)?;
                    // Logs before 2026-12-20 wrote zeros as the error of a search that
                    // could not run (no verdict), before 2026-12-21 of one whose image
                    // had no texture; read as the absent error it is.
                    if a.verdict.as_deref().is_none_or(|v| v == "NoTexture") {
                        a.error = None;
                    }
                    // A frame's messages are written relative, command, absolute: the
                    // result belongs to the frame held.
                    if let Some(held) = self.held.as_mut()
                        && held.command.seq == a.seq
                    {
                        held.absolute = Some(a);
                    }
                }
                "/control/command" => {
                    let command: CommandMsg = serde_json::from_slice(data)?;
                    let relative = self.relative.take().with_context(|| {
                        format!("frame {}: a command before its pose", command.seq)
                    })?;
                    let next = Outputs {
                        relative,
                        absolute: None,
                        command,
                    };
                    if let Some(done) = self.held.replace(next) {
                        return Ok(Some(done));
                    }
                }
                _ => {}
            }
        }
    }
}

impl<I: Iterator<Item = Result<Message, String>>> Iterator for OutputsReader<I> {
    type Item = Result<Outputs>;

    fn next(&mut self) -> Option<Self::Item> {
        self.step().transpose()
    }
}
