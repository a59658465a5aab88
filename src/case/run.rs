//! The run driver: carries a [`Case`] out into an output directory, with probes, frames,
//! checkpoints and a summary, and resumes it from its latest checkpoint.
//!
//! The directory receives
//! - `probes.csv`: `t` in s, then one column per probe named as in the case, SI units, `nan`
//!   where a probe is dry; one row at t = 0 and one after every step (or every
//!   `output.probe_interval`), appended and handed to the operating system row by row;
//! - `energy.csv`, with a row at each probe row's time: `t`, the fluid's `kinetic` and
//!   `potential` energy then, and the changes of their sum since t = 0 by each stage of the
//!   step (`corrector`, `wall_guard`, `collisions`, `damping`, `shifting`, `removed`: the
//!   sums of [`StepReport`]'s `energy_change_*`), all in J per metre of width; written as
//!   `probes.csv` is;
//! - particle frames every `output.frame_interval`, the first at t = 0 and the last at the end:
//!   VTK `frame_NNNNNN.vtp` and `frames.pvd`, written atomically, or, with `output.format =
//!   "hdf5"` (the `hdf5` feature), all frames and the probe series in `run.h5`;
//! - `checkpoint_NNNNNN.bin` every `output.checkpoint_interval` and at the end (when the interval
//!   is positive), atomically, the latest `output.checkpoint_keep` kept;
//! - `case.toml`: the case as run (the file with its command-line overrides);
//! - `summary.json`: particle counts, steps, wall-clock time, PPE iterations, the exact
//!   parameters, the version, and whether the run completed.
//!
//! A resumed run ([`Run::resume`]) reads the latest checkpoint, cuts `probes.csv` and
//! `energy.csv` back to the rows written before it, forgets the frames written after it and
//! goes on; with the same number of threads it writes exactly what the uninterrupted run would
//! have written.
//!
//! Steps land on frame times (and on `t_end`) without perturbing the adaptive step more than
//! needed: when the next frame is within one step the step is shortened onto it; within two
//! steps, half the remainder is taken first, so no step is much shorter than the others. Probe
//! rows and checkpoints are taken after the first step that reaches their time. Walls with a
//! motion get the motion's velocity at the time a step starts.

use super::{Case, CaseMotion, FrameFormat};
use crate::checkpoint::{self, Checkpoint};
use crate::math::Real;
use crate::output::{self, vtk, FrameEntry, OutputDir, COLLECTION_FILE};
use crate::probes::ProbeSet;
use crate::solver::{Solver, StepReport};
use serde::{Deserialize, Serialize};
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The probe log's file name.
pub const PROBES_FILE: &str = "probes.csv";
/// The energy log's file name.
pub const ENERGY_FILE: &str = "energy.csv";
/// The energy log's header line (without its line break).
const ENERGY_HEADER: &str =
    "t,kinetic,potential,corrector,wall_guard,collisions,damping,shifting,removed";
/// The summary's file name.
pub const SUMMARY_FILE: &str = "summary.json";
/// The file name of the case as run.
pub const CASE_FILE: &str = "case.toml";

/// Times closer than this (s) are the same time for frames, probes and checkpoints.
const EPS: Real = 1e-9;

/// Why a run could not start or go on. Its message is one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The solver could not be built from the case.
    #[error("cannot set up the case: {0}")]
    Setup(String),
    /// Writing or reading an output file failed.
    #[error("{0}")]
    Output(String),
    /// A checkpoint could not be found, read or used.
    #[error("{0}")]
    Resume(String),
}

impl From<output::OutputError> for RunError {
    fn from(e: output::OutputError) -> Self {
        RunError::Output(e.to_string())
    }
}

/// The state of a run, passed to the progress observer after every step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Simulated time in s.
    pub time: Real,
    /// End time in s.
    pub t_end: Real,
    /// Simulated time when this session (start or resume) began, in s.
    pub session_start: Real,
    /// Last step length in s.
    pub dt: Real,
    /// Steps taken in total.
    pub steps: u64,
    /// Steps taken in this session.
    pub session_steps: u64,
    /// PPE iterations of the last step.
    pub ppe_iterations: usize,
    /// Wall-clock seconds of this session.
    pub elapsed: Real,
    /// Frames written.
    pub frames: usize,
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The summary as written to `summary.json`.
    pub summary: serde_json::Value,
    /// The step failure that stopped the run early, if any.
    pub failure: Option<String>,
}

