//! One HDF5 file per run (feature `hdf5`): every particle frame, the probe time series and the
//! run's attributes, in the VTKHDF layout that ParaView opens directly, written so that a crash
//! or kill of the writing process never corrupts a frame written before it.
//!
//! The layout is documented in `docs/hdf5-layout.md`. In short: the frames are appended to one
//! set of growing datasets (`/VTKHDF/Points`, `/VTKHDF/PointData/pressure`, ...), and the index
//! `/VTKHDF/Steps` says where each frame starts. A frame `k` is read as
//! `Points[o..o + n]` with `o = Steps/PointOffsets[k]` and `n = NumberOfPoints[k]`.
//!
//! # Crash safety
//!
//! The file is written in HDF5's single-writer/multiple-reader (SWMR) mode: every object is
//! created when the file is created, frames only append to datasets, and HDF5 orders its metadata
//! writes so that the file is consistent at every instant. [`Hdf5Output::write_frame`] appends the
//! frame's data and flushes, and only then appends the frame to the index and flushes again, so a
//! frame is listed only once all its data is in the file. A process killed at any point leaves
//! every frame whose `write_frame` had returned readable, and at most the frame being written
//! partly present but not listed (or listed by some index datasets only; readers take the
//! shortest, see [`Hdf5Run::frame_count`]).
//!
//! A file whose writer died is still marked as open for writing: [`Hdf5Run::open`] and
//! `h5py.File(path, "r", swmr=True)` read it as it is, while tools that open it in the plain way
//! (ParaView, `h5dump`) refuse until [`recover`] has rewritten it (or `h5clear -s` has cleared
//! the mark). Each frame also ends with an `fsync`, but against a power loss or an operating
//! system crash nothing is guaranteed: HDF5 does not order its writes across a power loss.
//!
//! Probe rows ([`Hdf5Output::append_probe_row`]) are buffered in memory and written with the next
//! frame or [`Hdf5Output::flush`]; a crash loses the rows appended since then.

use super::{temporary_path, OutputError};
use crate::math::{Real, Vector};
use crate::solver::Fields;
use hdf5::types::{FixedAscii, VarLenUnicode};
use hdf5::{Dataset, File, Group, H5Type, OpenMode};
use ndarray::{s, ArrayView1, ArrayView2};
use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// Version of this crate's layout, stored as the root attribute `mdbc_isph_layout`.
pub const LAYOUT_VERSION: i64 = 1;

/// The VTKHDF version the file follows (the `Version` attribute of `/VTKHDF`): 2.0, the first
/// with time series (VTK 9.3, ParaView 5.12).
pub const VTKHDF_VERSION: [i64; 2] = [2, 0];

/// VTK cell type of a vertex (`VTK_VERTEX`): one cell per particle.
const VTK_VERTEX: u8 = 1;

/// Rows per chunk of the particle datasets (a frame of a few thousand particles fills one).
const PARTICLE_CHUNK: usize = 4096;

/// Rows per chunk of the per-frame index and the probe datasets.
const SERIES_CHUNK: usize = 256;

/// The cell-block counts of `/VTKHDF`, one entry per block of cells.
const BLOCK_COUNTS: [&str; 3] = ["NumberOfPoints", "NumberOfCells", "NumberOfConnectivityIds"];

/// The index datasets of `/VTKHDF/Steps` after `Values`, one entry per frame.
const STEP_INDEX: [&str; 5] = [
    "PartOffsets",
    "NumberOfParts",
    "PointOffsets",
    "CellOffsets",
    "ConnectivityIdOffsets",
];

/// The point-data arrays of `/VTKHDF/PointData`, each with its offsets in
/// `/VTKHDF/Steps/PointDataOffsets`.
const POINT_DATA: [&str; 5] = ["velocity", "pressure", "kind", "free_surface", "id"];

fn h5_error<'a>(path: &'a Path, action: &'static str) -> impl Fn(hdf5::Error) -> OutputError + 'a {
    move |e| OutputError::new(path, action, io::Error::other(e.to_string()))
}

fn invalid(path: &Path, message: String) -> OutputError {
    OutputError::new(
        path,
        "write",
        io::Error::new(io::ErrorKind::InvalidInput, message),
    )
}

fn corrupt(path: &Path, message: String) -> OutputError {
    OutputError::new(
        path,
        "read",
        io::Error::new(io::ErrorKind::InvalidData, message),
    )
}

/// Creates an empty, growable 1-D dataset.
fn series<T: H5Type>(group: &Group, name: &str, chunk: usize) -> hdf5::Result<Dataset> {
    group
        .new_dataset::<T>()
        .chunk(chunk)
        .shape(0..)
        .create(name)
}

