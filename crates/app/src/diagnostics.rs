//! Diagnostics a vehicle operator can use: messages go through `tracing` with levels, to
//! standard error (warnings and errors by default; `RUST_LOG` as `tracing` reads it, e.g.
//! `RUST_LOG=debug` or `RUST_LOG=groundtrack=info`, or `-v` / `-vv` / `-vvv` for info,
//! debug, trace), and the same events, from info up, onto the `/log` topic of the MCAP
//! log being written, if one is. The binary installs this at start; the library alone
//! (tests, benches) writes no messages anywhere.

use std::fmt::Write as _;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use crossbeam_channel::Sender;
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::filter::{LevelFilter, Targets};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};
use tracing_subscriber::util::SubscriberInitExt;

use crate::mcap_log::LogItem;

/// The log being written, if any, and which start of a log it was.
static CURRENT_LOG: Mutex<Option<(u64, Sender<LogItem>)>> = Mutex::new(None);

/// Counts the logs started, to tell them apart.
static LOGS: AtomicU64 = AtomicU64::new(0);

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
        let Ok(current) = CURRENT_LOG.lock() else {
            return;
        };
        let Some((_, log)) = current.as_ref() else {
            return;
        };
        let mut line = Line(String::new());
        event.record(&mut line);
        let _ = log.try_send(LogItem::Line {
            level: foxglove_level(*event.metadata().level()),
            message: line.0,
        });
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

/// Makes `log` the log that events go to until [`detach`] with the returned ticket.
pub(crate) fn attach(log: Sender<LogItem>) -> u64 {
    let ticket = LOGS.fetch_add(1, Ordering::Relaxed);
    if let Ok(mut current) = CURRENT_LOG.lock() {
        *current = Some((ticket, log));
    }
    ticket
}

/// Stops sending events to the log of `ticket`, if it is still the current one (so that
/// its logger can end).
pub(crate) fn detach(ticket: u64) {
    if let Ok(mut current) = CURRENT_LOG.lock()
        && current.as_ref().is_some_and(|(t, _)| *t == ticket)
    {
        *current = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_detached_by_another_ticket_stays() {
        let (tx, rx) = crossbeam_channel::bounded(4);
        let first = attach(tx.clone());
        let second = attach(tx);
        detach(first);
        assert!(CURRENT_LOG.lock().is_ok_and(|c| c.is_some()));
        detach(second);
        assert!(CURRENT_LOG.lock().is_ok_and(|c| c.is_none()));
        // Nothing was sent: no subscriber is installed in the library's tests.
        assert!(rx.try_recv().is_err());
    }
}
