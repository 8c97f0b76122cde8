!> Kinds and physical constants shared by every granudamp module.
module gd_kinds
  use, intrinsic :: iso_fortran_env, only: real64, int64
  implicit none
  private
  public :: wp, i8, pi

  integer, parameter :: wp = real64   !! working precision
  integer, parameter :: i8 = int64    !! step counters
  real(wp), parameter :: pi = 3.14159265358979323846264338327950288_wp
end module gd_kinds
