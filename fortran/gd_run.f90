!> The run loop shared by the f2py extension and the standalone solver:
!! advance a state by a number of samples, recording each one.
module gd_run
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t
  use gd_model, only: model_t, rk4_step, record_sample, n_series, n_energy
  implicit none
  private
  public :: advance

contains

  !> Take `every` RK4 steps and record a sample, `nsamp` times (every = 0: record
  !! the current state once per sample).  Excitation time t = istep*dt exactly.
  !! On error `ndone` tells how many samples were recorded before it.
  subroutine advance(m, y, istep, nsamp, every, series, energy, gran, n_violations, ndone, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsamp, every
    real(wp), intent(inout) :: series(:, :)    !! (nsamp, n_series)
    real(wp), intent(inout) :: energy(:, :)    !! (nsamp, n_energy)
    real(wp), intent(inout) :: gran(:, :, :)   !! (nsamp, n, 6)
    integer, intent(inout) :: n_violations
    integer, intent(out) :: ndone
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: work(:, :), g(:, :)
    real(wp) :: row_s(n_series), row_e(n_energy)
    integer :: s, k
    allocate (work(size(y), 4), g(m%n, 6))
    ndone = 0
    do s = 1, nsamp
      do k = 1, every
        call rk4_step(m, istep*m%dt, y, work, .false.)
        istep = istep + 1
      end do
      call record_sample(m, istep*m%dt, y, row_s, row_e, g, n_violations, err)
      if (err%code /= 0) return
      series(s, :) = row_s
      energy(s, :) = row_e
      gran(s, :, :) = g
      ndone = s
    end do
  end subroutine advance
end module gd_run
