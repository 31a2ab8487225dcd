//! Every launch of a program by a test goes through here, each with a time limit: a child
//! that hangs fails its test instead of holding CI, and a child is killed when its test
//! ends early (a failed assertion), never left running. And a test that cannot run for
//! want of something says so by name, or fails where CI requires it.

use std::ffi::OsStr;
use std::io::{Read, Write};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::Duration;

use wait_timeout::ChildExt;

/// How long any one run of a program may take unless its test says otherwise.
pub const LIMIT: Duration = Duration::from_secs(600);

/// The `groundtrack` binary as a command, its standard input closed.
pub fn binary() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_groundtrack"));
    command.stdin(Stdio::null());
    command
}

/// Runs the `groundtrack` binary with `args` within [`LIMIT`].
pub fn groundtrack(args: &[&str]) -> Output {
    groundtrack_within(args, LIMIT)
}

/// [`groundtrack`] within `limit`.
pub fn groundtrack_within(args: &[&str], limit: Duration) -> Output {
    output_within(binary().args(args), limit)
}

/// Runs `command` to its end within `limit`, its output collected.
pub fn output_within(command: &mut Command, limit: Duration) -> Output {
    let mut child = Spawned::start(command.stdout(Stdio::piped()).stderr(Stdio::piped()));
    // Read on threads: a child whose output fills a pipe would wait on it for ever.
    let stdout = drain(child.child().stdout.take());
    let stderr = drain(child.child().stderr.take());
    let status = child.wait_within(limit);
    Output {
        status,
        stdout: stdout.join().unwrap_or_default(),
        stderr: stderr.join().unwrap_or_default(),
    }
}

/// Everything `from` gives, read on a thread of its own.
pub fn drain(from: Option<impl Read + Send + 'static>) -> std::thread::JoinHandle<Vec<u8>> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        if let Some(mut from) = from {
            let _ = from.read_to_end(&mut bytes);
        }
        bytes
    })
}

/// A running child of a test, killed if the test lets go of it before it ended.
pub struct Spawned {
    child: Child,
    what: String,
}

impl Spawned {
    /// Starts `command`.
    pub fn start(command: &mut Command) -> Spawned {
        let what = describe(command);
        let child = command.spawn().unwrap_or_else(|e| panic!("{what}: {e}"));
        Spawned { child, what }
    }

    /// The child, to take its pipes, signal it or poll it.
    pub fn child(&mut self) -> &mut Child {
        &mut self.child
    }

    /// Waits for the child to end; killed and the test failed after `limit`.
    pub fn wait_within(&mut self, limit: Duration) -> ExitStatus {
        match self.child.wait_timeout(limit) {
            Ok(Some(status)) => status,
            Ok(None) => {
                self.kill();
                panic!("{}: still running after {limit:?}, killed", self.what);
            }
            Err(e) => panic!("{}: {e}", self.what),
        }
    }

    /// Kills the child and waits for it; how it ended.
    pub fn kill(&mut self) -> Option<ExitStatus> {
        let _ = self.child.kill();
        self.child.wait().ok()
    }
}

impl Drop for Spawned {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            self.kill();
        }
    }
}

/// The program and its arguments, for a message.
fn describe(command: &Command) -> String {
    let args: Vec<_> = command.get_args().map(OsStr::to_string_lossy).collect();
    format!(
        "{} {}",
        command.get_program().to_string_lossy(),
        args.join(" ")
    )
}

/// A test that cannot run here for want of `what`: says so by name on the terminal (the
/// test harness shows a passing test's printed output only with `--nocapture`; standard
/// error written directly is always shown), and fails the test where `required` is set in
/// the environment (CI sets it where it installed what the test needs).
pub fn skipped(test: &str, what: &str, required: &str) {
    assert!(
        std::env::var_os(required).is_none(),
        "{test}: {required} is set, but {what}"
    );
    let _ = writeln!(std::io::stderr(), "skipped {test}: {what}");
}
