!> The classical fourth-order Runge-Kutta step (the paper: Runge-Kutta, fixed step).
module gd_rk4
  use gd_kinds, only: wp
  use gd_params, only: model_t
  use gd_state, only: integrated_size, live_spans
  use gd_forces, only: rhs, n_diag
  use gd_stepper, only: stepper_t
  use gd_wall_list, only: wall_list_t, list_near_walls
  implicit none
  private
  public :: rk4_t, rk4_stepper

  !> RK4 and its scratch: three stages and a trial state, the wall list and the spans
  !! of the state it leaves to advance.
  type, extends(stepper_t) :: rk4_t
    real(wp), allocatable :: work(:, :)   !! (state size, 4)
    type(wall_list_t) :: walls            !! the granules that may meet a wall in the step
    integer, allocatable :: spans(:, :)   !! (2, count) the entries advanced: [first, last]
  contains
    procedure :: step => rk4_step
  end type rk4_t

contains

  !> An RK4 stepper for states of ny entries.
  function rk4_stepper(ny) result(s)
    integer, intent(in) :: ny
    type(rk4_t) :: s
    allocate (s%work(ny, 4))
  end function rk4_stepper

  !> One classical fourth-order Runge-Kutta step of length m%dt from time t, of the
  !! integrated part of the state in use (gd_state's `integrated_size`): the slip springs
  !! of the pair list's free slots past np have no rate (they are zero, gd_neighbours),
  !! and the list's reference positions are not integrated.  The wall springs are
  !! advanced only for the granules that may meet a wall in the step (gd_wall_list):
  !! the others' are zero with zero rates, and every entry advanced takes the same
  !! arithmetic as in a step of the whole state.  The first evaluation brings the
  !! contact histories within their caps.
  subroutine rk4_step(self, m, t, y, pairs, np, fixed)
    class(rk4_t), intent(inout) :: self
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout), contiguous :: y(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed
    real(wp) :: h, diag(n_diag)
    integer :: ni, i, g, n_spans
    h = m%dt
    ni = integrated_size(m%s, np)
    call list_near_walls(m, t, y, fixed, self%walls)
    associate (u => y(1:ni), k1 => self%work(1:ni, 1), k2 => self%work(1:ni, 2), &
               k3 => self%work(1:ni, 3), yt => self%work(1:ni, 4), &
               near => self%walls%granule(1:self%walls%count))
      call live_spans(m%s, np, near, self%spans, n_spans)
      associate (spans => self%spans(:, 1:n_spans))
        call rhs(m, t, u, k1, pairs, np, fixed, .true., diag, near=near)
        do g = 1, n_spans
          do concurrent (i = spans(1, g):spans(2, g))
            yt(i) = u(i) + 0.5_wp*h*k1(i)
          end do
        end do
        call rhs(m, t + 0.5_wp*h, yt, k2, pairs, np, fixed, .false., diag, near=near)
        do g = 1, n_spans
          do concurrent (i = spans(1, g):spans(2, g))      ! k1 now holds k1 + 2 k2
            k1(i) = k1(i) + 2.0_wp*k2(i); yt(i) = u(i) + 0.5_wp*h*k2(i)
          end do
        end do
        call rhs(m, t + 0.5_wp*h, yt, k3, pairs, np, fixed, .false., diag, near=near)
        do g = 1, n_spans
          do concurrent (i = spans(1, g):spans(2, g))
            k1(i) = k1(i) + 2.0_wp*k3(i); yt(i) = u(i) + h*k3(i)
          end do
        end do
        call rhs(m, t + h, yt, k2, pairs, np, fixed, .false., diag, near=near) ! k2 now holds k4
        do g = 1, n_spans
          do concurrent (i = spans(1, g):spans(2, g))
            u(i) = u(i) + h/6.0_wp*(k1(i) + k2(i))
          end do
        end do
      end associate
    end associate
  end subroutine rk4_step
end module gd_rk4
