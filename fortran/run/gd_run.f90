!> The run loop shared by the f2py extension and the standalone solver:
!! advance a state by a number of samples, recording each one.
module gd_run
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_config, only: int_str
  use gd_params, only: model_t, state_size, n_series, n_energy
  use gd_neighbours, only: rebuild_pairs, pairs_stale
  use gd_integrate, only: integrate, make_stepper
  use gd_stepper, only: stepper_t
  use gd_sample, only: record_sample
  implicit none
  private
  public :: advance, check_sizes

contains

  !> Take `every` RK4 steps and record a sample, `nsamp` times (every = 0: record
  !! the current state once per sample).  The run ends at step m%nsteps: the last
  !! interval is shorter when the run is not a whole number of intervals, and no
  !! sample is taken past the end.  Excitation time t = istep*dt exactly.
  !! Granule snapshots are kept for the samples whose index in the run (0-based,
  !! `sample0` for the first one of this call) is a multiple of m%granule_every,
  !! in the rows of `gran` in order.  On error `ndone` tells how many samples were
  !! recorded before it.
  subroutine advance(m, y, pairs, np, istep, nsamp, every, sample0, series, energy, gran, &
                     n_violations, ndone, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout), contiguous :: y(:)
    integer, intent(inout) :: pairs(:, :)      !! (2, cap) pair list
    integer, intent(inout) :: np               !! pairs in use
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsamp, every
    integer, intent(in) :: sample0             !! index in the run of the first sample
    real(wp), intent(inout) :: series(:, :)    !! (nsamp, n_series)
    real(wp), intent(inout) :: energy(:, :)    !! (nsamp, n_energy)
    real(wp), intent(inout) :: gran(:, :, :)   !! (snapshots of this call, n, columns: 6 or 9)
    integer, intent(inout) :: n_violations
    integer, intent(out) :: ndone
    type(error_t), intent(inout) :: err
    class(stepper_t), allocatable :: stepper
    real(wp), allocatable :: g(:, :)
    real(wp) :: row_s(n_series), row_e(n_energy)
    integer :: s, kept
    call make_stepper(m, stepper)
    allocate (g(m%n, m%s%columns))
    kept = 0
    ndone = 0
    ! a state edited by hand may bring no list, or a stale one (its reference says so)
    if (m%general) then
      if (pairs_stale(m, y)) call rebuild_pairs(m, y, pairs, np, err)
      if (err%code /= 0) return
    end if
    do s = 1, nsamp
      if (every > 0) then
        if (istep >= m%nsteps) return
        call integrate(m, stepper, y, pairs, np, istep, int(min(int(every, i8), &
                       m%nsteps - istep)), .false., err)
      end if
      if (err%code /= 0) return
      call record_sample(m, istep*m%dt, y, pairs, np, row_s, row_e, g, n_violations, err)
      if (err%code /= 0) return
      series(s, :) = row_s
      energy(s, :) = row_e
      if (m%granule_every > 0) then
        if (mod(sample0 + s - 1, m%granule_every) == 0 .and. kept < size(gran, 1)) then
          kept = kept + 1
          gran(kept, :, :) = g
        end if
      end if
      ndone = s
    end do
  end subroutine advance
  !> Check that a model was found (m associated; `handle` names it in the message) and
  !! the sizes of a state vector (ny) and pair list (cap) handed in for it.
  subroutine check_sizes(m, handle, ny, cap, err)
    type(model_t), pointer, intent(in) :: m
    integer, intent(in) :: handle, ny, cap
    type(error_t), intent(inout) :: err
    if (.not. associated(m)) then
      call set_error(err, GD_BAD_INPUT, 'no model is open under handle '//int_str(handle))
    else if (ny /= state_size(m) .or. cap /= m%cap) then
      call set_error(err, GD_BAD_INPUT, 'the state vector has '//int_str(ny)// &
        ' entries and the pair list '//int_str(cap)//' slots, but this case needs '// &
        int_str(state_size(m))//' and '//int_str(m%cap))
    end if
  end subroutine check_sizes
end module gd_run