/// Creates an empty, growable dataset of rows of three values.
fn triples<T: H5Type>(group: &Group, name: &str) -> hdf5::Result<Dataset> {
    group
        .new_dataset::<T>()
        .chunk((PARTICLE_CHUNK, 3))
        .shape((0.., 3))
        .create(name)
}

/// Writes `data` at rows `at..at + data.len()` of a 1-D dataset, growing it.
fn append<T: H5Type>(ds: &Dataset, at: usize, data: &[T]) -> hdf5::Result<()> {
    if data.is_empty() {
        return Ok(());
    }
    ds.resize(at + data.len())?;
    ds.write_slice(ArrayView1::from(data), at..at + data.len())
}

/// Writes `data` (rows of three values, flattened) at rows `at..` of a dataset of triples.
fn append_triples<T: H5Type>(ds: &Dataset, at: usize, data: &[T]) -> hdf5::Result<()> {
    let rows = data.len() / 3;
    if rows == 0 {
        return Ok(());
    }
    ds.resize((at + rows, 3))?;
    let view = ArrayView2::from_shape((rows, 3), data).map_err(|e| e.to_string())?;
    ds.write_slice(view, s![at..at + rows, ..])
}

/// Positions or velocities as rows `x y 0`.
fn flatten(vectors: &[Vector]) -> Vec<Real> {
    vectors.iter().flat_map(|v| [v.x, v.y, 0.0]).collect()
}

fn check_probe_names(path: &Path, names: &[&str]) -> Result<(), OutputError> {
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() || n.contains('/') || n.contains('\0') || *n == "." || *n == "t" {
            return Err(invalid(path, format!("invalid probe name {n:?}")));
        }
        if names[..i].contains(n) {
            return Err(invalid(path, format!("probe name {n:?} given twice")));
        }
    }
    Ok(())
}

/// The datasets a frame appends to.
#[derive(Debug)]
struct Datasets {
    block_counts: [Dataset; 3],
    points: Dataset,
    connectivity: Dataset,
    offsets: Dataset,
    types: Dataset,
    /// `PointData/*` in the order of [`POINT_DATA`].
    point_data: [Dataset; 5],
    values: Dataset,
    /// `Steps/*` in the order of [`STEP_INDEX`].
    step_index: [Dataset; 5],
    /// `Steps/PointDataOffsets/*` in the order of [`POINT_DATA`].
    point_data_offsets: [Dataset; 5],
    steps: Group,
    frame_step: Dataset,
    probe_t: Dataset,
    probes: Vec<Dataset>,
}

/// How much of each dataset is written, and where the blocks that frames share start: the
/// cells, the ids and the particle counts do not change while the number of particles stays the
/// same, nor the kinds while they stay equal.
#[derive(Clone, Debug, Default)]
struct Written {
    frames: usize,
    probe_rows: usize,
    /// Rows of `Points` and of the per-frame point data.
    points: usize,
    /// Rows of `Types` (cells), `Connectivity`, `PointData/id` and `PointData/kind`.
    cells: usize,
    connectivity: usize,
    ids: usize,
    kinds: usize,
    /// Cell blocks written (entries of the `NumberOf*` datasets); the current block's particle
    /// count and first rows in `Types`, `Connectivity` and `PointData/id`.
    blocks: usize,
    block_n: usize,
    block_cells: usize,
    block_connectivity: usize,
    block_ids: usize,
    /// The current block of `PointData/kind` and its first row.
    kind: Option<Vec<u8>>,
    kind_offset: usize,
}

/// Writes one HDF5 file per run: particle frames, probe series and attributes (see the
/// [module documentation](self) for the guarantees and `docs/hdf5-layout.md` for the layout).
///
/// ```no_run
/// use mdbc_isph::output::hdf5::Hdf5Output;
/// # fn run(solver: &mut mdbc_isph::Solver) -> Result<(), Box<dyn std::error::Error>> {
/// let params = String::from("{\"dx\": 0.02}");
/// let mut out = Hdf5Output::create(
///     std::path::Path::new("run.h5"),
///     &[("parameters", params)],
///     &["p_bottom"],
/// )?;
/// out.write_frame(solver.time(), solver.steps(), &solver.fields())?;
/// solver.step()?;
/// let p = solver.pressure_at(mdbc_isph::Vector::new(0.5, 0.0)).unwrap_or(f64::NAN);
/// out.append_probe_row(solver.time(), &[p])?;
/// out.write_frame(solver.time(), solver.steps(), &solver.fields())?;
/// out.close()?;
/// # Ok(())
/// # }
/// ```
///
/// Dropping the writer without [`close`](Self::close) writes the buffered probe rows and closes
/// the file as well, ignoring errors.
#[derive(Debug)]
pub struct Hdf5Output {
    path: PathBuf,
    /// `None` once closed.
    file: Option<File>,
    datasets: Option<Datasets>,
    /// A second handle on the file, used only to `fsync` it after each frame.
    sync_handle: Option<fs::File>,
    probe_names: Vec<String>,
    probe_buffer: Vec<(Real, Vec<Real>)>,
    written: Written,
}

