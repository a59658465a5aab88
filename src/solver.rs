//! The solver: one ISPH time step with mDBC walls, stage by stage as in the paper (section 2),
//! and the probes a host reads between steps.

use crate::corrector;
use crate::free_surface;
use crate::geometry::{
    self, GeneratedParticles, Geometry, GeometryError, GeometryOptions, Wall, WallMotion,
};
use crate::kernel::{Kernel, WendlandC2};
use crate::linsolve::{LinearSolver, SolveError};
use crate::math::{Matrix, Real, Vector};
use crate::mdbc::Boundary;
use crate::neighbours::{CellGrid, Pairs};
use crate::operators::{self, CutFraction};
use crate::params::{ParameterError, Parameters, Turbulence};
use crate::particles::Particles;
use crate::ppe::{self, NO_ROW};
use crate::predictor::{self, EddyViscosity, Laminar};
use crate::shifting;
use crate::timestep;
use crate::timing::{Lap, StageTimes};
use crate::turbulence;
use rayon::prelude::*;

/// Why a solver could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// A parameter is out of range.
    #[error(transparent)]
    Parameter(#[from] ParameterError),
    /// The geometry is invalid.
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    /// There is no fluid particle.
    #[error("the geometry holds no fluid particle")]
    NoFluid,
    /// The particles and walls lie too far apart for the neighbour grid of their domain, or too
    /// far from the origin for the particle spacing.
    #[error("{0}")]
    Extent(String),
}

/// Largest neighbour grid, in cells one kernel support wide, that a solver's domain may span
/// (the grid is built over the particles' bounding box at every step, and the particles may
/// spread over the whole domain): as many as particle generation may visit lattice points.
const MAX_GRID_CELLS: Real = crate::geometry::MAX_LATTICE_POINTS as Real;

/// Largest coordinate magnitude in particle spacings (2^40): beyond it round-off eats more than
/// `dx / 4096` of a position, and loops that walk in fractions of `dx` no longer advance.
const MAX_COORDINATE_IN_DX: Real = 1_099_511_627_776.0;

/// Why a step failed. The solver state is left as it was before the step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// The pressure Poisson equation could not be solved.
    #[error("pressure Poisson equation failed at t = {time:.6} s: {source}")]
    Ppe {
        /// Time at the start of the step.
        time: Real,
        /// The linear solver's error.
        source: SolveError,
    },
    /// The PPE could not be assembled.
    #[error("pressure Poisson equation assembly failed at t = {time:.6} s: {reason}")]
    Assembly {
        /// Time at the start of the step.
        time: Real,
        /// What went wrong.
        reason: String,
    },
    /// A non-finite value appeared.
    #[error("non-finite {what} of particle {id} at t = {time:.6} s")]
    NonFinite {
        /// Which field.
        what: &'static str,
        /// Particle id.
        id: u32,
        /// Time at the start of the step.
        time: Real,
    },
    /// A fluid particle, or a dummy of a wall moved out of it, left the domain (the bounding box
    /// of the walls and particles grown by half its larger side, at least ten kernel supports).
    #[error("particle {id} left the domain at ({x:.4}, {y:.4}) m, t = {time:.6} s")]
    LeftDomain {
        /// Particle id.
        id: u32,
        /// Position x in m.
        x: Real,
        /// Position y in m.
        y: Real,
        /// Time at the start of the step.
        time: Real,
    },
    /// The requested step is not a finite positive number.
    #[error("invalid time step {0}")]
    InvalidTimeStep(Real),
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct StepReport {
    /// Time after the step, in s.
    pub time: Real,
    /// Step length in s.
    pub dt: Real,
    /// Krylov iterations of the PPE solve.
    pub ppe_iterations: usize,
    /// Final relative residual of the PPE solve.
    pub ppe_residual: Real,
    /// Unknowns of the PPE.
    pub ppe_unknowns: usize,
    /// Fluid particles.
    pub n_fluid: usize,
    /// Fluid particles flagged free surface.
    pub n_free_surface: usize,
    /// Dummies that took part in the step.
    pub n_active_dummies: usize,
    /// Largest fluid speed after the step, in m/s.
    pub max_speed: Real,
    /// Fluid particles whose velocity into a wall the wall guard removed this step.
    pub n_wall_guarded: usize,
    /// Fluid particles whose approach to a neighbour closer than `collision_distance` was
    /// removed this step.
    pub n_collisions: usize,
    /// Fluid particles removed this step because they left the domain
    /// (`Parameters::remove_escaped_fluid`).
    pub n_removed: usize,
    /// Kinetic energy of the fluid after the step, `sum m |v|^2 / 2` with `m = rho dx^2`, in J
    /// per metre of width.
    pub kinetic_energy: Real,
    /// Potential energy of the fluid after the step, `-sum m g . r` (zero at the origin), in J/m.
    pub potential_energy: Real,
    /// Change of the fluid's kinetic plus potential energy, in J/m, from the step's start
    /// through the predictor, the PPE, the corrector and the position update: the work of the
    /// pressure (a moving wall's work on the water enters here), of viscosity and, as kinetic
    /// against potential energy, of gravity.
    pub energy_change_corrector: Real,
    /// Change of the fluid's kinetic energy by the wall guard this step, in J/m.
    pub energy_change_wall_guard: Real,
    /// Change of the fluid's kinetic energy by the particle collisions this step, in J/m (at
    /// most zero for one colliding pair; they are inelastic).
    pub energy_change_collisions: Real,
    /// Change of the fluid's kinetic energy in the damping zone this step, in J/m (at most zero).
    pub energy_change_damping: Real,
    /// Change of the fluid's kinetic plus potential energy by the shifting this step (the moved
    /// positions and, with the Taylor step, the carried velocities), in J/m.
    pub energy_change_shifting: Real,
    /// Change of the fluid's kinetic plus potential energy by the removal of escaped particles
    /// this step, in J/m. The changes sum to the difference of `kinetic_energy +
    /// potential_energy` between two steps, up to round-off.
    pub energy_change_removed: Real,
}

/// Kinetic and potential energy, in J/m, of particles of mass `m` (per metre of width) at
/// `position` with `velocity` under `gravity`. Summed in order, so the same on any number of
/// threads.
fn mechanical_energy(
    position: &[Vector],
    velocity: &[Vector],
    gravity: Vector,
    m: Real,
) -> (Real, Real) {
    position
        .iter()
        .zip(velocity)
        .fold((0.0, 0.0), |(k, p), (r, v)| {
            (k + 0.5 * m * v.norm_squared(), p - m * gravity.dot(r))
        })
}

/// Fields of the fluid and dummy particles, in original order (by id).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Fields {
    /// Positions in m.
    pub position: Vec<Vector>,
    /// Velocities in m/s.
    pub velocity: Vec<Vector>,
    /// Pressures in Pa.
    pub pressure: Vec<Real>,
    /// 0 fluid, 1 dummy.
    pub kind: Vec<u8>,
    /// Free-surface flag (false for dummies).
    pub free_surface: Vec<bool>,
    /// Turbulent kinetic energy in m^2/s^2 with the k-epsilon model (0 for dummies); empty when
    /// laminar.
    pub k: Vec<Real>,
    /// Dissipation rate in m^2/s^3, as `k`.
    pub eps: Vec<Real>,
    /// Eddy viscosity of the last step in m^2/s, as `k`.
    pub nu_t: Vec<Real>,
}

