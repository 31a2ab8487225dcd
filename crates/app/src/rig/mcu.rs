//! The microcontroller `run` drives: a serial port, or a `groundtrack mcu-sim` it starts
//! on a pseudo-terminal and ends with it.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::thread;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use groundtrack_vehicle::serial::{SerialDrive, SerialLink};
use groundtrack_vehicle::{Drive, DriveCommand, DriveError};

use crate::files::config::SerialSetup;
use crate::priority::Priority;

/// How long `mcu-sim` may take to say where to connect.
const MCU_SIM_START: Duration = Duration::from_secs(5);

/// The microcontroller: the link, and the `mcu-sim` process behind it if `run` started one.
pub struct Mcu {
    /// The link.
    pub link: SerialLink,
    child: Option<McuSimChild>,
}

impl Mcu {
    /// A `mcu-sim` started here runs at `board`'s priority: it stands in for a board with
    /// a processor of its own, which the PC's load does not slow (under a load of both
    /// cores, 2 of 6 `tests/run_log.rs` runs lost the link for 200 ms with it at normal
    /// priority, while a SCHED_FIFO process never slept more than 26 ms late).
    pub fn connect(serial: &SerialSetup, board: Priority) -> Result<Mcu> {
        match serial {
            SerialSetup::Port { path, baud } => Ok(Mcu {
                link: SerialLink::open(path, *baud)?,
                child: None,
            }),
            SerialSetup::McuSim { script } => {
                let child = McuSimChild::start(script.as_deref(), board)?;
                let link = SerialLink::open(&child.port, groundtrack_vehicle::serial::BAUD)?;
                Ok(Mcu {
                    link,
                    child: Some(child),
                })
            }
        }
    }

    /// The port, and the process behind it if one was started.
    pub fn describe(&self) -> String {
        match &self.child {
            Some(child) => format!("{} (mcu-sim, pid {})", self.link.port(), child.process.id()),
            None => self.link.port().to_owned(),
        }
    }
}

/// A `groundtrack mcu-sim` started by `run`, ended with it.
struct McuSimChild {
    process: Child,
    port: String,
}

impl McuSimChild {
    fn start(script: Option<&Path>, board: Priority) -> Result<McuSimChild> {
        let exe = std::env::current_exe().context("finding this binary to start mcu-sim")?;
        let mut command = Command::new(exe);
        command.arg("mcu-sim");
        if let Priority::Fifo(p) = board {
            command.arg("--fifo").arg(p.to_string());
        }
        if let Some(script) = script {
            command.arg("--script").arg(script);
        }
        let mut process = command
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("starting mcu-sim")?;
        let stdout = process.stdout.take().context("mcu-sim's output")?;
        let (tx, rx) = crossbeam_channel::bounded(1);
        thread::Builder::new()
            .name("mcu-sim-out".into())
            .spawn(move || {
                let mut lines = BufReader::new(stdout).lines();
                for line in lines.by_ref() {
                    let Ok(line) = line else { break };
                    if let Some(port) = line.strip_prefix("mcu-sim: connect to ") {
                        let _ = tx.send(port.to_owned());
                        break;
                    }
                }
                // Its line a second is not ours to print; read on so it never blocks.
                for _ in lines {}
            })
            .context("starting the mcu-sim reader")?;
        let mut child = McuSimChild {
            process,
            port: String::new(),
        };
        match rx.recv_timeout(MCU_SIM_START) {
            Ok(port) => child.port = port,
            Err(_) => bail!("mcu-sim did not say where to connect within {MCU_SIM_START:?}"),
        }
        Ok(child)
    }
}

impl Drop for McuSimChild {
    fn drop(&mut self) {
        let _ = self.process.kill();
        let _ = self.process.wait();
    }
}

/// The pipeline's commands over the serial link: none while a person drives (the
/// microcontroller passes the RC through), the controller's while repeating. A lost link
/// ends nothing: the inputs say so and the vehicle is stopped (the microcontroller's
/// watchdog has stopped it already); the command has nowhere to go meanwhile, and the
/// link says why and keeps trying.
pub struct McuDrive(pub SerialDrive);

impl Drive for McuDrive {
    fn send(&mut self, command: &DriveCommand) -> Result<(), DriveError> {
        tolerate_loss(self.0.send(command))
    }

    fn pass_through(&mut self) -> Result<(), DriveError> {
        tolerate_loss(self.0.pass_through())
    }
}

fn tolerate_loss(sent: Result<(), DriveError>) -> Result<(), DriveError> {
    match sent {
        Ok(()) | Err(DriveError::Disconnected { .. } | DriveError::Io { .. }) => Ok(()),
    }
}