impl Hdf5Output {
    /// Creates (or truncates) the file at `path`, stores `attributes` as string attributes of the
    /// root group (for example `("parameters", json)`; the attribute `creator` is set to this
    /// crate and version), creates the probe series `probes` (names must be non-empty, distinct,
    /// without `/` or NUL, and not `t` or `.`) and starts SWMR writing.
    pub fn create(
        path: &Path,
        attributes: &[(&str, String)],
        probes: &[&str],
    ) -> Result<Self, OutputError> {
        check_probe_names(path, probes)?;
        let mut root_attributes = vec![(
            "creator",
            format!("mdbc_isph {}", env!("CARGO_PKG_VERSION")),
        )];
        for (name, value) in attributes {
            if name.is_empty() || name.contains('\0') || *name == "mdbc_isph_layout" {
                return Err(invalid(path, format!("invalid attribute name {name:?}")));
            }
            if *name != "creator" {
                root_attributes.push((name, value.clone()));
            }
        }
        let err = h5_error(path, "create the HDF5 file");
        let file = File::with_options()
            .with_fapl(|p| p.libver_latest())
            .create(path)
            .map_err(&err)?;
        for (name, value) in root_attributes {
            let value: VarLenUnicode = value
                .parse()
                .map_err(|_| invalid(path, format!("attribute {name:?} holds a NUL byte")))?;
            file.new_attr::<VarLenUnicode>()
                .create(name)
                .and_then(|a| a.write_scalar(&value))
                .map_err(&err)?;
        }
        file.new_attr::<i64>()
            .create("mdbc_isph_layout")
            .and_then(|a| a.write_scalar(&LAYOUT_VERSION))
            .map_err(&err)?;
        let datasets = Self::create_layout(&file, probes).map_err(&err)?;
        file.start_swmr().map_err(&err)?;
        let sync_handle = fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(path)
            .ok();
        Ok(Self {
            path: path.to_path_buf(),
            file: Some(file),
            datasets: Some(datasets),
            sync_handle,
            probe_names: probes.iter().map(|s| s.to_string()).collect(),
            probe_buffer: Vec::new(),
            written: Written::default(),
        })
    }

