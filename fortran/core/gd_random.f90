!> The kernel's random numbers: xorshift64 (Marsaglia 13, 7, 17), the same sequence on
!! every compiler and in both front doors, so a seed always gives the same bed.
module gd_random
  use gd_kinds, only: wp, i8
  implicit none
  private
  public :: rng_t, seeded, uniform

  !> A generator's state (never zero).
  type :: rng_t
    integer(i8) :: state = 88172645463325252_i8
  end type rng_t

contains

  !> A generator for `seed` in a stream of its own, told apart by `salt` (nonzero).
  pure function seeded(seed, salt) result(g)
    integer, intent(in) :: seed
    integer(i8), intent(in) :: salt
    type(rng_t) :: g
    g%state = ieor(int(seed, i8), salt)
    if (g%state == 0) g%state = salt
  end function seeded

  !> The next number, uniform in [0, 1), from the top 53 bits of the state.
  real(wp) function uniform(g)
    type(rng_t), intent(inout) :: g
    g%state = ieor(g%state, ishft(g%state, 13))
    g%state = ieor(g%state, ishft(g%state, -7))
    g%state = ieor(g%state, ishft(g%state, 17))
    uniform = real(ishft(g%state, -11), wp)*2.0_wp**(-53)
  end function uniform
end module gd_random
