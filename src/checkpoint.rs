//! Checkpoints: the complete state of a [`Solver`] in a compact binary file, from which a run
//! continues bit for bit as if it had never stopped.
//!
//! [`Solver::checkpoint_state`] takes a [`SolverState`]: every per-particle array (positions,
//! velocities, pressures, which are also the warm start of the next pressure solve, ids, free-surface
//! flags, reference kernel sums and surface distances), the wall data (normals, mirror and edge
//! points, which move with the walls, activity flags, wall velocities), the time, the step count,
//! the largest speed and acceleration of the last step (which choose the next adaptive step), the
//! derived bounds (`dt_max` at rest, the domain, the up direction) and the parameters.
//! [`Solver::restore_state`] puts it back into a solver built from the same case; the linear
//! solver keeps nothing between solves but its warm start, which lives in the pressures, so the
//! restored solver takes exactly the steps the original would have taken (with the same number of
//! threads: the parallel reductions are deterministic for a given thread count).
//!
//! # File format (version 2)
//! All numbers little-endian; `f64` as their IEEE-754 bits, so every value reads back exactly.
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `MDBCCKPT` |
//! | 4 | format version, `u32` (2; version 1 files are read too) |
//! | 8 | payload length `n`, `u64` |
//! | n | payload |
//! | 8 | FNV-1a 64-bit hash of everything before it, `u64` |
//!
//! The payload is a sequence of fields: a `u64` for every count and index, `u32` ids, one byte
//! per flag and enum, vectors as a `u64` length then their elements, strings and byte blobs as a
//! `u64` length then their bytes. In order: the crate version that wrote it, the parameters as
//! JSON, the time, steps, `v_max`, `a_max`, `dt_max` at rest, the domain corners and the up
//! direction; the particle arrays; the wall data; and an opaque blob for the host's own
//! bookkeeping ([`Checkpoint::extra`]; the `mdbc-isph` command keeps its frame and probe
//! counters there). Version 2 adds the turbulence arrays `k`, `eps` and `nu_t` after the
//! surface distances (empty in laminar runs); a version 1 file, written before the k-epsilon
//! model existed, reads with them empty, the laminar state it ran with.
//!
//! ```
//! use mdbc_isph::checkpoint::{self, Checkpoint};
//! use mdbc_isph::geometry::presets;
//! use mdbc_isph::{Parameters, Solver};
//!
//! let geometry = presets::still_tank(1.0, 0.5, 0.7);
//! let params = Parameters { dx: 0.05, ..Parameters::default() };
//! let mut solver = Solver::new(params.clone(), &geometry).unwrap();
//! solver.step().unwrap();
//! let bytes = checkpoint::encode(&Checkpoint::new(solver.checkpoint_state()));
//!
//! let mut resumed = Solver::new(params, &geometry).unwrap();
//! resumed.restore_state(checkpoint::decode(&bytes).unwrap().state).unwrap();
//! assert_eq!(resumed.steps(), 1);
//! assert_eq!(solver.step().unwrap(), resumed.step().unwrap());
//! ```

use crate::geometry::{WallCondition, WallMotion};
use crate::math::{Real, Vector};
use crate::mdbc::{Boundary, WallState};
use crate::output::{self, OutputError};
use crate::params::Parameters;
use crate::particles::Particles;
use crate::solver::Solver;
use std::path::Path;

/// The first eight bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"MDBCCKPT";
/// The format version this build writes (it reads this one and version 1).
pub const FORMAT_VERSION: u32 = 2;

/// Everything a [`Solver`] reads when it takes its next step.
#[derive(Clone, Debug)]
pub struct SolverState {
    /// The parameters; a state restores only into a solver built with the same ones.
    pub parameters: Parameters,
    /// Simulated time in s.
    pub time: Real,
    /// Steps taken.
    pub steps: u64,
    /// Largest fluid speed after the last step, in m/s.
    pub v_max: Real,
    /// Largest fluid acceleration of the last step, in m/s^2.
    pub a_max: Real,
    /// Upper bound of the adaptive step at rest, in s.
    pub dt_max_default: Real,
    /// Lower-left and upper-right corners of the domain, in m.
    pub domain: (Vector, Vector),
    /// Unit vector against gravity.
    pub up: Vector,
    /// The particles, in their current internal order.
    pub particles: Particles,
    /// The wall data.
    pub boundary: Boundary,
}

