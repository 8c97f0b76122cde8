!> The starting bed: the paper's square grid (MODEL.md Sect. 1).
module gd_grid
  use gd_kinds, only: wp
  use gd_errors, only: error_t
  use gd_params, only: model_t
  use gd_neighbours, only: rebuild_pairs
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
    real(wp), intent(out) :: y(:)
    integer, intent(out) :: pairs(:, :)   !! (2, cap)
    integer, intent(out) :: np
    type(error_t), intent(inout) :: err
    integer :: k, i, j, n
    real(wp) :: x0, y0
    n = m%n
    y = 0.0_wp
    pairs = 0
    x0 = 0.5_wp*(m%width - 2.0_wp*m%r*min(m%q, max(n, 1)))
    y0 = 0.0_wp
    y(m%s%x_m) = m%x_rest
    if (m%vertical) then
      y0 = m%x_rest
    else
      x0 = x0 + m%x_rest
    end if
    do k = 1, n
      i = (k - 1)/m%q + 1; j = mod(k - 1, m%q) + 1
      y(m%s%z_h + k) = x0 + m%r + 2.0_wp*m%r*(j - 1)
      y(m%s%z_v + k) = y0 + m%r + 2.0_wp*m%r*(i - 1)
    end do
    np = 0
    if (m%general) then
      call rebuild_pairs(m, y, pairs, np, err)
    else
      do k = 1, n          ! right and upper grid neighbour, in sorted order
        j = mod(k - 1, m%q) + 1
        if (j < m%q .and. k + 1 <= n) call add(k, k + 1)
        if (k + m%q <= n) call add(k, k + m%q)
      end do
    end if
  contains
    subroutine add(a, b)
      integer, intent(in) :: a, b
      np = np + 1
      pairs(:, np) = [a, b]
    end subroutine add
  end subroutine initial_state
end module gd_grid
