!> The run loop shared by the f2py extension and the standalone solver:
!! advance a state by a number of samples, recording each one.
module gd_run
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_config, only: config_t, read_config, int_str
  use gd_params, only: model_t, build_model, state_size, n_series, n_energy
  use gd_neighbours, only: rebuild_pairs, pairs_stale
  use gd_integrate, only: integrate
  use gd_sample, only: record_sample
  implicit none
  private
  public :: advance, load_case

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
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :)      !! (2, cap) pair list
    integer, intent(inout) :: np               !! pairs in use
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsamp, every
    integer, intent(in) :: sample0             !! index in the run of the first sample
    real(wp), intent(inout) :: series(:, :)    !! (nsamp, n_series)
    real(wp), intent(inout) :: energy(:, :)    !! (nsamp, n_energy)
    real(wp), intent(inout) :: gran(:, :, :)   !! (snapshots of this call, n, 6)
    integer, intent(inout) :: n_violations
    integer, intent(out) :: ndone
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: work(:, :), g(:, :)
    real(wp) :: row_s(n_series), row_e(n_energy)
    integer :: s, kept
    allocate (work(size(y), 4), g(m%n, 6))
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
        call integrate(m, y, pairs, np, istep, int(min(int(every, i8), m%nsteps - istep)), &
                       .false., work, err)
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
  !> Read and build a case from namelist text; check the sizes of a state vector
  !! (ny) and pair list (cap) handed in for it.
  subroutine load_case(text, ny, cap, m, err)
    character(len=*), intent(in) :: text
    integer, intent(in) :: ny, cap
    type(model_t), intent(out) :: m
    type(error_t), intent(inout) :: err
    type(config_t) :: cfg
    call read_config(text, cfg, err)
    if (err%code == 0) call build_model(cfg, m, err)
    if (err%code /= 0) return
    if (ny /= state_size(m) .or. cap /= m%cap) call set_error(err, GD_BAD_INPUT, &
      'the state vector has '//int_str(ny)//' entries and the pair list '//int_str(cap)// &
      ' slots, but this case needs '//int_str(state_size(m))//' and '//int_str(m%cap))
  end subroutine load_case
end module gd_run