/// What a run keeps besides the solver state, saved in every checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Book {
    /// The case without its end time ([`Case::resume_key`]).
    case: serde_json::Value,
    /// Frames written: time and file name.
    frames: Vec<(Real, String)>,
    /// Number k of the next frame, due at `k * frame_interval`.
    frame_index: u64,
    /// Data rows in the probe log.
    probe_rows: u64,
    /// Number k of the next probe row, due at `k * probe_interval`.
    probe_index: u64,
    /// Number k of the next checkpoint, due at `k * checkpoint_interval`.
    checkpoint_index: u64,
    /// Serial number of the next checkpoint file.
    checkpoint_serial: u64,
    /// Checkpoint files on disk, oldest first.
    checkpoint_files: Vec<String>,
    /// Length of the last step in s.
    last_dt: Option<Real>,
    /// Sum and maximum of the PPE iterations over the steps.
    iterations_sum: u64,
    iterations_max: u64,
    /// Wall-clock seconds of the earlier sessions.
    wall_clock_s: Real,
    /// Times this run was resumed from, in s.
    resumed_from: Vec<Real>,
    /// Fluid particles removed for leaving the domain (`remove_escaped_fluid`).
    #[serde(default)]
    fluid_removed: u64,
    /// The fluid's energy changes since t = 0 by stage, in J/m: corrector, wall guard,
    /// collisions, damping zone, shifting, removal (zero in checkpoints written before the
    /// energy log existed: the log of such a run counts from its resumption).
    #[serde(default)]
    energy_changes: [Real; 6],
}

/// A run of a case in an output directory.
pub struct Run {
    case: Case,
    solver: Solver,
    probes: ProbeSet,
    out: PathBuf,
    frames: Frames,
    probe_log: File,
    energy_log: File,
    book: Book,
    started: Instant,
    session_start: Real,
    session_steps: u64,
    last_report: Option<StepReport>,
    last_checkpoint_time: Option<Real>,
}

/// The HDF5 file of a run with `output.format = "hdf5"`.
pub const HDF5_FILE: &str = "run.h5";

/// The particle frames: VTK files and their collection, or one HDF5 file (which also holds the
/// probe series).
struct Frames {
    format: FrameFormat,
    #[cfg(feature = "hdf5")]
    h5: Option<crate::output::hdf5::Hdf5Output>,
}

#[cfg(not(feature = "hdf5"))]
fn no_hdf5() -> RunError {
    RunError::Setup(
        "output.format = \"hdf5\": this build of mdbc_isph was built without the hdf5 feature \
         (rebuild with --features hdf5)"
            .into(),
    )
}

impl Frames {
    /// Frames of a fresh run in `dir`.
    #[cfg_attr(not(feature = "hdf5"), allow(unused_variables))]
    fn create(
        format: FrameFormat,
        dir: &Path,
        attributes: &[(&str, String)],
        probes: &[&str],
    ) -> Result<Self, RunError> {
        match format {
            FrameFormat::Vtk => Ok(Self {
                format,
                #[cfg(feature = "hdf5")]
                h5: None,
            }),
            #[cfg(feature = "hdf5")]
            FrameFormat::Hdf5 => Ok(Self {
                format,
                h5: Some(crate::output::hdf5::Hdf5Output::create(
                    &dir.join(HDF5_FILE),
                    attributes,
                    probes,
                )?),
            }),
            #[cfg(not(feature = "hdf5"))]
            FrameFormat::Hdf5 => Err(no_hdf5()),
        }
    }

