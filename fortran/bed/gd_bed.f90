!> The starting bed (&granules columns, layout): the paper's square grid (docs/model.md,
!! Sect. 1), a hexagonal packing, or granules placed at random without overlap (a seed
!! makes it repeatable); for spheres the same in layers (Sect. 12).  Its extent (rows,
!! height) is known before it is built: the lid must clear it.
module gd_bed
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, msg_len
  use gd_text, only: lower, int_str, real_str
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad
  use gd_particles, only: particles_t, SHAPE_CYLINDER, SHAPE_SPHERE
  use gd_container, only: container_t, CONTAINER_BORE
  use gd_primary, only: primary_t
  use gd_contact, only: contact_t
  use gd_neighbours, only: pair_list_t, rebuild_pairs
  use gd_order, only: spatial_order, spatial_order_min
  use gd_state, only: layout_t, view_t, view, forget_kick
  use gd_random, only: rng_t, seeded, uniform
  implicit none
  private
  public :: bed_input_t, bed_t, bed_fields, bed_namelist, make_bed, initial_state
  public :: bed_info_names, bed_info_units, bed_info, LAYOUT_GRID, LAYOUT_HEX, LAYOUT_RANDOM

  !> The starting bed: the paper's square grid, a hexagonal packing, or granules placed
  !! at random (no overlap) with a seed
  integer, parameter :: LAYOUT_GRID = 1, LAYOUT_HEX = 2, LAYOUT_RANDOM = 3
  !> packing fraction of the box a 'random' layout fills [-] (cylinders, spheres)
  real(wp), parameter :: random_fill = 0.35_wp, random_fill_3d = 0.25_wp
  character(len=*), parameter :: bed_info_names = 'columns rows'
  character(len=*), parameter :: bed_info_units = '- -'

  !> The bed as given (&granules).
  type :: bed_input_t
    integer :: columns = 20                    !! q, granules per row [-]
    character(len=name_len) :: layout = 'grid'
  end type bed_input_t

  !> The starting bed.
  type :: bed_t
    integer :: layout = LAYOUT_GRID
    character(len=name_len) :: name = 'grid'   !! the layout's name
    integer :: q = 1                    !! columns
    integer :: rows = 0                 !! rows (spheres: layers)
    real(wp) :: bed_height = 0.0_wp     !! height of the starting bed [m]
  end type bed_t

