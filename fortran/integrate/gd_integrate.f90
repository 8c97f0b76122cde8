!> Time integration: the classical fourth-order Runge-Kutta step (paper: Runge-Kutta,
!! fixed step), runs of steps with the pair list kept valid, and settling under gravity.
module gd_integrate
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t
  use gd_state, only: n_ledger, n_impulse
  use gd_params, only: model_t
  use gd_neighbours, only: rebuild_pairs, pairs_stale
  use gd_forces, only: rhs, n_diag
  implicit none
  private
  public :: rk4_step, integrate, settle, kinetic_granules

contains

  !> One classical fourth-order Runge-Kutta step of length m%dt from time t, of the
  !! integrated part of the state in use, y(1:m%s%xi_pair + np): the slip springs of
  !! the pair list's free slots past np have no rate (they are zero, gd_neighbours),
  !! and the list's reference positions past m%s%integrated are not integrated.
  subroutine rk4_step(m, t, y, pairs, np, work, fixed)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(inout) :: work(:, :)   !! (size(y), 4) scratch
    logical, intent(in) :: fixed
    real(wp) :: h, diag(n_diag)
    integer :: ni, i
    h = m%dt
    ni = m%s%xi_pair + np
    associate (u => y(1:ni), k1 => work(1:ni, 1), k2 => work(1:ni, 2), k3 => work(1:ni, 3), &
               yt => work(1:ni, 4))
      call rhs(m, t, u, k1, pairs, np, fixed, .true., diag)
      yt = u + 0.5_wp*h*k1
      call rhs(m, t + 0.5_wp*h, yt, k2, pairs, np, fixed, .false., diag)
      do concurrent (i = 1:ni)                ! k1 now holds k1 + 2 k2
        k1(i) = k1(i) + 2.0_wp*k2(i); yt(i) = u(i) + 0.5_wp*h*k2(i)
      end do
      call rhs(m, t + 0.5_wp*h, yt, k3, pairs, np, fixed, .false., diag)
      do concurrent (i = 1:ni)
        k1(i) = k1(i) + 2.0_wp*k3(i); yt(i) = u(i) + h*k3(i)
      end do
      call rhs(m, t + h, yt, k2, pairs, np, fixed, .false., diag) ! k2 now holds k4
      u = u + h/6.0_wp*(k1 + k2)
    end associate
  end subroutine rk4_step

  !> `nsteps` RK4 steps from step `istep` (t = istep*dt); a general pair list is
  !! rebuilt before a step whenever it may have gone stale (gd_neighbours: a granule
  !! moved half the skin since the last build), and at no other time.
  subroutine integrate(m, y, pairs, np, istep, nsteps, fixed, work, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsteps
    logical, intent(in) :: fixed
    real(wp), intent(inout) :: work(:, :)
    type(error_t), intent(inout) :: err
    integer :: k
    do k = 1, nsteps
      if (m%general) then
        if (pairs_stale(m, y)) call rebuild_pairs(m, y, pairs, np, err)
        if (err%code /= 0) return
      end if
      if (fixed) then
        call rk4_step(m, 0.0_wp, y, pairs, np, work, fixed)
      else
        call rk4_step(m, istep*m%dt, y, pairs, np, work, fixed)
        istep = istep + 1
      end if
    end do
  end subroutine integrate

  !> Settle under gravity in the resting container (MODEL.md Sect. 4), held at its rest
  !! position (the static deflection of a vertical primary); ledger reset.
  !!
  !! Done when the granules' kinetic energy has stayed below 1e-8 of n m_p g r for a
  !! whole `settle_window`, checked 40 times a window: a bed still ringing in its
  !! slowest mode passes through low kinetic energy twice a period but cannot stay
  !! there for two periods, so it cannot stop on a turning point.  At most settle_time.
  subroutine settle(m, y, pairs, np, t_used, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    real(wp), intent(out) :: t_used   !! settling time actually used [s]
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: work(:, :)
    integer(i8) :: kmax, k, quiet, dummy
    integer :: check
    real(wp) :: tol, window
    t_used = 0.0_wp
    if (m%n == 0 .or. m%settle_time <= 0.0_wp) return
    allocate (work(size(y), 4))
    kmax = max(1_i8, nint(m%settle_time/m%dt, i8))
    window = settle_window(m)
    check = int(max(1_i8, min(kmax, nint(window/40.0_wp/m%dt, i8))))
    tol = 1.0e-8_wp*m%n*m%m_p*max(m%g, 1.0_wp)*m%r
    k = 0; quiet = 0; dummy = 0
    do while (k < kmax)
      call integrate(m, y, pairs, np, dummy, int(min(int(check, i8), kmax - k)), .true., work, err)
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
    y(m%s%x_m) = m%x_rest; y(m%s%v_m) = 0.0_wp
    y(m%s%ledger + 1:m%s%ledger + n_ledger) = 0.0_wp
    y(m%s%impulse + 1:m%s%impulse + n_impulse) = 0.0_wp
  end subroutine settle

  !> Twice the period of the bed's slowest vertical mode [s]: a column of `rows` granules
  !! on the Hertz contact stiffness at the top (the softest, under one granule's weight),
  !! period (2 rows + 1) pi sqrt(m_p/k_lin) of a fixed-free chain; at least 2 ms,
  !! at most a quarter of settle_time.
  pure real(wp) function settle_window(m) result(w)
    type(model_t), intent(in) :: m
    real(wp) :: delta, k_lin
    delta = (m%m_p*max(m%g, 1.0_wp)/m%gran%k)**(2.0_wp/3.0_wp)
    k_lin = 1.5_wp*m%gran%k*sqrt(delta)
    w = 2.0_wp*(2.0_wp*m%rows + 1.0_wp)*pi*sqrt(m%m_p/k_lin)
    w = min(max(w, 2.0e-3_wp), 0.25_wp*m%settle_time)
  end function settle_window

  !> Kinetic energy of the granules, translation and rotation [J].
  pure real(wp) function kinetic_granules(m, y)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: y(:)
    associate (o => m%s, n => m%n)
      kinetic_granules = 0.5_wp*m%m_p*(sum(y(o%v_h + 1:o%v_h + n)**2) + &
        sum(y(o%v_v + 1:o%v_v + n)**2)) + 0.5_wp*m%I_p*sum(y(o%omega + 1:o%omega + n)**2)
    end associate
  end function kinetic_granules
end module gd_integrate