    /// Creates every group and (empty) dataset of the layout.
    fn create_layout(file: &File, probes: &[&str]) -> hdf5::Result<Datasets> {
        let vtk = file.create_group("VTKHDF")?;
        vtk.new_attr::<i64>()
            .shape(2)
            .create("Version")?
            .write_raw(&VTKHDF_VERSION)?;
        let kind: FixedAscii<16> =
            FixedAscii::from_ascii(b"UnstructuredGrid").map_err(|e| e.to_string())?;
        vtk.new_attr::<FixedAscii<16>>()
            .create("Type")?
            .write_scalar(&kind)?;
        let block_counts = [
            series::<i64>(&vtk, BLOCK_COUNTS[0], SERIES_CHUNK)?,
            series::<i64>(&vtk, BLOCK_COUNTS[1], SERIES_CHUNK)?,
            series::<i64>(&vtk, BLOCK_COUNTS[2], SERIES_CHUNK)?,
        ];
        let points = triples::<f64>(&vtk, "Points")?;
        let connectivity = series::<i64>(&vtk, "Connectivity", PARTICLE_CHUNK)?;
        let offsets = series::<i64>(&vtk, "Offsets", PARTICLE_CHUNK)?;
        let types = series::<u8>(&vtk, "Types", PARTICLE_CHUNK)?;
        let pd = vtk.create_group("PointData")?;
        let point_data = [
            triples::<f64>(&pd, POINT_DATA[0])?,
            series::<f64>(&pd, POINT_DATA[1], PARTICLE_CHUNK)?,
            series::<u8>(&pd, POINT_DATA[2], PARTICLE_CHUNK)?,
            series::<u8>(&pd, POINT_DATA[3], PARTICLE_CHUNK)?,
            series::<u32>(&pd, POINT_DATA[4], PARTICLE_CHUNK)?,
        ];
        vtk.create_group("CellData")?;
        vtk.create_group("FieldData")?;

        let steps = vtk.create_group("Steps")?;
        steps
            .new_attr::<i64>()
            .create("NSteps")?
            .write_scalar(&0i64)?;
        let values = series::<f64>(&steps, "Values", SERIES_CHUNK)?;
        let step_index = [
            series::<i64>(&steps, STEP_INDEX[0], SERIES_CHUNK)?,
            series::<i64>(&steps, STEP_INDEX[1], SERIES_CHUNK)?,
            series::<i64>(&steps, STEP_INDEX[2], SERIES_CHUNK)?,
            series::<i64>(&steps, STEP_INDEX[3], SERIES_CHUNK)?,
            series::<i64>(&steps, STEP_INDEX[4], SERIES_CHUNK)?,
        ];
        let pdo = steps.create_group("PointDataOffsets")?;
        let point_data_offsets = [
            series::<i64>(&pdo, POINT_DATA[0], SERIES_CHUNK)?,
            series::<i64>(&pdo, POINT_DATA[1], SERIES_CHUNK)?,
            series::<i64>(&pdo, POINT_DATA[2], SERIES_CHUNK)?,
            series::<i64>(&pdo, POINT_DATA[3], SERIES_CHUNK)?,
            series::<i64>(&pdo, POINT_DATA[4], SERIES_CHUNK)?,
        ];
        steps.create_group("CellDataOffsets")?;
        steps.create_group("FieldDataOffsets")?;

        let frames = file.create_group("frames")?;
        let frame_step = series::<u64>(&frames, "step", SERIES_CHUNK)?;

        let probe_group = file.create_group("probes")?;
        if !probes.is_empty() {
            let columns: Vec<VarLenUnicode> = probes
                .iter()
                .map(|n| n.parse::<VarLenUnicode>().map_err(|e| e.to_string()))
                .collect::<Result<_, _>>()?;
            probe_group
                .new_attr::<VarLenUnicode>()
                .shape(columns.len())
                .create("columns")?
                .write_raw(&columns)?;
        }
        let probe_t = series::<f64>(&probe_group, "t", SERIES_CHUNK)?;
        let probes = probes
            .iter()
            .map(|name| series::<f64>(&probe_group, name, SERIES_CHUNK))
            .collect::<hdf5::Result<_>>()?;
        Ok(Datasets {
            block_counts,
            points,
            connectivity,
            offsets,
            types,
            point_data,
            values,
            step_index,
            point_data_offsets,
            steps,
            frame_step,
            probe_t,
            probes,
        })
    }

