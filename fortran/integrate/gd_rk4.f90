!> The classical fourth-order Runge-Kutta step (the paper: Runge-Kutta, fixed step).
module gd_rk4
  use gd_kinds, only: wp
  use gd_state, only: integrated_size, live_spans, view_t, view, LEDGER_FRICTION_WALL, &
    LEDGER_FRICTION_GRANULE
  use gd_dynamics, only: dynamics_t, rhs, rhs_scratch_t, container_offset, &
    slip_spring_energies
  use gd_stepper, only: stepper_t
  use gd_wall_list, only: wall_list_t, list_near_walls
  use gd_stage, only: stage_t, trial, middle, last, STAGE_FIRST, STAGE_MIDDLE, STAGE_LAST
  implicit none
  private
  public :: rk4_t, start_rk4

  !> RK4 and its scratch: the weighted sum of the rates, a rate and two trial states
  !! (one read while the other is written), the wall list, the spans of the state it
  !! advances itself and the force evaluations' own arrays.
  type, extends(stepper_t) :: rk4_t
    real(wp), allocatable :: work(:, :)   !! (state size, 4)
    type(wall_list_t) :: walls            !! the granules that may meet a wall in the step
    integer, allocatable :: spans(:, :)   !! (2, count) the entries advanced: [first, last]
    type(rhs_scratch_t) :: scratch        !! the force evaluations' arrays, kept from step to step
  contains
    procedure :: step => rk4_step
  end type rk4_t

contains

  !> s: an RK4 stepper of step dt [s] for states of ny entries, looking for wall contacts
  !! within `skin` [m] of the walls.
  subroutine start_rk4(s, ny, dt, skin)
    type(rk4_t), intent(out) :: s
    integer, intent(in) :: ny
    real(wp), intent(in) :: dt, skin
    allocate (s%work(ny, 4))
    s%dt = dt; s%skin = skin
  end subroutine start_rk4

  !> One classical fourth-order Runge-Kutta step of length self%dt from time t, of the
  !! integrated part of the state in use (gd_state's `integrated_size`): the slip springs
  !! of the pair list's free slots past np have no rate (they are zero, gd_neighbours),
  !! and the list's reference positions are not integrated.  The wall springs are
  !! advanced only for the granules that may meet a wall in the step (gd_wall_list):
  !! the others' are zero with zero rates.  The granules' positions and velocities take
  !! their stage arithmetic inside each evaluation (gd_stage), the rest of the state
  !! here; every entry takes the same arithmetic as in a step of stored rates.  The first
  !! evaluation brings the contact histories within their caps.  The friction entries of
  !! the ledger integrate the work the friction forces take from the bodies; the change
  !! of the slip springs' energy over the step, from the capped springs at its start to
  !! the springs at its end, is booked here, exactly (a spring's energy is a function of
  !! the state, as the contacts' elastic energy is).
  subroutine rk4_step(self, dyn, t, y, pairs, np, fixed)
    class(rk4_t), intent(inout), target :: self
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: t
    real(wp), intent(inout), contiguous, target :: y(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed
    real(wp) :: h
    real(wp) :: u_wall, u_pair, u_wall_end, u_pair_end   !! the slip springs' energy [J]
    integer :: ni, g, n_spans
    type(stage_t) :: stage
    type(view_t) :: st
    real(wp), pointer, contiguous :: next_a(:, :), next_b(:, :)   !! the trial states' granules
    h = self%dt
    ni = integrated_size(dyn%s, np)
    call list_near_walls(dyn%box%walls, dyn%p, dyn%s, self%skin, container_offset(dyn, t, y, fixed), &
                         y, self%walls)
    associate (u => y(1:ni), acc => self%work(1:ni, 1), k => self%work(1:ni, 2), &
               ya => self%work(1:ni, 3), yb => self%work(1:ni, 4), &
               near => self%walls%granule(1:self%walls%count))
      call live_spans(dyn%s, np, near, .false., self%spans, n_spans)
      associate (spans => self%spans(:, 1:n_spans))
        stage%u => granules_of(u); stage%acc => granules_of(acc)
        next_a => granules_of(ya); next_b => granules_of(yb)
        stage%kind = STAGE_FIRST; stage%c = 0.5_wp*h; stage%next => next_a
        call rhs(dyn, t, u, acc, pairs, np, fixed, .true., near=near, stage=stage, &
                 scratch=self%scratch)
        call slip_spring_energies(dyn, u, pairs, np, u_wall, u_pair, near=near)
        do g = 1, n_spans            ! the rest of the state, span by span (acc holds k1)
          associate (e => spans(1, g), f => spans(2, g))
            call trial(u(e:f), 0.5_wp*h, acc(e:f), ya(e:f))
          end associate
        end do
        stage%kind = STAGE_MIDDLE; stage%next => next_b
        call rhs(dyn, t + 0.5_wp*h, ya, k, pairs, np, fixed, .false., near=near, stage=stage, &
                 scratch=self%scratch)
        do g = 1, n_spans
          associate (e => spans(1, g), f => spans(2, g))
            call middle(u(e:f), 0.5_wp*h, k(e:f), acc(e:f), yb(e:f))
          end associate
        end do
        stage%c = h; stage%next => next_a
        call rhs(dyn, t + 0.5_wp*h, yb, k, pairs, np, fixed, .false., near=near, stage=stage, &
                 scratch=self%scratch)
        do g = 1, n_spans
          associate (e => spans(1, g), f => spans(2, g))
            call middle(u(e:f), h, k(e:f), acc(e:f), ya(e:f))
          end associate
        end do
        stage%kind = STAGE_LAST; stage%c = h/6.0_wp; stage%next => null()
        call rhs(dyn, t + h, ya, k, pairs, np, fixed, .false., near=near, stage=stage, &
                 scratch=self%scratch)
        do g = 1, n_spans
          associate (e => spans(1, g), f => spans(2, g))
            call last(u(e:f), h/6.0_wp, acc(e:f), k(e:f))
          end associate
        end do
        call slip_spring_energies(dyn, u, pairs, np, u_wall_end, u_pair_end, near=near)
        call view(dyn%s, u, np, st)
        st%ledger(LEDGER_FRICTION_WALL) = st%ledger(LEDGER_FRICTION_WALL) + (u_wall - u_wall_end)
        st%ledger(LEDGER_FRICTION_GRANULE) = st%ledger(LEDGER_FRICTION_GRANULE) + &
          (u_pair - u_pair_end)
      end associate
    end associate
  contains
    !> The granules' block (n, columns) of a state-sized array.
    function granules_of(a) result(block)
      real(wp), intent(in), target, contiguous :: a(:)
      real(wp), pointer, contiguous :: block(:, :)
      type(view_t) :: v
      call view(dyn%s, a, np, v)
      block => v%granules
    end function granules_of
  end subroutine rk4_step
end module gd_rk4
