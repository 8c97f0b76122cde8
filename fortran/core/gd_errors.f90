!> Error codes and messages returned to the caller.
!!
!! Library code never calls `stop`: every failure sets an `error_t`, which the
!! f2py layer turns into a Python exception and the standalone solver into a
!! message on stderr and a non-zero exit status.
module gd_errors
  implicit none
  private
  public :: error_t, set_error, msg_len
  public :: GD_OK, GD_BAD_INPUT, GD_UNSTABLE, GD_BLOWUP, GD_IO

  integer, parameter :: msg_len = 512

  integer, parameter :: GD_OK = 0         !! no error
  integer, parameter :: GD_BAD_INPUT = 1  !! a configuration field is out of range
  integer, parameter :: GD_UNSTABLE = 2   !! the requested time step is above the stable step
  integer, parameter :: GD_BLOWUP = 3     !! NaN or excessive overlap during a run
  integer, parameter :: GD_IO = 4         !! reading or writing a file failed

  type :: error_t
    integer :: code = GD_OK
    character(len=msg_len) :: message = ''
  end type error_t

contains

  !> Record the first error only: later failures are consequences of it.
  pure subroutine set_error(err, code, message)
    type(error_t), intent(inout) :: err
    integer, intent(in) :: code
    character(len=*), intent(in) :: message
    if (err%code /= GD_OK) return
    err%code = code
    err%message = message
  end subroutine set_error
end module gd_errors