    /// The file written to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.written.frames
    }

    /// Probe rows written to the file so far (not counting those still buffered).
    pub fn probe_rows(&self) -> usize {
        self.written.probe_rows
    }

    /// The probe names given to [`create`](Self::create).
    pub fn probe_names(&self) -> &[String] {
        &self.probe_names
    }

    fn closed(&self) -> OutputError {
        OutputError::new(
            &self.path,
            "write",
            io::Error::other("the HDF5 writer is closed"),
        )
    }

    /// Appends one frame at simulated time `t` (s) after `step` solver steps, with the probe rows
    /// buffered so far. When this returns, the frame is in the file and listed, and survives a
    /// kill of the process.
    ///
    /// Returns an [`io::ErrorKind::InvalidInput`] error when the fields have different lengths or
    /// more particles than a `u32` id can number, or `t` is not finite. After any error the file
    /// still holds every frame written before, and the next frame can be tried again.
    pub fn write_frame(&mut self, t: Real, step: u64, fields: &Fields) -> Result<(), OutputError> {
        let n = fields.position.len();
        if fields.velocity.len() != n
            || fields.pressure.len() != n
            || fields.kind.len() != n
            || fields.free_surface.len() != n
        {
            return Err(invalid(
                &self.path,
                "the particle fields have different lengths".into(),
            ));
        }
        if u32::try_from(n).is_err() {
            return Err(invalid(
                &self.path,
                "too many particles for a u32 id".into(),
            ));
        }
        if !t.is_finite() {
            return Err(invalid(&self.path, format!("frame time {t} is not finite")));
        }
        let (Some(file), Some(ds)) = (&self.file, &self.datasets) else {
            return Err(self.closed());
        };
        let err = h5_error(&self.path, "write a frame to");
        // The counters are committed only when the whole frame is written, so that a failed
        // frame is overwritten by the next one and never referenced.
        let mut w = self.written.clone();

        // 1. The frame's data, then a flush: nothing lists it yet. The cells (one vertex per
        //    particle), the ids and the particle counts are written only when the number of
        //    particles changes, the kinds only when they change; otherwise the frame points at
        //    the last block. VTK readers find a block's `Offsets` at its first cell plus its
        //    block number, since every block holds one offset more than it has cells.
        if w.blocks == 0 || w.block_n != n {
            let types = vec![VTK_VERTEX; n];
            let connectivity: Vec<i64> = (0..n as i64).collect();
            let offsets: Vec<i64> = (0..=n as i64).collect();
            let ids: Vec<u32> = (0..n as u32).collect();
            append(&ds.types, w.cells, &types).map_err(&err)?;
            append(&ds.connectivity, w.connectivity, &connectivity).map_err(&err)?;
            append(&ds.offsets, w.cells + w.blocks, &offsets).map_err(&err)?;
            for d in &ds.block_counts {
                append(d, w.blocks, &[n as i64]).map_err(&err)?;
            }
            append(&ds.point_data[4], w.ids, &ids).map_err(&err)?;
            w.block_n = n;
            w.block_cells = w.cells;
            w.block_connectivity = w.connectivity;
            w.block_ids = w.ids;
            w.blocks += 1;
            w.cells += n;
            w.connectivity += n;
            w.ids += n;
        }
        if w.kind.as_deref() != Some(&fields.kind[..]) {
            append(&ds.point_data[2], w.kinds, &fields.kind).map_err(&err)?;
            w.kind = Some(fields.kind.clone());
            w.kind_offset = w.kinds;
            w.kinds += n;
        }
        let at = w.points;
        append_triples(&ds.points, at, &flatten(&fields.position)).map_err(&err)?;
        append_triples(&ds.point_data[0], at, &flatten(&fields.velocity)).map_err(&err)?;
        append(&ds.point_data[1], at, &fields.pressure).map_err(&err)?;
        let surface: Vec<u8> = fields.free_surface.iter().map(|&f| f as u8).collect();
        append(&ds.point_data[3], at, &surface).map_err(&err)?;
        w.points += n;
        let rows = Self::write_rows(ds, w.probe_rows, &self.probe_buffer).map_err(&err)?;
        file.flush().map_err(&err)?;
        w.probe_rows += rows;
        self.probe_buffer.clear();

        // 2. The index, then a flush: the frame is listed.
        let k = w.frames;
        append(&ds.values, k, &[t]).map_err(&err)?;
        let index = [w.blocks - 1, 1, at, w.block_cells, w.block_connectivity];
        for (d, value) in ds.step_index.iter().zip(index) {
            append(d, k, &[value as i64]).map_err(&err)?;
        }
        let offsets = [at, at, w.kind_offset, at, w.block_ids];
        for (d, value) in ds.point_data_offsets.iter().zip(offsets) {
            append(d, k, &[value as i64]).map_err(&err)?;
        }
        append(&ds.frame_step, k, &[step]).map_err(&err)?;
        ds.steps
            .attr("NSteps")
            .and_then(|a| a.write_scalar(&((k + 1) as i64)))
            .map_err(&err)?;
        file.flush().map_err(&err)?;
        w.frames += 1;
        self.written = w;
        self.sync()
    }

    /// Appends `rows` to the probe datasets from row `at`; returns how many were written.
    fn write_rows(ds: &Datasets, at: usize, rows: &[(Real, Vec<Real>)]) -> hdf5::Result<usize> {
        if rows.is_empty() {
            return Ok(0);
        }
        let t: Vec<Real> = rows.iter().map(|r| r.0).collect();
        append(&ds.probe_t, at, &t)?;
        for (j, d) in ds.probes.iter().enumerate() {
            let column: Vec<Real> = rows.iter().map(|r| r.1[j]).collect();
            append(d, at, &column)?;
        }
        Ok(rows.len())
    }

    fn sync(&self) -> Result<(), OutputError> {
        match &self.sync_handle {
            Some(handle) => handle
                .sync_data()
                .map_err(|e| OutputError::new(&self.path, "sync", e)),
            None => Ok(()),
        }
    }

    /// Buffers one probe row: time `t` (s) and one value per probe (NaN for a dry probe). It is
    /// written with the next frame, [`flush`](Self::flush) or [`close`](Self::close). A row of
    /// the wrong length is rejected with an [`io::ErrorKind::InvalidInput`] error.
    pub fn append_probe_row(&mut self, t: Real, values: &[Real]) -> Result<(), OutputError> {
        if values.len() != self.probe_names.len() {
            return Err(invalid(
                &self.path,
                format!(
                    "a probe row of {} values for {} probes",
                    values.len(),
                    self.probe_names.len()
                ),
            ));
        }
        if self.file.is_none() {
            return Err(self.closed());
        }
        self.probe_buffer.push((t, values.to_vec()));
        Ok(())
    }

    /// Buffers several probe rows (see [`append_probe_row`](Self::append_probe_row)); nothing is
    /// buffered if any row has the wrong length.
    pub fn append_probe_rows(&mut self, rows: &[(Real, Vec<Real>)]) -> Result<(), OutputError> {
        if let Some(bad) = rows.iter().find(|r| r.1.len() != self.probe_names.len()) {
            return Err(invalid(
                &self.path,
                format!(
                    "a probe row of {} values for {} probes",
                    bad.1.len(),
                    self.probe_names.len()
                ),
            ));
        }
        if self.file.is_none() {
            return Err(self.closed());
        }
        self.probe_buffer.extend(rows.iter().cloned());
        Ok(())
    }

    /// Writes the buffered probe rows and flushes the file.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        let (Some(file), Some(ds)) = (&self.file, &self.datasets) else {
            return Err(self.closed());
        };
        let err = h5_error(&self.path, "write probes to");
        let rows =
            Self::write_rows(ds, self.written.probe_rows, &self.probe_buffer).map_err(&err)?;
        file.flush().map_err(&err)?;
        self.written.probe_rows += rows;
        self.probe_buffer.clear();
        self.sync()
    }

    /// Writes the buffered probe rows and closes the file, which then opens in any HDF5 reader.
    pub fn close(mut self) -> Result<(), OutputError> {
        let flushed = self.flush();
        let closed = self.close_file();
        flushed.and(closed)
    }

    fn close_file(&mut self) -> Result<(), OutputError> {
        // Every handle on an object of the file must go before the file itself can close.
        self.datasets = None;
        match self.file.take() {
            Some(file) => file
                .close()
                .map_err(h5_error(&self.path, "close the HDF5 file")),
            None => Ok(()),
        }
    }
}

