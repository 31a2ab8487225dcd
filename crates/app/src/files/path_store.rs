//! The paths a vehicle keeps, by name, in one directory (the config's `paths.dir`): each
//! teaching writes `NAME.gtpath.partial` there, record by record, and renames it to
//! `NAME.gtpath` when the goal is written (a path of that name is replaced only with
//! `paths.overwrite = true`, and kept until then); PLAY repeats the one selected, else
//! the newest. `groundtrack path list` shows them.

use std::fs;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use anyhow::{Context, Result, bail};
use groundtrack_registry::path_file::{self, Loaded};
use groundtrack_registry::{Experience, GroundImage, PathParams, PathWriter, TaughtPath};
use groundtrack_tracker::ImagePose;

use crate::files::input_file::Budget;
use crate::files::output_file::{self, Overwrite, Pending, Unfinished};

/// The extension of a path file.
pub const EXTENSION: &str = "gtpath";

/// A directory of at most this many paths is listed (and searched for the newest).
const MAX_PATHS: usize = 10_000;

/// Whether `name` can name a path: 1 to 64 letters, digits, `-`, `_` or `.`, not starting
/// with a dot (so it stays a file in the directory).
pub fn valid_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// One path kept.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Its name.
    pub name: String,
    /// Its file.
    pub file: PathBuf,
    /// When it was last written.
    pub modified: SystemTime,
}

/// The directory of paths.
#[derive(Clone, Debug)]
pub struct PathStore {
    dir: PathBuf,
}

impl PathStore {
    /// The store in `dir`, made if it is not there.
    pub fn open(dir: &Path) -> Result<PathStore> {
        // A file where the directory belongs is named as such, not as create_dir_all's
        // "File exists".
        if dir.exists() && !dir.is_dir() {
            bail!("paths directory {}: not a directory", dir.display());
        }
        fs::create_dir_all(dir).with_context(|| format!("paths directory {}", dir.display()))?;
        Ok(PathStore {
            dir: dir.to_owned(),
        })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The file of the path `name`.
    pub fn file(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.{EXTENSION}"))
    }

    /// The paths kept, oldest first (by the time written, then by name).
    pub fn list(&self) -> Result<Vec<Entry>> {
        let what = || format!("paths directory {}", self.dir.display());
        let mut entries = Vec::new();
        for item in fs::read_dir(&self.dir).with_context(what)? {
            let item = item.with_context(what)?;
            let file = item.path();
            let Some(name) = file
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_suffix(&format!(".{EXTENSION}")))
            else {
                continue;
            };
            let meta = item
                .metadata()
                .with_context(|| file.display().to_string())?;
            if !meta.is_file() || !valid_name(name) {
                continue;
            }
            if entries.len() == MAX_PATHS {
                bail!("{}: more than {MAX_PATHS} paths", what());
            }
            entries.push(Entry {
                name: name.to_owned(),
                modified: meta.modified().unwrap_or(SystemTime::UNIX_EPOCH),
                file,
            });
        }
        entries.sort_by(|a, b| (a.modified, &a.name).cmp(&(b.modified, &b.name)));
        Ok(entries)
    }

    /// The path PLAY repeats: `select` if given (it must be there), else the newest;
    /// `None` when there is none yet.
    pub fn selected(&self, select: Option<&str>) -> Result<Option<Entry>> {
        let entries = self.list()?;
        match select {
            Some(name) => match entries.into_iter().find(|e| e.name == name) {
                Some(entry) => Ok(Some(entry)),
                None => bail!("paths.select: no path {name} in {}", self.dir.display()),
            },
            None => Ok(entries.into_iter().last()),
        }
    }

    /// A new path file for a path taught with `params`: named `name`, or `path-NNN` after
    /// the highest number taken. A path of that name is replaced only with
    /// [`Overwrite::Replace`], and only once the new one is whole.
    pub fn create(
        &self,
        params: &PathParams,
        name: Option<&str>,
        overwrite: Overwrite,
    ) -> Result<(String, PathOutput)> {
        let name = match name {
            Some(name) => name.to_owned(),
            None => {
                let highest = self
                    .list()?
                    .iter()
                    .filter_map(|e| e.name.strip_prefix("path-")?.parse::<u32>().ok())
                    .max()
                    .unwrap_or(0);
                // Past any number a teaching cut short still holds as its partial file.
                (highest + 1..)
                    .map(|n| format!("path-{n:03}"))
                    .find(|n| !output_file::partial_of(&self.file(n)).exists())
                    .unwrap_or_default()
            }
        };
        let file = self.file(&name);
        if file.exists() && overwrite == Overwrite::Refuse {
            bail!(
                "path {name} exists in {}; paths.overwrite = true replaces it",
                self.dir.display()
            );
        }
        Ok((name, PathOutput::create(&file, params, overwrite)?))
    }
}

