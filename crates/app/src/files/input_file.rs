//! Reading a file named on the command line or in a config: it must be a regular file
//! (a device, a FIFO or a directory given where a file belongs is refused before a byte is
//! read: `/dev/zero` would be read for ever, a FIFO waited on) and no bigger than what
//! its kind can be, so that nothing is read or allocated beyond what such a file holds.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result, bail};
use groundtrack_sim::Texture;
use groundtrack_vehicle::png;

/// A PNG file (a frame, a texture, a flat field) can be at most this big.
pub const PNG_LIMIT: u64 = 256 << 20;

/// What the inputs of one command may take in memory, summed: textures, a photograph, a
/// path, a log's attachments. Enough for the largest texture (8192 × 8192: 320 MiB) or a
/// path of 130 000 images (6.5 km), not for several of them.
pub const MEMORY_BUDGET: u64 = 512 << 20;

/// The memory one command's inputs have taken, against [`MEMORY_BUDGET`]: each input says
/// what it will take before it is read, and one that would go beyond is refused in a line.
#[derive(Debug, Default)]
pub struct Budget {
    taken: u64,
}

impl Budget {
    /// Takes `bytes` for `what` (a file, named as its flag names it), or says why not.
    pub fn take(&mut self, what: &str, bytes: u64) -> Result<()> {
        let total = self.taken.saturating_add(bytes);
        if total > MEMORY_BUDGET {
            bail!(
                "{what}: would take {} MiB of memory, {} MiB with the inputs before it: more \
                 than the {} MiB a command's inputs may take",
                bytes >> 20,
                total >> 20,
                MEMORY_BUDGET >> 20
            );
        }
        self.taken = total;
        Ok(())
    }
}

/// The size of `path`, a regular file of at most `limit` bytes; errors name `what` and
/// the file (`what` is e.g. "config", "log").
pub fn regular_len(path: &Path, limit: u64, what: &str) -> Result<u64> {
    Ok(open_regular(path, limit, what)?.1)
}

/// `path` opened, with its size, if it is a regular file of at most `limit` bytes.
fn open_regular(path: &Path, limit: u64, what: &str) -> Result<(File, u64)> {
    let name = || format!("{what} {}", path.display());
    // Looked at before it is opened: opening a FIFO waits for a writer.
    if !std::fs::metadata(path).with_context(name)?.is_file() {
        bail!("{}: not a regular file", name());
    }
    let file = File::open(path).with_context(name)?;
    let meta = file.metadata().with_context(name)?;
    if !meta.is_file() {
        bail!("{}: not a regular file", name());
    }
    if meta.len() > limit {
        bail!(
            "{}: {} bytes, more than a {what}'s {limit}",
            name(),
            meta.len()
        );
    }
    Ok((file, meta.len()))
}

/// The bytes of `path`, a regular file of at most `limit` bytes; errors name `what` and
/// the file (`what` is e.g. "config", "log").
pub fn read(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let name = || format!("{what} {}", path.display());
    let (file, len) = open_regular(path, limit, what)?;
    // The size said may be less than what is read if the file grows meanwhile.
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .with_context(name)?;
    if bytes.len() as u64 > limit {
        bail!(
            "{}: grew past a {what}'s {limit} bytes as it was read",
            name()
        );
    }
    Ok(bytes)
}

/// Takes from `budget` what the texture in the PNG `file` will take once decoded, from
/// its header alone (`what` names it: "texture", "floor photograph"): every input of a
/// command is reserved so before any is decoded.
pub fn reserve_texture(file: &Path, what: &str, budget: &mut Budget) -> Result<()> {
    let name = format!("{what} {}", file.display());
    let (opened, _) = open_regular(file, PNG_LIMIT, what)?;
    // The size is in the IHDR chunk, right after the signature.
    let mut header = Vec::with_capacity(64);
    opened
        .take(64)
        .read_to_end(&mut header)
        .with_context(|| name.clone())?;
    let (w, h) = png::dimensions(&header).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
    budget.take(&name, Texture::bytes_for(w as usize, h as usize))
}

/// The texture in the PNG `file` (`what` names it), at `mm_per_px`.
pub fn texture(file: &Path, what: &str, mm_per_px: f64) -> Result<Texture> {
    let bytes = read(file, PNG_LIMIT, what)?;
    Ok(Texture::from_png(
        file.display().to_string(),
        &bytes,
        mm_per_px,
    )?)
}

/// [`read`], as UTF-8 text; a byte-order mark at its start (which some editors write) is
/// left out, in every kind of text file alike.
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String> {
    let mut text = String::from_utf8(read(path, limit, what)?)
        .map_err(|e| anyhow::anyhow!("{what} {}: not UTF-8 text: {e}", path.display()))?;
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_directories_and_big_files_are_refused_by_name() {
        let err = |p: &str, limit| format!("{:#}", read(Path::new(p), limit, "log").unwrap_err());
        assert_eq!(
            err("/dev/zero", 1 << 20),
            "log /dev/zero: not a regular file"
        );
        assert_eq!(err("/tmp", 1 << 20), "log /tmp: not a regular file");
        let fifo = std::env::temp_dir().join(format!("groundtrack-fifo-{}", std::process::id()));
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            // Opened, it would wait for a writer for ever.
            let message = err(fifo.to_str().unwrap_or_default(), 1 << 20);
            assert!(message.ends_with(": not a regular file"), "{message}");
            let _ = std::fs::remove_file(&fifo);
        }
        assert!(err("/nonexistent/x", 10).starts_with("log /nonexistent/x: "));
        let file = std::env::temp_dir().join(format!("groundtrack-input-{}", std::process::id()));
        std::fs::write(&file, [7u8; 100]).unwrap_or_default();
        let message = read(&file, 99, "path").unwrap_err().to_string();
        assert!(
            message.ends_with(": 100 bytes, more than a path's 99"),
            "{message}"
        );
        assert_eq!(read(&file, 100, "path").unwrap_or_default(), [7u8; 100]);
        std::fs::write(&file, [0xff, 0xfe]).unwrap_or_default();
        assert!(read_text(&file, 100, "script").is_err());
        let _ = std::fs::remove_file(&file);
    }
}