    /// Frames of a resumed run: for HDF5, the file is rebuilt with the frames and probe rows
    /// written before the checkpoint (from `run.h5.resume`, the file as the earlier run left it,
    /// which survives until the rebuilt file is complete).
    #[cfg_attr(not(feature = "hdf5"), allow(unused_variables))]
    fn resume(
        format: FrameFormat,
        dir: &Path,
        attributes: &[(&str, String)],
        probes: &[&str],
        frames: usize,
        probe_rows: usize,
    ) -> Result<Self, RunError> {
        match format {
            FrameFormat::Vtk => Self::create(format, dir, attributes, probes),
            #[cfg(feature = "hdf5")]
            FrameFormat::Hdf5 => {
                use crate::output::hdf5::{Hdf5Output, Hdf5Run};
                let path = dir.join(HDF5_FILE);
                let source = dir.join(format!("{HDF5_FILE}.resume"));
                if !source.exists() {
                    fs::rename(&path, &source)
                        .map_err(|e| output_error(&path, "rename a file onto", e))?;
                }
                let old = Hdf5Run::open(&source)?;
                if old.frame_count() < frames {
                    return Err(RunError::Resume(format!(
                        "`{}` holds {} frames, the checkpoint was taken after {frames}",
                        source.display(),
                        old.frame_count()
                    )));
                }
                let rows = old.read_probes()?;
                if rows.len() < probe_rows {
                    return Err(RunError::Resume(format!(
                        "`{}` holds {} probe rows, the checkpoint was taken after {probe_rows}",
                        source.display(),
                        rows.len()
                    )));
                }
                let mut h5 = Hdf5Output::create(&path, attributes, probes)?;
                // Frames and probe rows interleave as in the original file: each frame carries
                // the rows up to its time.
                let mut next_row = 0;
                for k in 0..frames {
                    let frame = old.read_frame(k)?;
                    let upto = rows[..probe_rows].partition_point(|r| r.0 <= frame.time);
                    h5.append_probe_rows(&rows[next_row..upto.max(next_row)])?;
                    next_row = upto.max(next_row);
                    h5.write_frame(frame.time, frame.step, &frame.fields)?;
                }
                h5.append_probe_rows(&rows[next_row..probe_rows])?;
                h5.flush()?;
                drop(old);
                fs::remove_file(&source).map_err(|e| output_error(&source, "remove", e))?;
                Ok(Self {
                    format,
                    h5: Some(h5),
                })
            }
            #[cfg(not(feature = "hdf5"))]
            FrameFormat::Hdf5 => Err(no_hdf5()),
        }
    }

    fn write(
        &mut self,
        dir: &Path,
        book: &mut Book,
        time: Real,
        solver: &Solver,
    ) -> Result<(), RunError> {
        let fields = solver.fields();
        match self.format {
            #[cfg(feature = "hdf5")]
            FrameFormat::Hdf5 => {
                if let Some(h5) = &mut self.h5 {
                    h5.write_frame(time, solver.steps(), &fields)?;
                }
                book.frames.push((time, HDF5_FILE.to_string()));
                Ok(())
            }
            _ => {
                let name = OutputDir::frame_name(book.frames.len());
                output::write_atomic_with(&dir.join(&name), |w| vtk::write_vtp(w, time, &fields))?;
                book.frames.push((time, name));
                write_collection(dir, &book.frames)
            }
        }
    }

    /// Adds a probe row to the HDF5 file (the CSV log has it already).
    #[cfg_attr(not(feature = "hdf5"), allow(unused_variables))]
    fn probe_row(&mut self, time: Real, values: &[Real]) -> Result<(), RunError> {
        #[cfg(feature = "hdf5")]
        if let Some(h5) = &mut self.h5 {
            h5.append_probe_row(time, values)?;
        }
        Ok(())
    }

    /// Puts everything written so far in the file (before a checkpoint).
    fn flush(&mut self) -> Result<(), RunError> {
        #[cfg(feature = "hdf5")]
        if let Some(h5) = &mut self.h5 {
            h5.flush()?;
        }
        Ok(())
    }

    /// Closes the HDF5 file, which then opens in any reader.
    fn close(&mut self) -> Result<(), RunError> {
        #[cfg(feature = "hdf5")]
        if let Some(h5) = self.h5.take() {
            h5.close()?;
        }
        Ok(())
    }
}

fn write_collection(dir: &Path, frames: &[(Real, String)]) -> Result<(), RunError> {
    let entries: Vec<FrameEntry> = frames
        .iter()
        .map(|(time, file)| FrameEntry {
            time: *time,
            file: file.clone(),
        })
        .collect();
    output::write_atomic_with(&dir.join(COLLECTION_FILE), |w| vtk::write_pvd(w, &entries))?;
    Ok(())
}

