//! Standard output and standard error, which may go away: a command piped into `head`,
//! the terminal of a vehicle's session closed. `println!` panics then; [`outln!`] and
//! [`errln!`] do not. A line that cannot be written is dropped, and the stream is marked
//! gone; a command whose product is its standard output (`track` without `--out`,
//! `path info`, `run --print-config`) asks [`check_stdout`] and ends quietly with
//! [`Gone`], while `run` keeps driving and logging without its status line.

use std::fmt;
use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};

static STDOUT_GONE: AtomicBool = AtomicBool::new(false);

/// The error of a command that stopped because its standard output went away: the binary
/// ends quietly with exit status 0 (the reader stopped reading; nothing went wrong here).
#[derive(Debug, thiserror::Error)]
#[error("standard output closed")]
pub struct Gone;

/// Writes one line (`args` and a newline) to standard output; dropped once it is gone.
pub fn out_line(args: fmt::Arguments) {
    if STDOUT_GONE.load(Ordering::Relaxed) {
        return;
    }
    let mut out = io::stdout().lock();
    let written = out
        .write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .and_then(|()| out.flush());
    if written.is_err() {
        STDOUT_GONE.store(true, Ordering::Relaxed);
    }
}

/// Writes one line to standard error; dropped if it cannot be written.
pub fn err_line(args: fmt::Arguments) {
    let mut err = io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// [`Gone`] as an error if standard output has gone away (a write to it failed): a
/// command whose output is its product stops there.
pub fn check_stdout() -> anyhow::Result<()> {
    match STDOUT_GONE.load(Ordering::Relaxed) {
        true => Err(Gone.into()),
        false => Ok(()),
    }
}

/// Standard output as a [`Write`] for a command's product: an error writing it is
/// [`Gone`] (the stream marked gone), so the command ends quietly.
pub struct Stdout;

impl Write for Stdout {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let written = io::stdout().lock().write(buf);
        self.seen(written)
    }

    fn flush(&mut self) -> io::Result<()> {
        let flushed = io::stdout().lock().flush();
        self.seen(flushed)
    }
}

impl Stdout {
    fn seen<T>(&self, result: io::Result<T>) -> io::Result<T> {
        result.map_err(|e| {
            STDOUT_GONE.store(true, Ordering::Relaxed);
            io::Error::new(e.kind(), Gone)
        })
    }
}

/// A message is cut to at most this many characters: what it echoes of an input (a value,
/// a line, a name) cannot flood the terminal.
pub const MESSAGE_CHARS: usize = 300;

/// One word of a message (a run without spaces: a value, a name, a path it echoes) is cut
/// to about this many characters.
pub const ECHO_CHARS: usize = 100;

/// `text` fit for a terminal, on one line: control characters (an escape sequence, a
/// newline, a NUL in a file name) written as escapes; the middle of a word longer than
/// [`ECHO_CHARS`] and of a text longer than [`MESSAGE_CHARS`] left out, keeping their
/// start (what and which file) and their end (why).
pub fn printable(text: &str) -> String {
    let escaped: String = text
        .chars()
        .flat_map(|c| match c.is_control() {
            true => c.escape_default().collect::<Vec<_>>(),
            false => vec![c],
        })
        .collect();
    let words: Vec<String> = escaped
        .split(' ')
        .map(|word| shortened(word, ECHO_CHARS))
        .collect();
    shortened(&words.join(" "), MESSAGE_CHARS)
}

/// `text` with its middle left out (and said to be) when it has more than `most` characters.
fn shortened(text: &str, most: usize) -> String {
    let chars: Vec<char> = text.chars().collect();
    if chars.len() <= most {
        return text.to_owned();
    }
    let (head, tail) = (most * 2 / 3, most / 3);
    let left_out = chars.len() - head - tail;
    let mut out: String = chars[..head].iter().collect();
    out.push_str(&format!(" […{left_out} characters left out…] "));
    out.extend(&chars[chars.len() - tail..]);
    out
}

/// Whether `err` (anywhere in its chain) is standard output gone away.
pub fn is_gone(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.is::<Gone>()
            || e.downcast_ref::<io::Error>()
                .and_then(|io| io.get_ref())
                .is_some_and(|inner| inner.is::<Gone>())
    })
}

/// A line on standard output, dropped if it has gone away (`println!` would panic).
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::console::out_line(format_args!($($arg)*))
    };
}

/// A line on standard error, dropped if it has gone away (`eprintln!` would panic).
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::console::err_line(format_args!($($arg)*))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_bounded_line_without_control_characters() {
        assert_eq!(printable("path a\u{1b}[31mb\nc"), "path a\\u{1b}[31mb\\nc");
        let long = format!("config x: value '{}' is bad", "y".repeat(100_000));
        let shown = printable(&long);
        assert!(
            shown.chars().count() < MESSAGE_CHARS + 40,
            "{}",
            shown.len()
        );
        assert!(shown.starts_with("config x: value 'yyy") && shown.ends_with("yyy' is bad"));
        assert!(shown.contains("characters left out"));
        assert_eq!(printable("short"), "short");
        // An echoed value is cut on its own, the message around it kept whole.
        let echoed = format!(
            "camera.source: unknown variant `{}`, expected `sim`",
            "x".repeat(5000)
        );
        let shown = printable(&echoed);
        assert!(shown.chars().count() < ECHO_CHARS + 80, "{shown}");
        assert!(
            shown.starts_with("camera.source: unknown variant `xx"),
            "{shown}"
        );
        assert!(shown.ends_with("xx`, expected `sim`"), "{shown}");
    }
}
