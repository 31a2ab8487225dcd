//! A camera under a watcher's hand: it ends when the window closes, and when it
//! replays a log it holds, steps and paces its frames as the window says (pause, single
//! step, speed). The waiting is the camera thread's: the real-time thread only waits for
//! frames, as it always does.

use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use groundtrack_vehicle::{
    Camera, CameraError, Capture, Frame, InputError, InputState, Inputs, Truth,
};

use crate::runtime::watch::Controls;

/// How often a held replay looks at the window's buttons.
const HOLD_POLL: Duration = Duration::from_millis(10);

/// Whether the window paces the frames.
#[derive(Clone, Copy, Debug)]
pub enum Pacing {
    /// The source keeps its own time (a camera, the simulator).
    Own,
    /// A replay of frames `period` apart: held, stepped and sped up as the window says.
    Replay {
        /// The log's frame period.
        period: Duration,
    },
}

/// `inner`, ended by the window's closing and paced as `pacing` says; as it is when no
/// window watches.
pub struct Watched<S> {
    inner: S,
    controls: Option<Arc<Controls>>,
    pacing: Pacing,
    last: Option<Instant>,
}

impl<S> Watched<S> {
    /// `inner` under `controls`, if there are any.
    pub fn new(inner: S, controls: Option<Arc<Controls>>, pacing: Pacing) -> Watched<S> {
        Watched {
            inner,
            controls,
            pacing,
            last: None,
        }
    }

    /// The source again.
    pub fn into_inner(self) -> S {
        self.inner
    }

    /// Waits as the window `c` says before the next replayed frame; false once it closed.
    fn wait(&mut self, c: &Controls, period: Duration) -> bool {
        while c.paused() && !c.take_step() {
            if c.closed() {
                return false;
            }
            thread::sleep(HOLD_POLL);
        }
        let percent = c.speed_percent();
        if let (Some(last), true) = (self.last, percent > 0) {
            let due = last + period.mul_f64(100.0 / f64::from(percent));
            let now = Instant::now();
            if due > now {
                thread::sleep(due - now);
            }
        }
        self.last = Some(Instant::now());
        !c.closed()
    }
}

impl<S: Camera> Camera for Watched<S> {
    fn capture(&mut self, frame: &mut Frame) -> Result<Capture, CameraError> {
        if let Some(c) = self.controls.clone() {
            let open = match self.pacing {
                Pacing::Own => !c.closed(),
                Pacing::Replay { period } => self.wait(&c, period),
            };
            if !open {
                return Ok(Capture::Ended);
            }
        }
        self.inner.capture(frame)
    }

    fn width(&self) -> u32 {
        self.inner.width()
    }

    fn height(&self) -> u32 {
        self.inner.height()
    }

    fn truth(&self) -> Option<Truth> {
        self.inner.truth()
    }

    fn simulated(&self) -> bool {
        self.inner.simulated()
    }
}

impl<S: Inputs> Inputs for Watched<S> {
    fn poll(&mut self) -> Result<InputState, InputError> {
        self.inner.poll()
    }
}
