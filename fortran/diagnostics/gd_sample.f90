!> Sampling: what a run records at each sample (time series, energy ledger and
!! stored energy, granule snapshots), with the checks that stop a run that blew up.
module gd_sample
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP
  use gd_config, only: real_str, int_str
  use gd_state, only: n_ledger, n_walls, IMPULSE_COS, IMPULSE_SIN
  use gd_params, only: model_t, n_series, n_energy, DRIVE_CONTAINER
  use gd_forces, only: rhs, drive_motion, container_motion, n_diag
  use gd_signal, only: signal_value
  implicit none
  private
  public :: record_sample
  public :: series_names, energy_names, series_units, energy_units, granule_names, granule_units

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

contains

  !> One sample: the series row, the energy row and the granule rows at time t.
  !! Fails (GD_BLOWUP) on a non-finite state or an overlap above r/2; counts
  !! overlaps of lattice non-neighbours (the lattice assumption has failed).
  subroutine record_sample(m, t, y, pairs, np, series, energy, gran, n_violations, err)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(in) :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(out) :: series(n_series)
    real(wp), intent(out) :: energy(n_energy)
    real(wp), intent(out) :: gran(:, :)       !! (n, 6): z_h z_v theta v_h v_v omega
    integer, intent(inout) :: n_violations
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: yc(:), dy(:)
    real(wp) :: diag(n_diag), xb, vb, ab, xm, vm, am, ledger(n_ledger), stored(6)
    logical :: primary
    integer :: i, a, b
    associate (o => m%s, n => m%n)
      if (.not. all(abs(y) <= huge(1.0_wp))) then
        do i = 1, n      ! the first granule whose position or velocity is not finite
          if (.not. all(abs(y(o%z_h + i:o%omega + i:n)) <= huge(1.0_wp))) exit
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
      if (diag(4) > 0.5_wp*m%r) then
        call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
          ' s: granule '//int_str(nint(diag(5)))//' overlaps by '//real_str(diag(4))// &
          ' m, more than radius/2; reduce run.dt or raise the contact stiffness')
        return
      end if
      primary = m%drive /= DRIVE_CONTAINER    ! M, K, C take part (base drive)
      xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
      if (m%measured) then      ! only the acceleration is known: x_m, xd_m are relative
        if (primary) ab = signal_value(m%signal, t)
      else if (primary) then
        call drive_motion(m, t, xb, vb, ab)
      end if
      call container_motion(m, t, y, .false., xm, vm, am)
      series = [t, xb, vb, ab, xm, vm, diag(6), diag(1), diag(2), &
        yc(o%impulse + IMPULSE_COS), yc(o%impulse + IMPULSE_SIN)]
      ledger = yc(o%ledger + 1:o%ledger + n_ledger)
      stored = 0.0_wp
      if (primary) stored(1) = 0.5_wp*m%M*vm**2                              ! primary
      stored(2) = 0.5_wp*m%m_p*(sum(y(o%v_h + 1:o%v_h + n)**2) + &
        sum(y(o%v_v + 1:o%v_v + n)**2))                                        ! translation
      stored(3) = 0.5_wp*m%I_p*sum(y(o%omega + 1:o%omega + n)**2)            ! rotation
      if (primary) stored(4) = 0.5_wp*m%K*(xm - xb)**2                       ! spring K
      stored(5) = m%m_p*m%g*sum(y(o%z_v + 1:o%z_v + n))                      ! gravity
      if (primary .and. m%vertical) stored(5) = stored(5) + m%M*m%g*xm
      stored(6) = diag(3) + 0.5_wp*m%wall%kt*sum(yc(o%xi_wall + 1:o%xi_wall + n_walls*n)**2) + &
        0.5_wp*m%gran%kt*sum(yc(o%xi_pair + 1:o%xi_pair + np)**2)            ! contacts
      energy = [ledger(1), sum(ledger(2:)), sum(stored), ledger(2:), stored]
      gran = reshape(y(o%positions(1):o%velocities(2)), [n, 6])   ! z_h .. omega, in order
      if (m%general) return
      ! lattice check: any overlapping pair that is not a grid neighbour
      do a = 1, n - 1
        do b = a + 1, n
          if ((y(o%z_h + a) - y(o%z_h + b))**2 + (y(o%z_v + a) - y(o%z_v + b))**2 >= &
              4.0_wp*m%r**2) cycle
          if (neighbours(a, b)) cycle
          n_violations = n_violations + 1
        end do
      end do
    end associate
  contains
    pure logical function neighbours(a, b)
      integer, intent(in) :: a, b
      integer :: ia, ja, ib, jb
      ia = (a - 1)/m%q; ja = mod(a - 1, m%q); ib = (b - 1)/m%q; jb = mod(b - 1, m%q)
      neighbours = (ia == ib .and. abs(ja - jb) == 1) .or. (ja == jb .and. abs(ia - ib) == 1)
    end function neighbours
  end subroutine record_sample
end module gd_sample
