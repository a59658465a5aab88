//! Result output: particle frames as VTK XML PolyData with a `.pvd` time collection, probe time
//! series as CSV, and atomic file writing; with the feature `hdf5`, the whole run in one HDF5 file
//! (`hdf5::Hdf5Output`).
//!
//! Every file except the CSV probe log is written atomically: the content goes to
//! `<name>.tmp` in the same directory, is flushed and synced to disk, and only then renamed over
//! `<name>`. A crash while writing leaves the previous version of the file (or no file) in place,
//! never a truncated one. The CSV log is appended to and flushed after every row instead, so a
//! crash loses at most the row being written.
//!
//! ```no_run
//! use mdbc_isph::output::OutputDir;
//! # fn run(solver: &mut mdbc_isph::Solver) -> Result<(), Box<dyn std::error::Error>> {
//! let mut out = OutputDir::create("results")?;
//! let mut probes = out.probe_writer("probes.csv", &["p_bottom"])?;
//! out.write_frame(solver.time(), &solver.fields())?;
//! solver.step()?;
//! let p = solver.pressure_at(mdbc_isph::Vector::new(0.5, 0.0)).unwrap_or(f64::NAN);
//! probes.write_row(solver.time(), &[p])?;
//! out.write_frame(solver.time(), &solver.fields())?;
//! # Ok(())
//! # }
//! ```

pub mod csv;
#[cfg(feature = "hdf5")]
pub mod hdf5;
pub mod vtk;

pub use csv::ProbeWriter;

use crate::math::Real;
use crate::solver::Fields;
use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// Name of the collection file that [`OutputDir`] keeps up to date.
pub const COLLECTION_FILE: &str = "frames.pvd";

/// An output operation that failed, with the file it failed on.
#[derive(Debug, thiserror::Error)]
#[error("could not {action} `{}`: {source}", path.display())]
pub struct OutputError {
    /// The file or directory concerned.
    pub path: PathBuf,
    /// What was being done, e.g. "write" or "create directory".
    pub action: &'static str,
    /// The underlying I/O error.
    pub source: io::Error,
}

impl OutputError {
    /// Wraps an I/O error with the path and action it concerns.
    pub fn new(path: impl Into<PathBuf>, action: &'static str, source: io::Error) -> Self {
        Self {
            path: path.into(),
            action,
            source,
        }
    }
}

/// The temporary file that [`write_atomic_with`] writes before renaming it over `path`:
/// `path` with `.tmp` appended to its file name, in the same directory.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    name.push(".tmp");
    path.with_file_name(name)
}

/// Writes `path` atomically: `write` fills a buffered writer on [`temporary_path`]`(path)`, which
/// is then flushed, synced and renamed over `path`.
///
/// If `write` returns an error, or any of the file operations fails, the temporary file is
/// removed, `path` is left exactly as it was and the error is returned. The directory is synced
/// after the rename where the platform allows it, so the rename itself survives a power loss.
pub fn write_atomic_with<F>(path: &Path, write: F) -> Result<(), OutputError>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let tmp = temporary_path(path);
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| OutputError::new(&tmp, "create", e))?;
        let mut buf = BufWriter::with_capacity(1 << 16, file);
        write(&mut buf).map_err(|e| OutputError::new(&tmp, "write", e))?;
        let file = buf
            .into_inner()
            .map_err(|e| OutputError::new(&tmp, "write", e.into_error()))?;
        file.sync_all()
            .map_err(|e| OutputError::new(&tmp, "sync", e))?;
        drop(file);
        fs::rename(&tmp, path).map_err(|e| OutputError::new(path, "rename a file onto", e))
    })();
    match result {
        Ok(()) => {
            sync_parent(path);
            Ok(())
        }
        Err(e) => {
            // The temporary file may not exist (creation failed); nothing more to do then.
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Writes `contents` to `path` atomically (see [`write_atomic_with`]).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(path, |w| w.write_all(contents))
}

/// Best-effort sync of the directory holding `path`, so that a rename is durable. Platforms that
/// cannot open a directory as a file simply skip it.
fn sync_parent(path: &Path) {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let Ok(dir) = File::open(parent) {
        let _ = dir.sync_all();
    }
}

/// One frame listed in the collection file.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameEntry {
    /// Simulated time of the frame in s.
    pub time: Real,
    /// File name of the frame, relative to the output directory.
    pub file: String,
}

/// An output directory: numbered particle frames `frame_000000.vtp`, `frame_000001.vtp`, ...,
/// the collection [`COLLECTION_FILE`] listing them with their times, and any other files the
/// caller adds (probe logs, summaries).
///
/// Frames and the collection are written atomically, the collection rewritten after every frame,
/// so after a crash the directory holds every frame written before it, listed in `frames.pvd`.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    frames: Vec<FrameEntry>,
}

impl OutputDir {
    /// Creates the directory (and its parents) if needed. Frames are numbered from zero; files of
    /// an earlier run in the same directory are overwritten as new frames reach their numbers,
    /// and the collection lists only the frames of this run.
    pub fn create(dir: impl AsRef<Path>) -> Result<Self, OutputError> {
        let dir = dir.as_ref().to_path_buf();
        fs::create_dir_all(&dir).map_err(|e| OutputError::new(&dir, "create directory", e))?;
        Ok(Self {
            dir,
            frames: Vec::new(),
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The frames written so far, in order.
    pub fn frames(&self) -> &[FrameEntry] {
        &self.frames
    }

    /// The file name of frame number `index`: `frame_000042.vtp`.
    pub fn frame_name(index: usize) -> String {
        format!("frame_{index:06}.vtp")
    }

    /// Writes the next frame (see [`vtk::write_vtp`]) at simulated time `time` (s), then rewrites
    /// the collection. Returns the path of the frame.
    ///
    /// If the collection cannot be rewritten the error is returned, but the frame stays on disk
    /// and is listed by the next successful rewrite.
    pub fn write_frame(&mut self, time: Real, fields: &Fields) -> Result<PathBuf, OutputError> {
        let name = Self::frame_name(self.frames.len());
        let path = self.dir.join(&name);
        write_atomic_with(&path, |w| vtk::write_vtp(w, time, fields))?;
        self.frames.push(FrameEntry { time, file: name });
        self.write_collection()?;
        Ok(path)
    }

    /// Rewrites the collection file from the frames written so far.
    pub fn write_collection(&self) -> Result<(), OutputError> {
        let path = self.dir.join(COLLECTION_FILE);
        write_atomic_with(&path, |w| vtk::write_pvd(w, &self.frames))
    }

    /// Writes `contents` atomically to the file `name` in the directory; returns its path.
    pub fn write_file(&self, name: &str, contents: &[u8]) -> Result<PathBuf, OutputError> {
        let path = self.dir.join(name);
        write_atomic(&path, contents)?;
        Ok(path)
    }

    /// Creates (truncating) the probe log `name` in the directory with the given probe columns
    /// after the time column (see [`ProbeWriter::create`]).
    pub fn probe_writer(&self, name: &str, columns: &[&str]) -> Result<ProbeWriter, OutputError> {
        ProbeWriter::create(self.dir.join(name), columns)
    }
}