/// A checkpoint: a solver state and the host's own bookkeeping.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// The solver state.
    pub state: SolverState,
    /// Opaque bytes for the host (empty by default), stored and returned unchanged.
    pub extra: Vec<u8>,
}

impl Checkpoint {
    /// A checkpoint of `state` with no host bookkeeping.
    pub fn new(state: SolverState) -> Self {
        Self {
            state,
            extra: Vec::new(),
        }
    }
}

/// Why a checkpoint could not be written, read or restored.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CheckpointError {
    /// Reading or writing the file failed.
    #[error(transparent)]
    Io(#[from] OutputError),
    /// The bytes are not a valid checkpoint (wrong magic, version, length or checksum, or a
    /// malformed field).
    #[error("not a valid checkpoint: {0}")]
    Format(String),
    /// The checkpoint belongs to another case (other parameters or particles).
    #[error("the checkpoint does not match this case: {0}")]
    Mismatch(String),
}

impl SolverState {
    /// Checks that this state can be restored into `solver`: same parameters, same numbers of
    /// fluid particles (at most as many with `remove_escaped_fluid`), dummies, edge points and
    /// walls (with the same ids).
    pub fn check_compatible(&self, solver: &Solver) -> Result<(), CheckpointError> {
        let mismatch = |m: String| Err(CheckpointError::Mismatch(m));
        if &self.parameters != solver.parameters() {
            let field = differing_field(&self.parameters, solver.parameters());
            return mismatch(format!("parameter `{field}` differs"));
        }
        let (p, q) = (&self.particles, solver.particles());
        // With `remove_escaped_fluid` a state may hold fewer fluid particles than the case.
        let fluid_ok = if self.parameters.remove_escaped_fluid {
            p.n_fluid <= q.n_fluid
        } else {
            p.n_fluid == q.n_fluid
        };
        if !fluid_ok || p.n_dummy() != q.n_dummy() {
            return mismatch(format!(
                "{} fluid particles and {} dummies in the checkpoint, {} and {} in the case",
                p.n_fluid,
                p.n_dummy(),
                q.n_fluid,
                q.n_dummy()
            ));
        }
        let (b, c) = (&self.boundary, solver.boundary());
        let ids = |b: &Boundary| b.walls.iter().map(|w| w.id).collect::<Vec<_>>();
        if ids(b) != ids(c) {
            return mismatch(format!(
                "wall ids {:?} in the checkpoint, {:?} in the case",
                ids(b),
                ids(c)
            ));
        }
        if b.edges.len() != c.edges.len() || b.normal.len() != c.normal.len() {
            return mismatch(format!(
                "{} edge points in the checkpoint, {} in the case",
                b.edges.len(),
                c.edges.len()
            ));
        }
        Ok(())
    }
}

/// The name of the first top-level field whose JSON form differs between two parameter sets.
fn differing_field(a: &Parameters, b: &Parameters) -> String {
    let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
        (serde_json::to_value(a), serde_json::to_value(b))
    else {
        return "?".into();
    };
    a.iter()
        .find(|(k, v)| b.get(k.as_str()) != Some(v))
        .map_or_else(|| "?".into(), |(k, _)| k.clone())
}

/// FNV-1a, 64 bits.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Little-endian field writer.
struct Enc(Vec<u8>);

impl Enc {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }
    fn f64(&mut self, v: Real) {
        self.0.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    fn vector(&mut self, v: &Vector) {
        self.f64(v.x);
        self.f64(v.y);
    }
    fn bytes(&mut self, b: &[u8]) {
        self.usize(b.len());
        self.0.extend_from_slice(b);
    }
    fn seq<T>(&mut self, v: &[T], mut f: impl FnMut(&mut Self, &T)) {
        self.usize(v.len());
        for x in v {
            f(self, x);
        }
    }
    fn vectors(&mut self, v: &[Vector]) {
        self.seq(v, |e, x| e.vector(x));
    }
    fn reals(&mut self, v: &[Real]) {
        self.seq(v, |e, x| e.f64(*x));
    }
    fn flags(&mut self, v: &[bool]) {
        self.seq(v, |e, x| e.u8(*x as u8));
    }
    fn indices(&mut self, v: &[usize]) {
        self.seq(v, |e, x| e.usize(*x));
    }
}

/// Little-endian field reader over a payload.
struct Dec<'a> {
    b: &'a [u8],
    at: usize,
}

type DecResult<T> = Result<T, CheckpointError>;

