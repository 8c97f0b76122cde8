!> A stage of the classical Runge-Kutta step (gd_rk4) as the force evaluation takes it:
!! what to do with the granules' rates as they are made.
!!
!! The granules' block of the state (positions and velocities, gd_state's `granules`)
!! is most of a large bed's state.  Storing its rates at each evaluation and reading
!! them back for the stage arithmetic sweeps it twice more per stage, through memory
!! once the bed outgrows the cache; so the evaluation (gd_forces's rhs) hands each
!! column of rates to `take`, which does the stage's arithmetic on it at once.  The
!! arithmetic is the same as RK4's on stored rates, entry by entry, and so are the
!! numbers.  With u the step's start, acc the weighted sum of the rates so far, k the
!! rate just made and `next` the next evaluation's state:
!!
!! - first stage:  acc = k;            next = u + c k   (c = h/2)
!! - middle stages: acc = acc + 2 k;   next = u + c k   (c = h/2, then h)
!! - last stage:   u = u + c (acc + k)                  (c = h/6)
module gd_stage
  use gd_kinds, only: wp
  implicit none
  private
  public :: stage_t, take, STAGE_FIRST, STAGE_MIDDLE, STAGE_LAST

  integer, parameter :: STAGE_FIRST = 1, STAGE_MIDDLE = 2, STAGE_LAST = 3

  !> One stage: its kind, its coefficient c [s] and the granule blocks (n, columns) of
  !! the step's start, the weighted sum of rates and the next evaluation's state.
  type :: stage_t
    integer :: kind = STAGE_FIRST
    real(wp) :: c = 0.0_wp
    real(wp), pointer, contiguous :: u(:, :) => null(), acc(:, :) => null()
    real(wp), pointer, contiguous :: next(:, :) => null()
  end type stage_t

contains

  !> The stage's arithmetic on column `col` of the granule block, whose rates (one a
  !! granule, in the column's units per second) are k.
  subroutine take(stage, col, k)
    type(stage_t), intent(in) :: stage
    integer, intent(in) :: col
    real(wp), intent(in), contiguous :: k(:)
    integer :: i
    associate (u => stage%u(:, col), acc => stage%acc(:, col), c => stage%c)
      select case (stage%kind)
      case (STAGE_FIRST)
        do concurrent (i = 1:size(k))
          acc(i) = k(i); stage%next(i, col) = u(i) + c*k(i)
        end do
      case (STAGE_MIDDLE)
        do concurrent (i = 1:size(k))
          acc(i) = acc(i) + 2.0_wp*k(i); stage%next(i, col) = u(i) + c*k(i)
        end do
      case default
        do concurrent (i = 1:size(k))
          u(i) = u(i) + c*(acc(i) + k(i))
        end do
      end select
    end associate
  end subroutine take
end module gd_stage
