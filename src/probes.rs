//! Probes: what a gauge in a laboratory tank would read, sampled from a [`Solver`] between steps.
//!
//! - [`Probe::Pressure`]: pressure in Pa at a point on or near a wall, optionally averaged over a
//!   sensor of finite size;
//! - [`Probe::Elevation`]: free-surface elevation in m at a horizontal position (a wave gauge);
//! - [`Probe::Front`]: position in m of a surge front running along a floor ([`surge_front`]);
//! - [`Probe::WallForce`]: one component, in N/m, of the force per unit width that the fluid
//!   exerts on a wall ([`wall_force`]).
//!
//! A probe that finds no water (a dry pressure sensor, a dry gauge) reads `None`, written as
//! NaN by [`ProbeSet::sample`].
//!
//! ```
//! use mdbc_isph::geometry::presets;
//! use mdbc_isph::probes::{NamedProbe, Probe, ProbeSet};
//! use mdbc_isph::{Parameters, Solver, Vector};
//!
//! let geometry = presets::still_tank(1.0, 0.5, 0.7);
//! let params = Parameters { dx: 0.05, ..Parameters::default() };
//! let solver = Solver::new(params, &geometry).unwrap();
//! let probes = ProbeSet::new(
//!     &solver,
//!     &geometry.walls,
//!     vec![
//!         NamedProbe::new("p_bottom", Probe::pressure(Vector::new(0.5, 0.0))),
//!         NamedProbe::new("eta_mid", Probe::Elevation { x: 0.5 }),
//!     ],
//! )
//! .unwrap();
//! let values = probes.sample(&solver);
//! assert_eq!(values.len(), 2);
//! ```

use crate::geometry::{FluidSide, Wall};
use crate::kernel::Kernel;
use crate::math::{perp, Real, Vector};
use crate::neighbours::CellGrid;
use crate::solver::Solver;

/// Point readings of one state of a solver: Shepard averages of the pressure (over the fluid
/// and the active dummies) and of the fluid velocity within one kernel support. For many points
/// ([`PointSampler::new`]) the particles are found through a cell grid built once, with the
/// values of a scan of every particle per point ([`PointSampler::scanning`]) bit for bit (the
/// same particles, summed in the same order). A wall-force probe reads a pressure every
/// `dx / 2` along its wall (about 1,900 points on the breakwater cases' floor and wall at
/// dx = 5 mm): with a scan of 52k particles per point, that was 42 % of a step.
pub struct PointSampler<'a> {
    solver: &'a Solver,
    /// The cell grid of the particles; `None` for a sampler that scans every particle.
    grid: Option<std::cell::OnceCell<CellGrid>>,
}

impl<'a> PointSampler<'a> {
    /// A sampler of `solver`'s present state. The grid (the particles, fluid and dummies, in
    /// cells one kernel support wide) is built at the first reading.
    pub fn new(solver: &'a Solver) -> Self {
        Self {
            solver,
            grid: Some(std::cell::OnceCell::new()),
        }
    }

    /// A sampler that reads each point by a scan of every particle, with no grid to build: the
    /// cheaper way for one point ([`Solver::pressure_at`] and [`Solver::velocity_at`] are it).
    pub fn scanning(solver: &'a Solver) -> Self {
        Self { solver, grid: None }
    }

    /// The particles within one kernel support of `x` that `keep` accepts, with their kernel
    /// weights, in increasing index order (the order of a scan).
    fn near(&self, x: Vector, keep: impl Fn(usize) -> bool) -> Vec<(usize, Real)> {
        let kernel = self.solver.kernel();
        let s = kernel.support();
        let position = &self.solver.particles().position;
        let mut near = Vec::new();
        let visit = |i: usize| {
            if keep(i) {
                let d = (position[i] - x).norm();
                if d < s {
                    near.push((i, kernel.w(d)));
                }
            }
        };
        match &self.grid {
            None => (0..position.len()).for_each(visit),
            Some(grid) => {
                let grid = grid.get_or_init(|| CellGrid::build(position, s));
                grid.for_each_candidate(&x, visit);
                near.sort_unstable_by_key(|&(i, _)| i);
            }
        }
        near
    }

