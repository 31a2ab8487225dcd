//! Diagnostics a vehicle operator can use: messages go through `tracing` with levels, to
//! standard error (warnings and errors by default; `RUST_LOG` as `tracing` reads it, e.g.
//! `RUST_LOG=debug` or `RUST_LOG=groundtrack=info`, or `-v` / `-vv` / `-vvv` for info,
//! debug, trace), and the same events, from info up, onto the `/log` topic of the MCAP
//! log being written, if one is. The binary installs this at start; the library alone
//! (tests, benches) writes no messages anywhere.

use std::fmt::Write as _;

use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::filter::{LevelFilter, Targets};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

use crate::files::mcap_log;

/// Installs the subscriber: `verbose` counts `-v`; `RUST_LOG`, when set and readable, wins.
pub fn init(verbose: u8) {
    let from_flag = match verbose {
        0 => LevelFilter::WARN,
        1 => LevelFilter::INFO,
        2 => LevelFilter::DEBUG,
        _ => LevelFilter::TRACE,
    };
    let (filter, bad) = match std::env::var("RUST_LOG") {
        Ok(spec) if verbose == 0 => match spec.parse::<Targets>() {
            Ok(targets) => (targets, None),
            Err(e) => (Targets::new().with_default(from_flag), Some((spec, e))),
        },
        _ => (Targets::new().with_default(from_flag), None),
    };
    let stderr = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        // Standard error gone away: the line is dropped (its own message would panic).
        .log_internal_errors(false)
        .with_target(false)
        .without_time()
        .with_filter(filter);
    let to_log = ToLog.with_filter(LevelFilter::INFO);
    // Only fails if a subscriber is set already; then that one stays.
    let _ = tracing_subscriber::registry()
        .with(stderr)
        .with(to_log)
        .try_init();
    if let Some((spec, e)) = bad {
        tracing::warn!("RUST_LOG={spec}: {e}; using the default level");
    }
}

/// Sends the events to the current log's `/log` topic, as they come; if the logger is
/// behind, the line is left out rather than wait.
struct ToLog;

impl<S: Subscriber> Layer<S> for ToLog {
    fn on_event(&self, event: &Event<'_>, _: Context<'_, S>) {
        if !mcap_log::logging() {
            return;
        }
        let mut line = Line(String::new());
        event.record(&mut line);
        mcap_log::message(foxglove_level(*event.metadata().level()), line.0);
    }
}

/// Foxglove's Log levels: 1 debug, 2 info, 3 warning, 4 error.
fn foxglove_level(level: Level) -> i32 {
    match level {
        Level::ERROR => 4,
        Level::WARN => 3,
        Level::INFO => 2,
        _ => 1,
    }
}

/// An event's message and fields as one line: `message key=value …`.
struct Line(String);

impl Visit for Line {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        let sep = if self.0.is_empty() { "" } else { " " };
        let _ = match field.name() {
            "message" => write!(self.0, "{sep}{value:?}"),
            name => write!(self.0, "{sep}{name}={value:?}"),
        };
    }

    fn record_str(&mut self, field: &Field, value: &str) {
        let sep = if self.0.is_empty() { "" } else { " " };
        let _ = match field.name() {
            "message" => write!(self.0, "{sep}{value}"),
            name => write!(self.0, "{sep}{name}={value}"),
        };
    }
}
