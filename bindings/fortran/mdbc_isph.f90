!> Fortran interface to mdbc_isph, an incompressible SPH solver with mDBC walls.
!>
!> Two layers: private bind(c) interfaces to the C functions of include/mdbc_isph.h, and the
!> public derived types mdbc_geometry and mdbc_solver whose type-bound procedures call them.
!> Point arrays are points(2, n): column k holds x and y of point k, which is the interleaved
!> x0, y0, x1, y1, ... layout of the C interface.
!> Every procedure that can fail takes optional stat and errmsg arguments: with stat present,
!> the status (MDBC_STATUS_OK = 0 on success) is returned in it and errmsg receives the
!> library's message; with stat absent, a failure stops the program with that message.
!> A handle must not be copied by assignment; it is freed by destroy or by finalization.
module mdbc_isph
  use, intrinsic :: iso_c_binding, only: c_ptr, c_null_ptr, c_associated, c_loc, c_sizeof, &
    c_double, c_int32_t, c_int64_t, c_size_t, c_char, c_null_char, c_f_pointer
  use, intrinsic :: iso_fortran_env, only: error_unit
  implicit none
  private

  public :: mdbc_params_t, mdbc_step_report_t, mdbc_geometry, mdbc_solver, mdbc_hdf5
  public :: mdbc_default_params, mdbc_version, mdbc_status_name, mdbc_last_error
  public :: mdbc_map_large_allocations
  public :: mdbc_piston_t, mdbc_piston_init, mdbc_piston_motion

  !> Status codes (the numbers of MdbcStatus in the C header).
  integer(c_int32_t), parameter, public :: MDBC_STATUS_OK = 0
  integer(c_int32_t), parameter, public :: MDBC_STATUS_NULL_POINTER = 1
  integer(c_int32_t), parameter, public :: MDBC_STATUS_INVALID_ARGUMENT = 2
  integer(c_int32_t), parameter, public :: MDBC_STATUS_BUFFER_TOO_SMALL = 3
  integer(c_int32_t), parameter, public :: MDBC_STATUS_GEOMETRY_ERROR = 4
  integer(c_int32_t), parameter, public :: MDBC_STATUS_PPE_NOT_CONVERGED = 5
  integer(c_int32_t), parameter, public :: MDBC_STATUS_NON_FINITE = 6
  integer(c_int32_t), parameter, public :: MDBC_STATUS_LEFT_DOMAIN = 7
  integer(c_int32_t), parameter, public :: MDBC_STATUS_PANIC = 8
  integer(c_int32_t), parameter, public :: MDBC_STATUS_INVALID_PARAMETER = 9
  integer(c_int32_t), parameter, public :: MDBC_STATUS_NO_FLUID = 10
  integer(c_int32_t), parameter, public :: MDBC_STATUS_PPE_ASSEMBLY = 11
  integer(c_int32_t), parameter, public :: MDBC_STATUS_UNKNOWN_WALL = 12
  integer(c_int32_t), parameter, public :: MDBC_STATUS_WALL_NOT_MOVABLE = 13
  integer(c_int32_t), parameter, public :: MDBC_STATUS_DRY = 14
  integer(c_int32_t), parameter, public :: MDBC_STATUS_IO_ERROR = 15
  integer(c_int32_t), parameter, public :: MDBC_STATUS_NO_GEOMETRY = 16
  integer(c_int32_t), parameter, public :: MDBC_STATUS_GEOMETRY_ALREADY_SET = 17
  integer(c_int32_t), parameter, public :: MDBC_STATUS_NOT_BUILT = 18
  integer(c_int32_t), parameter, public :: MDBC_STATUS_BAD_CHECKPOINT = 19
  integer(c_int32_t), parameter, public :: MDBC_STATUS_CHECKPOINT_MISMATCH = 20

  !> Arguments of add_wall and fields of mdbc_params_t.
  integer(c_int32_t), parameter, public :: MDBC_FLUID_SIDE_LEFT = 0
  integer(c_int32_t), parameter, public :: MDBC_FLUID_SIDE_RIGHT = 1
  integer(c_int32_t), parameter, public :: MDBC_WALL_CONDITION_NO_SLIP = 0
  integer(c_int32_t), parameter, public :: MDBC_WALL_CONDITION_FREE_SLIP = 1
  integer(c_int32_t), parameter, public :: MDBC_WALL_MOTION_FIXED = 0
  integer(c_int32_t), parameter, public :: MDBC_WALL_MOTION_PRESCRIBED = 1
  integer(c_int32_t), parameter, public :: MDBC_TIME_STEPPING_ADAPTIVE = 0
  integer(c_int32_t), parameter, public :: MDBC_TIME_STEPPING_FIXED = 1
  integer(c_int32_t), parameter, public :: MDBC_PRECONDITIONER_JACOBI = 0
  integer(c_int32_t), parameter, public :: MDBC_PRECONDITIONER_ILU0 = 1
  integer(c_int32_t), parameter, public :: MDBC_PRECONDITIONER_AMG = 2
  integer(c_int32_t), parameter, public :: MDBC_TURBULENCE_LAMINAR = 0
  integer(c_int32_t), parameter, public :: MDBC_TURBULENCE_K_EPSILON = 1
  integer(c_int32_t), parameter, public :: MDBC_PRESSURE_GRADIENT_CORRECTED = 0
  integer(c_int32_t), parameter, public :: MDBC_PRESSURE_GRADIENT_SYMMETRIC = 1

  !> Every tunable of the solver (MdbcParams; the header documents each field and its default).
  !> Get the defaults from mdbc_default_params(), then change fields.
  type, bind(c) :: mdbc_params_t
    real(c_double) :: dx
    real(c_double) :: h_over_dx
    integer(c_int32_t) :: n_layers
    real(c_double) :: rho
    real(c_double) :: nu
    real(c_double) :: gravity_x
    real(c_double) :: gravity_y
    integer(c_int32_t) :: time_stepping
    real(c_double) :: fixed_dt
    real(c_double) :: cfl
    real(c_double) :: dt_max
    real(c_double) :: free_surface_threshold
    real(c_double) :: shift_coefficient
    real(c_double) :: shift_max_fraction
    real(c_double) :: c_cut_beta
    integer(c_int32_t) :: c_cut
    integer(c_int32_t) :: c_van
    integer(c_int32_t) :: first_order_mirror
    integer(c_int32_t) :: mirror_includes_dummies
    real(c_double) :: volume_relaxation
    real(c_double) :: ppe_tolerance
    integer(c_int32_t) :: ppe_max_iterations
    integer(c_int32_t) :: ppe_preconditioner
    integer(c_int32_t) :: reorder_interval
    real(c_double) :: correction_min_eigenvalue
    integer(c_int32_t) :: wall_guard
    real(c_double) :: volume_error_limit
    integer(c_int32_t) :: clamp_negative_pressure
    real(c_double) :: shift_velocity_coefficient
    integer(c_int32_t) :: particle_collisions
    real(c_double) :: correction_eigenvalue_floor
    real(c_double) :: collision_distance
    real(c_double) :: damping_zone_start
    real(c_double) :: damping_zone_end
    real(c_double) :: damping_alpha
    real(c_double) :: damping_reference_dt
    integer(c_int32_t) :: remove_escaped_fluid
    integer(c_int32_t) :: turbulence
    real(c_double) :: turbulence_k0
    real(c_double) :: turbulence_eps0
    integer(c_int32_t) :: ppe_amg_reuse
    real(c_double) :: divergence_relaxation
    real(c_double) :: free_surface_interior_eigenvalue
    integer(c_int32_t) :: ppe_ilu_blocks
    integer(c_int32_t) :: shift_velocity_correction
    real(c_double) :: edge_velocity_fill
    integer(c_int32_t) :: log_law_wall_shear
    integer(c_int32_t) :: free_surface_connected
    real(c_double) :: free_surface_depth
    real(c_double) :: shift_pairing_coefficient
    integer(c_int32_t) :: pressure_gradient
  end type mdbc_params_t

  !> What one step did (MdbcStepReport).
  type, bind(c) :: mdbc_step_report_t
    real(c_double) :: time
    real(c_double) :: dt
    integer(c_int64_t) :: ppe_iterations
    real(c_double) :: ppe_residual
    integer(c_int64_t) :: ppe_unknowns
    integer(c_int64_t) :: n_fluid
    integer(c_int64_t) :: n_free_surface
    integer(c_int64_t) :: n_active_dummies
    real(c_double) :: max_speed
    integer(c_int64_t) :: n_wall_guarded
    integer(c_int64_t) :: n_collisions
    integer(c_int64_t) :: n_removed
    real(c_double) :: kinetic_energy
    real(c_double) :: potential_energy
    real(c_double) :: energy_change_corrector
    real(c_double) :: energy_change_wall_guard
    real(c_double) :: energy_change_collisions
    real(c_double) :: energy_change_damping
    real(c_double) :: energy_change_shifting
    real(c_double) :: energy_change_removed
  end type mdbc_step_report_t

  !> A piston wave maker for regular waves (MdbcPiston), filled by mdbc_piston_init.
  type, bind(c) :: mdbc_piston_t
    real(c_double) :: height
    real(c_double) :: depth
    real(c_double) :: wave_number
    real(c_double) :: omega
    real(c_double) :: stroke
    real(c_double) :: ramp
    real(c_double) :: second_order
  end type mdbc_piston_t

  !> A geometry under construction: walls, fluid regions, explicit particles.
  type :: mdbc_geometry
    private
    type(c_ptr) :: ptr = c_null_ptr
  contains
    procedure :: create => geometry_create
    procedure :: add_wall => geometry_add_wall
    procedure :: add_fluid_rectangle => geometry_add_fluid_rectangle
    procedure :: add_fluid_polygon => geometry_add_fluid_polygon
    procedure :: add_fluid_particles => geometry_add_fluid_particles
    procedure :: add_dummy_particles => geometry_add_dummy_particles
    procedure :: destroy => geometry_destroy
    final :: geometry_final
  end type mdbc_geometry

  !> A solver built from parameters and a geometry (given to create, or later to set_geometry).
  type :: mdbc_solver
    private
    type(c_ptr) :: ptr = c_null_ptr
  contains
    procedure :: create => solver_create
    procedure :: set_geometry => solver_set_geometry
    procedure :: step => solver_step
    procedure :: step_with => solver_step_with
    procedure :: advance_to => solver_advance_to
    procedure :: time => solver_time
    procedure :: steps => solver_steps
    procedure :: particle_counts => solver_particle_counts
    procedure :: get_fields => solver_get_fields
    procedure :: pressure_at => solver_pressure_at
    procedure :: pressures_at => solver_pressures_at
    procedure :: surface_elevation => solver_surface_elevation
    procedure :: set_wall_velocity => solver_set_wall_velocity
    procedure :: wall_force => solver_wall_force
    procedure :: write_vtk => solver_write_vtk
    procedure :: write_checkpoint => solver_write_checkpoint
    procedure :: read_checkpoint => solver_read_checkpoint
    procedure :: set_linear_solver => solver_set_linear_solver
    procedure :: set_threads => solver_set_threads
    procedure :: threads => solver_threads
    procedure :: destroy => solver_destroy
    final :: solver_final
  end type mdbc_solver

  !> An HDF5 output file (VTKHDF, docs/hdf5-layout.md) being written: frames of a solver and
  !> rows of probe values. MDBC_STATUS_NOT_BUILT from create in a library built without the
  !> hdf5 feature.
  type :: mdbc_hdf5
    private
    type(c_ptr) :: ptr = c_null_ptr
  contains
    procedure :: create => hdf5_create
    procedure :: write_frame => hdf5_write_frame
    procedure :: append_probes => hdf5_append_probes
    procedure :: close => hdf5_close
    final :: hdf5_final
  end type mdbc_hdf5

  interface
    integer(c_int32_t) function c_version(major, minor, patch) bind(c, name="mdbc_version")
      import :: c_int32_t
      integer(c_int32_t), intent(out) :: major, minor, patch
    end function c_version

    type(c_ptr) function c_version_string() bind(c, name="mdbc_version_string")
      import :: c_ptr
    end function c_version_string

    type(c_ptr) function c_status_name(status) bind(c, name="mdbc_status_name")
      import :: c_ptr, c_int32_t
      integer(c_int32_t), value, intent(in) :: status
    end function c_status_name

    integer(c_int32_t) function c_last_error_message(buf, capacity, len) &
        bind(c, name="mdbc_last_error_message")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: buf
      integer(c_size_t), value, intent(in) :: capacity
      integer(c_size_t), intent(out) :: len
    end function c_last_error_message

    pure integer(c_size_t) function c_params_size() bind(c, name="mdbc_params_size")
      import :: c_size_t
    end function c_params_size

    integer(c_int32_t) function c_map_large_allocations() &
        bind(c, name="mdbc_map_large_allocations")
      import :: c_int32_t
    end function c_map_large_allocations

    pure integer(c_size_t) function c_step_report_size() bind(c, name="mdbc_step_report_size")
      import :: c_size_t
    end function c_step_report_size

    integer(c_int32_t) function c_params_init(params) bind(c, name="mdbc_params_init")
      import :: c_int32_t, mdbc_params_t
      type(mdbc_params_t), intent(out) :: params
    end function c_params_init

    integer(c_int32_t) function c_geometry_new(geometry) bind(c, name="mdbc_geometry_new")
      import :: c_ptr, c_int32_t
      type(c_ptr), intent(out) :: geometry
    end function c_geometry_new

    subroutine c_geometry_free(geometry) bind(c, name="mdbc_geometry_free")
      import :: c_ptr
      type(c_ptr), value, intent(in) :: geometry
    end subroutine c_geometry_free

    integer(c_int32_t) function c_geometry_add_wall(geometry, points_xy, n_points, closed, &
        fluid_side, condition, motion, id) bind(c, name="mdbc_geometry_add_wall")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: geometry
      real(c_double), intent(in) :: points_xy(*)
      integer(c_size_t), value, intent(in) :: n_points
      integer(c_int32_t), value, intent(in) :: closed, fluid_side, condition, motion, id
    end function c_geometry_add_wall

    integer(c_int32_t) function c_geometry_add_fluid_rectangle(geometry, x_min, y_min, &
        x_max, y_max) bind(c, name="mdbc_geometry_add_fluid_rectangle")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: geometry
      real(c_double), value, intent(in) :: x_min, y_min, x_max, y_max
    end function c_geometry_add_fluid_rectangle

    integer(c_int32_t) function c_geometry_add_fluid_polygon(geometry, points_xy, n_points) &
        bind(c, name="mdbc_geometry_add_fluid_polygon")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: geometry
      real(c_double), intent(in) :: points_xy(*)
      integer(c_size_t), value, intent(in) :: n_points
    end function c_geometry_add_fluid_polygon

    integer(c_int32_t) function c_geometry_add_fluid_particles(geometry, positions_xy, n) &
        bind(c, name="mdbc_geometry_add_fluid_particles")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: geometry
      real(c_double), intent(in) :: positions_xy(*)
      integer(c_size_t), value, intent(in) :: n
    end function c_geometry_add_fluid_particles

    integer(c_int32_t) function c_geometry_add_dummy_particles(geometry, positions_xy, &
        normals_xy, distances, n, wall_id) bind(c, name="mdbc_geometry_add_dummy_particles")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: geometry
      real(c_double), intent(in) :: positions_xy(*), normals_xy(*), distances(*)
      integer(c_size_t), value, intent(in) :: n
      integer(c_int32_t), value, intent(in) :: wall_id
    end function c_geometry_add_dummy_particles

    integer(c_int32_t) function c_geometry_last_error(geometry, buf, capacity, len) &
        bind(c, name="mdbc_geometry_last_error")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: geometry, buf
      integer(c_size_t), value, intent(in) :: capacity
      integer(c_size_t), intent(out) :: len
    end function c_geometry_last_error

    integer(c_int32_t) function c_solver_new(params, geometry, solver) &
        bind(c, name="mdbc_solver_new")
      import :: c_ptr, c_int32_t, mdbc_params_t
      type(mdbc_params_t), intent(in) :: params
      type(c_ptr), value, intent(in) :: geometry
      type(c_ptr), intent(out) :: solver
    end function c_solver_new

    integer(c_int32_t) function c_solver_create(params, solver) &
        bind(c, name="mdbc_solver_create")
      import :: c_ptr, c_int32_t, mdbc_params_t
      type(mdbc_params_t), intent(in) :: params
      type(c_ptr), intent(out) :: solver
    end function c_solver_create

    integer(c_int32_t) function c_solver_set_geometry(solver, geometry) &
        bind(c, name="mdbc_solver_set_geometry")
      import :: c_ptr, c_int32_t
      type(c_ptr), value, intent(in) :: solver, geometry
    end function c_solver_set_geometry

    subroutine c_solver_free(solver) bind(c, name="mdbc_solver_free")
      import :: c_ptr
      type(c_ptr), value, intent(in) :: solver
    end subroutine c_solver_free

    integer(c_int32_t) function c_solver_last_error(solver, buf, capacity, len) &
        bind(c, name="mdbc_solver_last_error")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: solver, buf
      integer(c_size_t), value, intent(in) :: capacity
      integer(c_size_t), intent(out) :: len
    end function c_solver_last_error

    integer(c_int32_t) function c_solver_step(solver, report) bind(c, name="mdbc_solver_step")
      import :: c_ptr, c_int32_t, mdbc_step_report_t
      type(c_ptr), value, intent(in) :: solver
      type(mdbc_step_report_t), intent(out) :: report
    end function c_solver_step

    integer(c_int32_t) function c_solver_step_with(solver, dt, report) &
        bind(c, name="mdbc_solver_step_with")
      import :: c_ptr, c_int32_t, c_double, mdbc_step_report_t
      type(c_ptr), value, intent(in) :: solver
      real(c_double), value, intent(in) :: dt
      type(mdbc_step_report_t), intent(out) :: report
    end function c_solver_step_with

    integer(c_int32_t) function c_solver_advance_to(solver, t_end, report, steps) &
        bind(c, name="mdbc_solver_advance_to")
      import :: c_ptr, c_int32_t, c_int64_t, c_double, mdbc_step_report_t
      type(c_ptr), value, intent(in) :: solver
      real(c_double), value, intent(in) :: t_end
      type(mdbc_step_report_t), intent(out) :: report
      integer(c_int64_t), intent(out) :: steps
    end function c_solver_advance_to

    integer(c_int32_t) function c_solver_time(solver, time) bind(c, name="mdbc_solver_time")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: solver
      real(c_double), intent(out) :: time
    end function c_solver_time

    integer(c_int32_t) function c_solver_steps(solver, steps) bind(c, name="mdbc_solver_steps")
      import :: c_ptr, c_int32_t, c_int64_t
      type(c_ptr), value, intent(in) :: solver
      integer(c_int64_t), intent(out) :: steps
    end function c_solver_steps

    integer(c_int32_t) function c_solver_particle_counts(solver, n_fluid, n_dummy) &
        bind(c, name="mdbc_solver_particle_counts")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: solver
      integer(c_size_t), intent(out) :: n_fluid, n_dummy
    end function c_solver_particle_counts

    integer(c_int32_t) function c_solver_get_fields(solver, positions_xy, velocities_xy, &
        pressure, kind, free_surface, capacity, n) bind(c, name="mdbc_solver_get_fields")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: solver
      real(c_double), intent(inout) :: positions_xy(*), velocities_xy(*), pressure(*)
      integer(c_int32_t), intent(inout) :: kind(*), free_surface(*)
      integer(c_size_t), value, intent(in) :: capacity
      integer(c_size_t), intent(out) :: n
    end function c_solver_get_fields

    integer(c_int32_t) function c_solver_pressure_at(solver, x, y, pressure) &
        bind(c, name="mdbc_solver_pressure_at")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: solver
      real(c_double), value, intent(in) :: x, y
      real(c_double), intent(out) :: pressure
    end function c_solver_pressure_at

    integer(c_int32_t) function c_solver_pressures_at(solver, points_xy, n, pressures) &
        bind(c, name="mdbc_solver_pressures_at")
      import :: c_ptr, c_int32_t, c_size_t, c_double
      type(c_ptr), value, intent(in) :: solver
      real(c_double), intent(in) :: points_xy(*)
      integer(c_size_t), value, intent(in) :: n
      real(c_double), intent(inout) :: pressures(*)
    end function c_solver_pressures_at

    integer(c_int32_t) function c_solver_surface_elevation(solver, x, elevation) &
        bind(c, name="mdbc_solver_surface_elevation")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: solver
      real(c_double), value, intent(in) :: x
      real(c_double), intent(out) :: elevation
    end function c_solver_surface_elevation

    integer(c_int32_t) function c_solver_set_wall_velocity(solver, wall_id, vx, vy) &
        bind(c, name="mdbc_solver_set_wall_velocity")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: solver
      integer(c_int32_t), value, intent(in) :: wall_id
      real(c_double), value, intent(in) :: vx, vy
    end function c_solver_set_wall_velocity

    integer(c_int32_t) function c_solver_wall_force(solver, wall_id, fx, fy) &
        bind(c, name="mdbc_solver_wall_force")
      import :: c_ptr, c_int32_t, c_double
      type(c_ptr), value, intent(in) :: solver
      integer(c_int32_t), value, intent(in) :: wall_id
      real(c_double), intent(out) :: fx, fy
    end function c_solver_wall_force

    integer(c_int32_t) function c_solver_write_vtk(solver, path) &
        bind(c, name="mdbc_solver_write_vtk")
      import :: c_ptr, c_int32_t, c_char
      type(c_ptr), value, intent(in) :: solver
      character(kind=c_char), intent(in) :: path(*)
    end function c_solver_write_vtk

    integer(c_int32_t) function c_solver_write_checkpoint(solver, path) &
        bind(c, name="mdbc_solver_write_checkpoint")
      import :: c_ptr, c_int32_t, c_char
      type(c_ptr), value, intent(in) :: solver
      character(kind=c_char), intent(in) :: path(*)
    end function c_solver_write_checkpoint

    integer(c_int32_t) function c_solver_read_checkpoint(solver, path) &
        bind(c, name="mdbc_solver_read_checkpoint")
      import :: c_ptr, c_int32_t, c_char
      type(c_ptr), value, intent(in) :: solver
      character(kind=c_char), intent(in) :: path(*)
    end function c_solver_read_checkpoint

    integer(c_int32_t) function c_solver_set_threads(solver, n) &
        bind(c, name="mdbc_solver_set_threads")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: solver
      integer(c_size_t), value, intent(in) :: n
    end function c_solver_set_threads

    integer(c_int32_t) function c_solver_threads(solver, n) bind(c, name="mdbc_solver_threads")
      import :: c_ptr, c_int32_t, c_size_t
      type(c_ptr), value, intent(in) :: solver
      integer(c_size_t), intent(out) :: n
    end function c_solver_threads

    integer(c_int32_t) function c_hdf5_create(solver, path, probe_names, n_probes, out) &
        bind(c, name="mdbc_hdf5_create")
      import :: c_ptr, c_int32_t, c_char, c_size_t
      type(c_ptr), value, intent(in) :: solver
      character(kind=c_char), intent(in) :: path(*)
      type(c_ptr), intent(in) :: probe_names(*)
      integer(c_size_t), value, intent(in) :: n_probes
      type(c_ptr), intent(out) :: out
    end function c_hdf5_create

    integer(c_int32_t) function c_hdf5_write_frame(file, solver) &
        bind(c, name="mdbc_hdf5_write_frame")
      import :: c_ptr, c_int32_t
      type(c_ptr), value, intent(in) :: file, solver
    end function c_hdf5_write_frame

    integer(c_int32_t) function c_hdf5_append_probes(file, t, values, n_values) &
        bind(c, name="mdbc_hdf5_append_probes")
      import :: c_ptr, c_int32_t, c_double, c_size_t
      type(c_ptr), value, intent(in) :: file
      real(c_double), value, intent(in) :: t
      real(c_double), intent(in) :: values(*)
      integer(c_size_t), value, intent(in) :: n_values
    end function c_hdf5_append_probes

    integer(c_int32_t) function c_hdf5_close(file) bind(c, name="mdbc_hdf5_close")
      import :: c_ptr, c_int32_t
      type(c_ptr), value, intent(in) :: file
    end function c_hdf5_close

    integer(c_int32_t) function c_solver_set_linear_solver(solver, name, options) &
        bind(c, name="mdbc_solver_set_linear_solver")
      import :: c_ptr, c_int32_t, c_char
      type(c_ptr), value, intent(in) :: solver
      character(kind=c_char), intent(in) :: name(*), options(*)
    end function c_solver_set_linear_solver

    integer(c_int32_t) function c_piston_init(height, period, depth, ramp, order, gravity, &
        piston) bind(c, name="mdbc_piston_init")
      import :: c_int32_t, c_double, mdbc_piston_t
      real(c_double), value, intent(in) :: height, period, depth, ramp
      integer(c_int32_t), value, intent(in) :: order
      real(c_double), value, intent(in) :: gravity
      type(mdbc_piston_t), intent(inout) :: piston
    end function c_piston_init

    integer(c_int32_t) function c_piston_motion(piston, t, displacement, velocity) &
        bind(c, name="mdbc_piston_motion")
      import :: c_int32_t, c_double, mdbc_piston_t
      type(mdbc_piston_t), intent(in) :: piston
      real(c_double), value, intent(in) :: t
      real(c_double), intent(out) :: displacement, velocity
    end function c_piston_motion

    integer(c_size_t) function c_strlen(s) bind(c, name="strlen")
      import :: c_ptr, c_size_t
      type(c_ptr), value, intent(in) :: s
    end function c_strlen
  end interface