impl Drop for Hdf5Output {
    fn drop(&mut self) {
        if self.file.is_some() {
            let _ = self.flush();
            let _ = self.close_file();
        }
    }
}

/// One frame read back by [`Hdf5Run::read_frame`].
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Simulated time in s.
    pub time: Real,
    /// Solver steps taken before the frame.
    pub step: u64,
    /// The particle fields, in the order they were written.
    pub fields: Fields,
}

/// Where one frame's data lies.
#[derive(Clone, Copy, Debug)]
struct FrameIndex {
    time: Real,
    step: u64,
    n: usize,
    points: usize,
    velocity: usize,
    pressure: usize,
    kind: usize,
    free_surface: usize,
}

/// A run file opened for reading, also while it is being written or after its writer died.
#[derive(Debug)]
pub struct Hdf5Run {
    path: PathBuf,
    file: File,
    swmr: bool,
    consistent: bool,
    frames: Vec<FrameIndex>,
    probe_names: Vec<String>,
    probe_rows: usize,
}

fn read_all<T: H5Type>(group: &Group, name: &str) -> hdf5::Result<Vec<T>> {
    group.dataset(name)?.read_raw::<T>()
}

fn rows_of(group: &Group, name: &str) -> hdf5::Result<usize> {
    Ok(group.dataset(name)?.shape().first().copied().unwrap_or(0))
}

