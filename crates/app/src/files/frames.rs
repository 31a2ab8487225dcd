//! PNG frames: the frames of a directory in name order, and one frame read within the
//! size an input may have (`track --frames`, `run` with `camera.source = "frames"`, flat
//! fields).

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};

use crate::files::input_file;

/// The PNG files of a directory, in name order.
pub fn frame_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries =
        fs::read_dir(dir).with_context(|| format!("frame directory {}", dir.display()))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("png")))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("frame directory {}: no PNG frames", dir.display());
    }
    Ok(files)
}

/// The grey image of PNG `path`, within the size an input may have.
pub fn load_gray(path: &Path) -> Result<image::GrayImage> {
    let bytes = input_file::read(path, input_file::PNG_LIMIT, "PNG")?;
    groundtrack_vehicle::png::decode_gray(&bytes).map_err(|e| anyhow!("{}: {e}", path.display()))
}
