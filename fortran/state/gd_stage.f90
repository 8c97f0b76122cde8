!> A stage of the classical Runge-Kutta step (gd_rk4) as the force evaluation takes it:
!! what to do with the granules' rates as they are made.
!!
!! The granules' block of the state (positions and velocities, gd_state's `granules`)
!! is most of a large bed's state.  Storing its rates at each evaluation and reading
!! them back for the stage arithmetic sweeps it twice more per stage, through memory
!! once the bed outgrows the cache; so the evaluation (gd_dynamics's rhs) hands its
!! columns of rates, three at a time, to `take3`, which does the stage's arithmetic on
!! them at once (column by column through `take`, or, where threads share a long pass,
!! in one pass over the granules).  The
!! arithmetic is the same as RK4's on stored rates, entry by entry, and so are the
!! numbers.  With u the step's start, acc the weighted sum of the rates so far, k the
!! rate just made and `next` the next evaluation's state:
!!
!! - first stage:  acc = k;            next = u + c k   (c = h/2)
!! - middle stages: acc = acc + 2 k;   next = u + c k   (c = h/2, then h)
!! - last stage:   u = u + c (acc + k)                  (c = h/6)
!!
!! RK4 does the same arithmetic on the rest of the state with `trial`, `middle` and
!! `last`; `take3`'s shared pass writes the formulas once more, for three columns.
module gd_stage
  use gd_kinds, only: wp
  use gd_blocks, only: shared
  implicit none
  private
  public :: stage_t, take, take3, trial, middle, last, STAGE_FIRST, STAGE_MIDDLE, STAGE_LAST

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
    select case (stage%kind)
    case (STAGE_FIRST)
      call first(stage%u(:, col), stage%c, k, stage%acc(:, col), stage%next(:, col))
    case (STAGE_MIDDLE)
      call middle(stage%u(:, col), stage%c, k, stage%acc(:, col), stage%next(:, col))
    case default
      call last(stage%u(:, col), stage%c, stage%acc(:, col), k)
    end select
  end subroutine take

  !> take on three columns col, col + 1, col + 2 of rates k1, k2, k3 at once (one pass
  !! that threads share, the same arithmetic entry by entry as take's).
  subroutine take3(stage, col, k1, k2, k3)
    type(stage_t), intent(in) :: stage
    integer, intent(in) :: col
    real(wp), intent(in), contiguous :: k1(:), k2(:), k3(:)
    integer :: i
    if (.not. shared(3*size(k1))) then      ! column by column, as take
      call take(stage, col, k1); call take(stage, col + 1, k2); call take(stage, col + 2, k3)
      return
    end if
    associate (u => stage%u, acc => stage%acc, nx => stage%next, c => stage%c)
      select case (stage%kind)
      case (STAGE_FIRST)
        !$omp parallel do simd schedule(static)
        do i = 1, size(k1)
          acc(i, col) = k1(i); nx(i, col) = u(i, col) + c*k1(i)
          acc(i, col + 1) = k2(i); nx(i, col + 1) = u(i, col + 1) + c*k2(i)
          acc(i, col + 2) = k3(i); nx(i, col + 2) = u(i, col + 2) + c*k3(i)
        end do
        !$omp end parallel do simd
      case (STAGE_MIDDLE)
        !$omp parallel do simd schedule(static)
        do i = 1, size(k1)
          acc(i, col) = acc(i, col) + 2.0_wp*k1(i); nx(i, col) = u(i, col) + c*k1(i)
          acc(i, col + 1) = acc(i, col + 1) + 2.0_wp*k2(i); nx(i, col + 1) = u(i, col + 1) + c*k2(i)
          acc(i, col + 2) = acc(i, col + 2) + 2.0_wp*k3(i); nx(i, col + 2) = u(i, col + 2) + c*k3(i)
        end do
        !$omp end parallel do simd
      case default
        !$omp parallel do simd schedule(static)
        do i = 1, size(k1)
          u(i, col) = u(i, col) + c*(acc(i, col) + k1(i))
          u(i, col + 1) = u(i, col + 1) + c*(acc(i, col + 1) + k2(i))
          u(i, col + 2) = u(i, col + 2) + c*(acc(i, col + 2) + k3(i))
        end do
        !$omp end parallel do simd
      end select
    end associate
  end subroutine take3

  !> The first stage on entries of rates k: acc = k, next = u + c k.
  subroutine first(u, c, k, acc, next)
    real(wp), intent(in), contiguous :: u(:), k(:)
    real(wp), intent(in) :: c
    real(wp), intent(out), contiguous :: acc(:), next(:)
    integer :: i
    if (.not. shared(size(k))) then
      do concurrent (i = 1:size(k))
        acc(i) = k(i); next(i) = u(i) + c*k(i)
      end do
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(k)
      acc(i) = k(i); next(i) = u(i) + c*k(i)
    end do
    !$omp end parallel do simd
  end subroutine first

  !> A trial state from rates k alone: next = u + c k (the first stage, its rates
  !! already in acc).
  subroutine trial(u, c, k, next)
    real(wp), intent(in), contiguous :: u(:), k(:)
    real(wp), intent(in) :: c
    real(wp), intent(out), contiguous :: next(:)
    integer :: i
    if (.not. shared(size(k))) then
      do concurrent (i = 1:size(k))
        next(i) = u(i) + c*k(i)
      end do
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(k)
      next(i) = u(i) + c*k(i)
    end do
    !$omp end parallel do simd
  end subroutine trial

  !> A middle stage on entries of rates k: acc = acc + 2 k, next = u + c k.
  subroutine middle(u, c, k, acc, next)
    real(wp), intent(in), contiguous :: u(:), k(:)
    real(wp), intent(in) :: c
    real(wp), intent(inout), contiguous :: acc(:)
    real(wp), intent(out), contiguous :: next(:)
    integer :: i
    if (.not. shared(size(k))) then
      do concurrent (i = 1:size(k))
        acc(i) = acc(i) + 2.0_wp*k(i); next(i) = u(i) + c*k(i)
      end do
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(k)
      acc(i) = acc(i) + 2.0_wp*k(i); next(i) = u(i) + c*k(i)
    end do
    !$omp end parallel do simd
  end subroutine middle

  !> The last stage on entries of rates k: u = u + c (acc + k).
  subroutine last(u, c, acc, k)
    real(wp), intent(inout), contiguous :: u(:)
    real(wp), intent(in) :: c
    real(wp), intent(in), contiguous :: acc(:), k(:)
    integer :: i
    if (.not. shared(size(k))) then
      do concurrent (i = 1:size(k))
        u(i) = u(i) + c*(acc(i) + k(i))
      end do
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(k)
      u(i) = u(i) + c*(acc(i) + k(i))
    end do
    !$omp end parallel do simd
  end subroutine last
end module gd_stage