/// A path file being taught: written record by record (each synced) into its partial
/// file, renamed into place when the goal is written. Left unfinished (the run failed or
/// was killed), the partial file stays with every image written, for `path info`.
#[derive(Debug)]
pub struct PathOutput {
    writer: PathWriter,
    pending: Pending,
    /// "path FILE", for messages.
    name: String,
}

impl PathOutput {
    /// Starts the path file `file` (see [`output_file::create`]).
    pub fn create(file: &Path, params: &PathParams, overwrite: Overwrite) -> Result<PathOutput> {
        let name = format!("path {}", file.display());
        let (out, pending) = output_file::create(file, "path", overwrite, Unfinished::Kept)?;
        let writer = PathWriter::new(out, pending.partial(), params)
            .with_context(|| format!("{name}: writing its header"))?;
        Ok(PathOutput {
            writer,
            pending,
            name,
        })
    }

    /// Appends one registered image.
    pub fn append(&mut self, image: &GroundImage) -> Result<()> {
        let name = &self.name;
        (self.writer.append(image)).with_context(|| format!("{name}: appending an image"))
    }

    /// Appends the goal and puts the file in its place.
    pub fn finish(self, goal: &ImagePose) -> Result<()> {
        let name = &self.name;
        let out =
            (self.writer.finish(goal)).with_context(|| format!("{name}: writing its goal"))?;
        self.pending.commit(out)
    }
}

/// A path read from its file to repeat.
#[derive(Debug)]
pub struct Repeatable {
    /// The path, with its experiences.
    pub path: TaughtPath,
    /// Its file.
    pub file: PathBuf,
    /// Where the file's good records end.
    pub good_bytes: u64,
    /// Experience records in the file (the path keeps the newest of them).
    pub experience_records: usize,
    /// When the file was last written before: when it was taught (learning keeps it so).
    pub taught_at: Option<SystemTime>,
}

impl Repeatable {
    /// The file opened to append the experiences this repeat keeps; first written anew
    /// with those kept alone when it holds more than the path's images in records no
    /// longer kept (so that it holds at most about five an image, however often it is
    /// repeated: a new file put in place of the old when whole, as teaching's; if that
    /// fails, said on stderr, the old one is appended to).
    pub fn learner(&self) -> Result<ExperienceOutput> {
        let superseded = (self.experience_records).saturating_sub(self.path.experiences().total());
        let good_bytes = match superseded > self.path.len() && self.path.has_goal() {
            true => compact(&self.file, &self.path).unwrap_or_else(|e| {
                eprintln!("{e:#}; appending to it as it is");
                self.good_bytes
            }),
            false => self.good_bytes,
        };
        ExperienceOutput::open(&self.file, good_bytes, self.taught_at)
    }
}

/// Writes `path` (its images, goal and the experiences it keeps) anew into `file`; the
/// file's new length.
fn compact(file: &Path, path: &TaughtPath) -> Result<u64> {
    let name = format!("path {}", file.display());
    let (out, pending) =
        output_file::create(file, "path", Overwrite::Replace, Unfinished::Removed)?;
    let out = path_file::write_whole(out, pending.partial(), path)
        .with_context(|| format!("{name}: writing it anew without the experiences let go"))?;
    pending.commit(out)?;
    Ok(std::fs::metadata(file).with_context(|| name.clone())?.len())
}

/// A path file being repeated and learnt from: each experience kept is appended to it,
/// synced, after its good records; closed, it is given back the time it was taught (the
/// paths are listed and chosen by it).
#[derive(Debug)]
pub struct ExperienceOutput {
    writer: PathWriter,
    /// "path FILE", for messages.
    name: String,
    taught_at: Option<SystemTime>,
}

impl ExperienceOutput {
    /// Opens `file`, whose good records end at `good_bytes` and which was taught at
    /// `taught_at` (if known), to append to.
    pub fn open(
        file: &Path,
        good_bytes: u64,
        taught_at: Option<SystemTime>,
    ) -> Result<ExperienceOutput> {
        let name = format!("path {}", file.display());
        let writer = PathWriter::append_to(file, good_bytes)
            .with_context(|| format!("{name}: opening it to learn"))?;
        Ok(ExperienceOutput {
            writer,
            name,
            taught_at,
        })
    }

    /// Appends one experience.
    pub fn append(&mut self, experience: &Experience) -> Result<()> {
        let name = &self.name;
        (self.writer.append_experience(experience))
            .with_context(|| format!("{name}: appending an experience"))
    }
}

