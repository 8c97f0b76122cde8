!> Time integration: runs of steps of a stepper (gd_stepper; RK4, gd_rk4; velocity
!! Verlet, gd_verlet) with the pair
!! list kept valid, and settling under gravity.
module gd_integrate
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t
  use gd_state, only: view_t, view, forget_kick
  use gd_params, only: model_t, state_size, INTEGRATOR_VERLET
  use gd_neighbours, only: rebuild_pairs, pairs_stale
  use gd_particles, only: kinetic_translation, kinetic_rotation
  use gd_stepper, only: stepper_t
  use gd_rk4, only: rk4_stepper
  use gd_verlet, only: verlet_stepper
  implicit none
  private
  public :: make_stepper, integrate, settle, kinetic_granules

contains

  !> The stepper of the model's integrator, for its states.
  subroutine make_stepper(m, stepper)
    type(model_t), intent(in) :: m
    class(stepper_t), allocatable, intent(out) :: stepper
    if (m%integrator == INTEGRATOR_VERLET) then
      allocate (stepper, source=verlet_stepper(state_size(m)))
    else
      allocate (stepper, source=rk4_stepper(state_size(m)))
    end if
  end subroutine make_stepper

  !> `nsteps` steps of `stepper` from step `istep` (t = istep*dt); a general pair list is
  !! rebuilt before a step whenever it may have gone stale (gd_neighbours: a granule
  !! moved half the skin since the last build), and at no other time.
  subroutine integrate(m, stepper, y, pairs, np, istep, nsteps, fixed, err)
    type(model_t), intent(in) :: m
    class(stepper_t), intent(inout) :: stepper
    real(wp), intent(inout), contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsteps
    logical, intent(in) :: fixed
    type(error_t), intent(inout) :: err
    integer :: k
    do k = 1, nsteps
      if (m%general) then
        if (pairs_stale(m, y)) call rebuild_pairs(m, y, pairs, np, err)
        if (err%code /= 0) return
      end if
      if (fixed) then
        call stepper%step(m, 0.0_wp, y, pairs, np, fixed)
      else
        call stepper%step(m, istep*m%dt, y, pairs, np, fixed)
        istep = istep + 1
      end if
    end do
  end subroutine integrate

  !> Settle under gravity in the resting container (docs/model.md, Sect. 5), held at its rest
  !! position (the static deflection of a vertical primary); ledger reset.
  !!
  !! Done when the granules' kinetic energy has stayed below 1e-8 of n m_p g r for a
  !! whole `settle_window`, checked 40 times a window: a bed still ringing in its
  !! slowest mode passes through low kinetic energy twice a period but cannot stay
  !! there for two periods, so it cannot stop on a turning point.  At most settle_time.
  subroutine settle(m, y, pairs, np, t_used, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout), target, contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    real(wp), intent(out) :: t_used   !! settling time actually used [s]
    type(error_t), intent(inout) :: err
    class(stepper_t), allocatable :: stepper
    type(view_t) :: st
    integer(i8) :: kmax, k, quiet, dummy
    integer :: check
    real(wp) :: tol, window
    t_used = 0.0_wp
    if (m%n == 0 .or. m%settle_time <= 0.0_wp) return
    call make_stepper(m, stepper)
    kmax = max(1_i8, nint(m%settle_time/m%dt, i8))
    window = settle_window(m)
    check = int(max(1_i8, min(kmax, nint(window/40.0_wp/m%dt, i8))))
    tol = 1.0e-8_wp*m%n*m%p%m_max*max(m%g, 1.0_wp)*m%p%r_max
    k = 0; quiet = 0; dummy = 0
    do while (k < kmax)
      call integrate(m, stepper, y, pairs, np, dummy, int(min(int(check, i8), kmax - k)), .true., &
                     err)
      if (err%code /= 0) return
      k = k + check
      if (kinetic_granules(m, y) < tol) then
        quiet = quiet + check
      else
        quiet = 0
      end if
      if (quiet*m%dt >= window) exit
    end do
    t_used = min(k, kmax)*m%dt
    call view(m%s, y, np, st)
    st%x_m = m%x_rest; st%v_m = 0.0_wp
    st%ledger = 0.0_wp
    st%impulse = 0.0_wp
    call forget_kick(m%s, y)     ! the held container's rates are not the driven one's
  end subroutine settle

  !> Twice the period of the bed's slowest vertical mode [s]: a column of `rows` granules
  !! on the Hertz contact stiffness at the top (the softest, under one granule's weight),
  !! period (2 rows + 1) pi sqrt(m_p/k_lin) of a fixed-free chain; at least 2 ms,
  !! at most a quarter of settle_time.
  pure real(wp) function settle_window(m) result(w)
    type(model_t), intent(in) :: m
    real(wp) :: delta, k_lin
    delta = (m%p%m_max*max(m%g, 1.0_wp)/m%gran%normal%k)**(2.0_wp/3.0_wp)
    k_lin = 1.5_wp*m%gran%normal%k*sqrt(delta)
    w = 2.0_wp*(2.0_wp*m%rows + 1.0_wp)*pi*sqrt(m%p%m_max/k_lin)
    w = min(max(w, 2.0e-3_wp), 0.25_wp*m%settle_time)
  end function settle_window

  !> Kinetic energy of the granules, translation and rotation [J].
  real(wp) function kinetic_granules(m, y)
    type(model_t), intent(in) :: m
    real(wp), intent(in), target, contiguous :: y(:)
    type(view_t) :: st
    call view(m%s, y, 0, st)
    if (m%p%dim == 3) then
      kinetic_granules = kinetic_translation(m%p, st%v_h, st%v_v, st%v_d) + &
        kinetic_rotation(m%p, st%omega, st%omega_h, st%omega_v)
    else
      kinetic_granules = kinetic_translation(m%p, st%v_h, st%v_v) + &
        kinetic_rotation(m%p, st%omega)
    end if
  end function kinetic_granules
end module gd_integrate
