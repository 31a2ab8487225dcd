//! Writing a file the binary makes — a path, a log, a report, a CSV, a PNG, the README's
//! tables — through one writer, so that nothing a person saved is lost:
//!
//! - a command names its outputs and inputs before it opens anything ([`check`]): an output
//!   that is one of the inputs (the same device and inode, through symlinks and hard
//!   links) or another of the outputs is refused, and so is an existing output unless the
//!   command was told to overwrite (`--overwrite`; `paths.overwrite` in `run`);
//! - the bytes go to `NAME.partial` beside the output ([`create`]; its directory made if
//!   need be), which is synced and renamed over `NAME` only when complete
//!   ([`Pending::commit`]), so an existing file is kept whole until the new one is;
//! - outputs that make one result (a report and its figures, a directory of frames) are
//!   all written and synced before any is renamed into place ([`Staged`]), so a job that
//!   fails half-way through them changes none;
//! - a write that fails removes its partial file, or keeps it for a recording (a path
//!   taught, a log) that holds what a drive made; a partial file found when a write
//!   begins is never replaced, since it may be the only copy of a drive cut short.

use std::fs::{self, File};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

/// Whether an output may replace a file that is there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Overwrite {
    /// No: the command is refused before it begins.
    #[default]
    Refuse,
    /// Yes, once the new file is complete (the old one is kept until then).
    Replace,
}

impl Overwrite {
    /// From a command line's `--overwrite`.
    pub fn from_flag(overwrite: bool) -> Overwrite {
        match overwrite {
            true => Overwrite::Replace,
            false => Overwrite::Refuse,
        }
    }
}

/// What an unfinished write leaves behind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unfinished {
    /// Nothing: the partial file is removed (a report, a CSV, a PNG: made again by running
    /// the command again).
    Removed,
    /// The partial file, for inspection (a path taught, a log: a drive's record), unless
    /// nothing was written to it.
    Kept,
}

/// One output of a command, for [`check`].
#[derive(Clone, Copy, Debug)]
pub struct Named<'a> {
    /// What it is, in messages: "report", "log", "--out".
    pub what: &'a str,
    /// Its file.
    pub file: &'a Path,
}

/// The outputs given of `flags` (a flag and its optional file), for [`check`].
pub fn given<'a>(flags: &[(&'a str, &'a Option<PathBuf>)]) -> Vec<Named<'a>> {
    flags
        .iter()
        .filter_map(|&(what, file)| file.as_deref().map(|file| Named { what, file }))
        .collect()
}

/// Refuses, before any output is written, an output that is the same file as an input or
/// as another output, an existing output unless `overwrite` says replace, and one whose
/// partial file cannot be made (tried, and removed). Inputs that are not there are
/// skipped (reading them gives their own error).
pub fn check(outputs: &[Named], inputs: &[&Path], overwrite: Overwrite) -> Result<()> {
    let input_ids: Vec<_> = inputs
        .iter()
        .filter_map(|i| fs::metadata(i).ok().map(|m| ((m.dev(), m.ino()), *i)))
        .collect();
    let mut seen: Vec<(PathBuf, &Named)> = Vec::new();
    for out in outputs {
        let name = || format!("{} {}", out.what, out.file.display());
        let place = place_of(out.file).with_context(name)?;
        if let Some((_, other)) = seen.iter().find(|(p, _)| *p == place) {
            bail!("{}: also given as the {}", name(), other.what);
        }
        if let Ok(meta) = fs::metadata(out.file) {
            if let Some((_, input)) = input_ids
                .iter()
                .find(|(id, _)| *id == (meta.dev(), meta.ino()))
            {
                bail!("{}: the same file as the input {}", name(), input.display());
            }
            if !meta.is_file() {
                bail!("{}: exists and is not a regular file", name());
            }
            if overwrite == Overwrite::Refuse {
                bail!("{}: exists; --overwrite replaces it", name());
            }
        }
        refuse_partial(out.file, out.what)?;
        probe(out.file).with_context(name)?;
        seen.push((place, out));
    }
    Ok(())
}

