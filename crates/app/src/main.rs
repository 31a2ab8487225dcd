//! The `groundtrack` binary: parses the command line, runs the subcommand, prints an error
//! once and turns it into the exit code of DESIGN.md (0 ok, 1 a check failed, 2 bad usage
//! or bad input).

use std::process::ExitCode;

use clap::Parser;
use groundtrack::cli::{Cli, Command, SimArgs};
use groundtrack::replay_cmd::{self, CheckFailed};
use groundtrack::{calibrate, mcu_sim_cmd, path_cmd, run_cmd, sim_cmd, track_cmd};

fn main() -> ExitCode {
    let cli = Cli::parse();
    groundtrack::diagnostics::init(cli.verbose);
    let result = match cli.command {
        None => sim_cmd::run_default(),
        Some(Command::Sim(args)) => sim_cmd::run(&args),
        Some(Command::Track(args)) => track_cmd::run(&args),
        Some(Command::Path(args)) => path_cmd::run(&args),
        Some(Command::Replay(args)) => replay_cmd::run(&args),
        Some(Command::McuSim(args)) => mcu_sim_cmd::run(&args),
        Some(Command::Run(args)) => run_cmd::run(&args),
        Some(Command::Calibrate(args)) => calibrate::run(&args),
        Some(other) => Err(not_yet(&other)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) if err.downcast_ref::<CheckFailed>().is_some() => {
            eprintln!("groundtrack: check failed: {err:#}");
            ExitCode::from(1)
        }
        Err(err) => {
            eprintln!("groundtrack: {err:#}");
            ExitCode::from(2)
        }
    }
}

fn not_yet(command: &Command) -> anyhow::Error {
    let name = match command {
        Command::Sim(SimArgs { .. }) => "sim",
        Command::Track(_) => "track",
        Command::Replay(_) => "replay",
        Command::Run(_) => "run",
        Command::McuSim(_) => "mcu-sim",
        Command::Calibrate(_) => "calibrate",
        Command::Path(_) => "path",
        Command::Eval(_) => "eval",
        Command::Assess(_) => "assess",
    };
    anyhow::anyhow!("`{name}` is not implemented yet")
}
