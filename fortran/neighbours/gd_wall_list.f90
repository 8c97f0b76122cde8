!> The wall list: the granules a step looks at for contacts with the container's walls.
!!
!! In a large bed most granules are far from every wall, and their wall slip springs
!! are zero and stay zero.  Before each step a stepper lists the granules that may meet
!! a wall in it: those whose gap to some wall is below the margin (the pair list's
!! skin, 0.4 r), and those holding a spring at some wall (a slip spring or a torque
!! law's; a spring is released at the first evaluation of a step after its contact
!! opened).  The force evaluation
!! looks at the listed granules only, and RK4 advances only their wall springs: the
!! springs of the others are zero, their rates are zero, and leaving them out changes
!! no number.
!!
!! The list is kept from step to step, and made again only once some granule has moved
!! by half the margin, relative to the container, since it was made: a granule not
!! listed then had a gap of at least the margin to every wall and held no wall spring,
!! so until it has moved by half the margin it can meet no wall, and nothing writes it
!! a spring.  A granule listed stays listed until the list is made again, its contact
!! closed or not: looking at it changes no number, and the wall loops' blocks are
!! bounded by the granules' numbers (gd_blocks's listed_range), so which granules are
!! listed moves no block's sums either (a run does not depend on where it is cut into
!! kernel calls, each of which makes its list anew).  Under RK4 a step's stages
!! evaluate the forces up to a step's motion past the step's start, far below the half
!! margin left.  Each step costs one pass over the
!! positions (their displacement); a new list costs a pass per wall, and its springs
!! are those of the last list's granules (every granule's, the first time).  Looking at
!! every granule would cost a pass per wall at each evaluation and a pass over every
!! spring at each step (docs/performance.md, "Scaling").
module gd_wall_list
  use gd_kinds, only: wp
  use gd_state, only: layout_t, view_t, view
  use gd_walls, only: walls_t, wall_gap, WALL_PLANE
  use gd_particles, only: particles_t
  use gd_blocks, only: shared
  implicit none
  private
  public :: wall_list_t, list_near_walls

  !> The granules listed for a step, and the scratch that lists them.
  type :: wall_list_t
    integer :: count = -1                 !! granules listed; -1: no list yet
    integer, allocatable :: granule(:)    !! (n) the listed granules, increasing: 1:count
    logical, allocatable :: near(:)       !! (n) scratch: granule i is listed
    !> (3, n) each granule's position less the container's offset when the list was
    !! made [m] (3-D: x, y, z; 2-D: x, y, 0)
    real(wp), allocatable :: made_at(:, :)
  end type wall_list_t