/// Turbulence fields of the fluid particles in original order ([`Solver::turbulence_fields`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TurbulenceFields {
    /// Turbulent kinetic energy in m^2/s^2.
    pub k: Vec<Real>,
    /// Dissipation rate in m^2/s^3.
    pub eps: Vec<Real>,
    /// Eddy viscosity of the last step in m^2/s.
    pub nu_t: Vec<Real>,
}

/// `k`, `eps` and `nu_T` of `n_fluid` particles at the start of a run: the initial values with
/// the k-epsilon model, empty arrays when laminar.
fn initial_turbulence(params: &Parameters, n_fluid: usize) -> (Vec<Real>, Vec<Real>, Vec<Real>) {
    match params.turbulence {
        Turbulence::Laminar => (Vec::new(), Vec::new(), Vec::new()),
        Turbulence::KEpsilon => {
            let (k0, e0) = (params.turbulence_k0, params.turbulence_eps0);
            let nu_t0 = turbulence::eddy_viscosity(k0, e0, 0.0, Real::INFINITY);
            (vec![k0; n_fluid], vec![e0; n_fluid], vec![nu_t0; n_fluid])
        }
    }
}

/// An ISPH solver with mDBC walls.
pub struct Solver {
    params: Parameters,
    kernel: WendlandC2,
    particles: Particles,
    boundary: Boundary,
    linear: Box<dyn LinearSolver>,
    eddy: Box<dyn EddyViscosity>,
    cut: CutFraction,
    time: Real,
    steps: u64,
    v_max: Real,
    a_max: Real,
    dt_max_default: Real,
    domain: (Vector, Vector),
    up: Vector,
    stage_times: StageTimes,
    /// The dummies' kernel sum at each edge point (`Boundary::edge_dummy_sums`) at the dummies'
    /// positions of construction: what `Parameters::edge_velocity_fill` reads while no wall
    /// moves (the dummies of fixed walls never do); with a moving wall the step sums afresh.
    edge_dummy_sum: Vec<Real>,
    /// Set by [`Solver::checkpoint_state`]: the next step first makes the linear solver forget
    /// what it keeps between solves (a kept AMG hierarchy), as a solver restored from that state
    /// has nothing kept, so that both continue with the very same solves.
    state_taken: std::sync::atomic::AtomicBool,
    /// The arrays of the last step's PPE matrix, which the next assembly writes into
    /// (`ppe::assemble_into`); scratch, not state.
    ppe_storage: ppe::PpeStorage,
}

/// Most extra PPE solves per step that turn particles of negative pressure into Dirichlet
/// p = 0 particles (see `Parameters::clamp_negative_pressure`). Each pass is warm-started from the
/// last, and its iterations are added to the step's PPE iterations.
const CAVITATION_PASSES: usize = 3;

/// Neighbour data and operator values at the start of a step; the pair list reads the
/// positions of the particles it was made from.
struct Snapshot<'a> {
    grid: CellGrid,
    pairs: Pairs<'a>,
    kernel_sum: Vec<Real>,
    correction: Vec<Matrix>,
    free_surface: Vec<bool>,
    surface_distance: Vec<Real>,
    wall_distance: Vec<Real>,
}

impl Solver {
    /// Builds a solver from parameters and a geometry (walls, fluid regions, explicit particles).
    pub fn new(params: Parameters, geometry: &Geometry) -> Result<Self, BuildError> {
        params.validate()?;
        let options = GeometryOptions {
            n_layers: params.layers(),
            ..GeometryOptions::default()
        };
        let generated = geometry::generate(geometry, params.dx, &options)?;
        Self::from_generated(params, &generated, &geometry.walls)
    }

