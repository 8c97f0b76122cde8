!> The stepper interface: one time step of the whole state, whatever the scheme.
!!
!! A stepper advances the integrated part of a state (gd_state's `integrated_size`) by
!! m%dt from time t with the pair list held fixed; it owns its scratch, nothing else.
!! The contact histories are brought within their caps once a step (the `project` of
!! gd_forces's rhs) and the energy they shed is booked in the ledger.
module gd_stepper
  use gd_kinds, only: wp
  use gd_params, only: model_t
  implicit none
  private
  public :: stepper_t

  type, abstract :: stepper_t
  contains
    procedure(step_interface), deferred :: step
  end type stepper_t

  abstract interface
    !> One step of length m%dt from time t (fixed: the container held, the base still).
    subroutine step_interface(self, m, t, y, pairs, np, fixed)
      import :: stepper_t, model_t, wp
      class(stepper_t), intent(inout), target :: self
      type(model_t), intent(in) :: m
      real(wp), intent(in) :: t
      real(wp), intent(inout), contiguous, target :: y(:)
      integer, intent(in) :: pairs(:, :), np
      logical, intent(in) :: fixed
    end subroutine step_interface
  end interface
end module gd_stepper