/// Where `file` is, symlinks resolved as far as it exists: two names of one place compare
/// equal (`a/./x` and `x`; a symlink to it), and a directory still to be made is taken
/// from its nearest existing parent.
fn place_of(file: &Path) -> Result<PathBuf> {
    let mut rest = Vec::new();
    let mut at = file;
    loop {
        if let Ok(real) = fs::canonicalize(at) {
            return Ok(rest.iter().rev().fold(real, |p, name| p.join(name)));
        }
        match (at.file_name(), at.parent()) {
            (Some(name), Some(parent)) => {
                rest.push(name.to_owned());
                at = match parent.as_os_str().is_empty() {
                    true => Path::new("."),
                    false => parent,
                };
            }
            _ => bail!("not a file name"),
        }
    }
}

/// Tries to make, and removes, a file where `file` will be written: a directory that is
/// read-only or a file, a file system that takes no files (`/proc`), is said before the
/// job rather than after it. Directories still to be made (they are, by [`create`]) are
/// tried in their nearest existing parent.
fn probe(file: &Path) -> Result<()> {
    let parent = match file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut dir = parent;
    while fs::symlink_metadata(dir).is_err() {
        dir = match dir.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
    }
    let trial = match dir == parent {
        true => partial_of(file),
        false => dir.join(format!(".groundtrack-probe-{}.partial", std::process::id())),
    };
    File::options()
        .write(true)
        .create_new(true)
        .open(&trial)
        .with_context(|| format!("cannot create {}", trial.display()))?;
    let _ = fs::remove_file(&trial);
    Ok(())
}

/// The partial file of `file`.
pub fn partial_of(file: &Path) -> PathBuf {
    let mut name = file.file_name().unwrap_or_default().to_owned();
    name.push(".partial");
    file.with_file_name(name)
}

fn refuse_partial(file: &Path, what: &str) -> Result<()> {
    let partial = partial_of(file);
    if fs::symlink_metadata(&partial).is_ok() {
        bail!(
            "{what} {}: {} is there, left by a write that did not finish (it may hold a \
             drive cut short: look at it, then move or remove it)",
            file.display(),
            partial.display()
        );
    }
    Ok(())
}

/// A write under way: its partial file is renamed over the output by [`Pending::commit`];
/// dropped uncommitted, it is removed or kept as [`Unfinished`] says.
#[derive(Debug)]
pub struct Pending {
    target: PathBuf,
    partial: PathBuf,
    what: String,
    overwrite: Overwrite,
    unfinished: Unfinished,
    committed: bool,
}

/// Opens the partial file of `file` for a new output (`what` names it in messages). The
/// output must pass [`check`] still: it is looked at again here, and once more just before
/// the rename, so that a file made meanwhile is not replaced unasked.
pub fn create(
    file: &Path,
    what: &str,
    overwrite: Overwrite,
    unfinished: Unfinished,
) -> Result<(File, Pending)> {
    // Written where a symlink points, so that the link stays.
    let target = fs::canonicalize(file).unwrap_or_else(|_| file.to_owned());
    refuse_existing(&target, what, overwrite)?;
    refuse_partial(&target, what)?;
    if let Some(dir) = target.parent().filter(|d| !d.as_os_str().is_empty()) {
        fs::create_dir_all(dir)
            .with_context(|| format!("{what} {}: making {}", file.display(), dir.display()))?;
    }
    let partial = partial_of(&target);
    let out = File::options()
        .write(true)
        .read(true)
        .create_new(true)
        .open(&partial)
        .with_context(|| format!("{what} {}: creating {}", file.display(), partial.display()))?;
    Ok((
        out,
        Pending {
            target,
            partial,
            what: what.to_owned(),
            overwrite,
            unfinished,
            committed: false,
        },
    ))
}

fn refuse_existing(target: &Path, what: &str, overwrite: Overwrite) -> Result<()> {
    if overwrite == Overwrite::Refuse && fs::symlink_metadata(target).is_ok() {
        bail!(
            "{what} {}: exists; --overwrite replaces it",
            target.display()
        );
    }
    Ok(())
}

impl Pending {
    /// The partial file being written.
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// "WHAT FILE: writing FILE.partial", what a failed write says it was doing.
    pub fn writing(&self) -> String {
        format!(
            "{} {}: writing {}",
            self.what,
            self.target.display(),
            self.partial.display()
        )
    }

    /// Syncs `file` (the partial file, all written) and renames it over the output, then
    /// syncs the directory so that the rename survives a power cut.
    pub fn commit(mut self, file: File) -> Result<()> {
        self.sync(file)?;
        self.rename()?;
        sync_dir(self.target.parent());
        Ok(())
    }

