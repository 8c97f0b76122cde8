!> The run loop shared by the f2py extension and the standalone solver:
!! advance a state by a number of samples, recording each one; and the threads a run's
!! kernel uses (run.threads), set before any entry steps it.
module gd_run
  use omp_lib, only: omp_set_num_threads, omp_get_max_threads, omp_pause_resource_all, &
    omp_pause_hard
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t
  use gd_dynamics, only: dynamics_t
  use gd_neighbours, only: pair_list_t, rebuild_pairs, pairs_stale
  use gd_step, only: step_t
  use gd_integrate, only: integrate, make_stepper
  use gd_stepper, only: stepper_t
  use gd_sample, only: record_sample, n_series, n_energy
  use gd_plan, only: plan_t
  implicit none
  private
  public :: advance, use_threads, kernel_threads, release_threads

contains

  !> Let the kernel's OpenMP parallel regions that follow (on this thread) use the run's
  !! threads, run.threads (plan%threads).  Every entry that builds, settles or advances a
  !! run's state calls it first (the f2py API and granudamp-solve): the thread count is
  !! the plan's, not a setting left behind by the run before.
  subroutine use_threads(plan)
    type(plan_t), intent(in) :: plan
    call omp_set_num_threads(max(1, plan%threads))
  end subroutine use_threads

  !> The threads the kernel's next parallel region will use (OpenMP's nthreads-var).
  integer function kernel_threads()
    kernel_threads = omp_get_max_threads()
  end function kernel_threads

  !> End the threads the parallel regions of this thread have started (OpenMP's hard
  !! pause of every resource); the next parallel region starts them again.  A process
  !! about to fork must: GNU libgomp is not fork-safe, and a child forked while those
  !! threads live waits for them forever at its first parallel region on two threads or
  !! more.  Returns 0, or OpenMP's refusal (nonzero: inside a parallel region).
  integer function release_threads()
    release_threads = omp_pause_resource_all(omp_pause_hard)
  end function release_threads

  !> Take `every` steps and record a sample, `nsamp` times (every = 0: record the current
  !! state once per sample).  The run ends at step plan%nsteps: the last interval is
  !! shorter when the run is not a whole number of intervals, and no sample is taken
  !! past the end.  Excitation time t = istep*dt exactly.  Granule snapshots are kept
  !! for the samples whose index in the run (0-based, `sample0` for the first one of this
  !! call) is a multiple of plan%granule_every, in the rows of `gran` in order.  On
  !! error `ndone` tells how many samples were recorded before it.  lattice_q: the bed's
  !! columns under a lattice pair list (0: general), for the lattice check.
  subroutine advance(dyn, st, pl, plan, lattice_q, y, pairs, np, istep, nsamp, every, sample0, &
                     series, energy, gran, n_violations, ndone, err)
    type(dynamics_t), intent(in) :: dyn
    type(step_t), intent(in) :: st
    type(pair_list_t), intent(in) :: pl
    type(plan_t), intent(in) :: plan
    integer, intent(in) :: lattice_q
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
    call make_stepper(dyn, st, pl, stepper)
    allocate (g(dyn%p%n, dyn%s%columns))
    kept = 0
    ndone = 0
    ! a state edited by hand may bring no list, or a stale one (its reference says so)
    if (pl%general) then
      if (pairs_stale(pl, dyn%s, y)) call rebuild_pairs(pl, dyn%p, dyn%s, dyn%gran, y, pairs, &
                                                        np, err)
      if (err%code /= 0) return
    end if
    do s = 1, nsamp
      if (every > 0) then
        if (istep >= plan%nsteps) return
        call integrate(dyn, pl, stepper, y, pairs, np, istep, int(min(int(every, i8), &
                       plan%nsteps - istep)), .false., err)
      end if
      if (err%code /= 0) return
      call record_sample(dyn, lattice_q, istep*st%dt, y, pairs, np, row_s, row_e, g, &
                         n_violations, err)
      if (err%code /= 0) return
      series(s, :) = row_s
      energy(s, :) = row_e
      if (plan%granule_every > 0) then
        if (mod(sample0 + s - 1, plan%granule_every) == 0 .and. kept < size(gran, 1)) then
          kept = kept + 1
          gran(kept, :, :) = g
        end if
      end if
      ndone = s
    end do
  end subroutine advance
end module gd_run
