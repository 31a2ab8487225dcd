//! The `groundtrack` binary: parses the command line, runs the subcommand, prints an error
//! once and turns it into the exit code every command keeps (0 ok, 1 a check failed, 2 bad usage
//! or bad input).

use std::process::ExitCode;

use clap::Parser;
use groundtrack::cli::{Cli, Command};
use groundtrack::commands::replay::{self, CheckFailed};
use groundtrack::console::printable;
use groundtrack::errln;
use groundtrack::outln;
use groundtrack::{
    commands::assess, commands::calibrate, commands::eval, commands::mcu_sim, commands::path,
    commands::run, commands::sim, commands::track,
};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(err) => return refused(&err),
    };
    groundtrack::diagnostics::init(cli.verbose);
    let result = match cli.command {
        None => sim::run_default(),
        Some(Command::Sim(args)) => sim::run(&args),
        Some(Command::Track(args)) => track::run(&args),
        Some(Command::Path(args)) => path::run(&args),
        Some(Command::Replay(args)) => replay::run(&args),
        Some(Command::McuSim(args)) => mcu_sim::run(&args),
        Some(Command::Run(args)) => run::run(&args),
        Some(Command::Calibrate(args)) => calibrate::run(&args),
        Some(Command::Eval(args)) => eval::run(&args),
        Some(Command::Assess(args)) => assess::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of its output stopped reading (`| head`): nothing to say.
        Err(err) if groundtrack::console::is_gone(&err) => ExitCode::SUCCESS,
        Err(err) if err.downcast_ref::<CheckFailed>().is_some() => {
            errln!(
                "groundtrack: check failed: {}",
                printable(&format!("{err:#}"))
            );
            ExitCode::from(1)
        }
        Err(err) => {
            errln!("groundtrack: {}", printable(&format!("{err:#}")));
            ExitCode::from(2)
        }
    }
}

/// A command line clap could not take, or `--help` and `--version`: help goes to standard
/// output as it is; an error to standard error a line at a time, each made printable as
/// every other message is (clap echoes what it was given whole, control characters
/// included: a 100 kB argument, a carriage return).
fn refused(err: &clap::Error) -> ExitCode {
    let text = err.render().to_string();
    if !err.use_stderr() {
        outln!("{}", text.trim_end());
        return ExitCode::SUCCESS;
    }
    for line in text.trim_end().lines() {
        errln!("{}", printable(line));
    }
    ExitCode::from(2)
}