/// Root attributes of the HDF5 file: the exact parameters (JSON) and the case as run.
fn hdf5_attributes(solver: &Solver, case_text: &str) -> Vec<(&'static str, String)> {
    vec![
        (
            "parameters",
            serde_json::to_string(solver.parameters()).unwrap_or_default(),
        ),
        ("case", case_text.to_string()),
    ]
}

/// The probe log's header line (without its line break).
fn probe_header(probes: &ProbeSet) -> String {
    let mut h = String::from("t");
    for n in probes.names() {
        h.push(',');
        h.push_str(n);
    }
    h
}

fn output_error(path: &Path, action: &'static str, e: std::io::Error) -> RunError {
    RunError::Output(output::OutputError::new(path, action, e).to_string())
}

/// The number in `checkpoint_NNNNNN.bin`.
fn checkpoint_serial(name: &str) -> Option<u64> {
    name.strip_prefix("checkpoint_")?
        .strip_suffix(".bin")?
        .parse()
        .ok()
}

/// The file name of checkpoint number `serial`.
pub fn checkpoint_name(serial: u64) -> String {
    format!("checkpoint_{serial:06}.bin")
}

/// Checkpoint files in `dir`, newest (highest number) first.
pub fn checkpoints_in(dir: &Path) -> Vec<PathBuf> {
    let mut found: Vec<(u64, PathBuf)> = fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            Some((checkpoint_serial(&name)?, e.path()))
        })
        .collect();
    found.sort_by_key(|f| std::cmp::Reverse(f.0));
    found.into_iter().map(|(_, p)| p).collect()
}

/// The first key path (dotted) where two JSON values differ.
fn first_difference(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> String {
    use serde_json::Value;
    let join = |k: &str| {
        if path.is_empty() {
            k.to_string()
        } else {
            format!("{path}.{k}")
        }
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, v) in x {
                match y.get(k) {
                    Some(w) if w == v => {}
                    Some(w) => return first_difference(v, w, &join(k)),
                    None => return join(k),
                }
            }
            y.keys()
                .find(|k| !x.contains_key(*k))
                .map_or_else(|| path.to_string(), |k| join(k))
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => x
            .iter()
            .zip(y)
            .enumerate()
            .find(|(_, (v, w))| v != w)
            .map_or_else(
                || path.to_string(),
                |(i, (v, w))| first_difference(v, w, &join(&i.to_string())),
            ),
        _ => path.to_string(),
    }
}

impl Run {
    /// Starts a fresh run of `case` in `out` (created if needed); `case_text` is the case as run,
    /// written to `case.toml`. Checkpoints of an earlier run in `out` are removed; its frames are
    /// overwritten as the new ones reach their numbers.
    pub fn start(case: &Case, case_text: &str, out: &Path) -> Result<Self, RunError> {
        let solver = case.build_solver().map_err(RunError::Setup)?;
        let geometry = case.geometry();
        let probes = ProbeSet::new(&solver, &geometry.walls, case.probes())
            .map_err(|e| RunError::Setup(e.to_string()))?;
        fs::create_dir_all(out).map_err(|e| output_error(out, "create directory", e))?;
        let frames = Frames::create(
            case.output.format,
            out,
            &hdf5_attributes(&solver, case_text),
            &probes.names(),
        )?;
        for old in checkpoints_in(out) {
            fs::remove_file(&old).map_err(|e| output_error(&old, "remove", e))?;
        }
        output::write_atomic(&out.join(CASE_FILE), case_text.as_bytes())?;
        let log_path = out.join(PROBES_FILE);
        let mut probe_log =
            File::create(&log_path).map_err(|e| output_error(&log_path, "create", e))?;
        probe_log
            .write_all(format!("{}\n", probe_header(&probes)).as_bytes())
            .map_err(|e| output_error(&log_path, "write", e))?;
        let energy_path = out.join(ENERGY_FILE);
        let mut energy_log =
            File::create(&energy_path).map_err(|e| output_error(&energy_path, "create", e))?;
        energy_log
            .write_all(format!("{ENERGY_HEADER}\n").as_bytes())
            .map_err(|e| output_error(&energy_path, "write", e))?;
        let mut run = Run {
            book: Book {
                case: case.resume_key(),
                ..Book::default()
            },
            session_start: solver.time(),
            case: case.clone(),
            solver,
            probes,
            out: out.to_path_buf(),
            frames,
            probe_log,
            energy_log,
            started: Instant::now(),
            session_steps: 0,
            last_report: None,
            last_checkpoint_time: None,
        };
        run.sample_probes()?;
        run.book.probe_index = 1;
        run.write_frame()?;
        run.book.frame_index = 1;
        run.book.checkpoint_index = 1;
        Ok(run)
    }

