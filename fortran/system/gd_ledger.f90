!> The energy ledger and the force fundamentals: their rates, integrated with the motion.
!!
!! The contacts report what they dissipate and store in a `tally_t` (gd_contact's sums,
!! which the contact loops fill); here those sums and the drive's work become the rates
!! of the ledger's entries, and the force of the granules on the container the rates of
!! its Fourier integrals.
module gd_ledger
  use gd_kinds, only: wp
  use gd_state, only: LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, &
    LEDGER_NORMAL_GRANULE, LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE, IMPULSE_COS, &
    IMPULSE_SIN
  use gd_contact, only: tally_t
  use gd_drive, only: drive_t, DRIVE_CONTAINER
  use gd_primary, only: primary_t
  use gd_particles, only: particles_t, momentum_sum
  implicit none
  private
  public :: ledger_rates, impulse_rates, book_shed

contains

  !> Rates of the ledger's entries [W].  The work input: base drive, the base pushes the
  !! spring-damper with -(K x + C xd) and moves at vb; container drive, the container
  !! pushes the granules with -f_axis and moves at vm (docs/model.md, Sect. 9); a measured
  !! signal, the pseudo-forces' work in the driven frame (v_axis: the granules' velocities
  !! along the axis).  Then the dissipation by mechanism from the contacts' tally.
  !! Velocity Verlet evaluates its forces at the half-step velocities and applies them over
  !! two half kicks that end at the step's end: the work of a force is then h F . v(t + h)
  !! exactly, so the products of a force with a velocity take that velocity, `xd_end`
  !! (the primary's damper), `vm_end` and v_axis + hh a_axis (the pseudo-force's work:
  !! the granules' accelerations along the axis, `a_axis`, over the half step `hh`), when
  !! given; RK4 takes the velocities of its stage.
  pure subroutine ledger_rates(drive, primary, p, fixed, x, xd, vb, vm, f_axis, a_frame, v_axis, &
                              tally, rate, xd_end, vm_end, a_axis, hh)
    type(drive_t), intent(in) :: drive
    type(primary_t), intent(in) :: primary
    type(particles_t), intent(in) :: p
    logical, intent(in) :: fixed
    real(wp), intent(in) :: x, xd      !! spring extension [m] and its rate [m/s] (base drive)
    real(wp), intent(in) :: vb, vm     !! base and container velocity [m/s]
    real(wp), intent(in) :: f_axis     !! force of the granules on the container [N]
    real(wp), intent(in) :: a_frame    !! acceleration of the measured frame [m/s^2]
    real(wp), intent(in) :: v_axis(:)  !! [m/s]
    type(tally_t), intent(in) :: tally
    real(wp), intent(out) :: rate(:)   !! (n_ledger)
    real(wp), intent(in), optional :: xd_end, vm_end   !! [m/s]
    real(wp), intent(in), optional :: a_axis(:)        !! [m/s^2]
    real(wp), intent(in), optional :: hh               !! [s]
    real(wp) :: xd_work, vm_work
    xd_work = xd; vm_work = vm
    if (present(xd_end)) xd_work = xd_end
    if (present(vm_end)) vm_work = vm_end
    if (drive%measured) then
      if (present(a_axis)) then      ! (the velocities at the step's end made only here)
        rate(LEDGER_INPUT) = -a_frame*momentum_sum(p, v_axis + hh*a_axis)
      else
        rate(LEDGER_INPUT) = -a_frame*momentum_sum(p, v_axis)
      end if
      if (drive%kind /= DRIVE_CONTAINER) rate(LEDGER_INPUT) = rate(LEDGER_INPUT) - &
        a_frame*primary%M*vm_work
      rate(LEDGER_PRIMARY_DAMPER) = merge(0.0_wp, primary%C*xd*xd_work, &
        drive%kind == DRIVE_CONTAINER)
    else if (drive%kind == DRIVE_CONTAINER) then
      rate(LEDGER_INPUT) = merge(0.0_wp, -f_axis*vm, fixed)
      rate(LEDGER_PRIMARY_DAMPER) = 0.0_wp
    else
      rate(LEDGER_INPUT) = -(primary%K*x + primary%C*xd)*vb
      rate(LEDGER_PRIMARY_DAMPER) = primary%C*xd*xd_work
    end if
    rate(LEDGER_NORMAL_WALL) = tally%p_normal_wall
    rate(LEDGER_NORMAL_GRANULE) = tally%p_normal_granule
    rate(LEDGER_FRICTION_WALL) = tally%p_friction_wall
    rate(LEDGER_FRICTION_GRANULE) = tally%p_friction_granule
  end subroutine ledger_rates

  !> Rates of int F cos(w t) dt and int F sin(w t) dt of the force f_axis [N] on the
  !! container (exact fundamentals of an impulsive force; zero while settling)  [N]
  pure subroutine impulse_rates(omega, t, fixed, f_axis, rate)
    real(wp), intent(in) :: omega      !! the drive's [rad/s]
    real(wp), intent(in) :: t, f_axis
    logical, intent(in) :: fixed
    real(wp), intent(out) :: rate(:)   !! (n_impulse)
    if (fixed) then
      rate(IMPULSE_COS) = 0.0_wp; rate(IMPULSE_SIN) = 0.0_wp
    else
      rate(IMPULSE_COS) = f_axis*cos(omega*t)
      rate(IMPULSE_SIN) = f_axis*sin(omega*t)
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