    /// [`Solver::pressure_at`] at `x`.
    pub fn pressure_at(&self, x: Vector) -> Option<Real> {
        let p = self.solver.particles();
        let active = &self.solver.boundary().active;
        let nf = p.n_fluid;
        let volume = self.solver.parameters().dx.powi(2);
        let (mut num, mut den) = (0.0, 0.0);
        let (mut fluid, mut dummies) = (0.0, 0.0);
        for (i, w) in self.near(x, |_| true) {
            if i < nf {
                fluid += w;
            } else {
                dummies += w;
                if !active[i - nf] {
                    continue;
                }
            }
            num += w * p.pressure[i];
            den += w;
        }
        if fluid == 0.0 {
            return None;
        }
        Some(num / den * wet_share(fluid, dummies, volume))
    }

    /// [`Solver::velocity_at`] at `x`.
    pub fn velocity_at(&self, x: Vector) -> Option<Vector> {
        let p = self.solver.particles();
        let (mut num, mut den) = (Vector::zeros(), 0.0);
        for (i, w) in self.near(x, |i| i < p.n_fluid) {
            num += p.velocity[i] * w;
            den += w;
        }
        (den > 0.0).then(|| num / den)
    }
}

/// The share of a point reading's support that counts as wet: the fill of its fluid side
/// ([`crate::mdbc::side_fill`]), doubled and capped at one. A point is wholly wet once the water
/// fills half of its support, where the gauges put the free surface; below that the reading falls
/// with the fill, to zero where only a few particles at the support's rim reach it. Without it a
/// Shepard average there reads those particles' pressure at full weight: a wall sensor 15 mm
/// above the floor, whose support held almost no water (a fluid kernel sum of 0.001 of a full
/// side) and one active dummy 7.5 mm lower, read that dummy's 18.8 kPa.
fn wet_share(fluid: Real, dummies: Real, volume: Real) -> Real {
    (2.0 * crate::mdbc::side_fill(fluid, dummies, volume)).min(1.0)
}

/// A component of a vector quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Component {
    /// The x component.
    X,
    /// The y component.
    Y,
}

/// What a probe measures.
#[derive(Clone, Debug, PartialEq)]
pub enum Probe {
    /// Pressure in Pa: [`Solver::pressure_at`] at `point`, or, for a sensor of `size > 0`, the
    /// mean of [`Solver::pressure_at`] at points spaced at most `dx / 4` (and at least 3) over the
    /// segment of length `size` centred on `point` along the unit vector `along` (dry points left
    /// out; `None` when all are dry).
    Pressure {
        /// Sensor centre in m.
        point: Vector,
        /// Sensor diameter in m (0: a point).
        size: Real,
        /// Direction of the sensor face, a unit vector (the wall's tangent: `(0, 1)` on a
        /// vertical wall, `(1, 0)` on a floor).
        along: Vector,
    },
    /// Free-surface elevation in m (the y coordinate of the surface) at horizontal position `x`
    /// in m: [`Solver::surface_elevation`].
    Elevation {
        /// Horizontal position of the gauge in m.
        x: Real,
    },
    /// Position x in m of the tip of a surge front on a floor: see [`surge_front`].
    Front {
        /// Height y of the floor in m.
        floor: Real,
        /// Thickness of the band above the floor whose particles count, in m (`None`: `2 dx`).
        band: Option<Real>,
        /// Largest horizontal gap between neighbouring particles of the band that still
        /// connects them, in m (`None`: `2 dx`).
        gap: Option<Real>,
        /// Horizontal position the front starts from (the reservoir), in m (`None`: the
        /// smallest x of the band's particles).
        from: Option<Real>,
    },
    /// One component of the fluid velocity in m/s at `point`: [`Solver::velocity_at`]. Several
    /// at one x and different heights make a velocity profile.
    Velocity {
        /// Where, in m.
        point: Vector,
        /// Which component.
        component: Component,
    },
    /// One component of the force per unit width on the wall with this id, in N/m:
    /// see [`wall_force`].
    WallForce {
        /// The wall's id ([`Wall::id`]).
        wall: u32,
        /// Which component.
        component: Component,
    },
}