contains

  !> Copies a NUL-terminated C string that the library owns into a Fortran string.
  function c_f_string(p) result(s)
    type(c_ptr), intent(in) :: p
    character(len=:), allocatable :: s
    character(kind=c_char), pointer :: chars(:)
    integer :: n, i
    if (.not. c_associated(p)) then
      s = ''
      return
    end if
    n = int(c_strlen(p))
    call c_f_pointer(p, chars, [n])
    allocate (character(len=n) :: s)
    do i = 1, n
      s(i:i) = chars(i)
    end do
  end function c_f_string

  !> The message of the most recent failed call on this thread (empty when none failed).
  function mdbc_last_error() result(msg)
    character(len=:), allocatable :: msg
    character(kind=c_char), allocatable, target :: buf(:)
    integer(c_size_t) :: n, again
    integer(c_int32_t) :: status
    integer :: i
    status = c_last_error_message(c_null_ptr, 0_c_size_t, n)
    allocate (buf(n + 1))
    status = c_last_error_message(c_loc(buf), n + 1, again)
    allocate (character(len=int(min(n, again))) :: msg)
    do i = 1, len(msg)
      msg(i:i) = buf(i)
    end do
  end function mdbc_last_error

  !> The name of a status code, such as 'MDBC_STATUS_OK'.
  function mdbc_status_name(status) result(name)
    integer(c_int32_t), intent(in) :: status
    character(len=:), allocatable :: name
    name = c_f_string(c_status_name(status))
  end function mdbc_status_name

  !> The library's version as major, minor, patch and string.
  subroutine mdbc_version(major, minor, patch, text)
    integer, intent(out) :: major, minor, patch
    character(len=:), allocatable, intent(out), optional :: text
    integer(c_int32_t) :: a, b, c, status
    status = c_version(a, b, c)
    major = int(a)
    minor = int(b)
    patch = int(c)
    if (present(text)) text = c_f_string(c_version_string())
  end subroutine mdbc_version

  !> Asks the C library's allocator (glibc) to map every block of 1 MiB or more on its own, so
  !> that the solver's large arrays go back to the system when a step frees them; process-wide,
  !> call once at start-up. True when the setting was made.
  logical function mdbc_map_large_allocations()
    mdbc_map_large_allocations = c_map_large_allocations() == 1
  end function mdbc_map_large_allocations

  !> A piston wave maker for regular waves of height height (m) and period period (s) in water
  !> depth m deep, ramped up over ramp s; order 1 is linear generation (the paper's), 2 adds
  !> Madsen's second-order motion; gravity in m/s^2 (9.81 if absent). The motion of a case
  !> file's piston with these values.
  subroutine mdbc_piston_init(piston, height, period, depth, ramp, order, gravity, stat, errmsg)
    type(mdbc_piston_t), intent(inout) :: piston
    real(c_double), intent(in) :: height, period, depth, ramp
    integer, intent(in) :: order
    real(c_double), intent(in), optional :: gravity
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    real(c_double) :: g
    g = 9.81_c_double
    if (present(gravity)) g = gravity
    call report(c_piston_init(height, period, depth, ramp, int(order, c_int32_t), g, piston), &
      'piston_init', stat, errmsg)
  end subroutine mdbc_piston_init

  !> The paddle's displacement from its rest position (m) and velocity (m/s) at time t (s).
  subroutine mdbc_piston_motion(piston, t, displacement, velocity, stat, errmsg)
    type(mdbc_piston_t), intent(in) :: piston
    real(c_double), intent(in) :: t
    real(c_double), intent(out) :: displacement, velocity
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_piston_motion(piston, t, displacement, velocity), 'piston_motion', stat, &
      errmsg)
  end subroutine mdbc_piston_motion

  !> Reports the status of a library call: into stat and errmsg (with the library's message)
  !> when stat is present, else stops on a failure.
  subroutine report(status, what, stat, errmsg)
    integer(c_int32_t), intent(in) :: status
    character(len=*), intent(in) :: what
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (status == MDBC_STATUS_OK) then
      call deliver(status, '', stat, errmsg)
    else
      call deliver(status, what//': '//mdbc_status_name(status)//': '//mdbc_last_error(), &
        stat, errmsg)
    end if
  end subroutine report

  !> Reports a failure found in this module, with its own message.
  subroutine fail(status, msg, stat, errmsg)
    integer(c_int32_t), intent(in) :: status
    character(len=*), intent(in) :: msg
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call deliver(status, msg//': '//mdbc_status_name(status), stat, errmsg)
  end subroutine fail

  subroutine deliver(status, msg, stat, errmsg)
    integer(c_int32_t), intent(in) :: status
    character(len=*), intent(in) :: msg
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (present(errmsg)) errmsg = msg
    if (present(stat)) then
      stat = int(status)
    else if (status /= MDBC_STATUS_OK) then
      write (error_unit, '(a)') msg
      error stop 1
    end if
  end subroutine deliver

  !> The documented defaults of every parameter.
  function mdbc_default_params() result(params)
    type(mdbc_params_t) :: params
    integer(c_int32_t) :: status
    status = c_params_init(params)
    if (status /= MDBC_STATUS_OK) then
      write (error_unit, '(a)') 'mdbc_params_init: '//mdbc_last_error()
      error stop 1
    end if
  end function mdbc_default_params

  !> Creates an empty geometry (freeing one held before).
  subroutine geometry_create(self, stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call self%destroy()
    call report(c_geometry_new(self%ptr), 'mdbc_geometry_new', stat, errmsg)
  end subroutine geometry_create

  !> Adds a wall: points(2, n) in m, closed, fluid side, condition and motion constants, id.
  subroutine geometry_add_wall(self, points, closed, fluid_side, condition, motion, id, &
      stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    real(c_double), intent(in) :: points(:, :)
    logical, intent(in) :: closed
    integer(c_int32_t), intent(in) :: fluid_side, condition, motion, id
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    integer(c_int32_t) :: c_closed
    c_closed = merge(1_c_int32_t, 0_c_int32_t, closed)
    if (size(points, 1) /= 2) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, 'add_wall: points must have shape (2, n)', &
        stat, errmsg)
      return
    end if
    call report(c_geometry_add_wall(self%ptr, points, size(points, 2, kind=c_size_t), c_closed, &
      fluid_side, condition, motion, id), 'add_wall', stat, errmsg)
  end subroutine geometry_add_wall

  !> Adds an axis-aligned rectangle of fluid, in m.
  subroutine geometry_add_fluid_rectangle(self, x_min, y_min, x_max, y_max, stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    real(c_double), intent(in) :: x_min, y_min, x_max, y_max
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_geometry_add_fluid_rectangle(self%ptr, x_min, y_min, x_max, y_max), &
      'add_fluid_rectangle', stat, errmsg)
  end subroutine geometry_add_fluid_rectangle

  !> Adds a simple polygon of fluid, points(2, n) in m.
  subroutine geometry_add_fluid_polygon(self, points, stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    real(c_double), intent(in) :: points(:, :)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (size(points, 1) /= 2) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, 'add_fluid_polygon: points must have shape (2, n)', &
        stat, errmsg)
      return
    end if
    call report(c_geometry_add_fluid_polygon(self%ptr, points, size(points, 2, kind=c_size_t)), &
      'add_fluid_polygon', stat, errmsg)
  end subroutine geometry_add_fluid_polygon

  !> Adds fluid particles at positions(2, n), in m.
  subroutine geometry_add_fluid_particles(self, positions, stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    real(c_double), intent(in) :: positions(:, :)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (size(positions, 1) /= 2) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, 'add_fluid_particles: positions must have shape (2, n)', &
        stat, errmsg)
      return
    end if
    call report(c_geometry_add_fluid_particles(self%ptr, positions, &
      size(positions, 2, kind=c_size_t)), 'add_fluid_particles', stat, errmsg)
  end subroutine geometry_add_fluid_particles

  !> Adds dummy particles of wall wall_id: positions(2, n), unit normals(2, n) towards the
  !> fluid and distances(n) to the wall, in m.
  subroutine geometry_add_dummy_particles(self, positions, normals, distances, wall_id, &
      stat, errmsg)
    class(mdbc_geometry), intent(inout) :: self
    real(c_double), intent(in) :: positions(:, :), normals(:, :), distances(:)
    integer(c_int32_t), intent(in) :: wall_id
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (size(positions, 1) /= 2 .or. any(shape(normals) /= shape(positions)) .or. &
        size(distances) /= size(positions, 2)) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, &
        'add_dummy_particles: positions(2, n), normals(2, n) and distances(n) must agree', &
        stat, errmsg)
      return
    end if
    call report(c_geometry_add_dummy_particles(self%ptr, positions, normals, distances, &
      size(positions, 2, kind=c_size_t), wall_id), 'add_dummy_particles', stat, errmsg)
  end subroutine geometry_add_dummy_particles

  !> Frees the geometry; a later create starts a new one.
  subroutine geometry_destroy(self)
    class(mdbc_geometry), intent(inout) :: self
    call c_geometry_free(self%ptr)
    self%ptr = c_null_ptr
  end subroutine geometry_destroy

  subroutine geometry_final(self)
    type(mdbc_geometry), intent(inout) :: self
    call self%destroy()
  end subroutine geometry_final

  !> Builds the solver from parameters and a geometry (freeing one held before). The geometry
  !> is copied and may be destroyed afterwards. Without geometry, the solver holds the
  !> parameters only until set_geometry gives it one; until then every other procedure fails
  !> with MDBC_STATUS_NO_GEOMETRY.
  subroutine solver_create(self, params, geometry, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    type(mdbc_params_t), intent(in) :: params
    type(mdbc_geometry), intent(in), optional :: geometry
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    type(mdbc_step_report_t) :: probe
    logical :: same_layout
    call self%destroy()
    same_layout = c_sizeof(params) == c_params_size()
    same_layout = same_layout .and. c_sizeof(probe) == c_step_report_size()
    if (.not. same_layout) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, &
        'mdbc_solver_new: the Fortran module does not match the library version', stat, errmsg)
      return
    end if
    if (present(geometry)) then
      call report(c_solver_new(params, geometry%ptr, self%ptr), 'mdbc_solver_new', stat, errmsg)
    else
      call report(c_solver_create(params, self%ptr), 'mdbc_solver_create', stat, errmsg)
    end if
  end subroutine solver_create

  !> Builds the solver of one created without geometry from a geometry, which is copied and may
  !> be destroyed afterwards. A second geometry fails with MDBC_STATUS_GEOMETRY_ALREADY_SET and
  !> leaves the solver unchanged; a rejected geometry leaves it without one, ready for another.
  subroutine solver_set_geometry(self, geometry, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    type(mdbc_geometry), intent(in) :: geometry
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_set_geometry(self%ptr, geometry%ptr), 'set_geometry', stat, errmsg)
  end subroutine solver_set_geometry

  !> One step with the time-step rule of the parameters. On failure the solver is unchanged.
  subroutine solver_step(self, step_report, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    type(mdbc_step_report_t), intent(out) :: step_report
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_step(self%ptr, step_report), 'step', stat, errmsg)
  end subroutine solver_step

  !> One step of length dt (s). On failure the solver is unchanged.
  subroutine solver_step_with(self, dt, step_report, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    real(c_double), intent(in) :: dt
    type(mdbc_step_report_t), intent(out) :: step_report
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_step_with(self%ptr, dt, step_report), 'step_with', stat, errmsg)
  end subroutine solver_step_with

  !> Steps until time t_end (s); the report of the last step and the number of steps taken.
  subroutine solver_advance_to(self, t_end, step_report, steps, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    real(c_double), intent(in) :: t_end
    type(mdbc_step_report_t), intent(out) :: step_report
    integer(c_int64_t), intent(out) :: steps
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_advance_to(self%ptr, t_end, step_report, steps), 'advance_to', &
      stat, errmsg)
  end subroutine solver_advance_to

  !> Simulated time in s.
  function solver_time(self, stat, errmsg) result(t)
    class(mdbc_solver), intent(in) :: self
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    real(c_double) :: t
    t = 0.0_c_double
    call report(c_solver_time(self%ptr, t), 'time', stat, errmsg)
  end function solver_time

  !> Steps taken.
  function solver_steps(self, stat, errmsg) result(n)
    class(mdbc_solver), intent(in) :: self
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    integer(c_int64_t) :: n
    n = 0
    call report(c_solver_steps(self%ptr, n), 'steps', stat, errmsg)
  end function solver_steps

  !> Numbers of fluid and dummy particles.
  subroutine solver_particle_counts(self, n_fluid, n_dummy, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    integer(c_size_t), intent(out) :: n_fluid, n_dummy
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_particle_counts(self%ptr, n_fluid, n_dummy), 'particle_counts', &
      stat, errmsg)
  end subroutine solver_particle_counts

  !> The fields of every particle, fluid first: positions(2, n) and velocities(2, n) in m and
  !> m/s, pressure(n) in Pa, kind(n) (0 fluid, 1 dummy) and free_surface(n). The arrays are
  !> allocated here to the particle count.
  subroutine solver_get_fields(self, positions, velocities, pressure, kind, free_surface, &
      stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    real(c_double), allocatable, intent(out) :: positions(:, :), velocities(:, :), pressure(:)
    integer(c_int32_t), allocatable, intent(out) :: kind(:)
    logical, allocatable, intent(out) :: free_surface(:)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    integer(c_size_t) :: n_fluid, n_dummy, n, got
    integer(c_int32_t), allocatable :: flags(:)
    integer(c_int32_t) :: status
    status = c_solver_particle_counts(self%ptr, n_fluid, n_dummy)
    if (status /= MDBC_STATUS_OK) then
      call report(status, 'get_fields', stat, errmsg)
      return
    end if
    n = n_fluid + n_dummy
    allocate (positions(2, max(n, 1_c_size_t)), velocities(2, max(n, 1_c_size_t)))
    allocate (pressure(max(n, 1_c_size_t)), kind(max(n, 1_c_size_t)), flags(max(n, 1_c_size_t)))
    status = c_solver_get_fields(self%ptr, positions, velocities, pressure, kind, flags, n, got)
    free_surface = flags(1:n) /= 0
    if (n == 0) then
      deallocate (positions, velocities, pressure, kind)
      allocate (positions(2, 0), velocities(2, 0), pressure(0), kind(0))
    end if
    call report(status, 'get_fields', stat, errmsg)
  end subroutine solver_get_fields

  !> Pressure at (x, y) in Pa. A dry point gives MDBC_STATUS_DRY and NaN.
  subroutine solver_pressure_at(self, x, y, pressure, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    real(c_double), intent(in) :: x, y
    real(c_double), intent(out) :: pressure
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_pressure_at(self%ptr, x, y, pressure), 'pressure_at', stat, errmsg)
  end subroutine solver_pressure_at

  !> Pressures in Pa at the points (x(k), y(k)), read through one cell grid of the particles (the
  !> values of pressure_at, for many points at once; see mdbc_solver_pressures_at). A dry point
  !> reads NaN. x, y and pressures must have the same size; otherwise MDBC_STATUS_INVALID_ARGUMENT
  !> and pressures is left as it was.
  subroutine solver_pressures_at(self, x, y, pressures, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    real(c_double), intent(in) :: x(:), y(:)
    real(c_double), intent(inout) :: pressures(:)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    real(c_double), allocatable :: xy(:, :)
    if (size(y) /= size(x) .or. size(pressures) /= size(x)) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, 'pressures_at: x, y and pressures differ in size', &
        stat, errmsg)
      return
    end if
    allocate (xy(2, max(size(x), 1)))
    if (size(x) > 0) then
      xy(1, 1:size(x)) = x
      xy(2, 1:size(x)) = y
    end if
    call report(c_solver_pressures_at(self%ptr, xy, int(size(x), c_size_t), pressures), &
      'pressures_at', stat, errmsg)
  end subroutine solver_pressures_at

  !> Free-surface elevation at x in m (a wave gauge: the lowest water on the vertical through x
  !> plus its wetted length; see mdbc_solver_surface_elevation). A dry gauge gives
  !> MDBC_STATUS_DRY.
  subroutine solver_surface_elevation(self, x, elevation, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    real(c_double), intent(in) :: x
    real(c_double), intent(out) :: elevation
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_surface_elevation(self%ptr, x, elevation), 'surface_elevation', &
      stat, errmsg)
  end subroutine solver_surface_elevation

  !> Sets the velocity (m/s) of a wall with prescribed motion for the next steps.
  subroutine solver_set_wall_velocity(self, wall_id, vx, vy, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    integer(c_int32_t), intent(in) :: wall_id
    real(c_double), intent(in) :: vx, vy
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_set_wall_velocity(self%ptr, wall_id, vx, vy), 'set_wall_velocity', &
      stat, errmsg)
  end subroutine solver_set_wall_velocity

  !> Force per unit width (N/m) that the fluid exerts on a wall.
  subroutine solver_wall_force(self, wall_id, fx, fy, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    integer(c_int32_t), intent(in) :: wall_id
    real(c_double), intent(out) :: fx, fy
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_wall_force(self%ptr, wall_id, fx, fy), 'wall_force', stat, errmsg)
  end subroutine solver_wall_force

  !> Writes the fields to a VTK PolyData file at path.
  subroutine solver_write_vtk(self, path, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    character(len=*), intent(in) :: path
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_write_vtk(self%ptr, trim(path)//c_null_char), 'write_vtk', &
      stat, errmsg)
  end subroutine solver_write_vtk

  !> Writes a checkpoint of the solver's state to path, atomically; read_checkpoint on a solver
  !> built from the same parameters and geometry continues the run from it bit for bit.
  subroutine solver_write_checkpoint(self, path, stat, errmsg)
    class(mdbc_solver), intent(in) :: self
    character(len=*), intent(in) :: path
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_write_checkpoint(self%ptr, trim(path)//c_null_char), &
      'write_checkpoint', stat, errmsg)
  end subroutine solver_write_checkpoint

  !> Restores the state of the checkpoint at path (written by write_checkpoint for the same
  !> case). MDBC_STATUS_BAD_CHECKPOINT for a corrupted file, MDBC_STATUS_CHECKPOINT_MISMATCH
  !> for another case's; on error the solver is left as it was.
  subroutine solver_read_checkpoint(self, path, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    character(len=*), intent(in) :: path
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_solver_read_checkpoint(self%ptr, trim(path)//c_null_char), &
      'read_checkpoint', stat, errmsg)
  end subroutine solver_read_checkpoint

  !> Chooses the PPE solver: name 'native' (the default BiCGStab, no options) or 'petsc'
  !> (PETSc's KSP, BiCGStab with ILU(0) unless options, a PETSc options string such as
  !> '-ksp_type gmres -pc_type gamg', says otherwise). MDBC_STATUS_NOT_BUILT for 'petsc' in a
  !> library built without the petsc feature. Call after the geometry is set.
  subroutine solver_set_linear_solver(self, name, options, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    character(len=*), intent(in) :: name
    character(len=*), intent(in), optional :: options
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (present(options)) then
      call report(c_solver_set_linear_solver(self%ptr, trim(name)//c_null_char, &
        trim(options)//c_null_char), 'set_linear_solver', stat, errmsg)
    else
      call report(c_solver_set_linear_solver(self%ptr, trim(name)//c_null_char, c_null_char), &
        'set_linear_solver', stat, errmsg)
    end if
  end subroutine solver_set_linear_solver

  !> Runs the solver's calls on a pool of n threads of its own (n > 0), or on the process's
  !> shared pool (n = 0, the default: as many threads as cores, or RAYON_NUM_THREADS). Results
  !> do not depend on the number of threads.
  subroutine solver_set_threads(self, n, stat, errmsg)
    class(mdbc_solver), intent(inout) :: self
    integer, intent(in) :: n
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    if (n < 0) then
      call fail(MDBC_STATUS_INVALID_ARGUMENT, 'set_threads: n must not be negative', stat, errmsg)
      return
    end if
    call report(c_solver_set_threads(self%ptr, int(n, c_size_t)), 'set_threads', stat, errmsg)
  end subroutine solver_set_threads

  !> The number of threads the solver's calls run on.
  function solver_threads(self, stat, errmsg) result(n)
    class(mdbc_solver), intent(in) :: self
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    integer :: n
    integer(c_size_t) :: count
    count = 0
    call report(c_solver_threads(self%ptr, count), 'threads', stat, errmsg)
    n = int(count)
  end function solver_threads

  !> Frees the solver; a later create builds a new one.
  subroutine solver_destroy(self)
    class(mdbc_solver), intent(inout) :: self
    call c_solver_free(self%ptr)
    self%ptr = c_null_ptr
  end subroutine solver_destroy

  subroutine solver_final(self)
    type(mdbc_solver), intent(inout) :: self
    call self%destroy()
  end subroutine solver_final

  !> Creates (or truncates) the HDF5 file at path for the run of solver, with one probe series
  !> per entry of probe_names (trailing blanks trimmed). A file already open in this handle is
  !> closed first.
  subroutine hdf5_create(self, solver, path, probe_names, stat, errmsg)
    class(mdbc_hdf5), intent(inout) :: self
    type(mdbc_solver), intent(in) :: solver
    character(len=*), intent(in) :: path
    character(len=*), intent(in) :: probe_names(:)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    character(kind=c_char, len=len(probe_names) + 1), allocatable, target :: names(:)
    type(c_ptr), allocatable :: name_ptrs(:)
    integer :: k
    call self%close()
    allocate (names(size(probe_names)), name_ptrs(max(size(probe_names), 1)))
    name_ptrs = c_null_ptr
    do k = 1, size(probe_names)
      names(k) = trim(probe_names(k))//c_null_char
      name_ptrs(k) = c_loc(names(k))
    end do
    call report(c_hdf5_create(solver%ptr, trim(path)//c_null_char, name_ptrs, &
      int(size(probe_names), c_size_t), self%ptr), 'hdf5_create', stat, errmsg)
  end subroutine hdf5_create

  !> Appends a frame of every particle of solver to the file (durable on return).
  subroutine hdf5_write_frame(self, solver, stat, errmsg)
    class(mdbc_hdf5), intent(inout) :: self
    type(mdbc_solver), intent(in) :: solver
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    call report(c_hdf5_write_frame(self%ptr, solver%ptr), 'hdf5_write_frame', stat, errmsg)
  end subroutine hdf5_write_frame

  !> Appends one row of probe values at time t, one value per probe named at create.
  subroutine hdf5_append_probes(self, t, values, stat, errmsg)
    class(mdbc_hdf5), intent(inout) :: self
    real(c_double), intent(in) :: t
    real(c_double), intent(in) :: values(:)
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    real(c_double) :: none(1)
    if (size(values) == 0) then
      call report(c_hdf5_append_probes(self%ptr, t, none, 0_c_size_t), 'hdf5_append_probes', &
        stat, errmsg)
    else
      call report(c_hdf5_append_probes(self%ptr, t, values, int(size(values), c_size_t)), &
        'hdf5_append_probes', stat, errmsg)
    end if
  end subroutine hdf5_append_probes

  !> Writes the buffered rows and closes the file; the handle may then create another. Closing
  !> a handle without a file does nothing.
  subroutine hdf5_close(self, stat, errmsg)
    class(mdbc_hdf5), intent(inout) :: self
    integer, intent(out), optional :: stat
    character(len=:), allocatable, intent(out), optional :: errmsg
    integer(c_int32_t) :: status
    status = c_hdf5_close(self%ptr)
    self%ptr = c_null_ptr
    call report(status, 'hdf5_close', stat, errmsg)
  end subroutine hdf5_close

  subroutine hdf5_final(self)
    type(mdbc_hdf5), intent(inout) :: self
    integer :: stat
    call self%close(stat)
  end subroutine hdf5_final

end module mdbc_isph
