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
module gd_neighbours
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP
  use gd_config, only: int_str
  use gd_state, only: LEDGER_FRICTION_GRANULE, view_t, view
  use gd_tangential, only: spring_energy
  use gd_params, only: model_t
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
    pairs_stale = moved_half_skin(st%z_h, st%z_v, st%ref_h, st%ref_v, m%skin)
  end function pairs_stale

  !> Has some granule at (zh, zv) moved by skin/2 or more from (rh, rv) [m], less the mean
  !! displacement (NaN: yes)?
  pure logical function moved_half_skin(zh, zv, rh, rv, skin) result(moved)
    real(wp), intent(in), contiguous :: zh(:), zv(:), rh(:), rv(:)
    real(wp), intent(in) :: skin
    real(wp) :: shift_h, shift_v, moved2
    integer :: i, n
    n = size(zh)
    shift_h = 0.0_wp; shift_v = 0.0_wp
    do i = 1, n
      shift_h = shift_h + (zh(i) - rh(i))
      shift_v = shift_v + (zv(i) - rv(i))
    end do
    shift_h = shift_h/n; shift_v = shift_v/n
    moved2 = 0.0_wp
    do i = 1, n
      moved2 = max(moved2, (zh(i) - rh(i) - shift_h)**2 + (zv(i) - rv(i) - shift_v)**2)
    end do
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
    integer, allocatable :: newp(:, :), head(:, :), next(:), cand(:)
    real(wp), allocatable :: newh(:)
    integer :: i, j, k, ko, nbx, nby, bx, by, cx, cy, nc, a, b, tmp
    real(wp) :: cut2, shed, cell, xmin, ymin, xmax, ymax
    type(view_t) :: st
    allocate (newp(2, m%cap), newh(m%cap))
    call view(m%s, y, m%cap, st)
    associate (n => m%n)
      cut2 = (2.0_wp*m%p%r_max + m%skin)**2
      k = 0; ko = 1; shed = 0.0_wp
      ! the cell list
      cell = 2.0_wp*m%p%r_max + m%skin
      if (n > 0) then
        xmin = minval(st%z_h); xmax = maxval(st%z_h)
        ymin = minval(st%z_v); ymax = maxval(st%z_v)
      else
        xmin = 0.0_wp; xmax = 0.0_wp; ymin = 0.0_wp; ymax = 0.0_wp
      end if
      if (.not. (xmax - xmin <= 1.0e6_wp*cell .and. ymax - ymin <= 1.0e6_wp*cell)) then
        call set_error(err, GD_BLOWUP, 'the granules spread over more than a million '// &
          'granule diameters (a granule escaped the container?)')
        return
      end if
      nbx = max(1, int((xmax - xmin)/cell) + 1); nby = max(1, int((ymax - ymin)/cell) + 1)
      do while (real(nbx, wp)*nby > 4.0_wp*n + 16.0_wp)   ! a sparse bed: fewer, wider bins
        cell = 2.0_wp*cell
        nbx = max(1, int((xmax - xmin)/cell) + 1); nby = max(1, int((ymax - ymin)/cell) + 1)
      end do
      allocate (head(nbx, nby), next(n), cand(n))
      head = 0
      do i = n, 1, -1                   ! each bin's list in increasing granule order
        bx = int((st%z_h(i) - xmin)/cell) + 1; by = int((st%z_v(i) - ymin)/cell) + 1
        next(i) = head(bx, by); head(bx, by) = i
      end do
      do i = 1, n - 1
        bx = int((st%z_h(i) - xmin)/cell) + 1; by = int((st%z_v(i) - ymin)/cell) + 1
        nc = 0                          ! neighbours j > i, then sorted: the list stays (i, j) ordered
        do cx = max(1, bx - 1), min(nbx, bx + 1)
          do cy = max(1, by - 1), min(nby, by + 1)
            j = head(cx, cy)
            do while (j > 0)
              if (j > i) then
                if ((st%z_h(i) - st%z_h(j))**2 + (st%z_v(i) - st%z_v(j))**2 &
                    < cut2) then
                  nc = nc + 1; cand(nc) = j
                end if
              end if
              j = next(j)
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
              int_str(m%cap)//' pairs): granules are packed denser than a 2-D crystal')
            return
          end if
          newp(:, k) = [i, j]
          newh(k) = 0.0_wp
          do while (ko <= np)     ! listed pairs before (i, j) are dropped
            if (pairs(1, ko) > i .or. (pairs(1, ko) == i .and. pairs(2, ko) >= j)) exit
            shed = shed + spring_energy(m%gran%tangential, st%xi_pair(ko))
            ko = ko + 1
          end do
          if (ko <= np) then
            if (pairs(1, ko) == i .and. pairs(2, ko) == j) then
              newh(k) = st%xi_pair(ko); ko = ko + 1
            end if
          end if
        end do
      end do
      do while (ko <= np)
        shed = shed + spring_energy(m%gran%tangential, st%xi_pair(ko))
        ko = ko + 1
      end do
      np = k
      pairs(:, 1:k) = newp(:, 1:k)
      pairs(:, k + 1:) = 0
      st%xi_pair = 0.0_wp
      st%xi_pair(1:k) = newh(1:k)
      st%ledger(LEDGER_FRICTION_GRANULE) = st%ledger(LEDGER_FRICTION_GRANULE) + shed
      st%ref_h = st%z_h; st%ref_v = st%z_v
    end associate
  end subroutine rebuild_pairs
end module gd_neighbours
