!> The pair list: which granule pairs the force loop looks at.
!!
!! 'lattice' keeps the grid neighbours for good (gd_bed); 'general' keeps a
!! Verlet list of every pair closer than 2r + skin, rebuilt by `rebuild_pairs`
!! through a cell (bin) list: bins at least 2r + skin wide over the granules'
!! bounding box, each granule compared with those of its own and the eight
!! neighbouring bins only, so a rebuild costs O(n), not O(n^2).
!!
!! The list is rebuilt only when it may have gone stale (`pairs_stale`): when some
!! granule has moved more than half the skin since the last build, relative to the
!! granules' mean displacement.  Two granules whose displacements d_i, d_j (each less
!! the common shift) are below skin/2 have changed their distance by |d_i - d_j| <
!! skin, so no pair outside the list can have come into contact; a shift common to all
!! (the bed riding with the container) cannot close a gap and costs no rebuild.
!! Spheres (3-D) have bins in three dimensions (27 neighbouring bins) and a slip vector
!! per slot; unequal granules are listed within 2 r_max + skin.  With torque laws
!! (rolling and twisting resistance) each slot also holds their springs (gd_state).
module gd_neighbours
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP, msg_len
  use gd_text, only: lower, int_str, word
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, bad
  use gd_state, only: layout_t, LEDGER_FRICTION_GRANULE, view_t, view
  use gd_tangential, only: spring_energy
  use gd_contact, only: contact_t, law_for, torque_energy
  use gd_geometry, only: reduced
  use gd_particles, only: particles_t, SHAPE_SPHERE, RADII_MONO, distributions
  use, intrinsic :: ieee_arithmetic, only: ieee_is_nan
  implicit none
  private
  public :: pair_list_input_t, pair_list_t, pair_list_fields, pair_list_namelist
  public :: make_pair_list, rebuild_pairs, pairs_stale

  !> The pair list as given (&run topology).
  type :: pair_list_input_t
    character(len=name_len) :: topology = 'general'
  end type pair_list_input_t

  !> The pair list: all pairs near each other (a Verlet list) or the grid's neighbours.
  type :: pair_list_t
    logical :: general = .true.     !! all pairs (Verlet list), else the lattice
    real(wp) :: skin = 0.0_wp       !! Verlet skin [m]
    integer :: cap = 1              !! slots of the list
  end type pair_list_t