impl Drop for ExperienceOutput {
    fn drop(&mut self) {
        if let Some(time) = self.taught_at {
            // A time not put back only reorders `path list`: nothing to stop for.
            let _ = self.writer.set_modified(time);
        }
    }
}

/// The path in `file`, refused when damaged before its goal, too short to repeat, or
/// taught with another camera than `params` says; its memory (the file's bytes, then its
/// images: twice its size) taken from `budget` before it is read.
pub fn load_for(file: &Path, params: &PathParams, budget: &mut Budget) -> Result<Repeatable> {
    let len = std::fs::metadata(file).map_or(0, |m| m.len());
    budget.take(&format!("path {}", file.display()), 2 * len)?;
    let loaded = path_file::load(file)?;
    let (good_bytes, experience_records) = (loaded.good_bytes, loaded.experience_records);
    let taught_at = std::fs::metadata(file).and_then(|m| m.modified()).ok();
    Ok(Repeatable {
        path: usable(loaded, &file.display().to_string(), params)?,
        file: file.to_owned(),
        good_bytes,
        experience_records,
        taught_at,
    })
}

/// The path `loaded` from `what` (a file, an attachment), refused as [`load_for`] says.
/// Damage after the goal costs only experiences: said on stderr, and the path repeated.
pub fn usable(loaded: Loaded, what: &str, params: &PathParams) -> Result<TaughtPath> {
    if let Some(message) = loaded.damage_message(Path::new(what)) {
        if !loaded.whole() {
            bail!("{message} (not repeating a damaged path)");
        }
        eprintln!("{message} (after the goal: the path is whole; learning cuts it off)");
    }
    let p = loaded.path.params();
    if (p.width, p.height) != (params.width, params.height)
        || (p.mm_per_px - params.mm_per_px).abs() > 1e-9
    {
        bail!(
            "{what}: taught with {}x{} frames at {} mm/px; this camera is {}x{} at {} mm/px",
            p.width,
            p.height,
            p.mm_per_px,
            params.width,
            params.height,
            params.mm_per_px
        );
    }
    if loaded.path.len() < 2 {
        bail!(
            "{what}: a path of {} images cannot be repeated",
            loaded.path.len()
        );
    }
    Ok(loaded.path)
}