    /// Syncs `file`, the partial file all written, and closes it.
    fn sync(&self, file: File) -> Result<()> {
        file.sync_all().with_context(|| {
            format!(
                "{} {}: syncing {}",
                self.what,
                self.target.display(),
                self.partial.display()
            )
        })
    }

    /// Renames the partial file over the output.
    fn rename(&mut self) -> Result<()> {
        refuse_existing(&self.target, &self.what, self.overwrite)?;
        fs::rename(&self.partial, &self.target).with_context(|| {
            format!(
                "{} {}: renaming {} over it",
                self.what,
                self.target.display(),
                self.partial.display()
            )
        })?;
        self.committed = true;
        Ok(())
    }
}

/// Syncs the directory `dir` (none or empty: the current one), so that a rename there
/// survives a power cut. A directory that cannot be opened or synced (some file systems)
/// leaves it to the kernel's own time; the file itself is synced.
fn sync_dir(dir: Option<&Path>) {
    let dir = match dir {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Outputs that make one result (a report and its figures, a frame directory): each is
/// written whole and synced as its partial file, and only when all are does
/// [`Staged::commit`] rename them into place, so that a job failing half-way through its
/// outputs changes none of the files that were there. Dropped uncommitted, the partial
/// files are removed.
#[derive(Debug, Default)]
pub struct Staged {
    ready: Vec<Pending>,
}

impl Staged {
    /// Writes `bytes` as the output `file` (`what` names it in messages), not yet renamed
    /// into place.
    pub fn write(
        &mut self,
        file: &Path,
        what: &str,
        overwrite: Overwrite,
        bytes: &[u8],
    ) -> Result<()> {
        use std::io::Write;
        let (mut out, pending) = create(file, what, overwrite, Unfinished::Removed)?;
        out.write_all(bytes).with_context(|| pending.writing())?;
        pending.sync(out)?;
        self.ready.push(pending);
        Ok(())
    }

    /// Writes `pixels` (`size`, `color`) as the PNG `file`, not yet renamed into place.
    pub fn write_png(
        &mut self,
        file: &Path,
        what: &str,
        overwrite: Overwrite,
        size: (u32, u32),
        color: image::ColorType,
        pixels: &[u8],
    ) -> Result<()> {
        use image::ImageEncoder;
        let mut png = Vec::new();
        image::codecs::png::PngEncoder::new(&mut png)
            .write_image(pixels, size.0, size.1, color.into())
            .with_context(|| format!("{what} {}: encoding a PNG", file.display()))?;
        self.write(file, what, overwrite, &png)
    }

    /// Adds an output written through [`create`]: `file`, its partial file all written.
    pub fn add(&mut self, pending: Pending, file: File) -> Result<()> {
        pending.sync(file)?;
        self.ready.push(pending);
        Ok(())
    }

    /// Renames every output into place, then syncs their directories.
    pub fn commit(mut self) -> Result<()> {
        for pending in &mut self.ready {
            pending.rename()?;
        }
        let mut dirs: Vec<Option<&Path>> = self.ready.iter().map(|p| p.target.parent()).collect();
        dirs.sort();
        dirs.dedup();
        for dir in dirs {
            sync_dir(dir);
        }
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        // An empty partial file (its first write failed: the disk full) holds no drive.
        let empty = fs::metadata(&self.partial).is_ok_and(|m| m.len() == 0);
        if !self.committed && (self.unfinished == Unfinished::Removed || empty) {
            let _ = fs::remove_file(&self.partial);
        }
    }
}

/// Writes `bytes` as the output `file` at once (a [`Staged`] of one).
pub fn write(file: &Path, what: &str, overwrite: Overwrite, bytes: &[u8]) -> Result<()> {
    let mut staged = Staged::default();
    staged.write(file, what, overwrite, bytes)?;
    staged.commit()
}

/// Writes an image as the PNG output `file` at once: `size` pixels of `color`.
pub fn write_png(
    file: &Path,
    what: &str,
    overwrite: Overwrite,
    size: (u32, u32),
    color: image::ColorType,
    pixels: &[u8],
) -> Result<()> {
    let mut staged = Staged::default();
    staged.write_png(file, what, overwrite, size, color, pixels)?;
    staged.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("groundtrack-out-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap_or_default();
        dir
    }

    fn named<'a>(what: &'a str, file: &'a Path) -> Named<'a> {
        Named { what, file }
    }

    #[test]
    fn an_input_under_another_name_is_refused_as_an_output() {
        let dir = scratch("same");
        let input = dir.join("run.mcap");
        fs::write(&input, b"the only copy").unwrap_or_default();
        let link = dir.join("link.mcap");
        let hard = dir.join("hard.mcap");
        std::os::unix::fs::symlink(&input, &link).unwrap_or_default();
        fs::hard_link(&input, &hard).unwrap_or_default();
        for out in [&input, &link, &hard, &dir.join("./run.mcap")] {
            let err = check(&[named("report", out)], &[&input], Overwrite::Replace)
                .expect_err("the input as an output");
            assert!(
                err.to_string().contains("the same file as the input"),
                "{err}"
            );
        }
        let twice = check(
            &[
                named("report", &dir.join("a.json")),
                named("log", &dir.join("./a.json")),
            ],
            &[],
            Overwrite::Replace,
        );
        assert!(twice.is_err_and(|e| e.to_string().ends_with("also given as the report")));
        assert_eq!(fs::read(&input).unwrap_or_default(), b"the only copy");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn an_existing_output_is_kept_until_the_new_one_is_whole() {
        let dir = scratch("keep");
        let file = dir.join("report.json");
        fs::write(&file, b"old").unwrap_or_default();
        assert!(check(&[named("report", &file)], &[], Overwrite::Refuse).is_err());
        assert!(write(&file, "report", Overwrite::Refuse, b"new").is_err());
        assert!(check(&[named("report", &file)], &[], Overwrite::Replace).is_ok());
        // Dropped before it is committed (the job failed): nothing changed, nothing left.
        let (out, pending) =
            create(&file, "report", Overwrite::Replace, Unfinished::Removed).expect("created");
        drop((out, pending));
        assert_eq!(fs::read(&file).unwrap_or_default(), b"old");
        assert!(!partial_of(&file).exists());
        write(&file, "report", Overwrite::Replace, b"new").expect("replaced");
        assert_eq!(fs::read(&file).unwrap_or_default(), b"new");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn outputs_staged_together_change_nothing_unless_all_are_written() {
        let dir = scratch("staged");
        let (report, figure) = (dir.join("report.md"), dir.join("fig.png"));
        fs::write(&report, b"last week's").unwrap_or_default();
        fs::write(partial_of(&figure), b"a crash's").unwrap_or_default();
        let mut staged = Staged::default();
        let written = staged.write(&report, "--out", Overwrite::Replace, b"this week's");
        assert!(written.is_ok(), "{written:?}");
        let failed = staged.write(&figure, "figure", Overwrite::Replace, b"a figure");
        assert!(failed.is_err(), "its partial file is there");
        drop(staged);
        assert_eq!(fs::read(&report).unwrap_or_default(), b"last week's");
        assert!(!partial_of(&report).exists());
        assert!(!figure.exists());
        fs::remove_file(partial_of(&figure)).unwrap_or_default();
        let mut staged = Staged::default();
        let both = staged
            .write(&report, "--out", Overwrite::Replace, b"this week's")
            .and_then(|()| staged.write(&figure, "figure", Overwrite::Replace, b"a figure"));
        assert!(both.is_ok(), "{both:?}");
        assert_eq!(
            fs::read(&report).unwrap_or_default(),
            b"last week's",
            "not yet"
        );
        staged.commit().expect("committed");
        assert_eq!(fs::read(&report).unwrap_or_default(), b"this week's");
        assert_eq!(fs::read(&figure).unwrap_or_default(), b"a figure");
        let _ = fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_partial_file_left_by_a_crash_is_never_replaced() {
        let dir = scratch("partial");
        let file = dir.join("taught.gtpath");
        let partial = partial_of(&file);
        let (out, pending) =
            create(&file, "path", Overwrite::Refuse, Unfinished::Kept).expect("created");
        drop((out, pending));
        assert!(!partial.exists(), "nothing written: nothing kept");
        let (mut out, pending) =
            create(&file, "path", Overwrite::Refuse, Unfinished::Kept).expect("created");
        std::io::Write::write_all(&mut out, b"GTPATH").unwrap_or_default();
        drop((out, pending));
        assert!(partial.exists(), "kept for inspection");
        let err = check(&[named("path", &file)], &[], Overwrite::Replace).expect_err("refused");
        assert!(
            err.to_string()
                .contains("left by a write that did not finish"),
            "{err}"
        );
        assert!(create(&file, "path", Overwrite::Replace, Unfinished::Kept).is_err());
        let _ = fs::remove_dir_all(&dir);
    }
}
