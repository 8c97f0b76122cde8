!> The state vector y, named once: every other module reads y through these names.
!!
!! y (SI units) holds, in order: the container x_m [m] and v_m [m/s]; per granule
!! z_h, z_v [m], theta [rad], v_h, v_v [m/s], omega [rad/s]; the energy ledger [J];
!! the running Fourier integrals of the granules' force on the container along its
!! axis, int F cos(w t) dt and int F sin(w t) dt [N s] (alias-free fundamentals of an
!! impulsive force); the slip springs of 'history' friction [m], four a granule (bottom, lid, left,
!! right wall), then the springs of the torque laws at the same contacts (below), then
!! the slip springs of the pair list's slots, one a slot, then the torque laws' springs
!! of the slots.  The ledger, the integrals and the springs are integrated by the same
!! RK4 stages as the motion: RK4 advances y(1:s%integrated).  Past them, not integrated: the granules' positions z_h, z_v [m]
!! when the pair list was last built (ref_h, ref_v: the displacement test's reference,
!! constant between builds, NaN for "build it now").  Last, only for the velocity Verlet
!! stepper (gd_verlet), the rates of the kicked entries at the last force evaluation
!! (`kick`: d v_m/dt, then the rates of v_h .. omega, the ledger and the integrals, in
!! their order in y; NaN for "evaluate them now"): the next step's first half kick uses
!! them, so a run resumed or split into several calls steps exactly as one run.
!!
!! Spheres (3-D, docs/model.md, Sect. 11) have per granule z_h, z_v, z_d [m], v_h, v_v,
!! v_d [m/s] and omega_h, omega_v, omega [rad/s] (angular velocity about x, y, z; no
!! orientation), six wall slots a granule (a bore: three) and a slip vector (3 entries)
!! per contact; the pair list's reference positions gain ref_d.
!!
!! The torque laws (rolling and twisting resistance, gd_contact) keep springs of their
!! own at each contact, only in a case that has them: a record of `n_torque` entries a
!! contact, the rolling spring [m] (one entry a disc, three a sphere) then the twisting
!! spring [rad] (spheres: one), in blocks of their own (torque_wall, torque_pair) beside
!! the slip springs'.  A case without those laws has empty torque blocks, so its layout
!! is the same as without them, and the slip springs keep their own blocks either way.
!!
!! Other modules see y through a `view_t` of named arrays (`view`); only this
!! module knows where a block starts.
module gd_state
  use gd_kinds, only: wp
  use gd_blocks, only: copy_into, kept_axpy, axpy_drift
  use gd_walls, only: n_walls => n_wall_slots, n_wall_slots_3d
  use, intrinsic :: ieee_arithmetic, only: ieee_value, ieee_quiet_nan
  implicit none
  private
  public :: layout_t, make_layout, n_ledger, n_impulse, IMPULSE_COS, IMPULSE_SIN
  public :: LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, LEDGER_NORMAL_GRANULE
  public :: LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE, n_walls
  public :: view_t, view, integrated_size, forget_kick, keep_kick, live_spans
  public :: keep_and_kick, kick_and_drift
  public :: layout_blocks, block_names, container_of, torque_parts

  integer, parameter :: n_ledger = 6
  !> the Fourier integrals of the force on the container: int F cos(w t) dt, int F sin(w t) dt
  integer, parameter :: n_impulse = 2, IMPULSE_COS = 1, IMPULSE_SIN = 2
  !> the ledger's entries: work input, then dissipation by mechanism
  integer, parameter :: LEDGER_INPUT = 1, LEDGER_PRIMARY_DAMPER = 2, LEDGER_NORMAL_WALL = 3
  integer, parameter :: LEDGER_NORMAL_GRANULE = 4, LEDGER_FRICTION_WALL = 5
  integer, parameter :: LEDGER_FRICTION_GRANULE = 6

  !> Offsets of the blocks of y: entry k of block b is y(s%b + k).
  type :: layout_t
    integer :: n = 0                 !! granules
    integer :: cap = 0               !! slots of the pair list
    integer :: dim = 2               !! 2: cylinders in the plane; 3: spheres
    integer :: hist = 1              !! slip spring entries of a contact: 1 (2-D), 3 (3-D)
    integer :: n_torque = 0          !! torque laws' spring entries of a contact (0: none)
    integer :: roll_at = 0, n_roll = 0     !! the rolling spring in a torque record: first, entries
    integer :: twist_at = 0, n_twist = 0   !! the twisting spring in a torque record: first, entries
    integer :: wall_slots = n_walls  !! wall history slots a granule has
    integer :: columns = 6           !! a granule's entries: positions then velocities
    integer :: z_d = 2, v_d = 2, omega_h = 2, omega_v = 2   !! n each (3-D only)
    integer :: ref_d = 2             !! n (3-D only)
    integer :: x_m = 1, v_m = 2      !! the container (indices)
    integer :: z_h = 2, z_v = 2, theta = 2, v_h = 2, v_v = 2, omega = 2   !! n each
    integer :: ledger = 2            !! n_ledger
    integer :: impulse = 2           !! n_impulse
    integer :: xi_wall = 2           !! hist*wall_slots*n: the wall contacts' slip springs
    integer :: torque_wall = 2       !! n_torque*wall_slots*n: their torque laws' springs
    integer :: xi_pair = 2           !! hist*cap: the pair list's slip springs
    integer :: torque_pair = 2       !! n_torque*cap: their torque laws' springs
    integer :: integrated = 2        !! entries RK4 advances: y(1:integrated)
    integer :: ref_h = 2, ref_v = 2  !! n each: positions at the pair list's last build
    integer :: kick = 2              !! n_kick: the kicked entries' last rates (Verlet)
    integer :: n_kick = 0            !! 0 or 1 + kicked(2) - kicked(1) + 1
    integer :: size = 2              !! length of y
    integer :: positions(2) = [3, 2]     !! first and last index of z_h .. theta
    integer :: velocities(2) = [3, 2]    !! first and last index of v_h .. omega
    integer :: references(2) = [3, 2]    !! first and last index of ref_h .. ref_v
    integer :: kicked(2) = [3, 2]        !! first and last index of v_h .. the integrals
  end type layout_t

  !> The blocks of a state vector (or of its rate) as named arrays, pointing into it.
  !! x_m, v_m: the container; per granule z_h .. omega; ledger, impulse; xi_wall (n_walls,
  !! n): granule i's slip spring at wall slot w is xi_wall(w, i); xi_pair: the pair list's
  !! slots in use; ref_h, ref_v: the pair list's reference positions (only in a full
  !! state, else null); granules (n, 6): z_h .. omega as columns.
  type :: view_t
    real(wp), pointer :: x_m, v_m
    real(wp), pointer, contiguous :: z_h(:), z_v(:), theta(:)
    real(wp), pointer, contiguous :: v_h(:), v_v(:), omega(:)
    real(wp), pointer, contiguous :: ledger(:), impulse(:)
    real(wp), pointer, contiguous :: xi_wall(:, :), xi_pair(:)
    real(wp), pointer, contiguous :: wall_histories(:)   !! xi_wall (xi_wall3) as one array
    real(wp), pointer, contiguous :: pair_histories(:)   !! xi_pair (xi_pair3) as one array
    !> the torque laws' springs (zero length without them): granule i's record at wall
    !! slot w is torque_wall(:, w, i), a pair slot's torque_pair(:, k)
    real(wp), pointer, contiguous :: torque_wall(:, :, :), torque_pair(:, :)
    real(wp), pointer, contiguous :: ref_h(:), ref_v(:)
    !> 3-D only (else zero length): depth position and velocity, angular velocity about
    !! x and y, reference depth; the slip vectors (3, wall slot, n) and (3, np)
    real(wp), pointer, contiguous :: z_d(:), v_d(:), omega_h(:), omega_v(:), ref_d(:)
    real(wp), pointer, contiguous :: xi_wall3(:, :, :), xi_pair3(:, :)
    !> kick(1): the last d v_m/dt; kick(2:): the last rates of y(kicked(1):kicked(2))
    !! (only in a full state of a layout with a kick block, else null)
    real(wp), pointer, contiguous :: kick(:)
    real(wp), pointer, contiguous :: granules(:, :)
  end type view_t

