!> The starting bed: the paper's square grid (docs/model.md, Sect. 1), a hexagonal packing,
!! or granules placed at random without overlap (a seed makes it repeatable).
module gd_grid
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_config, only: int_str
  use gd_params, only: model_t, LAYOUT_HEX, LAYOUT_RANDOM, hex_odd_count, layer_sites, &
    CONTAINER_BORE
  use gd_neighbours, only: rebuild_pairs
  use gd_order, only: spatial_order, spatial_order_min
  use gd_state, only: view_t, view, forget_kick
  use gd_random, only: rng_t, seeded, uniform
  implicit none
  private
  public :: initial_state

contains

  !> The paper's grid: rows from the bottom, q columns centred in the container,
  !! pitch 2r, no overlap; everything at rest; ledger and slip springs zero.  The
  !! container is at its rest position x_rest along its axis (a vertical primary sits
  !! at its static deflection), the grid with it.
  !! The pair list starts as the grid neighbours (lattice) or all near pairs (general).
  subroutine initial_state(m, y, pairs, np, err)
    type(model_t), intent(in) :: m
    real(wp), intent(out), target, contiguous :: y(:)
    integer, intent(out) :: pairs(:, :)   !! (2, cap)
    integer, intent(out) :: np
    type(error_t), intent(inout) :: err
    integer :: k, i, j, n
    type(rng_t) :: rng                !! the random layout's generator
    real(wp) :: x0, y0, r   !! r: the granules' radius [m]
    type(view_t) :: st      !! y by name
    n = m%n
    r = m%p%r_max
    y = 0.0_wp
    call forget_kick(m%s, y)
    call view(m%s, y, 0, st)
    pairs = 0
    x0 = 0.5_wp*(m%width - 2.0_wp*r*min(m%q, max(n, 1)))
    y0 = 0.0_wp
    st%x_m = m%x_rest
    if (m%vertical) then
      y0 = m%x_rest
    else
      x0 = x0 + m%x_rest
    end if
    if (m%p%dim == 3) then
      call sphere_bed()
      if (err%code /= 0) return
    else
      select case (m%layout)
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
    if (m%general) then
      call rebuild_pairs(m, y, pairs, np, err)
    else
      do k = 1, n          ! right and upper grid neighbour, in sorted order
        j = mod(k - 1, m%q) + 1
        if (j < m%q .and. k + 1 <= n) call add(k, k + 1)
        if (k + m%q <= n) call add(k, k + m%q)
      end do
      st%ref_h = st%z_h; st%ref_v = st%z_v   ! (a lattice never rebuilds its list)
    end if
  contains
    !> The paper's grid: rows of q from the bottom, pitch 2r.
    subroutine square()
      do k = 1, n
        i = (k - 1)/m%q + 1; j = mod(k - 1, m%q) + 1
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
      x_wall = merge(0.0_wp, m%x_rest, m%vertical)
      if (m%layout == LAYOUT_RANDOM) then
        call random_bed()
        return
      end if
      pitch = merge(sqrt(2.0_wp)*r, 2.0_wp*r, m%layout == LAYOUT_HEX)
      placed = 0; layer = 0
      do while (placed < n)
        call layer_sites(m, mod(layer, 2) == 1 .and. m%layout == LAYOUT_HEX, xs, zs, count)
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
      q_odd = hex_odd_count(m%q, m%width, r)
      span = 2.0_wp*r*m%q + merge(r, 0.0_wp, q_odd == m%q)   ! both kinds of row
      start = merge(0.0_wp, m%x_rest, m%vertical) + 0.5_wp*(m%width - span)
      placed = 0; row = 0
      do while (placed < n)
        in_row = min(merge(m%q, q_odd, mod(row, 2) == 0), n - placed)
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
      deep = m%p%dim == 3
      rng = seeded(m%seed, 88172645463325252_i8)
      x_wall = merge(0.0_wp, m%x_rest, m%vertical)     ! the container's left wall
      nbx = max(1, int(m%width/(2.0_wp*r))); nby = max(1, int(m%bed_height/(2.0_wp*r)))
      nbz = 1
      if (deep) nbz = max(1, int(m%depth/(2.0_wp*r)))
      allocate (head(nbx, nby, nbz), next(n), px(n), py(n), pz(n))
      head = 0; next = 0; pz = 0.0_wp; bz = 1; w = 0.0_wp
      reach2 = 4.0_wp*r**2
      do k = 1, n
        rk = r
        if (deep) rk = m%p%radius(k)
        free = .false.
        do tries = 1, 100000
          u = rk + (m%width - 2.0_wp*rk)*uniform(rng)
          v = rk + max(m%bed_height - 2.0_wp*rk, 0.0_wp)*uniform(rng)
          if (deep) then
            w = rk + (m%depth - 2.0_wp*rk)*uniform(rng)
            if (m%container == CONTAINER_BORE .and. (u - 0.5_wp*m%width)**2 + &
                (w - 0.5_wp*m%width)**2 > (0.5_wp*m%width - rk)**2) cycle
            bz = bin(w, m%depth, nbz)
          end if
          bx = bin(u, m%width, nbx); by = bin(v, m%bed_height, nby)
          free = .true.
          do cx = max(1, bx - 1), min(nbx, bx + 1)
            do cy = max(1, by - 1), min(nby, by + 1)
              do cz = max(1, bz - 1), min(nbz, bz + 1)
                other = head(cx, cy, cz)
                do while (other > 0 .and. free)
                  d2 = (u - px(other))**2 + (v - py(other))**2
                  if (deep) then
                    d2 = d2 + (w - pz(other))**2
                    reach2 = (rk + m%p%radius(other))**2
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
      if (n >= spatial_order_min .and. (m%p%uniform .or. .not. deep)) then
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
end module gd_grid
