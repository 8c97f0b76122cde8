!> Time integration: runs of steps of a stepper (gd_stepper; RK4, gd_rk4; velocity
!! Verlet, gd_verlet) with the pair list kept valid, and settling under gravity.
module gd_integrate
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t
  use gd_state, only: view_t, view, forget_kick
  use gd_neighbours, only: pair_list_t, rebuild_pairs, pairs_stale
  use gd_particles, only: kinetic_translation, kinetic_rotation
  use gd_text, only: real_str
  use, intrinsic :: ieee_arithmetic, only: ieee_is_finite
  use gd_dynamics, only: dynamics_t
  use gd_step, only: step_t, INTEGRATOR_VERLET
  use gd_stepper, only: stepper_t
  use gd_rk4, only: rk4_t, start_rk4
  use gd_verlet, only: verlet_t, start_verlet
  implicit none
  private
  public :: make_stepper, integrate, settle, kinetic_granules, kinetic_ratio, settle_note
  public :: STILL_MOVING

  !> The granules' kinetic energy over sum(m_i g r_i) (kinetic_ratio: the energy of
  !! lifting each granule by its own radius) above which a bed is still moving when its
  !! settling ends [-] (docs/model.md, Sect. 5).  A bed at rest that still rings is far
  !! below it: the built-in sphere damper's 7 kg pour is at 11 after 0.2 s of settling
  !! (its top balls still falling) and at 1.6e-3 after 0.4 s.
  real(wp), parameter :: STILL_MOVING = 0.1_wp

