!> Sampling: what a run records at each sample (time series, energy ledger and
!! stored energy, granule snapshots), with the checks that stop a run that blew up.
module gd_sample
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP
  use gd_text, only: real_str, int_str
  use gd_state, only: view_t, view, IMPULSE_COS, IMPULSE_SIN
  use gd_dynamics, only: dynamics_t, rhs, n_diag, slip_spring_energies
  use gd_drive, only: drive_motion, container_motion, DRIVE_CONTAINER
  use gd_signal, only: signal_value
  use gd_particles, only: kinetic_translation, kinetic_rotation, gravity_energy
  implicit none
  private
  public :: record_sample
  public :: series_names, energy_names, series_units, energy_units, granule_names, granule_units
  public :: granule_names_3d, granule_units_3d, n_series, n_energy

  integer, parameter :: n_series = 11   !! columns of a sample's series
  integer, parameter :: n_energy = 14   !! energy entries of a sample

  !> Names (and order) of the sampled columns; the units are in `series_units`.
  !! x_b ..: the base (zero for drive = 'container'); x_m ..: the container along the
  !! primary's axis (x, or y for direction = 'vertical'); with a measured signal only
  !! xdd_b is known (x_b = xd_b = 0) and x_m, xd_m are relative to the driven part,
  !! xdd_m absolute; F_gx, F_gy: force of the
  !! granules on the container; impulse_cos, impulse_sin: int_0^t F cos(w t) dt and
  !! int_0^t F sin(w t) dt of that force along the axis (its exact Fourier integrals).
  character(len=*), parameter :: series_names = 't x_b xd_b xdd_b x_m xd_m xdd_m F_gx F_gy '// &
    'impulse_cos impulse_sin'
  character(len=*), parameter :: energy_names = 'input dissipated stored primary_damper '// &
    'normal_wall normal_granule friction_wall friction_granule kinetic_primary '// &
    'kinetic_translation kinetic_rotation spring gravity contact'
  character(len=*), parameter :: series_units = 's m m/s m/s^2 m m/s m/s^2 N N N*s N*s'
  character(len=*), parameter :: energy_units = 'J J J J J J J J J J J J J J'
  character(len=*), parameter :: granule_names = 'z_h z_v theta v_h v_v omega'
  character(len=*), parameter :: granule_units = 'm m rad m/s m/s rad/s'
  !> Spheres (3-D): position, velocity, angular velocity about x, y, z
  character(len=*), parameter :: granule_names_3d = 'z_h z_v z_d v_h v_v v_d omega_h omega_v omega'
  character(len=*), parameter :: granule_units_3d = 'm m m m/s m/s m/s rad/s rad/s rad/s'

