!> The wall list: the granules a step looks at for contacts with the container's walls.
!!
!! In a large bed most granules are far from every wall, and their wall slip springs
!! are zero and stay zero.  Before each step a stepper lists the granules that may meet
!! a wall in it: those whose gap to some wall is below the margin (the pair list's
!! skin, 0.4 r), and those holding a slip spring at some wall (a spring is released at
!! the first evaluation of a step after its contact opened).  The force evaluation
!! looks at the listed granules only, and RK4 advances only their wall springs: the
!! springs of the others are zero, their rates are zero, and leaving them out changes
!! no number.  An unlisted granule would have to move by the skin relative to the
!! container within one step to meet a wall: the pair list assumes as much of its
!! cut-off within a step.
!!
!! The list is kept from step to step: a granule that was not listed holds no wall
!! spring (nothing wrote one), so only the last list's springs are looked at (every
!! granule's, the first time).  A list costs a pass over the positions per wall, where
!! looking at every granule costs a pass per wall at each evaluation and a pass over
!! every spring at each step (docs/performance.md, "Scaling").
module gd_wall_list
  use gd_kinds, only: wp
  use gd_params, only: model_t
  use gd_state, only: view_t, view
  use gd_walls, only: wall_gap, WALL_PLANE
  use gd_drive, only: container_motion
  implicit none
  private
  public :: wall_list_t, list_near_walls

  !> The granules listed for a step, and the scratch that lists them.
  type :: wall_list_t
    integer :: count = -1                 !! granules listed; -1: no list yet
    integer, allocatable :: granule(:)    !! (n) the listed granules, increasing: 1:count
    logical, allocatable :: near(:)       !! (n) scratch: granule i is listed
  end type wall_list_t

contains

  !> List the granules of state y at time t [s] that may meet a wall in the next step
  !! (fixed: the container held where y has it, as gd_forces's rhs).
  subroutine list_near_walls(m, t, y, fixed, list)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(in), target, contiguous :: y(:)
    logical, intent(in) :: fixed
    type(wall_list_t), intent(inout) :: list
    type(view_t) :: st
    real(wp) :: um, vm, am, c(3), plane, gap, normal(3)
    real(wp), pointer, contiguous :: along(:)   !! the granules' coordinates along a normal
    integer :: i, k, q
    if (.not. allocated(list%granule)) allocate (list%granule(m%n), list%near(m%n))
    call view(m%s, y, 0, st)
    call container_motion(m, t, st%x_m, st%v_m, fixed, um, vm, am)
    c = 0.0_wp; c(merge(2, 1, m%vertical)) = um
    list%near = .false.
    if (list%count < 0) then          ! the springs held: of every granule the first time,
      do i = 1, m%n
        list%near(i) = holds_spring(i)
      end do
    else                              ! else of the last list's granules
      do q = 1, list%count
        i = list%granule(q)
        list%near(i) = holds_spring(i)
      end do
    end if
    do k = 1, m%walls%count           ! the granules within the margin of a wall
      associate (w => m%walls%w(k), r => m%p%radius)
        if (w%kind == WALL_PLANE) then
          plane = c(w%axis) + w%offset
          select case (w%axis)
          case (1); along => st%z_h
          case (2); along => st%z_v
          case default; along => st%z_d
          end select
          do i = 1, m%n
            if (w%sense*(along(i) - plane) - r(i) < m%skin) list%near(i) = .true.
          end do
        else
          do i = 1, m%n
            call wall_gap(w, [st%z_h(i), st%z_v(i), st%z_d(i)], c, gap, normal)
            if (gap - r(i) < m%skin) list%near(i) = .true.
          end do
        end if
      end associate
    end do
    list%count = 0
    do i = 1, m%n
      if (list%near(i)) then
        list%count = list%count + 1
        list%granule(list%count) = i
      end if
    end do
  contains
    !> Does granule g hold a slip spring at some wall?
    logical function holds_spring(g)
      integer, intent(in) :: g
      if (m%s%dim == 3) then
        holds_spring = any(st%xi_wall3(:, :, g) /= 0.0_wp)
      else
        holds_spring = any(st%xi_wall(:, g) /= 0.0_wp)
      end if
    end function holds_spring
  end subroutine list_near_walls
end module gd_wall_list
