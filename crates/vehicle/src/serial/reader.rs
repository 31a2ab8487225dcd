//! The link's reader thread: reads the port, decodes the MCU's frames, keeps the PC's
//! status watchdog, and while the link is lost opens the port again and repeats the Hello
//! until the MCU answers.

use std::io::{ErrorKind, Read};
use std::sync::Arc;
use std::time::Instant;

use groundtrack_link::wire::{self, Decoder};
use groundtrack_link::{Frame, FrameError, Message};

use super::{LinkLoss, LinkState, Port, READ_TIMEOUT, RETRY, STATUS_TIMEOUT, Shared, open_port};

pub(super) struct Reader {
    shared: Arc<Shared>,
    baud: u32,
    /// The port's reading half; `None` while it is closed.
    port: Option<Port>,
    decoder: Decoder,
    /// When the port is next opened again, or the Hello repeated.
    retry_at: Instant,
}

impl Reader {
    pub fn new(shared: Arc<Shared>, baud: u32, port: Port) -> Reader {
        Reader {
            shared,
            baud,
            port: Some(port),
            decoder: Decoder::default(),
            retry_at: Instant::now(),
        }
    }

    /// Runs until the link is dropped.
    pub fn run(mut self) {
        let mut buf = [0u8; 256];
        loop {
            if self.shared.lock().closing {
                return;
            }
            match self.port.as_mut().map(|p| p.read(&mut buf)) {
                Some(Ok(0)) => self.failed("closed at the other end".into()),
                Some(Ok(n)) => {
                    for &byte in &buf[..n] {
                        if let Some(frame) = self.decoder.push(byte) {
                            self.take(frame);
                        }
                    }
                }
                Some(Err(e))
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::Interrupted | ErrorKind::WouldBlock
                    ) => {}
                Some(Err(e)) => self.failed(e.to_string()),
                None => std::thread::sleep(READ_TIMEOUT),
            }
            self.keep_watch();
        }
    }

    /// One frame from the MCU, or why one was dropped.
    fn take(&mut self, frame: Result<Frame, FrameError>) {
        let shared = &self.shared;
        let mut inner = shared.lock();
        match frame {
            Ok(Frame {
                version,
                seq,
                message: Message::HelloAck,
            }) => {
                inner.mcu_seq = Some(seq);
                let next = if version != wire::VERSION {
                    LinkState::Lost(LinkLoss::Version(version))
                } else {
                    match inner.state {
                        LinkState::Connecting => LinkState::Connected,
                        LinkState::Lost(_) => LinkState::Holds,
                        ref same => same.clone(),
                    }
                };
                if next != LinkState::Connecting {
                    // The MCU counts from the answer: the watchdog starts now.
                    inner.last_status = Some(Instant::now());
                }
                shared.set_state(&mut inner, next);
            }
            // Before the answer to this connection's Hello, a status is one the board sent
            // to nobody (queued in the port while no PC read it): its buttons are old, and a
            // stale PLAY must not start a repeat.
            Ok(Frame {
                message: Message::Status(_),
                ..
            }) if matches!(inner.state, LinkState::Connecting | LinkState::Lost(_)) => {
                inner.counters.stale_statuses += 1;
            }
            Ok(Frame {
                seq,
                message: Message::Status(status),
                ..
            }) => {
                if let Some(last) = inner.mcu_seq {
                    let gap = seq.wrapping_sub(last).wrapping_sub(1);
                    inner.counters.statuses_missed += u64::from(gap);
                }
                inner.mcu_seq = Some(seq);
                inner.status = Some(status);
                inner.last_status = Some(Instant::now());
                inner.counters.statuses += 1;
                if inner.state == LinkState::Holds && status.buttons.play {
                    shared.set_state(&mut inner, LinkState::Connected);
                }
                if inner.counters.statuses == 1 {
                    // The first: `SerialLink::open` waits for it.
                    shared.changed.notify_all();
                }
            }
            // The PC's own kinds are not the MCU's to send.
            Ok(_) | Err(_) => inner.counters.bad_frames += 1,
        }
    }

    /// The port failed: close it, and try again in a while.
    fn failed(&mut self, why: String) {
        self.port = None;
        let shared = &self.shared;
        let mut inner = shared.lock();
        inner.writer = None;
        if !inner.closing {
            shared.set_state(&mut inner, LinkState::Lost(LinkLoss::PortFailed(why)));
        }
        self.retry_at = Instant::now() + RETRY;
    }

    /// The status watchdog; while not connected, the retries.
    fn keep_watch(&mut self) {
        let now = Instant::now();
        let shared = &self.shared;
        let mut inner = shared.lock();
        match inner.state {
            LinkState::Connected | LinkState::Holds => {
                if inner
                    .last_status
                    .is_none_or(|t| now.duration_since(t) > STATUS_TIMEOUT)
                {
                    shared.set_state(&mut inner, LinkState::Lost(LinkLoss::Silent));
                }
                return;
            }
            LinkState::Connecting | LinkState::Lost(_) => {}
        }
        if now < self.retry_at || inner.closing {
            return;
        }
        self.retry_at = now + RETRY;
        if self.port.is_none() {
            match open_port(&shared.port, self.baud) {
                Ok((reading, writer)) => {
                    self.port = Some(reading);
                    self.decoder = Decoder::default();
                    inner.writer = Some(writer);
                }
                Err(_) => return,
            }
        }
        if inner.send(Message::Hello).is_err() {
            drop(inner);
            self.failed("writing the hello failed".into());
        }
    }
}