impl Probe {
    /// A point pressure probe.
    pub fn pressure(point: Vector) -> Self {
        Probe::Pressure {
            point,
            size: 0.0,
            along: Vector::new(0.0, 1.0),
        }
    }
}

/// A probe with the name of its column.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedProbe {
    /// Name, unique within a [`ProbeSet`]; the CSV column header.
    pub name: String,
    /// What it measures.
    pub probe: Probe,
}

impl NamedProbe {
    /// A named probe.
    pub fn new(name: impl Into<String>, probe: Probe) -> Self {
        Self {
            name: name.into(),
            probe,
        }
    }
}

/// Why a probe set was rejected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ProbeError {
    /// Two probes share a name.
    #[error("probe name `{0}` is used twice")]
    DuplicateName(String),
    /// A name is empty or holds a comma, quote or line break (it must be a CSV column header).
    #[error("probe name {0:?} must be non-empty and hold no comma, quote or line break")]
    BadName(String),
    /// A wall-force probe names a wall that does not exist.
    #[error("probe `{probe}`: no wall with id {wall}")]
    UnknownWall {
        /// The probe.
        probe: String,
        /// The wall id it names.
        wall: u32,
    },
    /// A coordinate or length is not finite, or out of range.
    #[error("probe `{probe}`: {reason}")]
    Invalid {
        /// The probe.
        probe: String,
        /// What is wrong.
        reason: String,
    },
}

/// Follows the rigid displacement of each wall from one of its edge points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallTracker {
    /// Per wall (geometry order): one of its edge points and where it was at construction.
    reference: Vec<Option<(usize, Vector)>>,
}

impl WallTracker {
    /// Records where `n_walls` walls are now; displacements are measured from here.
    pub fn new(solver: &Solver, n_walls: usize) -> Self {
        let b = solver.boundary();
        let reference = (0..n_walls)
            .map(|w| {
                b.edge_wall
                    .iter()
                    .position(|&ew| ew == w)
                    .map(|e| (e, b.edges[e]))
            })
            .collect();
        Self { reference }
    }

    /// How far wall `w` (geometry index) has moved since [`WallTracker::new`], in m; zero for a
    /// wall without edge points.
    pub fn displacement(&self, solver: &Solver, w: usize) -> Vector {
        self.reference
            .get(w)
            .copied()
            .flatten()
            .map_or(Vector::zeros(), |(e, start)| {
                solver.boundary().edges[e] - start
            })
    }
}

/// Pressure in Pa read by a sensor: see [`Probe::Pressure`].
pub fn pressure(solver: &Solver, point: Vector, size: Real, along: Vector) -> Option<Real> {
    if !(size > 0.0) {
        return solver.pressure_at(point);
    }
    sensor_pressure(&PointSampler::new(solver), point, size, along)
}

/// [`pressure`] read through a sampler of the solver's state.
fn sensor_pressure(
    sampler: &PointSampler<'_>,
    point: Vector,
    size: Real,
    along: Vector,
) -> Option<Real> {
    if !(size > 0.0) {
        return sampler.pressure_at(point);
    }
    let dx = sampler.solver.parameters().dx;
    let n = ((size / (0.25 * dx)).ceil() as usize).max(3);
    let t = along.try_normalize(0.0).unwrap_or(Vector::new(0.0, 1.0));
    let (mut sum, mut wet) = (0.0, 0usize);
    for k in 0..n {
        let s = size * ((k as Real + 0.5) / n as Real - 0.5);
        if let Some(p) = sampler.pressure_at(point + t * s) {
            sum += p;
            wet += 1;
        }
    }
    (wet > 0).then(|| sum / wet as Real)
}