impl Hdf5Run {
    /// Opens the file at `path`: in the plain way if it was closed, in SWMR-read mode if it is
    /// still marked as being written (its writer is running or died).
    pub fn open(path: &Path) -> Result<Self, OutputError> {
        let (file, swmr) = match File::open(path) {
            Ok(f) => (f, false),
            Err(plain) => match File::open_as(path, OpenMode::ReadSWMR) {
                Ok(f) => (f, true),
                Err(_) => return Err(h5_error(path, "open the HDF5 file")(plain)),
            },
        };
        let err = h5_error(path, "read");
        let vtk = file.group("VTKHDF").map_err(&err)?;
        let steps = vtk.group("Steps").map_err(&err)?;
        let pdo = steps.group("PointDataOffsets").map_err(&err)?;
        let n_steps: i64 = steps
            .attr("NSteps")
            .and_then(|a| a.read_scalar())
            .map_err(&err)?;
        let values: Vec<f64> = read_all(&steps, "Values").map_err(&err)?;
        let index: Vec<Vec<i64>> = STEP_INDEX
            .iter()
            .map(|name| read_all::<i64>(&steps, name))
            .collect::<hdf5::Result<_>>()
            .map_err(&err)?;
        let offsets: Vec<Vec<i64>> = POINT_DATA
            .iter()
            .map(|name| read_all::<i64>(&pdo, name))
            .collect::<hdf5::Result<_>>()
            .map_err(&err)?;
        let frame_step: Vec<u64> = file
            .group("frames")
            .and_then(|g| read_all(&g, "step"))
            .map_err(&err)?;
        let counts: Vec<i64> = read_all(&vtk, "NumberOfPoints").map_err(&err)?;
        let pd = vtk.group("PointData").map_err(&err)?;
        let rows = |g: &Group, name: &str| rows_of(g, name).map_err(&err);
        let point_rows = rows(&vtk, "Points")?;
        let data_rows = [
            rows(&pd, "velocity")?,
            rows(&pd, "pressure")?,
            rows(&pd, "kind")?,
            rows(&pd, "free_surface")?,
        ];

        let lengths = std::iter::once(values.len())
            .chain(index.iter().map(Vec::len))
            .chain(offsets.iter().map(Vec::len))
            .chain(std::iter::once(frame_step.len()));
        let listed = lengths.fold(n_steps.max(0) as usize, usize::min);
        let mut consistent = lengths_equal(n_steps, &values, &index, &offsets, &frame_step);
        let mut frames = Vec::with_capacity(listed);
        for k in 0..listed {
            let block = index[0][k];
            let n = usize::try_from(block)
                .ok()
                .and_then(|b| counts.get(b))
                .and_then(|&n| usize::try_from(n).ok());
            let at = |v: i64| usize::try_from(v).ok();
            let entry = match (n, at(index[2][k]), at(offsets[0][k]), at(offsets[1][k])) {
                (Some(n), Some(points), Some(velocity), Some(pressure)) => {
                    match (at(offsets[2][k]), at(offsets[3][k])) {
                        (Some(kind), Some(free_surface)) => Some(FrameIndex {
                            time: values[k],
                            step: frame_step[k],
                            n,
                            points,
                            velocity,
                            pressure,
                            kind,
                            free_surface,
                        }),
                        _ => None,
                    }
                }
                _ => None,
            };
            // A frame is complete only if all its data lies within the datasets.
            let complete = entry.filter(|e| {
                e.points + e.n <= point_rows
                    && e.velocity + e.n <= data_rows[0]
                    && e.pressure + e.n <= data_rows[1]
                    && e.kind + e.n <= data_rows[2]
                    && e.free_surface + e.n <= data_rows[3]
            });
            match complete {
                Some(e) => frames.push(e),
                None => {
                    consistent = false;
                    break;
                }
            }
        }

        let probes = file.group("probes").map_err(&err)?;
        let probe_names: Vec<String> = match probes.attr("columns") {
            Ok(a) => a
                .read_raw::<VarLenUnicode>()
                .map_err(&err)?
                .iter()
                .map(|s| s.as_str().to_string())
                .collect(),
            Err(_) => Vec::new(),
        };
        let mut probe_lengths = vec![rows(&probes, "t")?];
        for name in &probe_names {
            probe_lengths.push(rows(&probes, name)?);
        }
        let probe_rows = probe_lengths.iter().copied().min().unwrap_or(0);
        consistent &= probe_lengths.iter().all(|&l| l == probe_rows);
        Ok(Self {
            path: path.to_path_buf(),
            file,
            swmr,
            consistent,
            frames,
            probe_names,
            probe_rows,
        })
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether the file is still marked as being written (it had to be opened in SWMR-read
    /// mode) or its index is not in step, as after a crash of its writer: then [`recover`]
    /// makes it readable by every HDF5 reader.
    pub fn needs_recovery(&self) -> bool {
        self.swmr || !self.consistent
    }

    /// Complete frames: those listed by every index dataset and `NSteps`, whose data lies
    /// within the data sets.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Time (s) of every complete frame.
    pub fn times(&self) -> Vec<Real> {
        self.frames.iter().map(|f| f.time).collect()
    }

    /// The string attributes of the root group (`creator`, and those given to
    /// [`Hdf5Output::create`]), sorted by name.
    pub fn attributes(&self) -> Result<Vec<(String, String)>, OutputError> {
        let err = h5_error(&self.path, "read");
        let mut out = Vec::new();
        for name in self.file.attr_names().map_err(&err)? {
            let attr = self.file.attr(&name).map_err(&err)?;
            if let Ok(value) = attr.read_scalar::<VarLenUnicode>() {
                out.push((name, value.as_str().to_string()));
            }
        }
        out.sort();
        Ok(out)
    }

    /// Reads complete frame `k` (counting from 0).
    pub fn read_frame(&self, k: usize) -> Result<Frame, OutputError> {
        let e = *self.frames.get(k).ok_or_else(|| {
            corrupt(
                &self.path,
                format!("no frame {k}: the file holds {}", self.frames.len()),
            )
        })?;
        let err = h5_error(&self.path, "read");
        let vtk = self.file.group("VTKHDF").map_err(&err)?;
        let pd = vtk.group("PointData").map_err(&err)?;
        let vectors = |g: &Group, name: &str, at: usize| -> Result<Vec<Vector>, OutputError> {
            let a = g
                .dataset(name)
                .and_then(|d| d.read_slice_2d::<f64, _>(s![at..at + e.n, 0..2]))
                .map_err(&err)?;
            Ok(a.rows()
                .into_iter()
                .map(|r| Vector::new(r[0], r[1]))
                .collect())
        };
        let scalars = |name: &str, at: usize| {
            pd.dataset(name)
                .and_then(|d| d.read_slice_1d::<f64, _>(at..at + e.n))
                .map(|a| a.to_vec())
                .map_err(&err)
        };
        let bytes = |name: &str, at: usize| {
            pd.dataset(name)
                .and_then(|d| d.read_slice_1d::<u8, _>(at..at + e.n))
                .map(|a| a.to_vec())
                .map_err(&err)
        };
        Ok(Frame {
            time: e.time,
            step: e.step,
            fields: Fields {
                position: vectors(&vtk, "Points", e.points)?,
                velocity: vectors(&pd, "velocity", e.velocity)?,
                pressure: scalars("pressure", e.pressure)?,
                kind: bytes("kind", e.kind)?,
                free_surface: bytes("free_surface", e.free_surface)?
                    .into_iter()
                    .map(|f| f != 0)
                    .collect(),
                // The HDF5 layout holds no turbulence fields (VTK frames do).
                k: Vec::new(),
                eps: Vec::new(),
                nu_t: Vec::new(),
            },
        })
    }

    /// The probe names, in the order of the values of [`read_probes`](Self::read_probes).
    pub fn probe_names(&self) -> &[String] {
        &self.probe_names
    }

    /// Every complete probe row: time (s) and one value per probe.
    pub fn read_probes(&self) -> Result<Vec<(Real, Vec<Real>)>, OutputError> {
        let err = h5_error(&self.path, "read");
        let probes = self.file.group("probes").map_err(&err)?;
        let column = |name: &str| {
            probes
                .dataset(name)
                .and_then(|d| d.read_slice_1d::<f64, _>(0..self.probe_rows))
                .map(|a| a.to_vec())
                .map_err(&err)
        };
        let t = column("t")?;
        let columns: Vec<Vec<f64>> = self
            .probe_names
            .iter()
            .map(|n| column(n))
            .collect::<Result<_, _>>()?;
        Ok(t.into_iter()
            .enumerate()
            .map(|(i, t)| (t, columns.iter().map(|c| c[i]).collect()))
            .collect())
    }
}

fn lengths_equal(
    n_steps: i64,
    values: &[f64],
    index: &[Vec<i64>],
    offsets: &[Vec<i64>],
    frame_step: &[u64],
) -> bool {
    let n = values.len();
    n_steps == n as i64
        && frame_step.len() == n
        && index.iter().chain(offsets).all(|v| v.len() == n)
}

/// Makes a run file whose writer died readable by every HDF5 reader (ParaView included): its
/// complete frames, complete probe rows and attributes are copied to a new file that replaces it
/// atomically (see [`super::write_atomic_with`] for the rename). A file that needs no recovery
/// is left as it is. Returns the number of frames the file holds.
pub fn recover(path: &Path) -> Result<usize, OutputError> {
    let run = Hdf5Run::open(path)?;
    if !run.needs_recovery() {
        return Ok(run.frame_count());
    }
    let attributes = run.attributes()?;
    let attributes: Vec<(&str, String)> = attributes
        .iter()
        .filter(|(k, _)| k != "creator")
        .map(|(k, v)| (k.as_str(), v.clone()))
        .collect();
    let names: Vec<&str> = run.probe_names().iter().map(String::as_str).collect();
    let tmp = temporary_path(path);
    let result = (|| {
        let mut out = Hdf5Output::create(&tmp, &attributes, &names)?;
        for k in 0..run.frame_count() {
            let frame = run.read_frame(k)?;
            out.write_frame(frame.time, frame.step, &frame.fields)?;
        }
        out.append_probe_rows(&run.read_probes()?)?;
        out.close()
    })();
    let frames = run.frame_count();
    drop(run);
    match result.and_then(|()| {
        fs::rename(&tmp, path).map_err(|e| OutputError::new(path, "rename a file onto", e))
    }) {
        Ok(()) => Ok(frames),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}
