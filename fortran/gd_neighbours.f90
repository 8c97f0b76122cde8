!> The pair list: which granule pairs the force loop looks at.
!!
!! 'lattice' keeps the grid neighbours for good (gd_grid); 'general' keeps a
!! Verlet list of every pair closer than 2r + skin, rebuilt by `rebuild_pairs`.
module gd_neighbours
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BLOWUP
  use gd_config, only: int_str
  use gd_state, only: LEDGER_FRICTION_GRANULE
  use gd_params, only: model_t
  implicit none
  private
  public :: rebuild_pairs

contains

  !> Verlet list: every pair closer than 2r + skin, sorted (i < j); the slip springs of
  !! pairs still listed are carried over, those of dropped pairs (apart, so open) are
  !! released into the friction ledger.
  subroutine rebuild_pairs(m, y, pairs, np, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :)
    integer, intent(inout) :: np
    type(error_t), intent(inout) :: err
    integer, allocatable :: newp(:, :)
    real(wp), allocatable :: newh(:)
    integer :: i, j, k, ko
    real(wp) :: cut2, shed
    allocate (newp(2, m%cap), newh(m%cap))
    associate (s => m%s, n => m%n)
      cut2 = (2.0_wp*m%r + m%skin)**2
      k = 0; ko = 1; shed = 0.0_wp
      do i = 1, n - 1
        do j = i + 1, n
          if ((y(s%z_h + i) - y(s%z_h + j))**2 + (y(s%z_v + i) - y(s%z_v + j))**2 >= cut2) cycle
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
            shed = shed + 0.5_wp*m%gran%kt*y(s%xi_pair + ko)**2
            ko = ko + 1
          end do
          if (ko <= np) then
            if (pairs(1, ko) == i .and. pairs(2, ko) == j) then
              newh(k) = y(s%xi_pair + ko); ko = ko + 1
            end if
          end if
        end do
      end do
      do while (ko <= np)
        shed = shed + 0.5_wp*m%gran%kt*y(s%xi_pair + ko)**2
        ko = ko + 1
      end do
      np = k
      pairs(:, 1:k) = newp(:, 1:k)
      pairs(:, k + 1:) = 0
      y(s%xi_pair + 1:s%xi_pair + m%cap) = 0.0_wp
      y(s%xi_pair + 1:s%xi_pair + k) = newh(1:k)
      y(s%ledger + LEDGER_FRICTION_GRANULE) = y(s%ledger + LEDGER_FRICTION_GRANULE) + shed
    end associate
  end subroutine rebuild_pairs
end module gd_neighbours