contains

  subroutine bed_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'granules', 'columns', '-', 'integer >= 1', '', &
      'q, granules per row; rows fill from the bottom')
    call describe(fl, 'granules', 'layout', '-', "'grid', 'hex', 'random'", &
      'run.topology = ''lattice'' needs ''grid''', 'starting bed: ''grid'' (the paper''s'// &
      ' square grid), ''hex'' (rows sqrt(3) r apart, every other one shifted by r) or'// &
      ' ''random'' (no overlap, a box filled to 35 %, spheres 25 %, from seed); settling'// &
      ' makes each a bed')
  end subroutine bed_fields

  !> Read (nml) or write (echo) the bed's fields of &granules.
  subroutine bed_namelist(inp, err, nml, echo)
    type(bed_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    integer :: columns
    character(len=name_len) :: layout
    namelist /granules/ columns, layout
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    columns = inp%columns; layout = inp%layout
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=granules)
      call echo_group(echo, u)
      return
    end if
    call bed_fields(fl); names = names_of(fl, 'granules')
    call group_slice(nml, 'granules', names, lines)
    iomsg = ''
    read (lines, nml=granules, iostat=ios, iomsg=iomsg)
    call nml_status('granules', names, ios, iomsg, err, lines, 'columns')
    inp%columns = columns; inp%layout = lower(layout)
  end subroutine bed_namelist

  !> The starting bed of `inp` for the granules p in the container `box`, checked: its
  !! rows and height, which the lid must clear.
  subroutine make_bed(inp, p, box, bed, err)
    type(bed_input_t), intent(in) :: inp
    type(particles_t), intent(in) :: p
    type(container_t), intent(in) :: box
    type(bed_t), intent(out) :: bed
    type(error_t), intent(inout) :: err
    real(wp) :: r
    if (inp%columns < 1) call bad(err, 'granules.columns = '//int_str(inp%columns)// &
      ' is not allowed: it must be an integer >= 1')
    if (err%code /= 0) return
    bed%q = inp%columns
    bed%name = inp%layout
    select case (inp%layout)
    case ('grid'); bed%layout = LAYOUT_GRID
    case ('hex'); bed%layout = LAYOUT_HEX
    case ('random'); bed%layout = LAYOUT_RANDOM
    case default
      call bad(err, 'granules.layout = '''//trim(inp%layout)//''' is not allowed: it must be'// &
        ' ''grid'' (the paper''s), ''hex'' or ''random'' (with granules.seed)')
    end select
    r = merge(p%r_max, p%radius_given, p%n > 0)   ! the starting bed's pitch: the largest granule's
    if (p%n > 0 .and. p%shape == SHAPE_CYLINDER .and. box%width < 2.0_wp*r*min(bed%q, p%n)) &
      call bad(err, 'container.width = '//real_str(box%width)//' m is not allowed: '// &
      int_str(min(bed%q, p%n))//' columns of radius '//real_str(r)// &
      ' m need width >= 2*radius*columns = '//real_str(2.0_wp*r*min(bed%q, p%n))//' m')
    if (err%code /= 0) return
    if (p%n == 0) then                     ! an empty container: no bed
      bed%rows = 0; bed%bed_height = 0.0_wp
    else if (p%shape == SHAPE_SPHERE) then
      call sphere_bed_extent()
      if (err%code /= 0) return
    else
      select case (bed%layout)
      case (LAYOUT_HEX)                    ! rows of q and (offset by r) q or q - 1
        bed%rows = hex_rows(p%n, bed%q, hex_odd_count(bed%q, box%width, r))
        bed%bed_height = 2.0_wp*r + max(bed%rows - 1, 0)*sqrt(3.0_wp)*r
      case (LAYOUT_RANDOM)                 ! a box of the width filled to random_fill
        if (p%uniform) then
          bed%bed_height = max(2.0_wp*r, p%n*pi*r**2/(random_fill*box%width))
        else                               ! by the granules' own areas
          bed%bed_height = max(2.0_wp*r, sum(pi*p%radius**2)/(random_fill*box%width))
        end if
        bed%rows = max(1, ceiling(bed%bed_height/(2.0_wp*r)))
      case default
        bed%rows = (p%n + bed%q - 1)/bed%q
        bed%bed_height = 2.0_wp*r*bed%rows
      end select
    end if
    if (box%has_lid .and. p%n > 0 .and. box%lid < bed%bed_height) call bad(err, &
      'container.lid_height = '//real_str(box%lid)//' m is not allowed: the starting bed ('// &
      trim(inp%layout)//', '//int_str(bed%rows)//' rows) is '//real_str(bed%bed_height)// &
      ' m high; use lid_height >= that (or <= 0 for an open top)')
  contains
    !> Spheres: the starting bed's layers (rows) and height [m] (docs/model.md, Sect. 12).
    subroutine sphere_bed_extent()
      integer :: even, odd, left
      real(wp), allocatable :: xs(:), zs(:)
      real(wp) :: area
      if (bed%layout == LAYOUT_RANDOM) then
        ! the centres reach a floor area less one radius at every wall, and a height of
        ! the bed's less 2r: that space filled to random_fill_3d by the spheres' volume
        area = (box%width - 2.0_wp*r)*(box%depth - 2.0_wp*r)
        if (box%shape == CONTAINER_BORE) area = pi*(0.5_wp*box%width - r)**2
        area = max(area, (2.0_wp*r)**2)
        bed%bed_height = 2.0_wp*r + sum(4.0_wp/3.0_wp*pi*p%radius**3)/(random_fill_3d*area)
        bed%rows = max(1, ceiling(bed%bed_height/(2.0_wp*r)))
        return
      end if
      call layer_sites(bed, p, box, .false., xs, zs, even)
      call layer_sites(bed, p, box, bed%layout == LAYOUT_HEX, xs, zs, odd)
      if (even < 1 .or. odd < 1) then
        call bad(err, 'container.width = '//real_str(box%width)//' m holds no layer of'// &
          ' spheres of radius '//real_str(r)//' m; widen the container')
        return
      end if
      bed%rows = 0; left = p%n
      do while (left > 0)
        left = left - merge(even, odd, mod(bed%rows, 2) == 0)
        bed%rows = bed%rows + 1
      end do
      bed%bed_height = 2.0_wp*r + max(bed%rows - 1, 0)*merge(sqrt(2.0_wp), 2.0_wp, &
        bed%layout == LAYOUT_HEX)*r
    end subroutine sphere_bed_extent
  end subroutine make_bed

  !> The bed's derived quantities, in the order of `bed_info_names`.
  pure function bed_info(bed) result(info)
    type(bed_t), intent(in) :: bed
    real(wp) :: info(2)
    info = [real(bed%q, wp), real(bed%rows, wp)]
  end function bed_info

  !> The sites (x, z) [m] of one layer of a starting bed of spheres, in the container's
  !! frame (docs/model.md, Sect. 12): a square lattice of pitch 2 r_max, in a box
  !! min(columns, what fits) along x by what fits along z, centred; in a bore the
  !! lattice's sites whose sphere fits inside it.  `shifted` (the odd layers of 'hex'):
  !! the lattice moved by (r, r), with one site fewer along an axis where it does not fit.
  pure subroutine layer_sites(bed, p, box, shifted, xs, zs, count)
    type(bed_t), intent(in) :: bed
    type(particles_t), intent(in) :: p
    type(container_t), intent(in) :: box
    logical, intent(in) :: shifted
    real(wp), allocatable, intent(out) :: xs(:), zs(:)
    integer, intent(out) :: count
    real(wp) :: r, shift, x0, z0, xc, zc, reach
    integer :: nx, nz, a, b, span
    r = p%r_max
    shift = merge(r, 0.0_wp, shifted)
    count = 0
    if (box%shape == CONTAINER_BORE) then
      reach = 0.5_wp*box%width - r          ! the farthest a centre may be from the axis
      span = int(0.5_wp*box%width/(2.0_wp*r)) + 1
      allocate (xs((2*span + 1)**2), zs((2*span + 1)**2))
      do b = -span, span
        do a = -span, span
          xc = shift + 2.0_wp*r*a; zc = shift + 2.0_wp*r*b
          if (xc*xc + zc*zc > reach*reach .or. reach < 0.0_wp) cycle
          count = count + 1
          xs(count) = 0.5_wp*box%width + xc; zs(count) = 0.5_wp*box%width + zc
        end do
      end do
      return
    end if
    call row(box%width, min(max(bed%q, 1), int(box%width/(2.0_wp*r))), x0, nx)
    call row(box%depth, int(box%depth/(2.0_wp*r)), z0, nz)
    allocate (xs(max(nx, 0)*max(nz, 0)), zs(max(nx, 0)*max(nz, 0)))
    do b = 1, nz
      do a = 1, nx
        count = count + 1
        xs(count) = x0 + r + 2.0_wp*r*(a - 1)
        zs(count) = z0 + r + 2.0_wp*r*(b - 1)
      end do
    end do
  contains
    !> Along an extent [m] holding `full` sites: where this layer's first site's sphere
    !! starts [m] and how many it has; 'hex' layers are centred together, the odd ones
    !! r further on (2-D's hexagonal rows, hex_odd_count, the same way).
    pure subroutine row(extent, full, start, sites)
      real(wp), intent(in) :: extent
      integer, intent(in) :: full
      real(wp), intent(out) :: start
      integer, intent(out) :: sites
      integer :: odd_sites
      real(wp) :: span
      if (bed%layout /= LAYOUT_HEX) then
        sites = full; start = 0.5_wp*(extent - 2.0_wp*r*full)
        return
      end if
      odd_sites = full
      if (extent < 2.0_wp*r*full + r) odd_sites = full - 1
      span = 2.0_wp*r*full + merge(r, 0.0_wp, odd_sites == full)
      start = 0.5_wp*(extent - span) + shift
      sites = merge(odd_sites, full, shifted)
    end subroutine row
  end subroutine layer_sites

  !> Granules in an offset row of a hexagonal packing: q if q of them fit shifted by r.
  pure integer function hex_odd_count(q, width, r) result(k)
    integer, intent(in) :: q
    real(wp), intent(in) :: width, r
    k = q
    if (width < 2.0_wp*r*q + r) k = max(q - 1, 1)
  end function hex_odd_count

  !> Rows of a hexagonal packing of n granules, q in even rows and q_odd in odd ones.
  pure integer function hex_rows(n, q, q_odd) result(rows)
    integer, intent(in) :: n, q, q_odd
    integer :: left
    rows = 0; left = n
    do while (left > 0)
      left = left - merge(q, q_odd, mod(rows, 2) == 0)
      rows = rows + 1
    end do
  end function hex_rows

  !> The paper's grid: rows from the bottom, q columns centred in the container,
  !! pitch 2r, no overlap; everything at rest; ledger and slip springs zero.  The
  !! container is at its rest position x_rest along its axis (a vertical primary sits
  !! at its static deflection), the grid with it.
  !! The pair list starts as the grid neighbours (lattice) or all near pairs (general).
  subroutine initial_state(bed, p, box, primary, s, pl, gran, y, pairs, np, err)
    type(bed_t), intent(in) :: bed
    type(particles_t), intent(in) :: p
    type(container_t), intent(in) :: box
    type(primary_t), intent(in) :: primary      !! the container's axis and rest position
    type(layout_t), intent(in) :: s
    type(pair_list_t), intent(in) :: pl
    type(contact_t), intent(in) :: gran         !! (rebuild_pairs' springs: none yet)
    real(wp), intent(out), target, contiguous :: y(:)
    integer, intent(out) :: pairs(:, :)   !! (2, cap)
    integer, intent(out) :: np
    type(error_t), intent(inout) :: err
    integer :: k, i, j, n
    type(rng_t) :: rng                !! the random layout's generator
    real(wp) :: x0, y0, r   !! r: the granules' radius [m]
    type(view_t) :: st      !! y by name
    n = p%n
    r = p%r_max
    y = 0.0_wp
    call forget_kick(s, y)
    call view(s, y, 0, st)
    pairs = 0
    x0 = 0.5_wp*(box%width - 2.0_wp*r*min(bed%q, max(n, 1)))
    y0 = 0.0_wp
    st%x_m = primary%x_rest
    if (primary%vertical) then
      y0 = primary%x_rest
    else
      x0 = x0 + primary%x_rest
    end if
    if (n == 0) then                   ! an empty container: nothing to place
    else if (p%dim == 3) then
      call sphere_bed()
      if (err%code /= 0) return
    else
      select case (bed%layout)
      case (LAYOUT_HEX)
        call hexagonal()
      case (LAYOUT_RANDOM)
        call random_bed()
        if (err%code /= 0) return
      case default
        call square()
      end select
    end if
    np = 0
    if (pl%general) then
      call rebuild_pairs(pl, p, s, gran, y, pairs, np, err)
    else
      do k = 1, n          ! right and upper grid neighbour, in sorted order
        j = mod(k - 1, bed%q) + 1
        if (j < bed%q .and. k + 1 <= n) call add(k, k + 1)
        if (k + bed%q <= n) call add(k, k + bed%q)
      end do
      st%ref_h = st%z_h; st%ref_v = st%z_v   ! (a lattice never rebuilds its list)
    end if
  contains
    !> The paper's grid: rows of q from the bottom, pitch 2r.
    subroutine square()
      do k = 1, n
        i = (k - 1)/bed%q + 1; j = mod(k - 1, bed%q) + 1
        st%z_h(k) = x0 + r + 2.0_wp*r*(j - 1)
        st%z_v(k) = y0 + r + 2.0_wp*r*(i - 1)
      end do
    end subroutine square

    !> Spheres (docs/model.md, Sect. 12): 'grid' and 'hex', layers of the sites of
    !! `layer_sites` from the bottom (pitch 2r, or for 'hex' every other layer shifted by
    !! (r, r) and layers sqrt(2) r apart: a face-centred cubic packing); 'random', random
    !! sequential addition in the container up to the bed's height.  r: the largest radius.
    subroutine sphere_bed()
      integer :: layer, placed, count, a
      real(wp), allocatable :: xs(:), zs(:)
      real(wp) :: pitch, x_wall
      x_wall = merge(0.0_wp, primary%x_rest, primary%vertical)
      if (bed%layout == LAYOUT_RANDOM) then
        call random_bed()
        return
      end if
      pitch = merge(sqrt(2.0_wp)*r, 2.0_wp*r, bed%layout == LAYOUT_HEX)
      placed = 0; layer = 0
      do while (placed < n)
        call layer_sites(bed, p, box, mod(layer, 2) == 1 .and. bed%layout == LAYOUT_HEX, xs, zs, count)
        do a = 1, min(count, n - placed)
          k = placed + a
          st%z_h(k) = x_wall + xs(a)
          st%z_v(k) = y0 + r + pitch*layer
          st%z_d(k) = zs(a)
        end do
        placed = placed + min(count, n - placed); layer = layer + 1
      end do
    end subroutine sphere_bed

    !> Rows sqrt(3) r apart, every other one shifted by r, the packing centred.
    subroutine hexagonal()
      integer :: row, placed, in_row, q_odd
      real(wp) :: shift, span, start
      q_odd = hex_odd_count(bed%q, box%width, r)
      span = 2.0_wp*r*bed%q + merge(r, 0.0_wp, q_odd == bed%q)   ! both kinds of row
      start = merge(0.0_wp, primary%x_rest, primary%vertical) + 0.5_wp*(box%width - span)
      placed = 0; row = 0
      do while (placed < n)
        in_row = min(merge(bed%q, q_odd, mod(row, 2) == 0), n - placed)
        shift = merge(0.0_wp, r, mod(row, 2) == 0)
        do j = 1, in_row
          k = placed + j
          st%z_h(k) = start + shift + r + 2.0_wp*r*(j - 1)
          st%z_v(k) = y0 + r + sqrt(3.0_wp)*r*row
        end do
        placed = placed + in_row; row = row + 1
      end do
    end subroutine hexagonal

    !> Random sequential addition (xorshift64 from granules.seed, so both front doors and
    !! every compiler place the same bed): cylinders in the box [0, width] x [0,
    !! bed_height], each taken as the largest (r, so any radius fits its place); spheres
    !! in the box [0, width] x [0, bed_height] x [0, depth] or the bore, each at its own
    !! radius.  Overlaps are checked against the granules already placed through bins of
    !! 2r; a bed of at least gd_order's spatial_order_min granules (spheres: of equal
    !! ones, whose numbers carry no radius) is then numbered in spatial order (gd_order).
    subroutine random_bed()
      integer :: nbx, nby, nbz, bx, by, bz, cx, cy, cz, tries, other
      integer, allocatable :: head(:, :, :), next(:), perm(:)
      real(wp), allocatable :: px(:), py(:), pz(:)
      real(wp) :: u, v, w, rk, d2, reach2, x_wall
      logical :: free, deep
      deep = p%dim == 3
      rng = seeded(p%seed, 88172645463325252_i8)
      x_wall = merge(0.0_wp, primary%x_rest, primary%vertical)     ! the container's left wall
      nbx = max(1, int(box%width/(2.0_wp*r))); nby = max(1, int(bed%bed_height/(2.0_wp*r)))
      nbz = 1
      if (deep) nbz = max(1, int(box%depth/(2.0_wp*r)))
      allocate (head(nbx, nby, nbz), next(n), px(n), py(n), pz(n))
      head = 0; next = 0; pz = 0.0_wp; bz = 1; w = 0.0_wp
      reach2 = 4.0_wp*r**2
      do k = 1, n
        rk = r
        if (deep) rk = p%radius(k)
        free = .false.
        do tries = 1, 100000
          u = rk + (box%width - 2.0_wp*rk)*uniform(rng)
          v = rk + max(bed%bed_height - 2.0_wp*rk, 0.0_wp)*uniform(rng)
          if (deep) then
            w = rk + (box%depth - 2.0_wp*rk)*uniform(rng)
            if (box%shape == CONTAINER_BORE .and. (u - 0.5_wp*box%width)**2 + &
                (w - 0.5_wp*box%width)**2 > (0.5_wp*box%width - rk)**2) cycle
            bz = bin(w, box%depth, nbz)
          end if
          bx = bin(u, box%width, nbx); by = bin(v, bed%bed_height, nby)
          free = .true.
          do cx = max(1, bx - 1), min(nbx, bx + 1)
            do cy = max(1, by - 1), min(nby, by + 1)
              do cz = max(1, bz - 1), min(nbz, bz + 1)
                other = head(cx, cy, cz)
                do while (other > 0 .and. free)
                  d2 = (u - px(other))**2 + (v - py(other))**2
                  if (deep) then
                    d2 = d2 + (w - pz(other))**2
                    reach2 = (rk + p%radius(other))**2
                  end if
                  free = d2 >= reach2
                  other = next(other)
                end do
              end do
            end do
          end do
          if (free) exit
        end do
        if (.not. free) then
          call set_error(err, GD_BAD_INPUT, 'granules.layout = ''random'': granule '// &
            int_str(k)//' of '//int_str(n)//' found no free place; use fewer granules or a'// &
            ' larger container')
          return
        end if
        px(k) = u; py(k) = v; pz(k) = w
        next(k) = head(bx, by, bz); head(bx, by, bz) = k
      end do
      if (n >= spatial_order_min .and. (p%uniform .or. .not. deep)) then
        allocate (perm(n))
        if (deep) then
          call spatial_order(2.0_wp*r, px, py, perm, pz)
        else
          call spatial_order(2.0_wp*r, px, py, perm)
        end if
        px = px(perm); py = py(perm); pz = pz(perm)
      end if
      st%z_h = x_wall + px
      st%z_v = y0 + py
      if (deep) st%z_d = pz
    end subroutine random_bed

    pure integer function bin(v, extent, nb)
      real(wp), intent(in) :: v, extent
      integer, intent(in) :: nb
      bin = min(nb, max(1, int(v/extent*nb) + 1))
    end function bin

    subroutine add(a, b)
      integer, intent(in) :: a, b
      np = np + 1
      pairs(:, np) = [a, b]
    end subroutine add
  end subroutine initial_state
end module gd_bed