fn malformed(what: &str) -> CheckpointError {
    CheckpointError::Format(format!("truncated or malformed field `{what}`"))
}

impl<'a> Dec<'a> {
    fn take(&mut self, n: usize, what: &str) -> DecResult<&'a [u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or_else(|| malformed(what))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self, what: &str) -> DecResult<u8> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> DecResult<u32> {
        let s = self.take(4, what)?;
        Ok(u32::from_le_bytes(s.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, what: &str) -> DecResult<u64> {
        let s = self.take(8, what)?;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn usize(&mut self, what: &str) -> DecResult<usize> {
        usize::try_from(self.u64(what)?).map_err(|_| malformed(what))
    }
    fn f64(&mut self, what: &str) -> DecResult<Real> {
        Ok(Real::from_bits(self.u64(what)?))
    }
    fn flag(&mut self, what: &str) -> DecResult<bool> {
        match self.u8(what)? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(malformed(what)),
        }
    }
    fn vector(&mut self, what: &str) -> DecResult<Vector> {
        Ok(Vector::new(self.f64(what)?, self.f64(what)?))
    }
    fn bytes(&mut self, what: &str) -> DecResult<Vec<u8>> {
        let n = self.usize(what)?;
        Ok(self.take(n, what)?.to_vec())
    }
    fn string(&mut self, what: &str) -> DecResult<String> {
        String::from_utf8(self.bytes(what)?).map_err(|_| malformed(what))
    }
    fn seq<T>(
        &mut self,
        what: &str,
        min_size: usize,
        mut f: impl FnMut(&mut Self) -> DecResult<T>,
    ) -> DecResult<Vec<T>> {
        let n = self.usize(what)?;
        // A length the remaining bytes cannot hold is malformed; checking first keeps a corrupt
        // length from allocating without bound.
        if n.checked_mul(min_size)
            .map_or(true, |need| need > self.b.len() - self.at)
        {
            return Err(malformed(what));
        }
        (0..n).map(|_| f(self)).collect()
    }
    fn vectors(&mut self, what: &str) -> DecResult<Vec<Vector>> {
        self.seq(what, 16, |d| d.vector(what))
    }
    fn reals(&mut self, what: &str) -> DecResult<Vec<Real>> {
        self.seq(what, 8, |d| d.f64(what))
    }
    fn flags(&mut self, what: &str) -> DecResult<Vec<bool>> {
        self.seq(what, 1, |d| d.flag(what))
    }
    fn indices(&mut self, what: &str) -> DecResult<Vec<usize>> {
        self.seq(what, 8, |d| d.usize(what))
    }
}

fn condition_code(c: WallCondition) -> u8 {
    match c {
        WallCondition::NoSlip => 0,
        WallCondition::FreeSlip => 1,
    }
}

fn motion_code(m: WallMotion) -> u8 {
    match m {
        WallMotion::Fixed => 0,
        WallMotion::Prescribed => 1,
    }
}

/// Encodes a checkpoint in the format of the [module documentation](self).
pub fn encode(checkpoint: &Checkpoint) -> Vec<u8> {
    encode_version(checkpoint, FORMAT_VERSION)
}

/// Encodes in format `version` (1 leaves the turbulence arrays out, as files written before
/// them; kept to test that such files still load).
fn encode_version(checkpoint: &Checkpoint, version: u32) -> Vec<u8> {
    let s = &checkpoint.state;
    let mut e = Enc(Vec::new());
    e.bytes(env!("CARGO_PKG_VERSION").as_bytes());
    // Parameters serialise to JSON without failure: plain numbers, flags and enums.
    let params = serde_json::to_vec(&s.parameters).unwrap_or_default();
    e.bytes(&params);
    e.f64(s.time);
    e.u64(s.steps);
    e.f64(s.v_max);
    e.f64(s.a_max);
    e.f64(s.dt_max_default);
    e.vector(&s.domain.0);
    e.vector(&s.domain.1);
    e.vector(&s.up);
    // Exhaustive destructuring: a new field in either struct fails to compile here until it is
    // written too.
    let Particles {
        n_fluid,
        position,
        velocity,
        pressure,
        id,
        free_surface,
        kernel_sum_ref,
        surface_distance_ref,
        k,
        eps,
        nu_t,
    } = &s.particles;
    e.usize(*n_fluid);
    e.vectors(position);
    e.vectors(velocity);
    e.reals(pressure);
    e.seq(id, |e, x| e.u32(*x));
    e.flags(free_surface);
    e.reals(kernel_sum_ref);
    e.reals(surface_distance_ref);
    if version >= 2 {
        e.reals(k);
        e.reals(eps);
        e.reals(nu_t);
    }
    let Boundary {
        walls,
        normal,
        mirror,
        mirror_distance,
        edge_of,
        wall_of,
        c_van_subject,
        edges,
        edge_wall,
        active,
    } = &s.boundary;
    e.seq(walls, |e, w| {
        let WallState {
            id,
            condition,
            motion,
            velocity,
        } = w;
        e.u32(*id);
        e.u8(condition_code(*condition));
        e.u8(motion_code(*motion));
        e.vector(velocity);
    });
    e.vectors(normal);
    e.vectors(mirror);
    e.reals(mirror_distance);
    e.indices(edge_of);
    e.indices(wall_of);
    e.flags(c_van_subject);
    e.vectors(edges);
    e.indices(edge_wall);
    e.flags(active);
    e.bytes(&checkpoint.extra);

    let payload = e.0;
    let mut out = Vec::with_capacity(payload.len() + 28);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&version.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let hash = fnv1a(&out);
    out.extend_from_slice(&hash.to_le_bytes());
    out
}

/// Decodes a checkpoint written by [`encode`], checking its magic, version, length, checksum and
/// the consistency of its array lengths.
pub fn decode(bytes: &[u8]) -> Result<Checkpoint, CheckpointError> {
    let bad = |m: &str| Err(CheckpointError::Format(m.to_string()));
    if bytes.len() < 28 || &bytes[..8] != MAGIC {
        return bad("no checkpoint header (magic MDBCCKPT)");
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION && version != 1 {
        return Err(CheckpointError::Format(format!(
            "format version {version}, this build reads versions 1 to {FORMAT_VERSION}"
        )));
    }
    let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    if len != (bytes.len() - 28) as u64 {
        return bad("the length does not match the file size (a truncated file?)");
    }
    let body = &bytes[..bytes.len() - 8];
    let hash = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().expect("8 bytes"));
    if fnv1a(body) != hash {
        return bad("checksum mismatch (a corrupted file)");
    }
    let mut d = Dec {
        b: &body[20..],
        at: 0,
    };
    let _writer_version = d.string("crate version")?;
    let params = d.bytes("parameters")?;
    let parameters: Parameters = serde_json::from_slice(&params)
        .map_err(|e| CheckpointError::Format(format!("parameters: {e}")))?;
    let time = d.f64("time")?;
    let steps = d.u64("steps")?;
    let v_max = d.f64("v_max")?;
    let a_max = d.f64("a_max")?;
    let dt_max_default = d.f64("dt_max")?;
    let domain = (d.vector("domain")?, d.vector("domain")?);
    let up = d.vector("up")?;
    let mut particles = Particles {
        n_fluid: d.usize("n_fluid")?,
        position: d.vectors("position")?,
        velocity: d.vectors("velocity")?,
        pressure: d.reals("pressure")?,
        id: d.seq("id", 4, |d| d.u32("id"))?,
        free_surface: d.flags("free_surface")?,
        kernel_sum_ref: d.reals("kernel_sum_ref")?,
        surface_distance_ref: d.reals("surface_distance_ref")?,
        ..Particles::default()
    };
    if version >= 2 {
        particles.k = d.reals("k")?;
        particles.eps = d.reals("eps")?;
        particles.nu_t = d.reals("nu_t")?;
    }
    let walls = d.seq("walls", 22, |d| {
        Ok(WallState {
            id: d.u32("wall id")?,
            condition: match d.u8("wall condition")? {
                0 => WallCondition::NoSlip,
                1 => WallCondition::FreeSlip,
                _ => return Err(malformed("wall condition")),
            },
            motion: match d.u8("wall motion")? {
                0 => WallMotion::Fixed,
                1 => WallMotion::Prescribed,
                _ => return Err(malformed("wall motion")),
            },
            velocity: d.vector("wall velocity")?,
        })
    })?;
    let boundary = Boundary {
        walls,
        normal: d.vectors("normal")?,
        mirror: d.vectors("mirror")?,
        mirror_distance: d.reals("mirror_distance")?,
        edge_of: d.indices("edge_of")?,
        wall_of: d.indices("wall_of")?,
        c_van_subject: d.flags("c_van_subject")?,
        edges: d.vectors("edges")?,
        edge_wall: d.indices("edge_wall")?,
        active: d.flags("active")?,
    };
    let extra = d.bytes("extra")?;
    if d.at != d.b.len() {
        return bad("trailing bytes after the last field");
    }
    check_lengths(&particles, &boundary)?;
    Ok(Checkpoint {
        state: SolverState {
            parameters,
            time,
            steps,
            v_max,
            a_max,
            dt_max_default,
            domain,
            up,
            particles,
            boundary,
        },
        extra,
    })
}

/// The array lengths agree with each other and every index is in range.
fn check_lengths(p: &Particles, b: &Boundary) -> Result<(), CheckpointError> {
    let n = p.position.len();
    let nf = p.n_fluid;
    let nd = n.checked_sub(nf);
    let ok = nd.is_some()
        && p.velocity.len() == n
        && p.pressure.len() == n
        && p.id.len() == n
        && p.free_surface.len() == nf
        && p.kernel_sum_ref.len() == nf
        && p.surface_distance_ref.len() == nf
        && (p.k.is_empty() || p.k.len() == nf)
        && p.eps.len() == p.k.len()
        && p.nu_t.len() == p.k.len()
        && p.k.iter().chain(&p.eps).all(|&x| x > 0.0 && x.is_finite())
        && [
            b.normal.len(),
            b.mirror.len(),
            b.mirror_distance.len(),
            b.edge_of.len(),
            b.wall_of.len(),
            b.c_van_subject.len(),
            b.active.len(),
        ]
        .iter()
        .all(|&l| Some(l) == nd)
        && b.edge_wall.len() == b.edges.len()
        && b.edge_of.iter().all(|&e| e < b.edges.len())
        && b.wall_of.iter().all(|&w| w < b.walls.len())
        && b.edge_wall.iter().all(|&w| w < b.walls.len())
        && ids_distinct(&p.id);
    if ok {
        Ok(())
    } else {
        Err(CheckpointError::Format(
            "the particle and wall arrays have inconsistent lengths".into(),
        ))
    }
}

/// Whether no id is given twice (ids need not be below the particle count: particles removed by
/// `remove_escaped_fluid` leave gaps).
fn ids_distinct(ids: &[u32]) -> bool {
    let mut sorted = ids.to_vec();
    sorted.sort_unstable();
    sorted.windows(2).all(|w| w[0] != w[1])
}

/// Writes a checkpoint to `path` atomically (a temporary file renamed over it).
pub fn write(path: &Path, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
    output::write_atomic(path, &encode(checkpoint))?;
    Ok(())
}

/// Reads and decodes the checkpoint at `path`.
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = std::fs::read(path).map_err(|e| OutputError::new(path, "read", e))?;
    decode(&bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::presets;

    fn solver(turbulence: crate::params::Turbulence) -> Solver {
        let params = Parameters {
            dx: 0.05,
            turbulence,
            ..Parameters::default()
        };
        let mut s = Solver::new(params, &presets::still_tank(1.0, 0.5, 0.7)).unwrap();
        s.step().unwrap();
        s
    }

    #[test]
    fn version_1_files_load_as_laminar_states() {
        let s = solver(crate::params::Turbulence::Laminar);
        let c = Checkpoint::new(s.checkpoint_state());
        let old = decode(&encode_version(&c, 1)).unwrap();
        let new = decode(&encode(&c)).unwrap();
        assert!(old.state.particles.k.is_empty() && old.state.particles.eps.is_empty());
        assert_eq!(old.state.particles.position, new.state.particles.position);
        let mut a = solver(crate::params::Turbulence::Laminar);
        a.restore_state(old.state).unwrap();
        assert_eq!(
            a.step().unwrap(),
            solver(crate::params::Turbulence::Laminar).step().unwrap()
        );
    }

    #[test]
    fn turbulence_arrays_round_trip() {
        let s = solver(crate::params::Turbulence::KEpsilon);
        let state = s.checkpoint_state();
        let back = decode(&encode(&Checkpoint::new(state.clone())))
            .unwrap()
            .state;
        assert_eq!(back.particles.k, state.particles.k);
        assert_eq!(back.particles.eps, state.particles.eps);
        assert_eq!(back.particles.nu_t, state.particles.nu_t);
        assert_eq!(back.particles.k.len(), back.particles.n_fluid);
    }
}
