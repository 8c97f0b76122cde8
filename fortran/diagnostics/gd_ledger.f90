!> The energy ledger and the force fundamentals: their rates, integrated with the motion.
!!
!! The contacts report what they dissipate and store in a `tally_t` (gd_forces fills it);
!! here those sums and the drive's work become the rates of the ledger's entries, and the
!! force of the granules on the container the rates of its Fourier integrals.
module gd_ledger
  use gd_kinds, only: wp
  use gd_state, only: LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, &
    LEDGER_NORMAL_GRANULE, LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE, IMPULSE_COS, &
    IMPULSE_SIN
  use gd_params, only: model_t, DRIVE_CONTAINER
  use gd_particles, only: momentum_sum
  implicit none
  private
  public :: tally_t, ledger_rates, impulse_rates, book_shed

  !> Sums over the contacts besides their forces (pair contacts, then wall contacts).
  type :: tally_t
    real(wp) :: p_normal_granule = 0.0_wp, p_normal_wall = 0.0_wp     !! normal damping power [W]
    real(wp) :: p_friction_granule = 0.0_wp, p_friction_wall = 0.0_wp !! friction power [W]
    real(wp) :: shed_granule = 0.0_wp, shed_wall = 0.0_wp  !! energy shed by the caps' projection [J]
    real(wp) :: u_el = 0.0_wp    !! elastic energy of all contacts [J]
    real(wp) :: dmax = 0.0_wp    !! largest overlap [m]
    integer :: imax = 0          !! its granule
  end type tally_t

contains

  !> Rates of the ledger's entries [W].  The work input: base drive, the base pushes the
  !! spring-damper with -(K x + C xd) and moves at vb; container drive, the container
  !! pushes the granules with -f_axis and moves at vm (docs/model.md, Sect. 9); a measured
  !! signal, the pseudo-forces' work in the driven frame (v_axis: the granules' velocities
  !! along the axis).  Then the dissipation by mechanism from the contacts' tally.
  pure subroutine ledger_rates(m, fixed, x, xd, vb, vm, f_axis, a_frame, v_axis, tally, rate)
    type(model_t), intent(in) :: m
    logical, intent(in) :: fixed
    real(wp), intent(in) :: x, xd      !! spring extension [m] and its rate [m/s] (base drive)
    real(wp), intent(in) :: vb, vm     !! base and container velocity [m/s]
    real(wp), intent(in) :: f_axis     !! force of the granules on the container [N]
    real(wp), intent(in) :: a_frame    !! acceleration of the measured frame [m/s^2]
    real(wp), intent(in) :: v_axis(:)  !! [m/s]
    type(tally_t), intent(in) :: tally
    real(wp), intent(out) :: rate(:)   !! (n_ledger)
    if (m%measured) then
      rate(LEDGER_INPUT) = -a_frame*(momentum_sum(m%p, v_axis) + &
        merge(0.0_wp, m%M*vm, m%drive == DRIVE_CONTAINER))
      rate(LEDGER_PRIMARY_DAMPER) = merge(0.0_wp, m%C*xd*xd, m%drive == DRIVE_CONTAINER)
    else if (m%drive == DRIVE_CONTAINER) then
      rate(LEDGER_INPUT) = merge(0.0_wp, -f_axis*vm, fixed)
      rate(LEDGER_PRIMARY_DAMPER) = 0.0_wp
    else
      rate(LEDGER_INPUT) = -(m%K*x + m%C*xd)*vb
      rate(LEDGER_PRIMARY_DAMPER) = m%C*xd*xd
    end if
    rate(LEDGER_NORMAL_WALL) = tally%p_normal_wall
    rate(LEDGER_NORMAL_GRANULE) = tally%p_normal_granule
    rate(LEDGER_FRICTION_WALL) = tally%p_friction_wall
    rate(LEDGER_FRICTION_GRANULE) = tally%p_friction_granule
  end subroutine ledger_rates

  !> Rates of int F cos(w t) dt and int F sin(w t) dt of the force f_axis [N] on the
  !! container (exact fundamentals of an impulsive force; zero while settling)  [N]
  pure subroutine impulse_rates(m, t, fixed, f_axis, rate)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t, f_axis
    logical, intent(in) :: fixed
    real(wp), intent(out) :: rate(:)   !! (n_impulse)
    if (fixed) then
      rate(IMPULSE_COS) = 0.0_wp; rate(IMPULSE_SIN) = 0.0_wp
    else
      rate(IMPULSE_COS) = f_axis*cos(m%omega*t)
      rate(IMPULSE_SIN) = f_axis*sin(m%omega*t)
    end if
  end subroutine impulse_rates

  !> Book the energy the caps' projection shed (tally) as friction in the ledger [J].
  pure subroutine book_shed(tally, ledger)
    type(tally_t), intent(in) :: tally
    real(wp), intent(inout) :: ledger(:)   !! (n_ledger)
    ledger(LEDGER_FRICTION_WALL) = ledger(LEDGER_FRICTION_WALL) + tally%shed_wall
    ledger(LEDGER_FRICTION_GRANULE) = ledger(LEDGER_FRICTION_GRANULE) + tally%shed_granule
  end subroutine book_shed
end module gd_ledger