/// The tip of a surge front on the floor at height `floor` (m), in m.
///
/// The fluid particles of the band `floor - band <= y < floor + band` (`band` default `2 dx`)
/// are sorted by x. Starting from the first of them at or beyond `from` (default: the first of
/// them), the front walks in the direction of increasing x from particle to particle as long as
/// the horizontal gap between two consecutive ones is less than `gap` (default `2 dx`); the x of
/// the last particle reached is the front. Spray that has left the connected sheet by more than
/// `gap` does not count. `None` when no particle lies in the band beyond `from`.
pub fn surge_front(
    solver: &Solver,
    floor: Real,
    band: Option<Real>,
    gap: Option<Real>,
    from: Option<Real>,
) -> Option<Real> {
    let dx = solver.parameters().dx;
    let band = band.unwrap_or(2.0 * dx);
    let gap = gap.unwrap_or(2.0 * dx);
    let p = solver.particles();
    let mut xs: Vec<Real> = p.position[..p.n_fluid]
        .iter()
        .filter(|r| r.y >= floor - band && r.y < floor + band)
        .map(|r| r.x)
        .filter(|&x| from.map_or(true, |f| x >= f))
        .collect();
    xs.sort_by(Real::total_cmp);
    let mut it = xs.into_iter();
    let mut front = it.next()?;
    for x in it {
        if x - front >= gap {
            break;
        }
        front = x;
    }
    Some(front)
}

/// The force per unit width that the fluid exerts on `wall`, in N/m, with the wall displaced
/// rigidly by `displacement` (m) from the polyline as given:
/// `F = -sum p(x) n ds` over the wall's segments, each cut into pieces of at most `dx / 2`
/// sampled at their midpoints, `n` the unit normal of the segment towards the fluid, `p` the
/// pressure of [`Solver::pressure_at`], zero at dry samples. On a floor under still water of
/// depth `H` and length `L` this is `(0, -rho g H L)`.
pub fn wall_force(solver: &Solver, wall: &Wall, displacement: Vector) -> Vector {
    sampled_wall_force(&PointSampler::new(solver), wall, displacement)
}

/// [`wall_force`] read through a sampler of the solver's state.
fn sampled_wall_force(sampler: &PointSampler<'_>, wall: &Wall, displacement: Vector) -> Vector {
    let side = match wall.fluid_side {
        FluidSide::Left => 1.0,
        FluidSide::Right => -1.0,
    };
    let n_pts = wall.points.len();
    let n_seg = match (wall.closed, n_pts) {
        (_, 0 | 1) => 0,
        (true, n) => n,
        (false, n) => n - 1,
    };
    let piece = 0.5 * sampler.solver.parameters().dx;
    let mut force = Vector::zeros();
    for s in 0..n_seg {
        let a = wall.points[s] + displacement;
        let t = wall.points[(s + 1) % n_pts] + displacement - a;
        let len = t.norm();
        if len == 0.0 {
            continue;
        }
        let normal = perp(&t) * (side / len);
        let m = (len / piece).ceil().max(1.0) as usize;
        let ds = len / m as Real;
        for k in 0..m {
            let x = a + t * ((k as Real + 0.5) / m as Real);
            if let Some(p) = sampler.pressure_at(x) {
                force -= normal * (p * ds);
            }
        }
    }
    force
}

/// Named probes bound to the walls of a solver, sampled together.
#[derive(Clone, Debug)]
pub struct ProbeSet {
    probes: Vec<NamedProbe>,
    walls: Vec<Wall>,
    tracker: WallTracker,
}

