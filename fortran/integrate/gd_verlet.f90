!> The velocity Verlet step, LAMMPS's scheme (fix nve, rotation as fix nve/sphere disc).
!!
!! Half kick, drift, forces, half kick: the velocities (container, granules' translation
!! and rotation) take half a step of the rates of the last force evaluation, the
!! positions a whole step at those half-step velocities, the forces are evaluated there
!! (the contact histories advanced by slip times dt and capped inside the evaluation,
!! as LAMMPS's pair styles do), and the velocities take the second half step of the new
!! rates.  The energy ledger and the force fundamentals are kicked with the velocities,
!! so each step adds dt/2 (rate before + rate after): the trapezoid rule on the powers
!! and forces at the force evaluations.  The rates of the last evaluation live in the
!! state's kick block (gd_state), not here: a run resumed or split into several calls
!! steps exactly as one run.
module gd_verlet
  use gd_kinds, only: wp
  use gd_state, only: integrated_size, view_t, view, keep_kick, keep_and_kick, kick_and_drift
  use gd_dynamics, only: dynamics_t, rhs, rhs_scratch_t, container_offset
  use gd_stepper, only: stepper_t
  use gd_wall_list, only: wall_list_t, list_near_walls
  use, intrinsic :: ieee_arithmetic, only: ieee_is_nan
  implicit none
  private
  public :: verlet_t, start_verlet

  !> Velocity Verlet and its scratch: the rate of the integrated part of the state, the
  !! wall list (the granules that may meet a wall at the force evaluation) and the force
  !! evaluation's own arrays.
  type, extends(stepper_t) :: verlet_t
    real(wp), allocatable :: rate(:)   !! (state size)
    type(wall_list_t) :: walls
    type(rhs_scratch_t) :: scratch     !! the force evaluations' arrays, kept from step to step
  contains
    procedure :: step => verlet_step
  end type verlet_t

contains

  !> s: a velocity Verlet stepper of step dt [s] for states of ny entries, looking for
  !! wall contacts within `skin` [m] of the walls.
  subroutine start_verlet(s, ny, dt, skin)
    type(verlet_t), intent(out) :: s
    integer, intent(in) :: ny
    real(wp), intent(in) :: dt, skin
    allocate (s%rate(ny))
    s%dt = dt; s%skin = skin
  end subroutine start_verlet

  !> One velocity Verlet step of length self%dt from time t of a full state y (with its kick
  !! block); when that block is stale (NaN: a new or settled state) the rates are first
  !! evaluated at (t, y), as LAMMPS's setup does before the first step.
  subroutine verlet_step(self, dyn, t, y, pairs, np, fixed)
    class(verlet_t), intent(inout), target :: self
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: t
    real(wp), intent(inout), contiguous, target :: y(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed
    real(wp) :: h
    integer :: ni
    type(view_t) :: st
    h = self%dt
    ni = integrated_size(dyn%s, np)
    call view(dyn%s, y, np, st)
    if (ieee_is_nan(st%kick(1))) then
      call list_near_walls(dyn%box%walls, dyn%p, dyn%s, self%skin, &
                           container_offset(dyn, t, y, fixed), y, self%walls)
      call rhs(dyn, t, y(1:ni), self%rate(1:ni), pairs, np, fixed, .true., &
               near=self%walls%granule(1:self%walls%count), scratch=self%scratch)
      call keep_rates()
    end if
    call kick_and_drift(dyn%s, y, h)                 ! half a kick, the granules' drift
    st%x_m = st%x_m + h*st%v_m                       ! the container's drift
    call list_near_walls(dyn%box%walls, dyn%p, dyn%s, self%skin, &
                         container_offset(dyn, t + h, y, fixed), y, self%walls)
    call rhs(dyn, t + h, y(1:ni), self%rate(1:ni), pairs, np, fixed, .true., advance=h, &
             near=self%walls%granule(1:self%walls%count), scratch=self%scratch)
    call keep_and_kick(dyn%s, y, self%rate(1:ni), h)   ! the rates kept, half a kick
  contains
    !> The kick block takes the rates of the evaluation just made.
    subroutine keep_rates()
      call keep_kick(dyn%s, y, self%rate(1:ni))
    end subroutine keep_rates
  end subroutine verlet_step
end module gd_verlet