    /// Builds a solver from already generated particles and the walls they came from.
    pub fn from_generated(
        params: Parameters,
        generated: &GeneratedParticles,
        walls: &[Wall],
    ) -> Result<Self, BuildError> {
        params.validate()?;
        if generated.fluid.is_empty() {
            return Err(BuildError::NoFluid);
        }
        let g = params.gravity.norm();
        let up = if g > 0.0 {
            -params.gravity / g
        } else {
            Vector::new(0.0, 1.0)
        };
        let n_fluid = generated.fluid.len();
        let mut position = generated.fluid.clone();
        position.extend(generated.dummies.iter().map(|d| d.position));
        let n = position.len();
        let (k, eps, nu_t) = initial_turbulence(&params, n_fluid);
        let particles = Particles {
            n_fluid,
            velocity: vec![Vector::zeros(); n],
            pressure: vec![0.0; n],
            id: (0..n as u32).collect(),
            free_surface: vec![false; n_fluid],
            kernel_sum_ref: vec![1.0; n_fluid],
            surface_distance_ref: vec![Real::INFINITY; n_fluid],
            position,
            k,
            eps,
            nu_t,
        };
        let boundary = Boundary::new(generated, walls, up);
        let kernel = WendlandC2::new(params.h());
        // Domain: bounding box of every particle and wall vertex, grown by a margin.
        let mut lo = Vector::repeat(Real::INFINITY);
        let mut hi = Vector::repeat(Real::NEG_INFINITY);
        for p in particles
            .position
            .iter()
            .chain(walls.iter().flat_map(|w| w.points.iter()))
        {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        // Open-topped tanks throw splashes above their walls that fall back in: the margin is half
        // the box's larger side (at least ten supports), so only a runaway particle leaves.
        let size = (hi - lo).max();
        let margin = Vector::repeat((0.5 * size).max(10.0 * kernel.support()));
        // Finite coordinates such as (0, 0) and (1e9, 1e9) would make the first neighbour search
        // overflow its cell count or allocate without bound: refused.
        let far = lo.abs().max().max(hi.abs().max());
        if !(far <= MAX_COORDINATE_IN_DX * params.dx) {
            return Err(BuildError::Extent(format!(
                "a coordinate of magnitude {far} m lies beyond 2^40 dx = {} m from the origin, \
                 where round-off swallows the particle spacing",
                MAX_COORDINATE_IN_DX * params.dx
            )));
        }
        let support = kernel.support();
        let span = hi - lo + 2.0 * margin;
        let cells = (span.x / support + 3.0) * (span.y / support + 3.0);
        if !(cells <= MAX_GRID_CELLS) {
            return Err(BuildError::Extent(format!(
                "the particles and walls span {:.6e} m x {:.6e} m: the neighbour grid of their \
                 domain would have {cells:.3e} cells of {support} m, more than {MAX_GRID_CELLS:.0e}; \
                 is dx too small or a coordinate far off?",
                hi.x - lo.x,
                hi.y - lo.y
            )));
        }
        // Bound of the adaptive step at rest: the Courant limit at the speed a fall from the
        // column's height would reach.
        let (ymin, ymax) =
            generated
                .fluid
                .iter()
                .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), p| {
                    let y = p.dot(&up);
                    (a.min(y), b.max(y))
                });
        let height = (ymax - ymin + params.dx).max(params.dx);
        let cfl = match params.time_stepping {
            crate::params::TimeStepping::Adaptive { cfl, .. } => cfl,
            crate::params::TimeStepping::Fixed(_) => 0.1,
        };
        let dt_max_default = cfl * params.dx / (2.0 * g.max(1e-12) * height).sqrt();
        let linear = crate::linsolve::native_solver(&params);
        let edge_dummy_sum = {
            let grid = CellGrid::build(&particles.position, kernel.support());
            let nf = particles.n_fluid;
            let pairs = Pairs::build(
                &boundary.edges,
                &particles.position,
                &grid,
                &kernel,
                |_, j| j >= nf,
            );
            boundary.edge_dummy_sums(&pairs)
        };
        let mut solver = Solver {
            params,
            kernel,
            particles,
            boundary,
            linear: Box::new(linear),
            eddy: Box::new(Laminar),
            cut: CutFraction::wendland_c2(),
            time: 0.0,
            steps: 0,
            v_max: 0.0,
            a_max: 0.0,
            dt_max_default,
            domain: (lo - margin, hi + margin),
            up,
            stage_times: StageTimes::default(),
            edge_dummy_sum,
            state_taken: false.into(),
            ppe_storage: ppe::PpeStorage::default(),
        };
        let mut boundary = solver.boundary.clone();
        let snap = solver.snapshot(&solver.particles, &mut boundary, &mut StageTimes::default());
        let Snapshot {
            kernel_sum,
            surface_distance,
            free_surface,
            ..
        } = snap;
        solver.boundary = boundary;
        solver.particles.kernel_sum_ref = kernel_sum;
        solver.particles.surface_distance_ref = surface_distance;
        solver.particles.free_surface = free_surface;
        Ok(solver)
    }

    /// The parameters in use.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// Kinetic and potential energy of the fluid now, in J per metre of width (as
    /// [`StepReport::kinetic_energy`] and [`StepReport::potential_energy`]).
    pub fn fluid_energy(&self) -> (Real, Real) {
        let nf = self.particles.n_fluid;
        let p = &self.particles;
        let mass = self.params.rho * self.params.dx * self.params.dx;
        mechanical_energy(
            &p.position[..nf],
            &p.velocity[..nf],
            self.params.gravity,
            mass,
        )
    }

    /// Simulated time in s.
    pub fn time(&self) -> Real {
        self.time
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The particles (fluid first, in the current internal order).
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The wall data.
    pub fn boundary(&self) -> &Boundary {
        &self.boundary
    }

    /// The smoothing kernel (its support is the reach of the point readings
    /// [`Solver::pressure_at`] and [`Solver::velocity_at`]).
    pub fn kernel(&self) -> &WendlandC2 {
        &self.kernel
    }

    /// Replaces the PPE solver (for example with the PETSc backend).
    pub fn set_linear_solver(&mut self, solver: Box<dyn LinearSolver>) {
        self.linear = solver;
        self.linear.forget();
    }

    /// Replaces the eddy-viscosity model (laminar by default). With
    /// `Parameters::turbulence` = k-epsilon the built-in model's `nu_T` is used instead and a
    /// model set here is ignored.
    pub fn set_eddy_viscosity(&mut self, model: Box<dyn EddyViscosity>) {
        self.eddy = model;
    }

    /// Prescribes the velocity of a wall with [`WallMotion::Prescribed`] for the next steps.
    pub fn set_wall_velocity(&mut self, wall_id: u32, velocity: Vector) -> Result<(), String> {
        if !(velocity.x.is_finite() && velocity.y.is_finite()) {
            return Err(format!("wall {wall_id}: velocity is not finite"));
        }
        let w = self
            .boundary
            .walls
            .iter_mut()
            .find(|w| w.id == wall_id)
            .ok_or_else(|| format!("no wall with id {wall_id}"))?;
        if w.motion != WallMotion::Prescribed {
            return Err(format!(
                "wall {wall_id} is fixed; only walls with prescribed motion can move"
            ));
        }
        w.velocity = velocity;
        Ok(())
    }

    /// Wall-clock time spent in each stage of the step, summed over the successful steps since
    /// the solver was built or [`Solver::reset_stage_times`] was called.
    pub fn stage_times(&self) -> StageTimes {
        self.stage_times
    }

    /// Sets the stage times of [`Solver::stage_times`] back to zero.
    pub fn reset_stage_times(&mut self) {
        self.stage_times = StageTimes::default();
    }

    /// The complete state the next steps read (see [`crate::checkpoint`]).
    ///
    /// The linear solver forgets what it keeps between solves (see
    /// [`LinearSolver::forget`]) before the next step, so that this solver and one restored from
    /// the state go on bit for bit alike.
    pub fn checkpoint_state(&self) -> crate::checkpoint::SolverState {
        self.state_taken
            .store(true, std::sync::atomic::Ordering::Relaxed);
        crate::checkpoint::SolverState {
            parameters: self.params.clone(),
            time: self.time,
            steps: self.steps,
            v_max: self.v_max,
            a_max: self.a_max,
            dt_max_default: self.dt_max_default,
            domain: self.domain,
            up: self.up,
            particles: self.particles.clone(),
            boundary: self.boundary.clone(),
        }
    }

    /// Restores a state taken by [`Solver::checkpoint_state`] from a solver built with the same
    /// parameters and geometry; the next steps are then bit-identical to the original's. On
    /// error (see [`crate::checkpoint::SolverState::check_compatible`]) nothing changes.
    pub fn restore_state(
        &mut self,
        state: crate::checkpoint::SolverState,
    ) -> Result<(), crate::checkpoint::CheckpointError> {
        state.check_compatible(self)?;
        self.time = state.time;
        self.steps = state.steps;
        self.v_max = state.v_max;
        self.a_max = state.a_max;
        self.dt_max_default = state.dt_max_default;
        self.domain = state.domain;
        self.up = state.up;
        self.particles = state.particles;
        self.boundary = state.boundary;
        self.linear.forget();
        Ok(())
    }

    /// Fields of all particles in original order (by id; removed particles leave gaps).
    pub fn fields(&self) -> Fields {
        let p = &self.particles;
        let n = p.len();
        let mut order = vec![usize::MAX; n];
        let mut dense = true;
        for (i, &id) in p.id.iter().enumerate() {
            match order.get_mut(id as usize) {
                Some(o) => *o = i,
                None => dense = false,
            }
        }
        if !dense {
            // Particles were removed (`remove_escaped_fluid`): the ids have gaps.
            order = (0..n).collect();
            order.sort_unstable_by_key(|&i| p.id[i]);
        }
        let turbulent = self.params.turbulence == Turbulence::KEpsilon
            && p.k.len() == p.n_fluid
            && p.eps.len() == p.n_fluid
            && p.nu_t.len() == p.n_fluid;
        let fluid_only = |f: &[Real]| -> Vec<Real> {
            if !turbulent {
                return Vec::new();
            }
            order
                .iter()
                .map(|&i| if i < p.n_fluid { f[i] } else { 0.0 })
                .collect()
        };
        Fields {
            k: fluid_only(&p.k),
            eps: fluid_only(&p.eps),
            nu_t: fluid_only(&p.nu_t),
            position: order.iter().map(|&i| p.position[i]).collect(),
            velocity: order.iter().map(|&i| p.velocity[i]).collect(),
            pressure: order.iter().map(|&i| p.pressure[i]).collect(),
            kind: order.iter().map(|&i| p.kind(i) as u8).collect(),
            free_surface: order
                .iter()
                .map(|&i| i < p.n_fluid && p.free_surface[i])
                .collect(),
        }
    }

    /// Turbulence fields of the k-epsilon model in original order (by id, fluid particles only,
    /// as the fluid part of [`Solver::fields`]): `k` in m^2/s^2, `eps` in m^2/s^3 and the eddy
    /// viscosity `nu_T` of the last step in m^2/s. `None` in laminar runs.
    pub fn turbulence_fields(&self) -> Option<TurbulenceFields> {
        let p = &self.particles;
        if p.k.len() != p.n_fluid || self.params.turbulence == Turbulence::Laminar {
            return None;
        }
        let mut order: Vec<usize> = (0..p.n_fluid).collect();
        order.sort_unstable_by_key(|&i| p.id[i]);
        Some(TurbulenceFields {
            k: order.iter().map(|&i| p.k[i]).collect(),
            eps: order.iter().map(|&i| p.eps[i]).collect(),
            nu_t: order.iter().map(|&i| p.nu_t[i]).collect(),
        })
    }

    /// Pressure at a point in Pa, by a Shepard average over the fluid and active dummy particles
    /// within one kernel support (what a sensor of that size reads), times the share of the
    /// support that is wet: one where the water fills at least half of what the walls leave of
    /// the support, falling with the fill below that (a sensor the surface has not covered
    /// reads the little water that reaches its rim at that water's weight, not at full weight).
    /// `None` when no fluid particle is that close (the point is dry). This scans every
    /// particle; for many points of one state,
    /// [`crate::probes::PointSampler::new`] reads the same values, bit for bit, from a cell grid.
    pub fn pressure_at(&self, x: Vector) -> Option<Real> {
        crate::probes::PointSampler::scanning(self).pressure_at(x)
    }

    /// Fluid velocity at a point in m/s, by a Shepard average over the fluid particles within one
    /// kernel support. `None` when no fluid particle is that close (the point is dry). As
    /// [`Solver::pressure_at`], this scans every particle.
    pub fn velocity_at(&self, x: Vector) -> Option<Vector> {
        crate::probes::PointSampler::scanning(self).velocity_at(x)
    }

    /// Free-surface elevation at horizontal position `x` (a wave gauge), in m along the up
    /// direction: the lowest point of the vertical line through `x` where the fluid's kernel
    /// sum reaches one half, plus the length of the line over which it is at least one half.
    /// For water standing on the bed in one body that is its surface, the point where the kernel
    /// sum falls below one half. Spray or a jet above it adds only its own thickness (the gap
    /// between is left out), and an air pocket under an overturned wave takes off its own
    /// height: the reading is the water's depth along the line, as a wire gauge that measures
    /// its wetted length reads it, counted from the lowest water. `None` when the line is dry.
    pub fn surface_elevation(&self, x: Real) -> Option<Real> {
        let p = &self.particles;
        let s = self.kernel.support();
        let v = self.params.dx * self.params.dx;
        let mut near: Vec<Vector> = p.position[..p.n_fluid]
            .iter()
            .filter(|r| (r.x - x).abs() < s)
            .copied()
            .collect();
        if near.is_empty() {
            return None;
        }
        near.sort_unstable_by(|a, b| a.y.total_cmp(&b.y));
        // The kernel sum at height y, over the particles within s of it in y.
        let c = |y: Real| -> Real {
            let lo = near.partition_point(|r| r.y <= y - s);
            near[lo..]
                .iter()
                .take_while(|r| r.y < y + s)
                .map(|r| self.kernel.w((r - Vector::new(x, y)).norm()))
                .sum::<Real>()
                * v
        };
        // The point between a (where `c >= 1/2` is `a_wet`) and b (where it is not) where the
        // kernel sum crosses one half, by bisection.
        let crossing = |mut a: Real, mut b: Real, a_wet: bool| -> Real {
            for _ in 0..30 {
                let m = 0.5 * (a + b);
                if (c(m) >= 0.5) == a_wet {
                    a = m;
                } else {
                    b = m;
                }
            }
            0.5 * (a + b)
        };
        let (bottom, top) = (near[0].y, near[near.len() - 1].y);
        // A step of a quarter dx: the kernel sum varies on the scale of the smoothing length
        // (1.3 dx by default), so a gap that takes it below one half is wider than the step.
        let step = 0.25 * self.params.dx;
        // From below the lowest particle (kernel sum 0) to above the highest.
        let mut y = bottom - s;
        let mut wet_from: Option<Real> = None;
        let mut lowest: Option<Real> = None;
        let mut length = 0.0;
        while y <= top + s {
            let wet = c(y) >= 0.5;
            match (wet_from, wet) {
                (None, true) => {
                    let enter = crossing(y, y - step, true);
                    lowest.get_or_insert(enter);
                    wet_from = Some(enter);
                }
                (Some(from), false) => {
                    length += crossing(y - step, y, true) - from;
                    wet_from = None;
                }
                _ => {}
            }
            y += step;
        }
        // The scan ends about a support above the highest particle, where the kernel sum is
        // near 0; a line still wet there counts to the scan's end.
        if let Some(from) = wet_from {
            length += y - from;
        }
        lowest.map(|low| low + length)
    }

    /// The step length (s) that [`Solver::step`] would take now: the time-step rule of the
    /// parameters for the state's speed and acceleration.
    pub fn next_dt(&self) -> Real {
        timestep::choose(&self.params, self.v_max, self.a_max, self.dt_max_default)
    }

    /// Advances one step with the time-step rule of the parameters.
    pub fn step(&mut self) -> Result<StepReport, StepError> {
        self.step_with(self.next_dt())
    }

    /// Advances one step of length `dt` (s). On error nothing changes.
    pub fn step_with(&mut self, dt: Real) -> Result<StepReport, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidTimeStep(dt));
        }
        let mut lap = Lap::start();
        let mut boundary = self.boundary.clone();
        let mut times = StageTimes {
            steps: 1,
            other: lap.split(),
            ..StageTimes::default()
        };
        let (particles, report, v_max, a_max) =
            crate::pool::on_pool_awake(|| self.advance(&mut boundary, dt, &mut times))?;
        self.stage_times.add(&times);
        self.particles = particles;
        self.boundary = boundary;
        self.time += dt;
        self.steps += 1;
        self.v_max = v_max;
        self.a_max = a_max;
        Ok(StepReport {
            time: self.time,
            ..report
        })
    }

    /// The length (s) of the next step towards `target` (s), so that the steps land on it
    /// exactly: the time-step rule's choice ([`Solver::next_dt`]) while two or more of those
    /// remain, half the rest while one to two remain, the rest within one. No step is then
    /// shorter than half the chosen one, but for a target closer than that (a sliver of a step
    /// would scale the PPE source, which goes with 1 / dt and 1 / dt^2, far beyond its usual
    /// size). A target at or before the present time gets the chosen step.
    pub fn dt_towards(&self, target: Real) -> Real {
        let chosen = self.next_dt();
        let remaining = target - self.time;
        if remaining <= 0.0 || remaining >= 2.0 * chosen {
            chosen
        } else if remaining <= chosen * (1.0 + 1e-9) {
            remaining
        } else {
            0.5 * remaining
        }
    }

    /// Steps until the time reaches `t_end` (s), landing on it exactly, each step of the length
    /// [`Solver::dt_towards`] gives.
    pub fn advance_to(&mut self, t_end: Real) -> Result<Vec<StepReport>, StepError> {
        let mut reports = Vec::new();
        while self.time < t_end - 1e-12 {
            reports.push(self.step_with(self.dt_towards(t_end))?);
        }
        Ok(reports)
    }

    /// Neighbour search, wall activity, kernel sums, correction and free surface of a state.
    fn snapshot<'a>(
        &self,
        particles: &'a Particles,
        boundary: &mut Boundary,
        times: &mut StageTimes,
    ) -> Snapshot<'a> {
        let mut lap = Lap::start();
        let nf = particles.n_fluid;
        let volume = self.params.dx * self.params.dx;
        let grid = CellGrid::build(&particles.position, self.kernel.support());
        times.neighbours += lap.split();
        boundary.update_activity(
            &particles.position,
            nf,
            &grid,
            &self.kernel,
            self.params.dx,
            self.up,
            self.params.c_van,
        );
        times.walls += lap.split();
        let active = &boundary.active;
        let pairs = Pairs::build_gradients(
            &particles.position[..nf],
            &particles.position,
            &grid,
            &self.kernel,
            |i, j| j != i && (j < nf || active[j - nf]),
        );
        times.neighbours += lap.split();
        let kernel_sum = operators::kernel_sums(&pairs, &self.kernel, volume);
        let div_r = operators::position_divergence(&pairs, volume);
        let corrections = operators::correction_matrices(
            &pairs,
            volume,
            self.params.correction_min_eigenvalue,
            self.params.correction_eigenvalue_floor,
        );
        let free_surface = free_surface::detect(
            &pairs,
            &div_r,
            self.params.free_surface_threshold,
            self.params.free_surface_interior_eigenvalue,
            &corrections.smallest_eigenvalue,
            self.kernel.h(),
            nf,
        );
        let free_surface = if self.params.free_surface_connected {
            free_surface::connected_to_open_surface(
                &pairs,
                &div_r,
                self.params.free_surface_threshold,
                &free_surface,
                self.kernel.h(),
                nf,
            )
        } else {
            free_surface
        };
        let correction = corrections.matrices;
        let surface_distance: Vec<Real> = crate::pool::par_range(nf)
            .map(|i| {
                if free_surface[i] {
                    return 0.0;
                }
                pairs
                    .range(i)
                    .filter(|&k| (pairs.j[k] as usize) < nf && free_surface[pairs.j[k] as usize])
                    .map(|k| pairs.r(i, k))
                    .fold(Real::INFINITY, Real::min)
            })
            .collect();
        let wall_distance: Vec<Real> = crate::pool::par_range(nf)
            .map(|i| {
                // The nearest distance, at least 0: the smallest of the distances each at
                // least 0.
                boundary
                    .nearest_wall(&pairs, i, nf, particles.position[i])
                    .map_or(Real::INFINITY, |(y, _)| y.max(0.0))
            })
            .collect();
        times.operators += lap.split();
        Snapshot {
            grid,
            pairs,
            kernel_sum,
            correction,
            free_surface,
            surface_distance,
            wall_distance,
        }
    }

    /// One step from `self.particles` (and `boundary`, a copy of the solver's, which it moves
    /// on): the particles after the step, the report, the new maximum speed and acceleration.
    /// The state is read, not copied, up to the end of the PPE solve, the step's peak of
    /// memory; the new state is built after it. The only change made to `self.particles` is the
    /// reordering of the fluid every `reorder_interval` steps, which a failed step undoes (a
    /// permutation, so bit for bit).
    fn advance(
        &mut self,
        boundary: &mut Boundary,
        dt: Real,
        times: &mut StageTimes,
    ) -> Result<(Particles, StepReport, Real, Real), StepError> {
        let mut lap = Lap::start();
        // 0. Reorder the fluid by cell now and then, for memory locality.
        let prm = &self.params;
        let nf = self.particles.n_fluid;
        let perm = (prm.reorder_interval > 0 && self.steps % prm.reorder_interval as u64 == 0)
            .then(|| {
                let grid = CellGrid::build(&self.particles.position[..nf], self.kernel.support());
                let perm: Vec<usize> = grid.cell_order().iter().map(|&i| i as usize).collect();
                self.particles.permute_fluid(&perm);
                perm
            });
        times.neighbours += lap.split();
        let result = self.advance_ordered(boundary, dt, times);
        if let (Err(_), Some(perm)) = (&result, perm) {
            let mut inverse = vec![0; perm.len()];
            for (i, &p) in perm.iter().enumerate() {
                inverse[p] = i;
            }
            self.particles.permute_fluid(&inverse);
        }
        result
    }

    /// [`Solver::advance`] after the reordering.
    fn advance_ordered(
        &mut self,
        boundary: &mut Boundary,
        dt: Real,
        times: &mut StageTimes,
    ) -> Result<(Particles, StepReport, Real, Real), StepError> {
        let mut lap = Lap::start();
        if self
            .state_taken
            .swap(false, std::sync::atomic::Ordering::Relaxed)
        {
            self.linear.forget();
        }
        let prm = self.params.clone();
        let time = self.time;
        let particles = &self.particles;
        let nf = particles.n_fluid;
        let volume = prm.dx * prm.dx;
        let h = self.kernel.h();
        let eta2 = (0.1 * h) * (0.1 * h);

        // 1-3. Neighbours, wall activity (C_van), kernel correction, free surface.
        let mut snap = self.snapshot(particles, boundary, times);
        lap.split();
        let pairs = &snap.pairs;
        let active = boundary.active.clone();
        let with_dummies = prm.mirror_includes_dummies;
        let mirror_pairs = Pairs::build(
            &boundary.mirror,
            &particles.position,
            &snap.grid,
            &self.kernel,
            |_, j| j < nf || (with_dummies && active[j - nf]),
        );
        let edge_pairs = Pairs::build(
            &boundary.edges,
            &particles.position,
            &snap.grid,
            &self.kernel,
            |_, j| j < nf,
        );
        times.neighbours += lap.split();

        // 4. Wall velocities (Eq. 10-12) from v^n.
        let v_mirror = boundary.mirror_velocities(&mirror_pairs, nf, &particles.velocity);
        let v_dummy = boundary.dummy_velocities(&v_mirror);
        let mut v_n = particles.velocity.clone();
        v_n[nf..].copy_from_slice(&v_dummy);
        times.walls += lap.split();

        // 4b. Turbulence (k-epsilon): nu_T^n for the predictor, k and eps to n+1.
        // k, eps and nu_T after the step, kept here until the new state is made.
        let mut turbulence_new = None;
        let nu_t = if prm.turbulence == Turbulence::KEpsilon {
            let fresh;
            let (k, eps) = if particles.k.len() != nf || particles.eps.len() != nf {
                // A state without turbulence fields (restored from a laminar one): start afresh.
                fresh = initial_turbulence(&prm, nf);
                (&fresh.0, &fresh.1)
            } else {
                (&particles.k, &particles.eps)
            };
            let update = turbulence::advance(
                &turbulence::Inputs {
                    pairs,
                    mirror_pairs: &mirror_pairs,
                    correction: &snap.correction,
                    velocity: &v_n,
                    position: &particles.position,
                    boundary,
                    n_fluid: nf,
                    nu: prm.nu,
                    volume,
                    eta2,
                    dx: prm.dx,
                    h,
                    dt,
                },
                k,
                eps,
            );
            let (_, _, nu_t) = turbulence_new.insert((update.k, update.eps, update.nu_t));
            Some(&*nu_t)
        } else {
            None
        };
        times.turbulence += lap.split();

        // 5. Predictor (Eq. 5).
        let v_star_fluid = match nu_t {
            Some(nu_t) => predictor::predict_variable(
                pairs,
                &v_n,
                prm.nu,
                nu_t,
                prm.gravity,
                volume,
                eta2,
                dt,
            ),
            None => predictor::predict(
                pairs,
                &v_n,
                prm.nu,
                self.eddy.as_ref(),
                prm.gravity,
                volume,
                eta2,
                dt,
            ),
        };
        // 5b. The log law's wall shear stress on the first layer at no-slip walls.
        let mut v_star_fluid = v_star_fluid;
        if prm.log_law_wall_shear {
            predictor::apply_log_law_wall_shear(
                pairs,
                &particles.position,
                &v_n,
                boundary,
                prm.nu,
                prm.dx,
                dt,
                &mut v_star_fluid,
            );
        }
        // 6. Divergence of v*: the dummies carry the fluid's predicted velocity extended from
        // their mirror points, so the source sees the predicted field itself; the wall condition
        // on the normal velocity enters through the dummy rows (Eq. 19).
        //
        // The source uses the plain kernel divergence, not the corrected one of Eq. 3. The
        // projection removes the divergence only if div(grad p) of the corrector's operators
        // does not exceed the PPE Laplacian: with the correction in the divergence, the gradient
        // and the Laplacian, that ratio grows like 1 / lambda (lambda the smallest eigenvalue of
        // the moment matrix, 0.2-0.5 near the free surface), the velocity correction overshoots
        // there and the divergence error changes sign and grows from step to step. At a surge
        // front this turned the tip into spray by 0.3 s (dam break, dx = 10 mm). Still water is
        // unaffected: its predicted velocity is uniform, whose divergence is zero in both forms.
        let mut v_star = v_star_fluid.clone();
        v_star.extend(v_dummy.iter());
        let v_star_mirror = boundary.mirror_velocities(&mirror_pairs, nf, &v_star);
        v_star[nf..].copy_from_slice(&v_star_mirror);
        //
        // With `divergence_relaxation` alpha < 1 the source keeps only alpha of the divergence
        // v^n carries (measured with the same operator, its dummies extended from their mirror
        // points likewise): `div v* - (1 - alpha) div v^n`.
        let carried = 1.0 - prm.divergence_relaxation;
        let v_old = if carried > 0.0 {
            let mut v_old = particles.velocity.clone();
            let v_old_mirror = boundary.mirror_velocities(&mirror_pairs, nf, &v_old);
            v_old[nf..].copy_from_slice(&v_old_mirror);
            Some(v_old)
        } else {
            None
        };
        let div_v: Vec<Real> = crate::pool::par_range(nf)
            .map(|i| {
                let identity = Matrix::identity();
                let d = operators::divergence(pairs, i, &identity, volume, &v_star, &v_star[i]);
                match &v_old {
                    Some(v) => {
                        d - carried * operators::divergence(pairs, i, &identity, volume, v, &v[i])
                    }
                    None => d,
                }
            })
            .collect();
        times.predictor += lap.split();

        // 7. Edge-point velocities with C_cut (Eq. 14-15).
        let mut v_edge = boundary.edge_velocities(
            &edge_pairs,
            &v_star,
            &snap.free_surface,
            &snap.wall_distance,
            prm.dx,
            prm.c_cut_beta,
            prm.c_cut,
        );
        // 7b. With `edge_velocity_fill`, each edge velocity scaled by its side's fill.
        if prm.edge_velocity_fill > 0.0 {
            let moved;
            let dummy_sum = if boundary.walls.iter().all(|w| w.motion == WallMotion::Fixed) {
                &self.edge_dummy_sum
            } else {
                let edge_dummies = Pairs::build(
                    &boundary.edges,
                    &particles.position,
                    &snap.grid,
                    &self.kernel,
                    |_, j| j >= nf,
                );
                moved = boundary.edge_dummy_sums(&edge_dummies);
                &moved
            };
            let fill = boundary.edge_fill(&edge_pairs, dummy_sum, volume);
            boundary.scale_edge_velocities_by_fill(&mut v_edge, &fill, prm.edge_velocity_fill);
        }
        times.walls += lap.split();
        // 8. Volume error: kernel sum against its reference, the reference rescaled by how much
        // of the kernel the free surface cuts off now compared with when it was taken.
        let volume_error: Vec<Real> = crate::pool::par_range(nf)
            .map(|i| {
                if prm.volume_relaxation == 0.0 || snap.free_surface[i] {
                    return 0.0;
                }
                let cut_now = self.cut.at((snap.surface_distance[i] + 0.5 * prm.dx) / h);
                let cut_ref = self
                    .cut
                    .at((particles.surface_distance_ref[i] + 0.5 * prm.dx) / h);
                let reference = particles.kernel_sum_ref[i] * cut_now / cut_ref;
                (1.0 - snap.kernel_sum[i] / reference)
                    .clamp(-prm.volume_error_limit, prm.volume_error_limit)
            })
            .collect();
        times.predictor += lap.split();

        // 9. PPE (Eq. 16-23): assemble, solve warm-started from p^n.
        let (weights, _) = boundary.mirror_weights(
            &mirror_pairs,
            &particles.position,
            h,
            prm.first_order_mirror,
        );
        times.walls += lap.split();
        // With `clamp_negative_pressure`, p >= 0 is a complementarity condition (water does not
        // sustain tension): a fluid particle whose solved pressure is negative becomes a
        // Dirichlet p = 0 particle, like the free surface, and the system is solved again, up to
        // CAVITATION_PASSES times; what is still negative after that is clamped. Clamping alone,
        // after a single solve, leaves a particle whose neighbours' negative pressures it was
        // balanced against with an unbalanced pressure force.
        // The first pass assembles the system; each later one drops the rows and columns of the
        // particles the pass before found in tension from it (`PpeSystem::pin_to_zero`, the
        // system an assembly with them on the free surface gives, bit for bit).
        //
        // What the assembly does not read goes before it, the step's peak of memory (the system
        // is made beside the lists and fields it reads, with the preconditioner and Krylov
        // vectors of the last solve kept): the velocity fields v^n and v* with their dummy and
        // mirror values, the edge lists, the cell grid, the kernel sums, the wall distances.
        drop((v_mirror, v_n, v_star, v_star_mirror, v_old, edge_pairs));
        drop((
            std::mem::take(&mut snap.grid),
            std::mem::take(&mut snap.kernel_sum),
            std::mem::take(&mut snap.wall_distance),
        ));
        // The free-surface particles' Dirichlet pressure (`Parameters::free_surface_depth`); a
        // particle pinned at zero by a cavitation pass below holds zero.
        let surface_pressure = prm.free_surface_pressure();
        let first = ppe::assemble_into(
            nf,
            &ppe::FluidRowInputs {
                pairs,
                correction: &snap.correction,
                free_surface: &snap.free_surface,
                surface_pressure,
                div_v: &div_v,
                volume_error: &volume_error,
                gamma: prm.volume_relaxation,
                volume,
                eta2,
            },
            &ppe::DummyRowInputs {
                boundary,
                pairs: &mirror_pairs,
                weights: &weights,
                edge_velocity: &v_edge,
            },
            prm.rho,
            dt,
            std::mem::take(&mut self.ppe_storage),
        )
        .map_err(|reason| StepError::Assembly { time, reason })?;
        // What only the assembly read goes before the solve: the mirror lists and weights, the
        // edge velocities, the source terms.
        drop((mirror_pairs, weights, v_edge, div_v, volume_error));
        times.assembly += lap.split();
        let mut system = first;
        let mut warm = particles.pressure.clone();
        let mut iterations = 0;
        let mut pass = 0;
        let mut cavitated_now = vec![false; particles.len()];
        let (system, x, info) = loop {
            let mut x: Vec<Real> = system
                .particle_of
                .iter()
                .map(|&i| warm[i as usize])
                .collect();
            let info = if system.rhs.is_empty() {
                crate::linsolve::SolveInfo::default()
            } else {
                let keys: Vec<u32> = system
                    .particle_of
                    .iter()
                    .map(|&i| particles.id[i as usize])
                    .collect();
                self.linear
                    .solve_keyed(&system.matrix, &system.rhs, &mut x, &keys)
                    .map_err(|source| StepError::Ppe { time, source })?
            };
            times.solve += lap.split();
            iterations += info.iterations;
            let mut cavitated = 0usize;
            if prm.clamp_negative_pressure && pass < CAVITATION_PASSES {
                for (r, &i) in system.particle_of.iter().enumerate() {
                    let i = i as usize;
                    cavitated_now[i] = i < nf && x[r] < 0.0;
                    cavitated += usize::from(cavitated_now[i]);
                    warm[i] = x[r].max(0.0);
                }
            }
            pass += 1;
            if cavitated == 0 {
                break (system, x, info);
            }
            system = system.pin_to_zero(&cavitated_now);
            times.assembly += lap.split();
        };
        let info = crate::linsolve::SolveInfo {
            iterations,
            residual: info.residual,
        };
        let mut p_new = vec![0.0; particles.len()];
        for (p, &s) in p_new.iter_mut().zip(&snap.free_surface) {
            if s {
                *p = surface_pressure;
            }
        }
        for (r, &i) in system.particle_of.iter().enumerate() {
            p_new[i as usize] = if prm.clamp_negative_pressure {
                x[r].max(0.0)
            } else {
                x[r]
            };
        }
        debug_assert!(
            system.row_of.len() == particles.len()
                && system.row_of.iter().filter(|&&r| r != NO_ROW).count() == x.len()
        );
        let ppe_unknowns = x.len();
        drop(x);
        self.ppe_storage = system.into_storage();
        times.assembly += lap.split();
        // The new state, made after the solve: the particles as they were, with the pressure,
        // free surface and turbulence fields the step has found (the stages below move the
        // particles and set their velocities).
        let (k, eps, nu_t) = turbulence_new.unwrap_or_else(|| {
            (
                particles.k.clone(),
                particles.eps.clone(),
                particles.nu_t.clone(),
            )
        });
        let mut particles = Particles {
            n_fluid: nf,
            position: particles.position.clone(),
            velocity: particles.velocity.clone(),
            pressure: p_new,
            id: particles.id.clone(),
            free_surface: std::mem::take(&mut snap.free_surface),
            kernel_sum_ref: particles.kernel_sum_ref.clone(),
            surface_distance_ref: particles.surface_distance_ref.clone(),
            k,
            eps,
            nu_t,
        };
        // The copy of the state is the failed step's guarantee, not the PPE's.
        times.other += lap.split();

        // 10. Corrector (Eq. 7) and positions (Eq. 8).
        let v_new = corrector::correct(
            pairs,
            &snap.correction,
            &v_star_fluid,
            &particles.pressure,
            prm.rho,
            volume,
            dt,
            prm.pressure_gradient,
        );
        let v_old: Vec<Vector> = particles.velocity[..nf].to_vec();
        corrector::advance_positions(&mut particles.position[..nf], &v_new, &v_old, dt);
        particles.velocity[..nf].copy_from_slice(&v_new);
        particles.velocity[nf..].copy_from_slice(&v_dummy);
        // The energy budget of the step's stages ([`StepReport::energy_change_corrector`] on):
        // whole sums where positions change (the corrector, the shifting), and the kinetic
        // energy each velocity-only stage takes from the particles it acts on.
        let mass = prm.rho * volume;
        let energy = |p: &Particles| {
            mechanical_energy(&p.position[..nf], &p.velocity[..nf], prm.gravity, mass)
        };
        let kinetic_change =
            |old: &Vector, new: &Vector| 0.5 * mass * (new.norm_squared() - old.norm_squared());
        let (k_start, u_start) = energy(&self.particles);
        let (k_corrected, u_corrected) = energy(&particles);

        // 10b. Wall guard: a fluid particle closer to a wall than 0.4 dx (a particle at rest sits at
        // dx / 2, so a guard at exactly dx / 2 would act on still water) and still
        // moving into it loses that normal velocity (an inelastic contact), the safeguard that
        // keeps under-resolved thin layers (a surge front one particle thick) out of the wall.
        let mut guarded = 0usize;
        let mut de_guard = 0.0;
        if prm.wall_guard {
            let limit = 0.4 * prm.dx;
            let corrections: Vec<Option<Vector>> = crate::pool::par_range(nf)
                .map(|i| {
                    let (s, d) = boundary.nearest_wall(pairs, i, nf, particles.position[i])?;
                    if s >= limit {
                        return None;
                    }
                    let n = boundary.normal[d];
                    let rel = (particles.velocity[i] - boundary.wall_velocity(d)).dot(&n);
                    let mut v = particles.velocity[i];
                    if rel < 0.0 {
                        v -= n * rel;
                    }
                    (rel < 0.0).then_some(v)
                })
                .collect();
            for (i, c) in corrections.into_iter().enumerate() {
                if let Some(v) = c {
                    de_guard += kinetic_change(&particles.velocity[i], &v);
                    particles.velocity[i] = v;
                    guarded += 1;
                }
            }
        }

        // 10c. Particle collisions (as in MPS, Lee et al. 2011): two fluid particles closer than
        // `collision_distance` spacings that still approach each other lose the approaching part
        // of their relative velocity, shared equally (inelastic). The difference-form pressure
        // gradient of Eq. 3 exerts no force between two particles of equal pressure and pulls a
        // particle of higher pressure towards its nearest neighbours, so nothing else stops a
        // pair from collapsing.
        let mut collided = 0usize;
        let mut de_collisions = 0.0;
        if prm.particle_collisions {
            let limit = prm.collision_distance * prm.dx;
            let vel = &particles.velocity;
            let pos = &particles.position;
            let kicks: Vec<(Vector, bool)> = crate::pool::par_range(nf)
                .map(|i| {
                    let mut dv = Vector::zeros();
                    let mut hit = false;
                    for k in pairs.range(i) {
                        let j = pairs.j[k] as usize;
                        if j >= nf {
                            continue;
                        }
                        let d = pos[i] - pos[j];
                        let r = d.norm();
                        if r >= limit || r <= 0.0 {
                            continue;
                        }
                        let n = d / r;
                        let approach = (vel[i] - vel[j]).dot(&n);
                        if approach < 0.0 {
                            dv -= n * (0.5 * approach);
                            hit = true;
                        }
                    }
                    (dv, hit)
                })
                .collect();
            for (i, (dv, hit)) in kicks.into_iter().enumerate() {
                if hit {
                    let v = particles.velocity[i] + dv;
                    de_collisions += kinetic_change(&particles.velocity[i], &v);
                    particles.velocity[i] = v;
                    collided += 1;
                }
            }
        }

        // 10d. Damping zone (Eq. 27), as a rate: f^(dt / reference_dt) per step.
        let mut de_damping = 0.0;
        if prm.damping_zone_start != prm.damping_zone_end {
            let (a, b) = (prm.damping_zone_start, prm.damping_zone_end);
            let (lo, hi) = (a.min(b), a.max(b));
            let exponent = dt / prm.damping_reference_dt;
            for (r, v) in particles.position[..nf]
                .iter()
                .zip(particles.velocity[..nf].iter_mut())
            {
                if r.x >= lo && r.x <= hi {
                    let damped = *v * damping_factor(r.x, b, prm.damping_alpha, exponent);
                    de_damping += kinetic_change(v, &damped);
                    *v = damped;
                }
            }
        }
        times.corrector += lap.split();

        // 11. Shifting (Eq. 9), tangential only at and just below the free surface; the velocity
        // is carried along only with `shift_velocity_correction`.
        if prm.shift_coefficient > 0.0 || prm.shift_velocity_coefficient > 0.0 {
            let near: Vec<bool> = snap
                .surface_distance
                .iter()
                .map(|d| d.is_finite())
                .collect();
            let dr = shifting::shifts(
                pairs,
                &particles.position,
                &self.kernel,
                &near,
                prm.shift_coefficient,
                prm.shift_velocity_coefficient,
                &particles.velocity,
                dt,
                prm.shift_max_fraction * prm.dx,
                volume,
                prm.shift_pairing_coefficient,
                prm.dx,
            );
            let grad_v: Option<Vec<Matrix>> = prm.shift_velocity_correction.then(|| {
                crate::pool::par_range(nf)
                    .map(|i| {
                        operators::gradient_vector(
                            pairs,
                            i,
                            &snap.correction[i],
                            volume,
                            &particles.velocity,
                            &particles.velocity[i],
                        )
                    })
                    .collect()
            });
            let (pos, vel) = (&mut particles.position[..nf], &mut particles.velocity[..nf]);
            shifting::apply(pos, vel, grad_v.as_deref(), &dr);
        }

        let (k_shifted, u_shifted) = energy(&particles);
        times.shifting += lap.split();

        // 12. Moving walls.
        boundary.move_walls(&mut particles.position[nf..], dt);

        // Checks: finite values, particles inside the domain.
        let mut escaped: Vec<usize> = Vec::new();
        for i in 0..nf {
            let (r, v) = (particles.position[i], particles.velocity[i]);
            let id = particles.id[i];
            if !(v.x.is_finite() && v.y.is_finite()) {
                return Err(StepError::NonFinite {
                    what: "velocity",
                    id,
                    time,
                });
            }
            if !(r.x.is_finite() && r.y.is_finite()) {
                return Err(StepError::NonFinite {
                    what: "position",
                    id,
                    time,
                });
            }
            if !particles.pressure[i].is_finite() {
                return Err(StepError::NonFinite {
                    what: "pressure",
                    id,
                    time,
                });
            }
            if let (Some(k), Some(e)) = (particles.k.get(i), particles.eps.get(i)) {
                if !(k.is_finite() && e.is_finite()) {
                    return Err(StepError::NonFinite {
                        what: "turbulence (k or eps)",
                        id,
                        time,
                    });
                }
            }
            let (lo, hi) = self.domain;
            if r.x < lo.x || r.y < lo.y || r.x > hi.x || r.y > hi.y {
                if prm.remove_escaped_fluid {
                    escaped.push(i);
                    continue;
                }
                return Err(StepError::LeftDomain {
                    id,
                    x: r.x,
                    y: r.y,
                    time,
                });
            }
        }
        // A wall driven out of the domain by its prescribed motion would carry its dummies beyond
        // the neighbour grid's reach (and its cell indices past any integer): refused in the same
        // way. The comparison also catches non-finite positions.
        let (lo, hi) = self.domain;
        for i in nf..particles.len() {
            let r = particles.position[i];
            if !(r.x >= lo.x && r.y >= lo.y && r.x <= hi.x && r.y <= hi.y) {
                return Err(StepError::LeftDomain {
                    id: particles.id[i],
                    x: r.x,
                    y: r.y,
                    time,
                });
            }
        }
        // The maxima that choose the next step, over the particles that stay (`escaped` is
        // sorted, and empty unless `remove_escaped_fluid` removed some).
        let stays = |i: &usize| escaped.binary_search(i).is_err();
        let v_max = (0..nf)
            .filter(stays)
            .map(|i| particles.velocity[i].norm())
            .fold(0.0, Real::max);
        let a_max = (0..nf)
            .filter(stays)
            .map(|i| ((v_new[i] - v_old[i]) / dt).norm())
            .fold(0.0, Real::max);
        if !escaped.is_empty() {
            let keep: Vec<usize> = (0..nf).filter(stays).collect();
            particles.retain_fluid(&keep);
        }
        let nf = particles.n_fluid;
        let (kinetic_energy, potential_energy) = if escaped.is_empty() {
            (k_shifted, u_shifted)
        } else {
            mechanical_energy(
                &particles.position[..nf],
                &particles.velocity[..nf],
                prm.gravity,
                mass,
            )
        };
        // The velocity-only stages, in turn, between the corrector's energy and the shifting's.
        let e_corrected = k_corrected + u_corrected;
        let e_damped = e_corrected + de_guard + de_collisions + de_damping;
        let e_shifted = k_shifted + u_shifted;
        let report = StepReport {
            time: time + dt,
            dt,
            ppe_iterations: info.iterations,
            ppe_residual: info.residual,
            ppe_unknowns,
            n_fluid: nf,
            n_free_surface: particles.free_surface.iter().filter(|&&f| f).count(),
            n_active_dummies: boundary.active.iter().filter(|&&a| a).count(),
            max_speed: v_max,
            n_wall_guarded: guarded,
            n_collisions: collided,
            n_removed: escaped.len(),
            kinetic_energy,
            potential_energy,
            energy_change_corrector: e_corrected - (k_start + u_start),
            energy_change_wall_guard: de_guard,
            energy_change_collisions: de_collisions,
            energy_change_damping: de_damping,
            energy_change_shifting: e_shifted - e_damped,
            energy_change_removed: kinetic_energy + potential_energy - e_shifted,
        };
        times.other += lap.split();
        Ok((particles, report, v_max, a_max))
    }
}

/// Velocity factor of the damping zone over one step: `f^exponent`, `f = 1 - exp(-alpha |x -
/// end|)` (paper Eq. 27), `exponent = dt / reference_dt`. `f^a f^b = f^(a+b)`: two half steps
/// damp exactly as one whole step.
pub fn damping_factor(x: Real, end: Real, alpha: Real, exponent: Real) -> Real {
    let f = 1.0 - (-alpha * (x - end).abs()).exp();
    f.clamp(0.0, 1.0).powf(exponent)
}
