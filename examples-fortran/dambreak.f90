!> Dam break in the tank of Lobovsky et al. (2014), driven through the Fortran module mdbc_isph:
!> the same case, steps and printed values as examples-c/dambreak.c. Exits non-zero on any error
!> status or when its own checks fail.
program dambreak
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t, c_size_t
  use, intrinsic :: iso_fortran_env, only: error_unit, output_unit
  use, intrinsic :: ieee_arithmetic, only: ieee_is_nan
  use mdbc_isph
  implicit none

  integer, parameter :: steps = 300, report_every = 30
  integer(c_int32_t), parameter :: tank_id = 1
  real(c_double), parameter :: rho_g_h = 1000.0_c_double*9.81_c_double*0.3_c_double
  type(mdbc_params_t) :: params
  type(mdbc_geometry) :: geometry
  type(mdbc_solver) :: solver
  type(mdbc_hdf5) :: h5
  type(mdbc_step_report_t) :: step_report
  type(mdbc_piston_t) :: paddle
  real(c_double) :: tank(2, 4), p, eta, fx, fy, t_checkpoint, t_now, x_paddle, u_paddle
  real(c_double) :: many(2)
  real(c_double), allocatable :: positions(:, :), velocities(:, :), pressure(:)
  integer(c_int32_t), allocatable :: kind(:)
  logical, allocatable :: free_surface(:)
  integer(c_size_t) :: n_fluid, n_dummy
  integer :: major, minor, patch, step, stat, i
  character(len=:), allocatable :: version, errmsg

  call mdbc_version(major, minor, patch, version)
  write (output_unit, '(a)') 'mdbc_isph '//version
  ! The solver's large arrays go back to the system when a step frees them (glibc; a
  ! process-wide setting, so the host's choice).
  if (.not. mdbc_map_large_allocations()) then
    write (error_unit, '(a)') 'dambreak: the allocator keeps its own settings'
  end if

  params = mdbc_default_params()
  params%dx = 0.02_c_double

  tank = reshape([0.0_c_double, 0.6_c_double, 0.0_c_double, 0.0_c_double, &
                  1.61_c_double, 0.0_c_double, 1.61_c_double, 0.6_c_double], [2, 4])
  call geometry%create()
  call geometry%add_wall(tank, .false., MDBC_FLUID_SIDE_LEFT, MDBC_WALL_CONDITION_NO_SLIP, &
                         MDBC_WALL_MOTION_FIXED, tank_id)
  call geometry%add_fluid_rectangle(0.0_c_double, 0.0_c_double, 0.6_c_double, 0.3_c_double)
  ! The solver in two calls: parameters first, then the geometry (copied), which it takes once.
  call solver%create(params, stat=stat, errmsg=errmsg)
  if (stat /= MDBC_STATUS_OK) then
    write (error_unit, '(a)') 'dambreak: '//errmsg
    error stop 1
  end if
  call solver%step(step_report, stat, errmsg)
  if (stat /= MDBC_STATUS_NO_GEOMETRY) then
    write (error_unit, '(a)') 'dambreak: a step before the geometry must fail'
    error stop 1
  end if
  call solver%set_geometry(geometry, stat, errmsg)
  if (stat /= MDBC_STATUS_OK) then
    write (error_unit, '(a)') 'dambreak: '//errmsg
    error stop 1
  end if
  call solver%set_geometry(geometry, stat, errmsg)
  if (stat /= MDBC_STATUS_GEOMETRY_ALREADY_SET) then
    write (error_unit, '(a)') 'dambreak: a second geometry must be refused'
    error stop 1
  end if
  call geometry%destroy()

  ! Two threads of the solver's own (the results do not depend on the number).
  call solver%set_threads(2)
  if (solver%threads() /= 2) then
    write (error_unit, '(a)') 'dambreak: the solver does not run on two threads'
    error stop 1
  end if
  call solver%particle_counts(n_fluid, n_dummy)
  write (output_unit, '(a,i0,a,i0)') 'fluid ', n_fluid, ' dummies ', n_dummy

  do step = 1, steps
    call solver%step(step_report, stat, errmsg)
    if (stat /= MDBC_STATUS_OK) then
      write (error_unit, '(a)') 'dambreak: '//errmsg
      error stop 1
    end if
    if (mod(step, report_every) == 0) then
      call solver%pressure_at(0.01_c_double, 0.01_c_double, p)
      call solver%surface_elevation(0.3_c_double, eta)
      call solver%wall_force(tank_id, fx, fy)
      write (output_unit, '(a,i0,2(a,es16.9e2),a,i0,4(a,es16.9e2))') 'step ', step, &
        ' t ', step_report%time, ' dt ', step_report%dt, ' iters ', step_report%ppe_iterations, &
        ' p ', p, ' eta ', eta, ' fx ', fx, ' fy ', fy
      if (.not. (p > 0.0_c_double .and. p < 2.0_c_double*rho_g_h) .or. &
          .not. (eta > 0.0_c_double .and. eta < 0.3_c_double + params%dx)) then
        write (error_unit, '(a,i0)') 'dambreak: probe out of range at step ', step
        error stop 1
      end if
    end if
  end do

  call solver%get_fields(positions, velocities, pressure, kind, free_surface)
  do i = 1, int(n_fluid)
    if (pressure(i) /= pressure(i) .or. positions(1, i) < -params%dx .or. &
        positions(1, i) > 1.61_c_double + params%dx .or. kind(i) /= 0) then
      write (error_unit, '(a,i0)') 'dambreak: bad fluid particle ', i - 1
      error stop 1
    end if
  end do
  if (count(free_surface) == 0 .or. size(velocities, 2) /= size(pressure)) then
    write (error_unit, '(a)') 'dambreak: fields inconsistent'
    error stop 1
  end if
  ! A checkpoint, a step past it, and the checkpoint read back: the solver is where it was.
  t_checkpoint = step_report%time
  call solver%write_checkpoint('dambreak_fortran.ckpt', stat, errmsg)
  if (stat /= MDBC_STATUS_OK) then
    write (error_unit, '(a)') 'dambreak: '//errmsg
    error stop 1
  end if
  call solver%step(step_report, stat, errmsg)
  if (stat /= MDBC_STATUS_OK .or. .not. (step_report%time > t_checkpoint)) then
    write (error_unit, '(a)') 'dambreak: the step past the checkpoint failed'
    error stop 1
  end if
  call solver%read_checkpoint('dambreak_fortran.ckpt', stat, errmsg)
  if (stat /= MDBC_STATUS_OK) then
    write (error_unit, '(a)') 'dambreak: '//errmsg
    error stop 1
  end if
  t_now = solver%time()
  call solver%read_checkpoint('no_such_checkpoint.ckpt', stat, errmsg)
  if (t_now /= t_checkpoint .or. stat /= MDBC_STATUS_IO_ERROR) then
    write (error_unit, '(a)') 'dambreak: the checkpoint did not restore the time'
    error stop 1
  end if
  open (newunit=i, file='dambreak_fortran.ckpt', status='old')
  close (i, status='delete')
  ! Many pressures at once: the single readings bit for bit, NaN at a dry point.
  call solver%pressures_at([0.01_c_double, 5.0_c_double], [0.01_c_double, 5.0_c_double], &
    many, stat, errmsg)
  call solver%pressure_at(0.01_c_double, 0.01_c_double, p)
  if (stat /= MDBC_STATUS_OK .or. many(1) /= p .or. .not. ieee_is_nan(many(2))) then
    write (error_unit, '(a)') 'dambreak: pressures_at disagrees with pressure_at'
    error stop 1
  end if
  call solver%pressures_at([0.01_c_double], [0.01_c_double, 0.02_c_double], many, stat)
  if (stat /= MDBC_STATUS_INVALID_ARGUMENT) then
    write (error_unit, '(a)') 'dambreak: pressures_at took arrays of different sizes'
    error stop 1
  end if
  ! HDF5 output, where the library has it: a frame and a row of two probes.
  call h5%create(solver, 'dambreak_fortran.h5', [character(len=7) :: 'p_floor', 'eta'], &
    stat, errmsg)
  if (stat == MDBC_STATUS_OK) then
    call h5%write_frame(solver)
    call solver%pressure_at(0.01_c_double, 0.01_c_double, p)
    call solver%surface_elevation(0.3_c_double, eta)
    call h5%append_probes(t_now, [p, eta])
    call h5%close()
    open (newunit=i, file='dambreak_fortran.h5', status='old')
    close (i, status='delete')
    write (output_unit, '(a)') 'dambreak: HDF5 file written and closed'
  else if (stat /= MDBC_STATUS_NOT_BUILT) then
    write (error_unit, '(a)') 'dambreak: '//errmsg
    error stop 1
  end if
  ! The piston wave maker of the case files, for the d = 0.266 m breakwater's waves: at
  ! t = 4 T, after the ramp, the second-order paddle is at rest position moving at
  ! -2 omega A2 = -0.020880 m/s (hand values in examples-c/api_test.c).
  call mdbc_piston_init(paddle, 0.1_c_double, 1.3_c_double, 0.266_c_double, 2.6_c_double, 2)
  call mdbc_piston_motion(paddle, 5.2_c_double, x_paddle, u_paddle)
  if (abs(paddle%stroke - 0.11369_c_double) > 5e-5_c_double .or. &
      abs(x_paddle) > 1e-12_c_double .or. abs(u_paddle + 0.020880_c_double) > 1e-5_c_double) then
    write (error_unit, '(a)') 'dambreak: the piston wave maker gave wrong values'
    error stop 1
  end if
  call mdbc_piston_init(paddle, 0.1_c_double, 1.3_c_double, 0.266_c_double, 2.6_c_double, 3, &
    stat=stat, errmsg=errmsg)
  if (stat /= MDBC_STATUS_INVALID_ARGUMENT) then
    write (error_unit, '(a)') 'dambreak: order 3 was not refused'
    error stop 1
  end if
  write (output_unit, '(a,i0,a,f6.4,a)') 'dambreak: ', steps, ' steps to t = ', &
    t_checkpoint, ' s, checks passed'
  call solver%destroy()
  ! The main program's allocatables live until it ends; they are freed here so that a memory
  ! checker sees every block returned.
  deallocate (positions, velocities, pressure, kind, free_surface)
  if (allocated(version)) deallocate (version)
  if (allocated(errmsg)) deallocate (errmsg)
end program dambreak
