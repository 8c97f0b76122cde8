!> The container's walls as geometry: each a plane, given by the axis of its normal, the
!! sense of the normal (into the container) and its position in the container's frame.
!!
!! A granule of radius r at position p meets wall w at overlap delta = r - gap, gap =
!! sense (p(axis) - (c(axis) + offset)), c the container's offset; the contact law is the
!! same for every wall (gd_contact).  The tangent is the other axis, positive; the lever
!! arm from the centre to the wall is r - delta.
module gd_walls
  use gd_kinds, only: wp
  implicit none
  private
  public :: wall_t, walls_t, box_walls, n_wall_slots
  public :: WALL_BOTTOM, WALL_LID, WALL_LEFT, WALL_RIGHT

  !> The box's walls, in the order of a granule's wall history slots
  integer, parameter :: WALL_BOTTOM = 1, WALL_LID = 2, WALL_LEFT = 3, WALL_RIGHT = 4
  integer, parameter :: n_wall_slots = 4   !! history slots a granule has for walls

  type :: wall_t
    integer :: axis = 2          !! coordinate along the normal: 1 (x) or 2 (y)
    integer :: tangent = 1       !! the other coordinate
    real(wp) :: sense = 1.0_wp   !! +1: the normal points along +axis, -1: along -axis
    !> +-1: the contact point's velocity along the tangent from the granule's rotation
    !! omega is rot*arm*omega; its torque from a tangential force F_t is rot*arm*F_t
    real(wp) :: rot = 1.0_wp
    real(wp) :: offset = 0.0_wp  !! position of the plane along axis in the container's frame [m]
    integer :: slot = WALL_BOTTOM   !! the granule's history slot at this wall
  end type wall_t

  !> The walls, floors and lids (normal along y) first: w(1:floors), then the sides.
  type :: walls_t
    integer :: count = 0
    integer :: floors = 0
    type(wall_t) :: w(n_wall_slots)
  end type walls_t

contains

  !> The box of inner width [m] from x = 0, bottom at y = 0, and a lid at height lid [m]
  !! when has_lid: bottom, lid, left, right.
  pure function box_walls(width, has_lid, lid) result(b)
    real(wp), intent(in) :: width, lid
    logical, intent(in) :: has_lid
    type(walls_t) :: b
    b%count = 0
    call add(2, 1.0_wp, 0.0_wp, WALL_BOTTOM)
    if (has_lid) call add(2, -1.0_wp, lid, WALL_LID)
    b%floors = b%count
    call add(1, 1.0_wp, 0.0_wp, WALL_LEFT)
    call add(1, -1.0_wp, width, WALL_RIGHT)
  contains
    pure subroutine add(axis, sense, offset, slot)
      integer, intent(in) :: axis, slot
      real(wp), intent(in) :: sense, offset
      b%count = b%count + 1
      b%w(b%count)%axis = axis
      b%w(b%count)%tangent = 3 - axis
      b%w(b%count)%sense = sense
      ! rot = -(n x t), t the positive tangent: +sense for a floor or lid, -sense for a side
      b%w(b%count)%rot = merge(sense, -sense, axis == 2)
      b%w(b%count)%offset = offset
      b%w(b%count)%slot = slot
    end subroutine add
  end function box_walls
end module gd_walls