contains

  !> List the granules p of state y (layout s) that may meet one of the walls in the
  !! next step, the container at offset c [m] (x, y, z): within `skin` [m] of a wall, or
  !! holding a spring at one, when the list was made; the list in hand is kept while no
  !! granule has moved by skin/2 relative to the container since then.
  subroutine list_near_walls(walls, p, s, skin, c, y, list)
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    type(layout_t), intent(in) :: s
    real(wp), intent(in) :: skin, c(3)
    real(wp), intent(in), target, contiguous :: y(:)
    type(wall_list_t), intent(inout) :: list
    type(view_t) :: st
    real(wp) :: plane, gap, normal(3), pos(3)
    real(wp), pointer, contiguous :: along(:)   !! the granules' coordinates along a normal
    integer :: i, k, q
    logical :: first, listed
    if (.not. allocated(list%granule)) then
      allocate (list%granule(p%n), list%near(p%n), list%made_at(3, p%n))
      list%near = .false.
    end if
    call view(s, y, 0, st)
    first = list%count < 0            ! (else near holds the last list: near(i), i listed)
    if (.not. first) then
      if (.not. moved_half_margin()) return
    end if
    if (shared(p%n*walls%count)) then  ! one pass over the granules, that threads share:
      !$omp parallel do schedule(static) private(k, pos, gap, normal, listed)
      do i = 1, p%n                    ! the springs held (of every granule the first
        listed = .false.               ! time, else of the last list's), the margins
        if (first .or. list%near(i)) listed = holds_spring(i)
        pos = [st%z_h(i), st%z_v(i), 0.0_wp]
        if (s%dim == 3) pos(3) = st%z_d(i)
        do k = 1, walls%count
          associate (w => walls%w(k))
            if (w%kind == WALL_PLANE) then
              gap = w%sense*(pos(w%axis) - (c(w%axis) + w%offset))
            else
              call wall_gap(w, pos, c, gap, normal)
            end if
            if (gap - p%radius(i) < skin) listed = .true.
          end associate
        end do
        list%near(i) = listed
      end do
      !$omp end parallel do
    else
      if (first) then                  ! the springs held: of every granule the first time,
        do i = 1, p%n
          list%near(i) = holds_spring(i)
        end do
      else                             ! else of the last list's granules
        list%near = .false.
        do q = 1, list%count
          i = list%granule(q)
          list%near(i) = holds_spring(i)
        end do
      end if
      do k = 1, walls%count            ! the granules within the margin of a wall
        associate (w => walls%w(k), r => p%radius)
          if (w%kind == WALL_PLANE) then
            plane = c(w%axis) + w%offset
            select case (w%axis)
            case (1); along => st%z_h
            case (2); along => st%z_v
            case default; along => st%z_d
            end select
            do i = 1, p%n
              if (w%sense*(along(i) - plane) - r(i) < skin) list%near(i) = .true.
            end do
          else
            do i = 1, p%n
              call wall_gap(w, [st%z_h(i), st%z_v(i), st%z_d(i)], c, gap, normal)
              if (gap - r(i) < skin) list%near(i) = .true.
            end do
          end if
        end associate
      end do
    end if
    list%count = 0
    do i = 1, p%n
      if (list%near(i)) then
        list%count = list%count + 1
        list%granule(list%count) = i
      end if
    end do
    list%made_at(1, :) = st%z_h - c(1); list%made_at(2, :) = st%z_v - c(2)
    if (s%dim == 3) then
      list%made_at(3, :) = st%z_d - c(3)
    else
      list%made_at(3, :) = 0.0_wp
    end if
  contains
    !> Has some granule moved by skin/2 or more relative to the container since the
    !! list was made (or is its displacement NaN)?  The same in any order: threads may
    !! share it.
    logical function moved_half_margin() result(moved)
      real(wp) :: reach2                 ! (skin/2)^2 [m^2]
      integer :: g
      reach2 = (0.5_wp*skin)**2
      moved = .false.
      if (shared(size(list%made_at))) then   ! (3 entries a granule)
        !$omp parallel do schedule(static) reduction(.or.: moved)
        do g = 1, p%n
          moved = moved .or. .not. (moved2(g) < reach2)
        end do
        !$omp end parallel do
      else                               ! one thread: outside OpenMP, to the first
        do g = 1, p%n
          if (.not. (moved2(g) < reach2)) then
            moved = .true.
            return
          end if
        end do
      end if
    end function moved_half_margin

    !> The squared displacement of granule g relative to the container since the list
    !! was made [m^2].
    real(wp) function moved2(g)
      integer, intent(in) :: g
      moved2 = (st%z_h(g) - c(1) - list%made_at(1, g))**2 + &
               (st%z_v(g) - c(2) - list%made_at(2, g))**2
      if (s%dim == 3) moved2 = moved2 + (st%z_d(g) - c(3) - list%made_at(3, g))**2
    end function moved2
    !> Does granule g hold a spring (its slip spring or a torque law's) at some wall?
    logical function holds_spring(g)
      integer, intent(in) :: g
      if (s%dim == 3) then
        holds_spring = any(st%xi_wall3(:, :, g) /= 0.0_wp)
      else
        holds_spring = any(st%xi_wall(:, g) /= 0.0_wp)
      end if
      if (s%n_torque > 0 .and. .not. holds_spring) &
        holds_spring = any(st%torque_wall(:, :, g) /= 0.0_wp)
    end function holds_spring
  end subroutine list_near_walls
end module gd_wall_list