/// `time` as `YYYY-MM-DD HH:MM` UTC.
pub fn utc_minute(time: SystemTime) -> String {
    let secs = time
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let (days, rest) = (secs / 86_400, secs % 86_400);
    // Days since 1970-01-01 to a civil date (the proleptic Gregorian calendar).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}",
        rest / 3600,
        rest % 3600 / 60
    )
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use std::time::Duration;

    use super::*;

    #[test]
    fn names_stay_files_in_the_directory() {
        for good in ["path-001", "kitchen_loop", "a.b"] {
            assert!(valid_name(good), "{good}");
        }
        for bad in ["", ".hidden", "../x", "a/b", "a b", &"x".repeat(65)] {
            assert!(!valid_name(bad), "{bad}");
        }
    }

    #[test]
    fn dates_are_utc() {
        let at = |s: u64| utc_minute(SystemTime::UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01 00:00");
        assert_eq!(at(951_782_400), "2000-02-29 00:00");
        assert_eq!(at(1_797_338_700), "2026-12-15 12:45");
    }

    #[test]
    fn teaching_never_overwrites_and_the_newest_is_selected() {
        let dir = std::env::temp_dir().join(format!("groundtrack-store-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        let store = PathStore::open(&dir).unwrap();
        assert!(store.selected(None).unwrap().is_none());
        let params = PathParams::new(512, 480, 0.390625);
        let goal = ImagePose::default();
        let (first, w1) = store.create(&params, None, Overwrite::Refuse).unwrap();
        w1.finish(&goal).unwrap();
        let (second, w2) = store.create(&params, None, Overwrite::Refuse).unwrap();
        w2.finish(&goal).unwrap();
        assert_eq!((first.as_str(), second.as_str()), ("path-001", "path-002"));
        // A name given is refused while it is taken, unless it may be replaced; the old
        // file is kept until the new one is whole.
        let e = store.create(&params, Some("path-001"), Overwrite::Refuse);
        assert!(format!("{:#}", e.unwrap_err()).contains("path path-001 exists"));
        let before = fs::read(store.file(&first)).unwrap();
        let (again, w3) = store
            .create(&params, Some("path-001"), Overwrite::Replace)
            .unwrap();
        assert_eq!(again, "path-001");
        drop(w3);
        assert_eq!(
            fs::read(store.file(&first)).unwrap(),
            before,
            "unfinished: kept"
        );
        let partial = output_file::partial_of(&store.file(&first));
        assert!(partial.is_file(), "the unfinished teaching kept beside it");
        fs::remove_file(&partial).unwrap();
        // A teaching cut short as path-003 holds its number: the next is path-004.
        fs::write(
            output_file::partial_of(&store.file("path-003")),
            b"cut short",
        )
        .unwrap();
        let (next, w4) = store.create(&params, None, Overwrite::Refuse).unwrap();
        drop(w4);
        assert_eq!(next, "path-004");
        for name in ["path-003", "path-004"] {
            fs::remove_file(output_file::partial_of(&store.file(name))).unwrap();
        }
        // The same name again is refused, not truncated.
        assert!(PathWriter::create_new(&store.file(&first), &params).is_err());
        fs::write(dir.join("notes.txt"), "not a path").unwrap();
        let names: Vec<_> = store.list().unwrap().into_iter().map(|e| e.name).collect();
        assert_eq!(names.len(), 2);
        // The newest by the time the file was written (set here: written within one tick
        // of the clock, their order would be the names').
        for (name, age_s) in [("path-001", 60), ("path-002", 30)] {
            let written = SystemTime::now() - std::time::Duration::from_secs(age_s);
            let file = fs::File::options().append(true).open(store.file(name));
            file.and_then(|f| f.set_modified(written)).unwrap();
        }
        assert_eq!(store.selected(None).unwrap().unwrap().name, "path-002");
        assert_eq!(
            store.selected(Some("path-001")).unwrap().unwrap().name,
            "path-001"
        );
        let e = store.selected(Some("path-009")).unwrap_err().to_string();
        assert!(e.contains("no path path-009"), "{e}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_of_many_repeats_is_written_anew_with_the_experiences_kept() {
        let dir = std::env::temp_dir().join(format!("groundtrack-compact-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        let file = dir.join("p.gtpath");
        let params = PathParams::new(512, 480, 0.390625);
        let at = |i: usize| ImagePose {
            x_px: -128.0 * i as f64,
            ..ImagePose::default()
        };
        let mut w = PathWriter::create(&file, &params).unwrap();
        w.set_sync(false);
        for i in 0..4 {
            w.append(&GroundImage {
                pose: at(i),
                pixels: [i as u8; groundtrack_registry::PATCH_PIXELS],
            })
            .unwrap();
        }
        drop(w.finish(&at(4)).unwrap());
        let taught = fs::metadata(&file).unwrap().len();
        // Five repeats, each keeping every image: 20 records, the newest 8 kept.
        let mut w = PathWriter::append_to(&file, taught).unwrap();
        w.set_sync(false);
        for session in 1..=5 {
            for image in 0..4 {
                w.append_experience(&Experience {
                    image,
                    session,
                    pose: at(image as usize),
                    pixels: [session as u8; groundtrack_registry::PATCH_PIXELS],
                })
                .unwrap();
            }
        }
        drop(w);
        let record = 1988;
        assert_eq!(fs::metadata(&file).unwrap().len(), taught + 20 * record);
        // Taught a minute ago: learning keeps that time (paths are chosen by it).
        let taught_at = SystemTime::now() - Duration::from_secs(60);
        let opened = fs::File::options().append(true).open(&file).unwrap();
        opened.set_modified(taught_at).unwrap();
        drop(opened);
        let kept = load_for(&file, &params, &mut Budget::default()).unwrap();
        assert_eq!(
            (kept.experience_records, kept.path.experiences().total()),
            (20, 8)
        );
        // Learning writes it anew first: the 8 kept, nothing else lost.
        drop(kept.learner().unwrap());
        assert_eq!(fs::metadata(&file).unwrap().len(), taught + 8 * record);
        let modified = fs::metadata(&file).unwrap().modified().unwrap();
        assert_eq!(modified, taught_at);
        let again = load_for(&file, &params, &mut Budget::default()).unwrap();
        assert_eq!(again.experience_records, 8);
        assert_eq!(again.path.poses(), kept.path.poses());
        assert_eq!(again.path.goal(), kept.path.goal());
        for i in 0..4 {
            let sessions = |p: &TaughtPath| {
                let mut s: Vec<u32> = p.experiences().of(i).map(|e| e.session).collect();
                s.sort();
                s
            };
            assert_eq!(sessions(&again.path), [4, 5]);
            assert_eq!(sessions(&again.path), sessions(&kept.path));
        }
        // Fewer let go than the images: appended to as it is.
        drop(again.learner().unwrap());
        assert_eq!(fs::metadata(&file).unwrap().len(), taught + 8 * record);
        fs::remove_dir_all(&dir).unwrap();
    }
}
