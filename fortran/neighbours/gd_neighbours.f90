!> The pair list: which granule pairs the force loop looks at.
!!
!! 'lattice' keeps the grid neighbours for good (gd_grid); 'general' keeps a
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
!! per slot; unequal granules are listed within 2 r_max + skin.
module gd_neighbours
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP
  use gd_config, only: int_str
  use gd_state, only: LEDGER_FRICTION_GRANULE, view_t, view
  use gd_tangential, only: spring_energy
  use gd_params, only: model_t
  use gd_contact, only: contact_t, law_for
  use gd_geometry, only: reduced
  implicit none
  private
  public :: rebuild_pairs, pairs_stale

contains

  !> Whether the pair list must be rebuilt before the next force evaluation: some
  !! granule has moved by skin/2 or more since the last build, less the mean
  !! displacement of all granules (or the reference is unset, NaN).
  logical function pairs_stale(m, y)
    type(model_t), intent(in) :: m
    real(wp), intent(in), target, contiguous :: y(:)
    type(view_t) :: st
    pairs_stale = .false.
    if (m%n == 0) return
    call view(m%s, y, 0, st)
    if (m%s%dim == 3) then
      pairs_stale = moved_half_skin(st%z_h, st%z_v, st%ref_h, st%ref_v, m%skin, st%z_d, st%ref_d)
    else
      pairs_stale = moved_half_skin(st%z_h, st%z_v, st%ref_h, st%ref_v, m%skin)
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
    moved2 = 0.0_wp
    if (present(zd)) then
      shift_d = sum(zd - rd)/n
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

  !> Verlet list: every pair closer than 2r + skin, sorted (i < j); the slip springs of
  !! pairs still listed are carried over, those of dropped pairs (apart, so open) are
  !! released into the friction ledger.  The positions become the displacement test's
  !! reference (ref_h, ref_v).
  subroutine rebuild_pairs(m, y, pairs, np, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout), target, contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :)
    integer, intent(inout) :: np
    type(error_t), intent(inout) :: err
    integer, allocatable :: newp(:, :), head(:, :, :), next(:), cand(:)
    real(wp), allocatable :: newh(:, :)
    real(wp), pointer, contiguous :: xi(:, :)   !! (hist, cap) the slots' springs
    real(wp), pointer, contiguous :: zd(:)      !! depth coordinates (3-D; else zeros)
    real(wp), allocatable, target :: flat(:)
    integer :: i, j, k, ko, nbx, nby, nbz, bx, by, bz, cx, cy, cz, nc, a, b, tmp, hist
    real(wp) :: cut2, shed, cell, xmin, ymin, zmin, xmax, ymax, zmax, d2
    logical :: deep                             !! 3-D
    type(view_t) :: st
    hist = m%s%hist
    deep = m%s%dim == 3
    allocate (newp(2, m%cap), newh(hist, m%cap))
    call view(m%s, y, m%cap, st)
    xi(1:hist, 1:m%cap) => st%histories(size(st%wall_histories) + 1:)
    if (deep) then
      zd => st%z_d
    else
      allocate (flat(m%n)); flat = 0.0_wp; zd => flat
    end if
    associate (n => m%n)
      cut2 = (2.0_wp*m%p%r_max + m%skin)**2
      k = 0; ko = 1; shed = 0.0_wp
      ! the cell list
      cell = 2.0_wp*m%p%r_max + m%skin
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
          if (k > m%cap) then
            call set_error(err, GD_BLOWUP, 'the neighbour list overflowed ('// &
              int_str(m%cap)//' pairs): granules are packed denser than a crystal')
            return
          end if
          newp(:, k) = [i, j]
          newh(:, k) = 0.0_wp
          do while (ko <= np)     ! listed pairs before (i, j) are dropped
            if (pairs(1, ko) > i .or. (pairs(1, ko) == i .and. pairs(2, ko) >= j)) exit
            shed = shed + dropped_energy(ko)
            ko = ko + 1
          end do
          if (ko <= np) then
            if (pairs(1, ko) == i .and. pairs(2, ko) == j) then
              newh(:, k) = xi(:, ko); ko = ko + 1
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
    !> The spring energy of listed slot `slot` [J], released when the pair is dropped.
    real(wp) function dropped_energy(slot) result(u)
      integer, intent(in) :: slot
      integer :: p1, p2
      type(contact_t) :: lw
      if (m%p%uniform) then
        u = sum(spring_energy(m%gran%tangential, xi(:, slot)))
      else
        p1 = pairs(1, slot); p2 = pairs(2, slot)
        lw = law_for(m%gran, reduced(m%p%radius(p1), m%p%radius(p2)), &
          reduced(m%p%mass(p1), m%p%mass(p2)))
        u = sum(spring_energy(lw%tangential, xi(:, slot)))
      end if
    end function dropped_energy
  end subroutine rebuild_pairs
end module gd_neighbours