contains

  subroutine pair_list_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'run', 'topology', '-', "'general', 'lattice'", '', &
      '''general'': all pairs (Verlet list); ''lattice'': grid neighbours only (the paper)')
  end subroutine pair_list_fields

  !> Read (nml) or write (echo) the pair list's field of &run.
  subroutine pair_list_namelist(inp, err, nml, echo)
    type(pair_list_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: topology
    namelist /run/ topology
    character(len=:), allocatable :: lines(:)
    character(len=msg_len) :: iomsg
    integer :: ios, u
    topology = inp%topology
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=run)
      call echo_group(echo, u)
      return
    end if
    call group_slice(nml, 'run', 'topology', lines)
    iomsg = ''
    read (lines, nml=run, iostat=ios, iomsg=iomsg)
    call nml_status('run', 'topology', ios, iomsg, err, lines)
    inp%topology = lower(topology)
  end subroutine pair_list_namelist

  !> The pair list of `inp` for the granules p whose starting bed is of `layout` (a
  !! 'lattice' needs the paper's grid: `grid_bed`), checked: a general list's skin (0.4
  !! r_max) and room for 3 pairs a cylinder and 8 a sphere (beds of unequal granules:
  !! below); a lattice's grid neighbours.
  subroutine make_pair_list(inp, p, grid_bed, layout, pl, err)
    type(pair_list_input_t), intent(in) :: inp
    type(particles_t), intent(in) :: p
    logical, intent(in) :: grid_bed           !! the starting bed is the paper's grid
    character(len=*), intent(in) :: layout    !! its name, for messages
    type(pair_list_t), intent(out) :: pl
    type(error_t), intent(inout) :: err
    real(wp) :: r
    select case (inp%topology)
    case ('lattice'); pl%general = .false.
    case ('general'); pl%general = .true.
    case default
      call bad(err, 'run.topology = '''//trim(inp%topology)// &
        ''' is not allowed: it must be ''general'' (all pairs) or ''lattice'' (grid neighbours)')
      return
    end select
    if (p%shape == SHAPE_SPHERE .and. .not. pl%general) call bad(err, 'run.topology ='// &
      ' ''lattice'' is not allowed with granules.shape = ''sphere'': use ''general''')
    if (p%distribution /= RADII_MONO .and. .not. pl%general) call bad(err, 'run.topology ='// &
      ' ''lattice'' is not allowed with radius_distribution = '''// &
      word(distributions, p%distribution)//''': use ''general''')
    if (.not. pl%general .and. .not. grid_bed) call bad(err, &
      'granules.layout = '''//trim(layout)//''' is not allowed with run.topology ='// &
      ' ''lattice'' (grid neighbours): use layout = ''grid'' or topology = ''general''')
    if (err%code /= 0) return
    r = merge(p%r_max, p%radius_given, p%n > 0)
    ! lattice = the grid neighbours for good; general = a Verlet list (cut-off 2 r_max +
    ! skin) rebuilt as the granules move, with room for 3 pairs a cylinder and 8 a
    ! sphere (beds of unequal granules: below)
    pl%skin = 0.4_wp*r
    if (pl%general .and. .not. p%uniform) then
      ! unequal granules: the pairs within the cut-off c = 2 r_max + skin of a granule in
      ! a dense bed, about half of c^3/<r^3> 0.74 (spheres) or c^2/<r^2> 0.91 (cylinders),
      ! with room for half as many again
      if (p%shape == SHAPE_SPHERE) then
        pl%cap = max(16, 8*p%n, ceiling(1.5_wp*0.5_wp*0.74_wp*(2.0_wp*r + pl%skin)**3/ &
          (sum(p%radius**3)/p%n)*p%n))
      else
        pl%cap = max(8, 4*p%n, ceiling(1.5_wp*0.5_wp*0.91_wp*(2.0_wp*r + pl%skin)**2/ &
          (sum(p%radius**2)/p%n)*p%n))
      end if
    else if (pl%general .and. p%shape == SHAPE_SPHERE) then
      pl%cap = max(16, 8*p%n)
    else if (pl%general) then
      pl%cap = max(8, 3*p%n)
    else
      pl%cap = max(1, 2*p%n)
    end if
  end subroutine make_pair_list

  !> Whether the pair list must be rebuilt before the next force evaluation: some
  !! granule has moved by skin/2 or more since the last build, less the mean
  !! displacement of all granules (or the reference is unset, NaN).
  logical function pairs_stale(pl, s, y)
    type(pair_list_t), intent(in) :: pl
    type(layout_t), intent(in) :: s
    real(wp), intent(in), target, contiguous :: y(:)
    type(view_t) :: st
    pairs_stale = .false.
    if (s%n == 0) return
    call view(s, y, 0, st)
    if (s%dim == 3) then
      pairs_stale = moved_half_skin(st%z_h, st%z_v, st%ref_h, st%ref_v, pl%skin, st%z_d, st%ref_d)
    else
      pairs_stale = moved_half_skin(st%z_h, st%z_v, st%ref_h, st%ref_v, pl%skin)
    end if
  end function pairs_stale

  !> Has some granule at (zh, zv) moved by skin/2 or more from (rh, rv) [m], less the mean
  !! displacement (NaN: yes)?
  !! (3-D: zd, rd the depth coordinates)
  pure logical function moved_half_skin(zh, zv, rh, rv, skin, zd, rd) result(moved)
    real(wp), intent(in), contiguous :: zh(:), zv(:), rh(:), rv(:)
    real(wp), intent(in) :: skin
    real(wp), intent(in), contiguous, optional :: zd(:), rd(:)
    real(wp) :: shift_h, shift_v, shift_d, moved2
    integer :: i, n
    n = size(zh)
    shift_h = 0.0_wp; shift_v = 0.0_wp
    do i = 1, n
      shift_h = shift_h + (zh(i) - rh(i))
      shift_v = shift_v + (zv(i) - rv(i))
    end do
    shift_h = shift_h/n; shift_v = shift_v/n
    shift_d = 0.0_wp
    if (present(zd)) shift_d = sum(zd - rd)/n
    ! a NaN anywhere (an unset reference) is in the mean shift: the largest of the
    ! displacements below would drop it (gfortran's max returns the number)
    moved = ieee_is_nan(shift_h + shift_v + shift_d)
    if (moved) return
    moved2 = 0.0_wp
    if (present(zd)) then
      do i = 1, n
        moved2 = max(moved2, (zh(i) - rh(i) - shift_h)**2 + (zv(i) - rv(i) - shift_v)**2 + &
                     (zd(i) - rd(i) - shift_d)**2)
      end do
    else
      do i = 1, n
        moved2 = max(moved2, (zh(i) - rh(i) - shift_h)**2 + (zv(i) - rv(i) - shift_v)**2)
      end do
    end if
    moved = .not. (moved2 < (0.5_wp*skin)**2)
  end function moved_half_skin

  !> Verlet list: every pair closer than 2r + skin, sorted (i < j); the springs of pairs
  !! still listed (the slip spring and the torque laws') are carried over, those of
  !! dropped pairs (apart, so open) are released into the friction ledger.  The positions become the displacement test's
  !! reference (ref_h, ref_v).
  subroutine rebuild_pairs(pl, p, s, gran, y, pairs, np, err)
    type(pair_list_t), intent(in) :: pl
    type(particles_t), intent(in) :: p
    type(layout_t), intent(in) :: s
    type(contact_t), intent(in) :: gran     !! the granules' law (their springs' energy)
    real(wp), intent(inout), target, contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :)
    integer, intent(inout) :: np
    type(error_t), intent(inout) :: err
    integer, allocatable :: newp(:, :), head(:, :, :), next(:), cand(:)
    real(wp), allocatable :: newh(:, :), newt(:, :)
    real(wp), pointer, contiguous :: xi(:, :)   !! (hist, cap) the slots' springs
    real(wp), pointer, contiguous :: xt(:, :)   !! (n_torque, cap) their torque laws' springs
    real(wp), pointer, contiguous :: zd(:)      !! depth coordinates (3-D; else zeros)
    real(wp), allocatable, target :: flat(:)
    integer :: i, j, k, ko, nbx, nby, nbz, bx, by, bz, cx, cy, cz, nc, a, b, tmp, hist
    real(wp) :: cut2, shed, cell, xmin, ymin, zmin, xmax, ymax, zmax, d2
    logical :: deep                             !! 3-D
    type(view_t) :: st
    hist = s%hist
    deep = s%dim == 3
    allocate (newp(2, pl%cap), newh(hist, pl%cap), newt(s%n_torque, pl%cap))
    call view(s, y, pl%cap, st)
    xi(1:hist, 1:pl%cap) => st%pair_histories
    xt => st%torque_pair
    if (deep) then
      zd => st%z_d
    else
      allocate (flat(p%n)); flat = 0.0_wp; zd => flat
    end if
    associate (n => p%n)
      cut2 = (2.0_wp*p%r_max + pl%skin)**2
      k = 0; ko = 1; shed = 0.0_wp
      ! the cell list
      cell = 2.0_wp*p%r_max + pl%skin
      if (n > 0) then
        xmin = minval(st%z_h); xmax = maxval(st%z_h)
        ymin = minval(st%z_v); ymax = maxval(st%z_v)
        zmin = minval(zd); zmax = maxval(zd)
      else
        xmin = 0.0_wp; xmax = 0.0_wp; ymin = 0.0_wp; ymax = 0.0_wp; zmin = 0.0_wp; zmax = 0.0_wp
      end if
      if (.not. (xmax - xmin <= 1.0e6_wp*cell .and. ymax - ymin <= 1.0e6_wp*cell .and. &
                 zmax - zmin <= 1.0e6_wp*cell)) then
        call set_error(err, GD_BLOWUP, 'the granules spread over more than a million '// &
          'granule diameters (a granule escaped the container?)')
        return
      end if
      call bins()
      do while (real(nbx, wp)*nby*nbz > 4.0_wp*n + 16.0_wp)   ! a sparse bed: fewer, wider bins
        cell = 2.0_wp*cell
        call bins()
      end do
      allocate (head(nbx, nby, nbz), next(n), cand(n))
      head = 0
      do i = n, 1, -1                   ! each bin's list in increasing granule order
        call bin_of(i, bx, by, bz)
        next(i) = head(bx, by, bz); head(bx, by, bz) = i
      end do
      do i = 1, n - 1
        call bin_of(i, bx, by, bz)
        nc = 0                          ! neighbours j > i, then sorted: the list stays (i, j) ordered
        do cx = max(1, bx - 1), min(nbx, bx + 1)
          do cy = max(1, by - 1), min(nby, by + 1)
            do cz = max(1, bz - 1), min(nbz, bz + 1)
              j = head(cx, cy, cz)
              do while (j > 0)
                if (j > i) then
                  d2 = (st%z_h(i) - st%z_h(j))**2 + (st%z_v(i) - st%z_v(j))**2
                  if (deep) d2 = d2 + (zd(i) - zd(j))**2
                  if (d2 < cut2) then
                    nc = nc + 1; cand(nc) = j
                  end if
                end if
                j = next(j)
              end do
            end do
          end do
        end do
        do a = 2, nc                    ! insertion sort of a handful
          tmp = cand(a); b = a - 1
          do while (b >= 1)
            if (cand(b) <= tmp) exit
            cand(b + 1) = cand(b); b = b - 1
          end do
          cand(b + 1) = tmp
        end do
        do a = 1, nc
          j = cand(a)
          k = k + 1
          if (k > pl%cap) then
            call set_error(err, GD_BLOWUP, 'the neighbour list overflowed ('// &
              int_str(pl%cap)//' pairs): granules are packed denser than a crystal')
            return
          end if
          newp(:, k) = [i, j]
          newh(:, k) = 0.0_wp
          newt(:, k) = 0.0_wp
          do while (ko <= np)     ! listed pairs before (i, j) are dropped
            if (pairs(1, ko) > i .or. (pairs(1, ko) == i .and. pairs(2, ko) >= j)) exit
            shed = shed + dropped_energy(ko)
            ko = ko + 1
          end do
          if (ko <= np) then
            if (pairs(1, ko) == i .and. pairs(2, ko) == j) then
              newh(:, k) = xi(:, ko); newt(:, k) = xt(:, ko); ko = ko + 1
            end if
          end if
        end do
      end do
      do while (ko <= np)
        shed = shed + dropped_energy(ko)
        ko = ko + 1
      end do
      np = k
      pairs(:, 1:k) = newp(:, 1:k)
      pairs(:, k + 1:) = 0
      xi = 0.0_wp
      xi(:, 1:k) = newh(:, 1:k)
      xt = 0.0_wp
      xt(:, 1:k) = newt(:, 1:k)
      st%ledger(LEDGER_FRICTION_GRANULE) = st%ledger(LEDGER_FRICTION_GRANULE) + shed
      st%ref_h = st%z_h; st%ref_v = st%z_v
      if (deep) st%ref_d = st%z_d
    end associate
  contains
    subroutine bins()
      nbx = max(1, int((xmax - xmin)/cell) + 1); nby = max(1, int((ymax - ymin)/cell) + 1)
      nbz = 1
      if (deep) nbz = max(1, int((zmax - zmin)/cell) + 1)
    end subroutine bins
    subroutine bin_of(g, gx, gy, gz)
      integer, intent(in) :: g
      integer, intent(out) :: gx, gy, gz
      gx = int((st%z_h(g) - xmin)/cell) + 1; gy = int((st%z_v(g) - ymin)/cell) + 1
      gz = 1
      if (deep) gz = int((zd(g) - zmin)/cell) + 1
    end subroutine bin_of
    !> The springs' energy of listed slot `slot` [J] (its slip spring's and its torque
    !! laws'), released when the pair is dropped.
    real(wp) function dropped_energy(slot) result(u)
      integer, intent(in) :: slot
      integer :: p1, p2
      type(contact_t) :: lw
      if (p%uniform) then
        u = sum(spring_energy(gran%tangential, xi(:, slot)))
        if (gran%turns) u = u + torque_energy(gran, xt(:, slot))
      else
        p1 = pairs(1, slot); p2 = pairs(2, slot)
        lw = law_for(gran, reduced(p%radius(p1), p%radius(p2)), &
          reduced(p%mass(p1), p%mass(p2)))
        u = sum(spring_energy(lw%tangential, xi(:, slot)))
        if (lw%turns) u = u + torque_energy(lw, xt(:, slot))
      end if
    end function dropped_energy
  end subroutine rebuild_pairs
end module gd_neighbours