contains

  !> The stepper of `st` for the states of `dyn`, looking for wall contacts within the
  !! skin of the pair list `pl`.
  subroutine make_stepper(dyn, st, pl, stepper)
    type(dynamics_t), intent(in) :: dyn
    type(step_t), intent(in) :: st
    type(pair_list_t), intent(in) :: pl
    class(stepper_t), allocatable, intent(out) :: stepper
    if (st%integrator == INTEGRATOR_VERLET) then
      allocate (verlet_t :: stepper)
    else
      allocate (rk4_t :: stepper)
    end if
    select type (stepper)         ! (made in place, not copied: its arrays are the state's size)
    type is (verlet_t)
      call start_verlet(stepper, dyn%s%size, st%dt, pl%skin)
    type is (rk4_t)
      call start_rk4(stepper, dyn%s%size, st%dt, pl%skin)
    end select
  end subroutine make_stepper

  !> `nsteps` steps of `stepper` from step `istep` (t = istep*dt); a general pair list is
  !! rebuilt before a step whenever it may have gone stale (gd_neighbours: a granule
  !! moved half the skin since the last build), and at no other time.
  subroutine integrate(dyn, pl, stepper, y, pairs, np, istep, nsteps, fixed, err)
    type(dynamics_t), intent(in) :: dyn
    type(pair_list_t), intent(in) :: pl
    class(stepper_t), intent(inout) :: stepper
    real(wp), intent(inout), contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsteps
    logical, intent(in) :: fixed
    type(error_t), intent(inout) :: err
    integer :: k
    do k = 1, nsteps
      if (pl%general) then
        if (pairs_stale(pl, dyn%s, y)) call rebuild_pairs(pl, dyn%p, dyn%s, dyn%gran, y, &
                                                          pairs, np, err)
        if (err%code /= 0) return
      end if
      if (fixed) then
        call stepper%step(dyn, 0.0_wp, y, pairs, np, fixed)
      else
        call stepper%step(dyn, istep*stepper%dt, y, pairs, np, fixed)
        istep = istep + 1
      end if
    end do
  end subroutine integrate

  !> Settle under gravity in the resting container (docs/model.md, Sect. 5), held at its rest
  !! position (the static deflection of a vertical primary); ledger reset.
  !!
  !! Done when the granules' kinetic energy has stayed below 1e-8 of n m_p g r for a
  !! whole settle window (gd_step), checked 40 times a window: a bed still ringing in
  !! its slowest mode passes through low kinetic energy twice a period but cannot stay
  !! there for two periods, so it cannot stop on a turning point.  At most settle_time;
  !! `moving` is the bed's kinetic_ratio when settling ends, `at_rest` whether it ended
  !! by that test (settle_note says what a bed still moving at the limit means).
  subroutine settle(dyn, st, pl, y, pairs, np, t_used, moving, at_rest, err)
    type(dynamics_t), intent(in) :: dyn
    type(step_t), intent(in) :: st
    type(pair_list_t), intent(in) :: pl
    real(wp), intent(inout), target, contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    real(wp), intent(out) :: t_used   !! settling time actually used [s]
    real(wp), intent(out) :: moving   !! kinetic_ratio at the end [-]
    logical, intent(out) :: at_rest   !! ended by the test of rest (or had nothing to settle)
    type(error_t), intent(inout) :: err
    class(stepper_t), allocatable :: stepper
    type(view_t) :: sv
    integer(i8) :: kmax, k, quiet, dummy
    integer :: check
    real(wp) :: tol
    t_used = 0.0_wp; moving = 0.0_wp; at_rest = .true.
    if (dyn%p%n == 0 .or. st%settle_time <= 0.0_wp) return
    call make_stepper(dyn, st, pl, stepper)
    kmax = max(1_i8, nint(st%settle_time/st%dt, i8))
    check = int(max(1_i8, min(kmax, nint(st%settle_window/40.0_wp/st%dt, i8))))
    tol = 1.0e-8_wp*dyn%p%n*dyn%p%m_max*max(dyn%g, 1.0_wp)*dyn%p%r_max
    k = 0; quiet = 0; dummy = 0
    do while (k < kmax)
      call integrate(dyn, pl, stepper, y, pairs, np, dummy, int(min(int(check, i8), kmax - k)), &
                     .true., err)
      if (err%code /= 0) return
      k = k + check
      if (kinetic_granules(dyn, y) < tol) then
        quiet = quiet + check
      else
        quiet = 0
      end if
      if (quiet*st%dt >= st%settle_window) exit
    end do
    t_used = min(k, kmax)*st%dt
    at_rest = quiet*st%dt >= st%settle_window
    moving = kinetic_ratio(dyn, y)
    call view(dyn%s, y, np, sv)
    sv%x_m = dyn%primary%x_rest; sv%v_m = 0.0_wp
    sv%ledger = 0.0_wp
    sv%impulse = 0.0_wp
    call forget_kick(dyn%s, y)     ! the held container's rates are not the driven one's
  end subroutine settle

  !> Kinetic energy of the granules, translation and rotation [J].
  real(wp) function kinetic_granules(dyn, y)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in), target, contiguous :: y(:)
    type(view_t) :: sv
    call view(dyn%s, y, 0, sv)
    if (dyn%p%dim == 3) then
      kinetic_granules = kinetic_translation(dyn%p, sv%v_h, sv%v_v, sv%v_d) + &
        kinetic_rotation(dyn%p, sv%omega, sv%omega_h, sv%omega_v)
    else
      kinetic_granules = kinetic_translation(dyn%p, sv%v_h, sv%v_v) + &
        kinetic_rotation(dyn%p, sv%omega)
    end if
  end function kinetic_granules

  !> The granules' kinetic energy (kinetic_granules) over sum(m_i g r_i), the energy of
  !! lifting each granule by its own radius, g at least 1 m/s^2 (as the test of rest in
  !! settle takes it, so a bed without gravity has a scale too) [-].  A granule falling
  !! from a height h has h/r; one spinning at w about its axis, (I/(m r^2)) r w^2/(2 g).
  real(wp) function kinetic_ratio(dyn, y)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in), target, contiguous :: y(:)
    kinetic_ratio = 0.0_wp
    if (dyn%p%n == 0) return
    kinetic_ratio = kinetic_granules(dyn, y)/(sum(dyn%p%mass*dyn%p%radius)*max(dyn%g, 1.0_wp))
  end function kinetic_ratio

  !> One line for a bed still moving when its settling ended (settle ran to settle_time,
  !! not `at_rest`, and its kinetic_ratio, `moving`, is above STILL_MOVING): the
  !! excitation then starts with granules in the air; empty otherwise.
  function settle_note(st, at_rest, moving) result(note)
    type(step_t), intent(in) :: st
    logical, intent(in) :: at_rest
    real(wp), intent(in) :: moving
    character(len=:), allocatable :: note
    note = ''
    if (at_rest .or. .not. moving > STILL_MOVING) return
    note = 'the bed was still moving when its settling ended (its kinetic energy after the '// &
      'whole run.settle_time = '//real_str(st%settle_time)//' s is '// &
      real_str(three_digits(moving))//' times that of lifting each granule by its radius; at '// &
      'rest it is below '//real_str(STILL_MOVING)//'): raise run.settle_time'
  contains
    real(wp) function three_digits(x)     ! x > 0 to 3 significant digits (inf as it is)
      real(wp), intent(in) :: x
      real(wp) :: unit
      three_digits = x
      if (.not. ieee_is_finite(x)) return
      unit = 10.0_wp**(floor(log10(x)) - 2)
      three_digits = nint(x/unit)*unit
    end function three_digits
  end function settle_note
end module gd_integrate