impl ProbeSet {
    /// Checks the probes (unique, CSV-safe names; known wall ids; finite coordinates) and binds
    /// them to `walls`, the walls the solver was built from, in the same order.
    ///
    /// Build it before the first step (or on a solver freshly built from the same case before a
    /// checkpoint is restored into it): wall displacements for [`Probe::WallForce`] are measured
    /// from where the walls are at this call.
    pub fn new(
        solver: &Solver,
        walls: &[Wall],
        probes: Vec<NamedProbe>,
    ) -> Result<Self, ProbeError> {
        let mut seen = std::collections::HashSet::new();
        for np in &probes {
            let name = &np.name;
            if name.is_empty() || name.contains([',', '"', '\n', '\r']) {
                return Err(ProbeError::BadName(name.clone()));
            }
            if !seen.insert(name.as_str()) {
                return Err(ProbeError::DuplicateName(name.clone()));
            }
            let invalid = |reason: &str| ProbeError::Invalid {
                probe: name.clone(),
                reason: reason.to_string(),
            };
            let finite = |v: &Vector| v.x.is_finite() && v.y.is_finite();
            match &np.probe {
                Probe::Pressure { point, size, along } => {
                    if !finite(point) {
                        return Err(invalid("the point has a non-finite coordinate"));
                    }
                    if !(size.is_finite() && *size >= 0.0) {
                        return Err(invalid("the sensor size must be finite and >= 0"));
                    }
                    if !(finite(along) && along.norm() > 0.0) {
                        return Err(invalid("`along` must be a finite non-zero vector"));
                    }
                }
                Probe::Elevation { x } => {
                    if !x.is_finite() {
                        return Err(invalid("x must be finite"));
                    }
                }
                Probe::Front {
                    floor,
                    band,
                    gap,
                    from,
                } => {
                    if !floor.is_finite() || from.is_some_and(|f| !f.is_finite()) {
                        return Err(invalid("floor and from must be finite"));
                    }
                    for v in [band, gap].into_iter().flatten() {
                        if !(v.is_finite() && *v > 0.0) {
                            return Err(invalid("band and gap must be finite and > 0"));
                        }
                    }
                }
                Probe::Velocity { point, .. } => {
                    if !finite(point) {
                        return Err(invalid("the point has a non-finite coordinate"));
                    }
                }
                Probe::WallForce { wall, .. } => {
                    if !walls.iter().any(|w| w.id == *wall) {
                        return Err(ProbeError::UnknownWall {
                            probe: name.clone(),
                            wall: *wall,
                        });
                    }
                }
            }
        }
        Ok(Self {
            tracker: WallTracker::new(solver, walls.len()),
            walls: walls.to_vec(),
            probes,
        })
    }

    /// The probes, in column order.
    pub fn probes(&self) -> &[NamedProbe] {
        &self.probes
    }

    /// The probe names, in column order.
    pub fn names(&self) -> Vec<&str> {
        self.probes.iter().map(|p| p.name.as_str()).collect()
    }

    /// Reads one probe; `None` when dry.
    pub fn read(&self, solver: &Solver, probe: &Probe) -> Option<Real> {
        self.read_with(&PointSampler::new(solver), probe)
    }

    /// Reads one probe through a sampler of the solver's state.
    fn read_with(&self, sampler: &PointSampler<'_>, probe: &Probe) -> Option<Real> {
        let solver = sampler.solver;
        match probe {
            Probe::Pressure { point, size, along } => {
                sensor_pressure(sampler, *point, *size, *along)
            }
            Probe::Elevation { x } => solver.surface_elevation(*x),
            Probe::Front {
                floor,
                band,
                gap,
                from,
            } => surge_front(solver, *floor, *band, *gap, *from),
            Probe::Velocity { point, component } => {
                sampler.velocity_at(*point).map(|v| match component {
                    Component::X => v.x,
                    Component::Y => v.y,
                })
            }
            Probe::WallForce { wall, component } => {
                let w = self.walls.iter().position(|w| w.id == *wall)?;
                let f = sampled_wall_force(
                    sampler,
                    &self.walls[w],
                    self.tracker.displacement(solver, w),
                );
                Some(match component {
                    Component::X => f.x,
                    Component::Y => f.y,
                })
            }
        }
    }

    /// Reads every probe, in column order; NaN where dry.
    pub fn sample(&self, solver: &Solver) -> Vec<Real> {
        let sampler = PointSampler::new(solver);
        self.probes
            .iter()
            .map(|p| self.read_with(&sampler, &p.probe).unwrap_or(Real::NAN))
            .collect()
    }
}