contains

  !> Named views into y (a state, or the rate of one): the pair list's slots in use are
  !! the first np; y may end there (the part a stepper integrates), or hold it all.
  subroutine view(s, y, np, v)
    type(layout_t), intent(in) :: s
    real(wp), intent(in), target, contiguous :: y(:)
    integer, intent(in) :: np
    type(view_t), intent(out) :: v
    integer :: n, nw, n3
    n = s%n; nw = s%wall_slots
    n3 = merge(n, 0, s%dim == 3)
    v%x_m => y(s%x_m); v%v_m => y(s%v_m)
    v%z_h => y(s%z_h + 1:s%z_h + n); v%z_v => y(s%z_v + 1:s%z_v + n)
    v%theta => y(s%theta + 1:s%theta + n - n3)
    v%v_h => y(s%v_h + 1:s%v_h + n); v%v_v => y(s%v_v + 1:s%v_v + n)
    v%omega => y(s%omega + 1:s%omega + n)
    v%z_d => y(s%z_d + 1:s%z_d + n3); v%v_d => y(s%v_d + 1:s%v_d + n3)
    v%omega_h => y(s%omega_h + 1:s%omega_h + n3); v%omega_v => y(s%omega_v + 1:s%omega_v + n3)
    v%granules(1:n, 1:s%columns) => y(s%positions(1):s%velocities(2))
    v%ledger => y(s%ledger + 1:s%ledger + n_ledger)
    v%impulse => y(s%impulse + 1:s%impulse + n_impulse)
    if (s%dim == 3) then
      v%xi_wall(1:0, 1:0) => y(s%xi_wall + 1:s%xi_wall)
      v%xi_pair => y(s%xi_pair + 1:s%xi_pair)
      v%xi_wall3(1:3, 1:nw, 1:n) => y(s%xi_wall + 1:s%xi_wall + 3*nw*n)
      v%xi_pair3(1:3, 1:np) => y(s%xi_pair + 1:s%xi_pair + 3*np)
    else
      v%xi_wall(1:nw, 1:n) => y(s%xi_wall + 1:s%xi_wall + nw*n)
      v%xi_pair => y(s%xi_pair + 1:s%xi_pair + np)
      v%xi_wall3(1:3, 1:0, 1:0) => y(s%xi_wall + 1:s%xi_wall)
      v%xi_pair3(1:3, 1:0) => y(s%xi_pair + 1:s%xi_pair)
    end if
    v%wall_histories => y(s%xi_wall + 1:s%torque_wall)
    v%pair_histories => y(s%xi_pair + 1:s%xi_pair + s%hist*np)
    v%torque_wall(1:s%n_torque, 1:nw, 1:n) => y(s%torque_wall + 1:s%xi_pair)
    v%torque_pair(1:s%n_torque, 1:np) => y(s%torque_pair + 1:s%torque_pair + s%n_torque*np)
    if (size(y) >= s%size) then
      v%ref_h => y(s%ref_h + 1:s%ref_h + n); v%ref_v => y(s%ref_v + 1:s%ref_v + n)
      v%ref_d => y(s%ref_d + 1:s%ref_d + n3)
    else
      nullify (v%ref_h, v%ref_v, v%ref_d)
    end if
    if (size(y) >= s%size .and. s%n_kick > 0) then
      v%kick => y(s%kick + 1:s%kick + s%n_kick)
    else
      nullify (v%kick)
    end if
  end subroutine view

  !> The container's position x_m [m] and velocity v_m [m/s] in a state y.
  pure subroutine container_of(s, y, x_m, v_m)
    type(layout_t), intent(in) :: s
    real(wp), intent(in) :: y(:)
    real(wp), intent(out) :: x_m, v_m
    x_m = y(s%x_m); v_m = y(s%v_m)
  end subroutine container_of

  !> Entries a stepper advances with np pairs in use: y(1:integrated_size(s, np)) (with
  !! torque laws, the slip springs of the pair list's free slots among them: zero, with
  !! zero rates).
  pure integer function integrated_size(s, np)
    type(layout_t), intent(in) :: s
    integer, intent(in) :: np
    if (s%n_torque > 0) then
      integrated_size = s%torque_pair + s%n_torque*np
    else
      integrated_size = s%xi_pair + s%hist*np
    end if
  end function integrated_size

  !> The spans of y(1:integrated_size(s, np)) a stepper advances when only the granules
  !! `listed` (increasing; gd_wall_list) may hold wall springs in the step: all but the
  !! wall springs and, with `granules` false, the granules' block (their positions and
  !! velocities, which RK4 then advances through gd_stage); and the listed granules'
  !! wall springs (their slip springs and their torque laws' springs).  As [first, last]
  !! in spans(:, 1:count), adjacent spans merged.  The wall springs left out are zero
  !! with zero rates, and so are the slip springs of the pair list's free slots.
  subroutine live_spans(s, np, listed, granules, spans, count)
    type(layout_t), intent(in) :: s
    integer, intent(in) :: np
    integer, intent(in) :: listed(:)
    logical, intent(in) :: granules
    integer, allocatable, intent(inout) :: spans(:, :)
    integer, intent(out) :: count
    integer :: per, q, first
    if (allocated(spans)) then
      if (size(spans, 2) < 2*size(listed) + 4) deallocate (spans)
    end if
    if (.not. allocated(spans)) allocate (spans(2, 2*size(listed) + 4))
    per = s%hist*s%wall_slots              ! a granule's wall springs, contiguous
    count = 1; spans(:, 1) = [1, s%v_m]     ! the container
    if (granules) call add(s%positions(1), s%velocities(2))
    call add(s%ledger + 1, s%xi_wall)      ! the ledger and the integrals
    do q = 1, size(listed)
      first = s%xi_wall + (listed(q) - 1)*per + 1
      call add(first, first + per - 1)
    end do
    if (s%n_torque > 0) then
      per = s%n_torque*s%wall_slots        ! a granule's torque laws' wall springs
      do q = 1, size(listed)
        first = s%torque_wall + (listed(q) - 1)*per + 1
        call add(first, first + per - 1)
      end do
    end if
    call add(s%xi_pair + 1, s%xi_pair + s%hist*np)
    if (s%n_torque > 0) call add(s%torque_pair + 1, s%torque_pair + s%n_torque*np)
  contains
    subroutine add(a, b)
      integer, intent(in) :: a, b
      if (b < a) return
      if (spans(2, count) == a - 1) then
        spans(2, count) = b
      else
        count = count + 1; spans(:, count) = [a, b]
      end if
    end subroutine add
  end subroutine live_spans

  !> Velocity Verlet: the kick block of a full state y takes the rates `rate` of its
  !! integrated part (d v_m/dt, then those of v_h .. the integrals).
  subroutine keep_kick(s, y, rate)
    type(layout_t), intent(in) :: s
    real(wp), intent(inout), contiguous :: y(:)   !! (contiguous: their sections pass to
    real(wp), intent(in), contiguous :: rate(:)   !! copy_into as they are, not copied first)
    y(s%kick + 1) = rate(s%v_m)
    call copy_into(y(s%kick + 2:s%kick + s%n_kick), rate(s%kicked(1):s%kicked(2)))
  end subroutine keep_kick

  !> Velocity Verlet: the kick block takes the rates `rate` (as keep_kick), and half a
  !! step h/2 [s] of them goes to the container's velocity and the kicked entries
  !! (velocities, ledger, integrals) of a full state y, in one pass.
  subroutine keep_and_kick(s, y, rate, h)
    type(layout_t), intent(in) :: s
    real(wp), intent(inout), contiguous :: y(:)
    real(wp), intent(in), contiguous :: rate(:)
    real(wp), intent(in) :: h
    y(s%kick + 1) = rate(s%v_m)
    y(s%v_m) = y(s%v_m) + 0.5_wp*h*y(s%kick + 1)
    call kept_axpy(y(s%kicked(1):s%kicked(2)), 0.5_wp*h, rate(s%kicked(1):s%kicked(2)), &
                   y(s%kick + 2:s%kick + s%n_kick))
  end subroutine keep_and_kick

  !> Velocity Verlet: half a step h/2 [s] of the kick block's rates (as keep_and_kick's
  !! kick), then the granules' drift by a whole step h at the velocities it gives: the positions (z_h, z_v, and theta or, spheres keeping no
  !! orientation, z_d) by the velocities that lead the kicked entries (v_h, v_v, and
  !! omega or v_d), in one pass.  (The container's drift is the caller's.)
  subroutine kick_and_drift(s, y, h)
    type(layout_t), intent(in) :: s
    real(wp), intent(inout), contiguous :: y(:)
    real(wp), intent(in) :: h
    y(s%v_m) = y(s%v_m) + 0.5_wp*h*y(s%kick + 1)
    call axpy_drift(y(s%kicked(1):s%kicked(2)), 0.5_wp*h, y(s%kick + 2:s%kick + s%n_kick), &
                    y(s%positions(1):s%positions(2)), h)
  end subroutine kick_and_drift

  !> Mark the kick block of a full state y (if its layout has one) as stale: the next
  !! Verlet step evaluates the rates first.
  subroutine forget_kick(s, y)
    type(layout_t), intent(in) :: s
    real(wp), intent(inout) :: y(:)
    if (s%n_kick > 0) y(s%kick + 1:s%kick + s%n_kick) = ieee_value(1.0_wp, ieee_quiet_nan)
  end subroutine forget_kick

  !> The layout for n granules and a pair list of `cap` slots; with `kick`, a kick block
  !! (the velocity Verlet stepper's); dim = 3: spheres (default 2, cylinders), with
  !! `wall_slots` history slots a sphere (default 6, a box's walls); `rolling` and
  !! `twisting`: the entries of those springs a contact (default 0: none).
  pure function make_layout(n, cap, kick, dim, wall_slots, rolling, twisting) result(s)
    integer, intent(in) :: n, cap
    logical, intent(in), optional :: kick
    integer, intent(in), optional :: dim, wall_slots, rolling, twisting
    type(layout_t) :: s
    s%n = n; s%cap = cap
    if (present(dim)) s%dim = dim
    if (present(rolling)) s%n_roll = rolling
    if (present(twisting)) s%n_twist = twisting
    s%n_torque = s%n_roll + s%n_twist
    if (s%n_roll > 0) s%roll_at = 1
    if (s%n_twist > 0) s%twist_at = s%n_roll + 1
    if (s%dim == 3) then
      s%hist = 3; s%wall_slots = n_wall_slots_3d; s%columns = 9
      if (present(wall_slots)) s%wall_slots = wall_slots
      s%z_h = 2; s%z_v = s%z_h + n; s%z_d = s%z_v + n
      s%theta = s%z_d + n                ! (no orientation: zero length)
      s%v_h = s%z_d + n; s%v_v = s%v_h + n; s%v_d = s%v_v + n
      s%omega_h = s%v_d + n; s%omega_v = s%omega_h + n; s%omega = s%omega_v + n
    else
      s%hist = 1; s%wall_slots = n_walls; s%columns = 6
      s%z_h = 2; s%z_v = s%z_h + n; s%theta = s%z_v + n
      s%v_h = s%theta + n; s%v_v = s%v_h + n; s%omega = s%v_v + n
    end if
    s%ledger = s%omega + n
    s%impulse = s%ledger + n_ledger
    s%xi_wall = s%impulse + n_impulse
    s%torque_wall = s%xi_wall + s%hist*s%wall_slots*n
    s%xi_pair = s%torque_wall + s%n_torque*s%wall_slots*n
    s%torque_pair = s%xi_pair + s%hist*cap
    s%integrated = s%torque_pair + s%n_torque*cap
    s%ref_h = s%integrated; s%ref_v = s%ref_h + n
    s%ref_d = s%ref_v + n
    s%kick = s%ref_d + merge(n, 0, s%dim == 3)
    s%kicked = [s%v_h + 1, s%impulse + n_impulse]
    s%n_kick = 0
    if (present(kick)) then
      if (kick) s%n_kick = 1 + s%kicked(2) - s%kicked(1) + 1
    end if
    s%size = s%kick + s%n_kick
    s%positions = [s%z_h + 1, s%v_h]
    s%velocities = [s%v_h + 1, s%omega + n]
    s%references = [s%ref_h + 1, s%kick]
  end function make_layout


  !> The names of the state vector's blocks, in their order (blank-separated): the
  !! container, the granules' positions and velocities (discs: z_h z_v theta v_h v_v
  !! omega; spheres: z_h z_v z_d v_h v_v v_d omega_h omega_v omega), the ledger, the
  !! force's Fourier integrals, the wall and pair slip springs, with torque laws each
  !! followed by their springs (the part a stepper integrates), the pair list's reference
  !! positions and the kick block.
  pure function block_names(s) result(names)
    type(layout_t), intent(in) :: s
    character(len=:), allocatable :: names, walls, pairs
    walls = 'xi_wall'; pairs = 'xi_pair'
    if (s%n_torque > 0) then
      walls = 'xi_wall torque_wall'; pairs = 'xi_pair torque_pair'
    end if
    if (s%dim == 3) then
      names = 'x_m v_m z_h z_v z_d v_h v_v v_d omega_h omega_v omega ledger impulse '// &
        walls//' '//pairs//' ref_h ref_v ref_d kick'
    else
      names = 'x_m v_m z_h z_v theta v_h v_v omega ledger impulse '//walls//' '//pairs// &
        ' ref_h ref_v kick'
    end if
  end function block_names

  !> The parts of a torque record (blank-separated): the rolling spring `xi_roll` and the
  !! twisting spring `xi_twist`, those the layout has; each part's first entry in the
  !! record (1-based) and its entries.
  pure subroutine torque_parts(s, names, first, length, count)
    type(layout_t), intent(in) :: s
    character(len=:), allocatable, intent(out) :: names
    integer, intent(out) :: first(:), length(:)   !! (parts)
    integer, intent(out) :: count
    names = ''; count = 0
    if (s%n_roll > 0) then
      names = 'xi_roll'; count = 1
      first(count) = s%roll_at; length(count) = s%n_roll
    end if
    if (s%n_twist > 0) then
      names = trim(names//' xi_twist'); count = count + 1
      first(count) = s%twist_at; length(count) = s%n_twist
    end if
  end subroutine torque_parts

  !> Where each block of `block_names` is: its first index (1-based) and its length.
  pure subroutine layout_blocks(s, first, length)
    type(layout_t), intent(in) :: s
    integer, intent(out) :: first(:), length(:)   !! (blocks)
    integer :: k
    integer, allocatable :: springs(:)      !! the first entries of the spring blocks
    if (s%n_torque > 0) then
      springs = [s%xi_wall + 1, s%torque_wall + 1, s%xi_pair + 1, s%torque_pair + 1]
    else
      springs = [s%xi_wall + 1, s%xi_pair + 1]
    end if
    if (s%dim == 3) then
      k = 17 + size(springs)
      first(1:k) = [s%x_m, s%v_m, s%z_h + 1, s%z_v + 1, s%z_d + 1, s%v_h + 1, s%v_v + 1, &
        s%v_d + 1, s%omega_h + 1, s%omega_v + 1, s%omega + 1, s%ledger + 1, s%impulse + 1, &
        springs, s%ref_h + 1, s%ref_v + 1, s%ref_d + 1, s%kick + 1]
    else
      k = 13 + size(springs)
      first(1:k) = [s%x_m, s%v_m, s%z_h + 1, s%z_v + 1, s%theta + 1, s%v_h + 1, s%v_v + 1, &
        s%omega + 1, s%ledger + 1, s%impulse + 1, springs, s%ref_h + 1, s%ref_v + 1, &
        s%kick + 1]
    end if
    length(1:k - 1) = first(2:k) - first(1:k - 1)
    length(k) = s%n_kick
  end subroutine layout_blocks
end module gd_state
