!> The state vector y, named once: every other module reads y through these names.
!!
!! y (SI units) holds, in order: the container x_m [m] and v_m [m/s]; per granule
!! z_h, z_v [m], theta [rad], v_h, v_v [m/s], omega [rad/s]; the energy ledger [J];
!! the running Fourier integrals of the granules' force on the container along its
!! axis, int F cos(w t) dt and int F sin(w t) dt [N s] (alias-free fundamentals of an
!! impulsive force); the slip springs of 'history' friction [m], four a granule (bottom, lid, left,
!! right wall) and one per slot of the pair list.  The ledger, the integrals and the
!! slip springs are integrated by the same RK4 stages as the motion: RK4 advances
!! y(1:s%integrated).  Past them, not integrated: the granules' positions z_h, z_v [m]
!! when the pair list was last built (ref_h, ref_v: the displacement test's reference,
!! constant between builds, NaN for "build it now").
!!
!! A block is addressed as `y(s%z_h + i)` for granule i, or as a whole with
!! `y(block(s%z_h, s%n))`-style sections: `s%z_h` is the offset of the block.
module gd_state
  implicit none
  private
  public :: layout_t, make_layout, wall_springs, n_ledger, n_impulse, IMPULSE_COS, IMPULSE_SIN
  public :: LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, LEDGER_NORMAL_GRANULE
  public :: LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE
  public :: WALL_BOTTOM, WALL_LID, WALL_LEFT, WALL_RIGHT, n_walls

  integer, parameter :: n_ledger = 6
  !> the Fourier integrals of the force on the container: int F cos(w t) dt, int F sin(w t) dt
  integer, parameter :: n_impulse = 2, IMPULSE_COS = 1, IMPULSE_SIN = 2
  !> the ledger's entries: work input, then dissipation by mechanism
  integer, parameter :: LEDGER_INPUT = 1, LEDGER_PRIMARY_DAMPER = 2, LEDGER_NORMAL_WALL = 3
  integer, parameter :: LEDGER_NORMAL_GRANULE = 4, LEDGER_FRICTION_WALL = 5
  integer, parameter :: LEDGER_FRICTION_GRANULE = 6
  !> the container's walls, in the order of a granule's wall slip springs
  integer, parameter :: WALL_BOTTOM = 1, WALL_LID = 2, WALL_LEFT = 3, WALL_RIGHT = 4
  integer, parameter :: n_walls = 4

  !> Offsets of the blocks of y: entry k of block b is y(s%b + k).
  type :: layout_t
    integer :: n = 0                 !! granules
    integer :: cap = 0               !! slots of the pair list
    integer :: x_m = 1, v_m = 2      !! the container (indices)
    integer :: z_h = 2, z_v = 2, theta = 2, v_h = 2, v_v = 2, omega = 2   !! n each
    integer :: ledger = 2            !! n_ledger
    integer :: impulse = 2           !! n_impulse
    integer :: xi_wall = 2           !! n_walls*n: granule i at wall w is xi_wall + wall_springs(i) + w
    integer :: xi_pair = 2           !! cap
    integer :: integrated = 2        !! entries RK4 advances: y(1:integrated)
    integer :: ref_h = 2, ref_v = 2  !! n each: positions at the pair list's last build
    integer :: size = 2              !! length of y
    integer :: positions(2) = [3, 2]     !! first and last index of z_h .. theta
    integer :: velocities(2) = [3, 2]    !! first and last index of v_h .. omega
    integer :: references(2) = [3, 2]    !! first and last index of ref_h .. ref_v
  end type layout_t

contains

  !> The layout for n granules and a pair list of `cap` slots.
  pure function make_layout(n, cap) result(s)
    integer, intent(in) :: n, cap
    type(layout_t) :: s
    s%n = n; s%cap = cap
    s%z_h = 2; s%z_v = s%z_h + n; s%theta = s%z_v + n
    s%v_h = s%theta + n; s%v_v = s%v_h + n; s%omega = s%v_v + n
    s%ledger = s%omega + n
    s%impulse = s%ledger + n_ledger
    s%xi_wall = s%impulse + n_impulse
    s%xi_pair = s%xi_wall + n_walls*n
    s%integrated = s%xi_pair + cap
    s%ref_h = s%integrated; s%ref_v = s%ref_h + n
    s%size = s%ref_v + n
    s%positions = [s%z_h + 1, s%theta + n]
    s%velocities = [s%v_h + 1, s%omega + n]
    s%references = [s%ref_h + 1, s%size]
  end function make_layout

  !> Offset of granule i's wall slip springs within the xi_wall block: its spring at
  !! wall w (WALL_BOTTOM ... WALL_RIGHT) is y(s%xi_wall + wall_springs(i) + w).
  pure integer function wall_springs(i)
    integer, intent(in) :: i
    wall_springs = n_walls*(i - 1)
  end function wall_springs
end module gd_state