contains

  !> One sample: the series row, the energy row and the granule rows at time t.
  !! Fails (GD_BLOWUP) on a non-finite state or an overlap above r/2; counts overlaps of
  !! lattice non-neighbours (lattice_q > 0: the bed's columns; the lattice assumption
  !! has failed).
  subroutine record_sample(m, lattice_q, t, y, pairs, np, series, energy, gran, n_violations, &
                           err)
    type(dynamics_t), intent(in) :: m
    integer, intent(in) :: lattice_q     !! the lattice's columns (0: a general pair list)
    real(wp), intent(in) :: t
    real(wp), intent(in), target, contiguous :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(out) :: series(n_series)
    real(wp), intent(out) :: energy(n_energy)
    real(wp), intent(out) :: gran(:, :)       !! (n, 6): z_h z_v theta v_h v_v omega (3-D: 9)
    integer, intent(inout) :: n_violations
    type(error_t), intent(inout) :: err
    real(wp), allocatable, target :: yc(:), dy(:)
    real(wp) :: diag(n_diag), xb, vb, ab, xm, vm, am, stored(6), r_deep, u_wall, u_pair
    logical :: primary
    integer :: i, a, b
    type(view_t) :: st, sc    !! the state, and the state as the next step sees it
    call view(m%s, y, np, st)
    associate (n => m%p%n)
      ! (the Verlet kick block, last, is NaN until its first evaluation)
      if (.not. all(abs(y(1:m%s%size - m%s%n_kick)) <= huge(1.0_wp))) then
        do i = 1, n      ! the first granule whose position or velocity is not finite
          if (.not. all(abs(st%granules(i, :)) <= huge(1.0_wp))) exit
        end do
        if (i <= n) then
          call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
            ' s: the state of granule '//int_str(i)//' is not finite; reduce run.dt'// &
            ' or check the contact constants')
        else
          call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
            ' s: the primary system state is not finite; reduce run.dt')
        end if
        return
      end if
      ! Report the state as the next step will see it: slip springs brought within their
      ! caps, the energy they shed booked as friction (so the friction ledger never runs
      ! backwards between samples while a spring waits for its projection).
      yc = y
      allocate (dy(size(y)))
      call rhs(m, t, yc, dy, pairs, np, .false., .true., diag)
      call view(m%s, yc, np, sc)
      r_deep = m%p%r_max                       ! the radius of the deepest-overlapping granule
      if (nint(diag(5)) >= 1) r_deep = m%p%radius(nint(diag(5)))
      if (diag(4) > 0.5_wp*r_deep) then
        call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
          ' s: granule '//int_str(nint(diag(5)))//' overlaps by '//real_str(diag(4))// &
          ' m, more than radius/2; reduce run.dt or raise the contact stiffness')
        return
      end if
      primary = m%drive%kind /= DRIVE_CONTAINER    ! M, K, C take part (base drive)
      xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
      if (m%drive%measured) then      ! only the acceleration is known: x_m, xd_m are relative
        if (primary) ab = signal_value(m%drive%signal, t)
      else if (primary) then
        call drive_motion(m%drive, t, xb, vb, ab)
      end if
      call container_motion(m%drive, m%primary, t, st%x_m, st%v_m, .false., xm, vm, am)
      series = [t, xb, vb, ab, xm, vm, diag(6), diag(1), diag(2), &
        sc%impulse(IMPULSE_COS), sc%impulse(IMPULSE_SIN)]
      stored = 0.0_wp
      if (primary) stored(1) = 0.5_wp*m%primary%M*vm**2                              ! primary
      if (m%p%dim == 3) then
        stored(2) = kinetic_translation(m%p, st%v_h, st%v_v, st%v_d)
        stored(3) = kinetic_rotation(m%p, st%omega, st%omega_h, st%omega_v)
      else
        stored(2) = kinetic_translation(m%p, st%v_h, st%v_v)                 ! translation
        stored(3) = kinetic_rotation(m%p, st%omega)                          ! rotation
      end if
      if (primary) stored(4) = 0.5_wp*m%primary%K*(xm - xb)**2                       ! spring K
      stored(5) = gravity_energy(m%p, m%g, st%z_v)                           ! gravity
      if (primary .and. m%primary%vertical) stored(5) = stored(5) + m%primary%M*m%g*xm
      ! contacts: their elastic energy and the torque laws' springs' (diag(3), the
      ! contact loops'), the slip springs' (here)
      call slip_spring_energies(m, yc, pairs, np, u_wall, u_pair)
      stored(6) = diag(3) + u_wall + u_pair
      energy = [sc%ledger(1), sum(sc%ledger(2:)), sum(stored), sc%ledger(2:), stored]
      gran = st%granules                                  ! z_h .. omega, in order
      if (lattice_q == 0) return
      ! lattice check: any overlapping pair that is not a grid neighbour
      do a = 1, n - 1
        do b = a + 1, n
          if ((st%z_h(a) - st%z_h(b))**2 + (st%z_v(a) - st%z_v(b))**2 >= &
              (m%p%radius(a) + m%p%radius(b))**2) cycle
          if (neighbours(a, b)) cycle
          n_violations = n_violations + 1
        end do
      end do
    end associate
  contains
    pure logical function neighbours(a, b)
      integer, intent(in) :: a, b
      integer :: ia, ja, ib, jb
      ia = (a - 1)/lattice_q; ja = mod(a - 1, lattice_q); ib = (b - 1)/lattice_q; jb = mod(b - 1, lattice_q)
      neighbours = (ia == ib .and. abs(ja - jb) == 1) .or. (ja == jb .and. abs(ia - ib) == 1)
    end function neighbours
  end subroutine record_sample
end module gd_sample