    /// Resumes the run in `out` from its latest readable checkpoint. `case` must be the case the
    /// checkpoint was written by, except for `t_end`, which may be later (to extend a finished
    /// run) but not before the checkpoint's time, and the checkpoint interval and count.
    pub fn resume(case: &Case, case_text: &str, out: &Path) -> Result<Self, RunError> {
        let candidates = checkpoints_in(out);
        if candidates.is_empty() {
            return Err(RunError::Resume(format!(
                "no checkpoint (checkpoint_*.bin) in `{}` to resume from",
                out.display()
            )));
        }
        let mut errors = Vec::new();
        let mut found = None;
        for path in &candidates {
            match checkpoint::read(path) {
                Ok(c) => {
                    found = Some((path.clone(), c));
                    break;
                }
                Err(e) => errors.push(format!("{}: {e}", path.display())),
            }
        }
        let Some((path, Checkpoint { state, extra })) = found else {
            return Err(RunError::Resume(format!(
                "no readable checkpoint in `{}`: {}",
                out.display(),
                errors.join("; ")
            )));
        };
        let resume_err = |m: String| RunError::Resume(format!("{}: {m}", path.display()));
        let mut book: Book = serde_json::from_slice(&extra)
            .map_err(|e| resume_err(format!("not written by a case run ({e})")))?;
        let key = case.resume_key();
        if book.case != key {
            let field = first_difference(&book.case, &key, "");
            return Err(resume_err(format!(
                "the case differs from the one the checkpoint was written by, at `{field}`"
            )));
        }
        let time = state.time;
        if case.t_end < time - EPS {
            return Err(resume_err(format!(
                "t_end = {} s is before the checkpoint's time t = {time} s",
                case.t_end
            )));
        }
        let mut solver = case.build_solver().map_err(RunError::Setup)?;
        let geometry = case.geometry();
        // Wall displacements are measured from the walls of the freshly built solver, i.e. from
        // the initial geometry, as in the original run.
        let probes = ProbeSet::new(&solver, &geometry.walls, case.probes())
            .map_err(|e| RunError::Setup(e.to_string()))?;
        solver
            .restore_state(state)
            .map_err(|e| resume_err(e.to_string()))?;
        let frames = Frames::resume(
            case.output.format,
            out,
            &hdf5_attributes(&solver, case_text),
            &probes.names(),
            book.frames.len(),
            book.probe_rows as usize,
        )?;

        // The probe log: the rows written before the checkpoint, then append.
        let log_path = out.join(PROBES_FILE);
        let text = fs::read_to_string(&log_path).map_err(|e| output_error(&log_path, "read", e))?;
        let mut lines = text.split_inclusive('\n');
        let header = lines.next().unwrap_or("");
        if header.trim_end() != probe_header(&probes) {
            return Err(resume_err(format!(
                "the header of `{}` is not `{}`",
                log_path.display(),
                probe_header(&probes)
            )));
        }
        let rows: Vec<&str> = lines
            .take(book.probe_rows as usize)
            .filter(|l| l.ends_with('\n'))
            .collect();
        if (rows.len() as u64) < book.probe_rows {
            return Err(resume_err(format!(
                "`{}` has {} complete rows, the checkpoint was taken after {}",
                log_path.display(),
                rows.len(),
                book.probe_rows
            )));
        }
        let mut kept = String::from(header);
        kept.extend(rows);
        output::write_atomic(&log_path, kept.as_bytes())?;
        let probe_log = OpenOptions::new()
            .append(true)
            .open(&log_path)
            .map_err(|e| output_error(&log_path, "open", e))?;

        // The energy log likewise; a run begun before the log existed starts one here.
        let energy_path = out.join(ENERGY_FILE);
        let mut kept = format!("{ENERGY_HEADER}\n");
        if let Ok(text) = fs::read_to_string(&energy_path) {
            let mut lines = text.split_inclusive('\n');
            if lines.next().is_some_and(|h| h.trim_end() == ENERGY_HEADER) {
                kept.extend(
                    lines
                        .take(book.probe_rows as usize)
                        .filter(|l| l.ends_with('\n')),
                );
            }
        }
        output::write_atomic(&energy_path, kept.as_bytes())?;
        let energy_log = OpenOptions::new()
            .append(true)
            .open(&energy_path)
            .map_err(|e| output_error(&energy_path, "open", e))?;

        // Frames written after the checkpoint are forgotten (and their files removed, so the
        // directory never holds frames of two histories), and so are the temporary files of
        // writes that a crash interrupted.
        for entry in fs::read_dir(out).into_iter().flatten().flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.ends_with(".tmp") {
                let p = entry.path();
                fs::remove_file(&p).map_err(|e| output_error(&p, "remove", e))?;
                continue;
            }
            let n = name
                .strip_prefix("frame_")
                .and_then(|s| s.strip_suffix(".vtp"))
                .and_then(|s| s.parse::<usize>().ok());
            if case.output.format == FrameFormat::Vtk && n.is_some_and(|n| n >= book.frames.len()) {
                let p = entry.path();
                fs::remove_file(&p).map_err(|e| output_error(&p, "remove", e))?;
            }
        }
        if case.output.format == FrameFormat::Vtk {
            write_collection(out, &book.frames)?;
        }
        // Checkpoints newer than the one resumed from belong to a history that is replaced.
        for newer in candidates.iter().take_while(|p| **p != path) {
            fs::remove_file(newer).map_err(|e| output_error(newer, "remove", e))?;
        }
        book.checkpoint_files.retain(|f| out.join(f).exists());
        output::write_atomic(&out.join(CASE_FILE), case_text.as_bytes())?;
        book.resumed_from.push(time);
        // The checkpoint interval may differ from the earlier run's: the next checkpoint is the
        // first multiple of the new interval after now.
        let ci = case.output.checkpoint_interval;
        book.checkpoint_index = if ci > 0.0 {
            ((time + EPS) / ci).floor() as u64 + 1
        } else {
            1
        };
        Ok(Run {
            session_start: time,
            case: case.clone(),
            solver,
            probes,
            out: out.to_path_buf(),
            frames,
            probe_log,
            energy_log,
            book,
            started: Instant::now(),
            session_steps: 0,
            last_report: None,
            last_checkpoint_time: Some(time),
        })
    }

    /// The solver.
    pub fn solver(&self) -> &Solver {
        &self.solver
    }

    /// The case being run.
    pub fn case(&self) -> &Case {
        &self.case
    }

    /// The output directory.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// True once the simulated time has reached `t_end`.
    pub fn finished(&self) -> bool {
        self.solver.time() >= self.case.t_end - EPS
    }

    /// The time of the next frame (or `t_end`), in s.
    fn next_frame_time(&self) -> Real {
        let fi = self.case.output.frame_interval;
        if fi > 0.0 {
            (self.book.frame_index as Real * fi).min(self.case.t_end)
        } else {
            self.case.t_end
        }
    }

    fn sample_probes(&mut self) -> Result<(), RunError> {
        let values = self.probes.sample(&self.solver);
        self.frames.probe_row(self.solver.time(), &values)?;
        let mut line = output::csv::format_value(self.solver.time());
        for v in values {
            line.push(',');
            line.push_str(&output::csv::format_value(v));
        }
        line.push('\n');
        let path = self.out.join(PROBES_FILE);
        self.probe_log
            .write_all(line.as_bytes())
            .map_err(|e| output_error(&path, "write", e))?;
        let (kinetic, potential) = self.solver.fluid_energy();
        let mut line = output::csv::format_value(self.solver.time());
        for v in [kinetic, potential].iter().chain(&self.book.energy_changes) {
            line.push(',');
            line.push_str(&output::csv::format_value(*v));
        }
        line.push('\n');
        let path = self.out.join(ENERGY_FILE);
        self.energy_log
            .write_all(line.as_bytes())
            .map_err(|e| output_error(&path, "write", e))?;
        self.book.probe_rows += 1;
        Ok(())
    }

    fn write_frame(&mut self) -> Result<(), RunError> {
        let time = self.solver.time();
        self.frames
            .write(&self.out, &mut self.book, time, &self.solver)
    }

    /// Writes a checkpoint now, and removes the ones beyond `output.checkpoint_keep`.
    pub fn write_checkpoint(&mut self) -> Result<PathBuf, RunError> {
        let name = checkpoint_name(self.book.checkpoint_serial);
        self.book.checkpoint_serial += 1;
        self.book.checkpoint_files.push(name.clone());
        let keep = self.case.output.checkpoint_keep;
        let drop = if keep > 0 {
            self.book.checkpoint_files.len().saturating_sub(keep)
        } else {
            0
        };
        let old: Vec<String> = self.book.checkpoint_files.drain(..drop).collect();
        self.frames.flush()?;
        let mut book = self.book.clone();
        book.wall_clock_s += self.started.elapsed().as_secs_f64();
        let extra = serde_json::to_vec(&book).map_err(|e| RunError::Output(e.to_string()))?;
        let path = self.out.join(&name);
        checkpoint::write(
            &path,
            &Checkpoint {
                state: self.solver.checkpoint_state(),
                extra,
            },
        )
        .map_err(|e| RunError::Output(e.to_string()))?;
        for f in old {
            let p = self.out.join(f);
            if p.exists() {
                fs::remove_file(&p).map_err(|e| output_error(&p, "remove", e))?;
            }
        }
        self.last_checkpoint_time = Some(self.solver.time());
        Ok(path)
    }

    /// Takes the next step (its length from [`Solver::dt_towards`] the next frame time, so that
    /// the steps land on it), then writes the probe row, frame and checkpoint that are due. A
    /// step failure is returned as `Ok(Err)`, with the solver left at its last good state; an
    /// output failure as `Err`.
    pub fn advance(&mut self) -> Result<Result<(), String>, RunError> {
        let t = self.solver.time();
        let motions: Vec<CaseMotion> = self.case.motions.clone();
        for m in &motions {
            self.solver
                .set_wall_velocity(m.wall(), m.velocity(t))
                .map_err(RunError::Setup)?;
        }
        // One step, towards the next frame (or the end), so that the steps land on it: the
        // wall motions above are the step's own, and the probes below see every step.
        let dt = self.solver.dt_towards(self.next_frame_time());
        let r = match self.solver.step_with(dt) {
            Ok(r) => r,
            Err(e) => return Ok(Err(e.to_string())),
        };
        self.session_steps += 1;
        self.book.iterations_sum += r.ppe_iterations as u64;
        self.book.iterations_max = self.book.iterations_max.max(r.ppe_iterations as u64);
        self.book.last_dt = Some(r.dt);
        self.book.fluid_removed += r.n_removed as u64;
        let changes = [
            r.energy_change_corrector,
            r.energy_change_wall_guard,
            r.energy_change_collisions,
            r.energy_change_damping,
            r.energy_change_shifting,
            r.energy_change_removed,
        ];
        for (total, c) in self.book.energy_changes.iter_mut().zip(changes) {
            *total += c;
        }
        self.last_report = Some(r);
        let time = self.solver.time();
        let o = &self.case.output;
        let (pi, fi, ci) = (o.probe_interval, o.frame_interval, o.checkpoint_interval);
        if pi <= 0.0 || time >= self.book.probe_index as Real * pi - EPS {
            self.sample_probes()?;
            if pi > 0.0 {
                while self.book.probe_index as Real * pi <= time + EPS {
                    self.book.probe_index += 1;
                }
            }
        }
        if time >= self.next_frame_time() - EPS {
            self.write_frame()?;
            if fi > 0.0 {
                while self.book.frame_index as Real * fi <= time + EPS {
                    self.book.frame_index += 1;
                }
            }
        }
        if ci > 0.0 && time >= self.book.checkpoint_index as Real * ci - EPS {
            while self.book.checkpoint_index as Real * ci <= time + EPS {
                self.book.checkpoint_index += 1;
            }
            self.write_checkpoint()?;
        }
        Ok(Ok(()))
    }

    /// The progress now.
    pub fn progress(&self) -> Progress {
        let r = self.last_report.unwrap_or_default();
        Progress {
            time: self.solver.time(),
            t_end: self.case.t_end,
            session_start: self.session_start,
            dt: self.book.last_dt.unwrap_or(0.0),
            steps: self.solver.steps(),
            session_steps: self.session_steps,
            ppe_iterations: r.ppe_iterations,
            elapsed: self.started.elapsed().as_secs_f64(),
            frames: self.book.frames.len(),
        }
    }

    /// Runs to `t_end`, calling `observer` after every step, then writes the summary (and a
    /// final checkpoint when checkpoints are on). A step failure ends the run early: the last
    /// good state is written as a frame and the summary says `"failed"`.
    pub fn run(mut self, mut observer: impl FnMut(&Progress)) -> Result<Outcome, RunError> {
        let mut failure = None;
        while !self.finished() {
            if let Err(e) = self.advance()? {
                failure = Some(e);
                break;
            }
            observer(&self.progress());
        }
        self.finish(failure)
    }

    /// Writes the summary (and, for a completed run with checkpoints on, a final checkpoint).
    pub fn finish(mut self, failure: Option<String>) -> Result<Outcome, RunError> {
        let time = self.solver.time();
        if failure.is_some() {
            if self.book.frames.last().map(|f| f.0) != Some(time) {
                self.write_frame()?;
            }
        } else if self.case.output.checkpoint_interval > 0.0
            && self.last_checkpoint_time != Some(time)
        {
            self.write_checkpoint()?;
        }
        self.frames.close()?;
        let summary = self.summary(failure.as_deref());
        let text =
            serde_json::to_string_pretty(&summary).map_err(|e| RunError::Output(e.to_string()))?;
        output::write_atomic(&self.out.join(SUMMARY_FILE), format!("{text}\n").as_bytes())?;
        Ok(Outcome { summary, failure })
    }

    fn summary(&self, failure: Option<&str>) -> serde_json::Value {
        let p = self.solver.particles();
        let steps = self.solver.steps();
        let mean = if steps > 0 {
            Some(self.book.iterations_sum as Real / steps as Real)
        } else {
            None
        };
        let params = self.solver.parameters();
        // Where this session's steps spent their time (a resumed run: since the resume).
        let times = self.solver.stage_times();
        let mut stages = serde_json::Map::new();
        stages.insert("steps".into(), times.steps.into());
        for (name, d) in times.stages() {
            stages.insert(name.into(), d.as_secs_f64().into());
        }
        stages.insert("total".into(), times.total().as_secs_f64().into());
        serde_json::json!({
            "case": self.case.name,
            "version": env!("CARGO_PKG_VERSION"),
            "crate_version": env!("CARGO_PKG_VERSION"),
            "status": if failure.is_some() { "failed" } else { "completed" },
            "error": failure,
            "dx": params.dx,
            "t_end": self.case.t_end,
            "t_reached": self.solver.time(),
            "frame_interval": self.case.output.frame_interval,
            "frames": self.book.frames.len(),
            "probe_rows": self.book.probe_rows,
            "threads": rayon::current_num_threads(),
            "particles": {
                "fluid": p.n_fluid,
                "dummy": p.n_dummy(),
                "total": p.len(),
                "fluid_removed": self.book.fluid_removed,
            },
            "steps": steps,
            "wall_clock_s": self.book.wall_clock_s + self.started.elapsed().as_secs_f64(),
            "ppe_iterations": { "mean": mean, "max": self.book.iterations_max },
            "ppe_backend": self.case.ppe.backend,
            "stage_seconds": stages,
            "resumed_from": self.book.resumed_from,
            "parameters": params,
        })
    }
}
