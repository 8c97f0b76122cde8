!> A run's length and what it records (&run cycles, duration, output_every; &output
!! granule_every, file): the steps it takes, the samples and the granule snapshots it
!! keeps, where the standalone solver writes them, and the threads its kernel uses
!! (&run threads).
module gd_plan
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t, msg_len
  use gd_text, only: real_str, int_str
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, path_fits, &
    path_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_nonneg
  use gd_drive, only: drive_t
  implicit none
  private
  public :: plan_input_t, plan_t, plan_fields, run_plan_namelist, output_namelist, make_plan
  public :: plan_info_names, plan_info_units, plan_info

  real(wp), parameter :: max_steps = 1.0e15_wp     !! step counter of a run
  !> Automatic granule snapshots (output.granule_every < 0): about this many a cycle
  real(wp), parameter :: snapshots_per_cycle = 8.0_wp
  character(len=*), parameter :: plan_info_names = 'nsteps output_every nsamples '// &
    'granule_every granule_samples'
  character(len=*), parameter :: plan_info_units = '- - - - -'

  !> The run as given (&run, &output).
  type :: plan_input_t
    integer :: cycles = 120                    !! excitation cycles [-]
    real(wp) :: duration = 0.0_wp              !! [s]; > 0 overrides cycles
    integer :: output_every = 0                !! steps per sample; 0: automatic
    character(len=path_len) :: file = 'granudamp_run.h5'   !! granudamp-solve's result
    integer :: granule_every = -1              !! snapshots every N samples; 0: none; < 0: ~8 a cycle
    integer :: threads = 1                     !! OpenMP threads of the run's kernel [-]
  end type plan_input_t

  !> What a run does and records.
  type :: plan_t
    integer(i8) :: nsteps = 1                  !! steps of the run
    integer :: every = 1                       !! steps per sample
    integer :: nsamples = 1                    !! samples, the start's included
    integer :: granule_every = 1               !! granule snapshots every N samples (0: none)
    integer :: granule_samples = 0             !! snapshots kept over the run
    real(wp) :: samples_real = 1.0_wp          !! nsamples before it is known to fit
    real(wp) :: snapshots_real = 0.0_wp        !! granule_samples likewise
    character(len=:), allocatable :: file      !! granudamp-solve's result file
    integer :: threads = 1                     !! OpenMP threads the run's kernel uses
  end type plan_t

contains

  subroutine plan_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'run', 'cycles', '-', 'integer >= 1', 'when duration is 0', &
      'excitation cycles to run (after settling); with a precision, the least')
    call describe(fl, 'run', 'duration', 's', '>= 0', '0: use cycles', &
      '> 0: run this long instead of `cycles` (the last sample is at the end)')
    call describe(fl, 'run', 'output_every', '-', 'integer >= 0', '0: automatic', &
      'RK4 steps per sample; 0: about 100 samples per cycle (or per run, if shorter)')
    call describe(fl, 'run', 'threads', '-', 'integer >= 1', '', &
      'OpenMP threads the kernel uses to step the run (its contact and integration passes);'// &
      ' the results do not depend on it')
    call describe(fl, 'output', 'file', '-', 'path', '', 'HDF5 result file of granudamp-solve')
    call describe(fl, 'output', 'granule_every', '-', 'integer', &
      '< 0: about 8 snapshots a cycle; 0: none', 'granule snapshots (for viewers and'// &
      ' animations) every N samples, the series keep every sample; < 0: about 8 a cycle'// &
      ' (every 13th sample at the automatic sampling); 0: none')
  end subroutine plan_fields

  !> Read (nml) or write (echo) the run's length and sampling in &run.
  subroutine run_plan_namelist(inp, err, nml, echo)
    type(plan_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    integer :: cycles, output_every, threads
    real(wp) :: duration
    namelist /run/ cycles, duration, output_every, threads
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    cycles = inp%cycles; duration = inp%duration; output_every = inp%output_every
    threads = inp%threads
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=run)
      call echo_group(echo, u)
      return
    end if
    call plan_fields(fl); names = names_of(fl, 'run')
    call group_slice(nml, 'run', names, lines)
    iomsg = ''
    read (lines, nml=run, iostat=ios, iomsg=iomsg)
    call nml_status('run', names, ios, iomsg, err, lines, 'cycles output_every threads')
    inp%cycles = cycles; inp%duration = duration; inp%output_every = output_every
    inp%threads = threads
  end subroutine run_plan_namelist

  !> Read (nml) or write (echo) &output.
  subroutine output_namelist(inp, err, nml, echo)
    type(plan_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=path_len) :: file
    integer :: granule_every
    namelist /output/ file, granule_every
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    file = inp%file; granule_every = inp%granule_every
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=output)
      call echo_group(echo, u)
      return
    end if
    call plan_fields(fl); names = names_of(fl, 'output')
    call group_slice(nml, 'output', names, lines)
    iomsg = ''
    read (lines, nml=output, iostat=ios, iomsg=iomsg)
    call nml_status('output', names, ios, iomsg, err, lines, 'granule_every')
    inp%file = file; inp%granule_every = granule_every
    call path_fits('output.file', file, err)
  end subroutine output_namelist

  !> Check the run's fields of `inp` (`fields_only`), or make its plan at the step dt [s]
  !! of the drive `drive` (a measured signal read from `signal_file`): its steps, samples
  !! and snapshots.
  subroutine make_plan(inp, pl, err, fields_only, dt, drive, signal_file)
    type(plan_input_t), intent(in) :: inp
    type(plan_t), intent(inout) :: pl
    type(error_t), intent(inout) :: err
    logical, intent(in) :: fields_only
    real(wp), intent(in), optional :: dt
    type(drive_t), intent(in), optional :: drive
    character(len=*), intent(in), optional :: signal_file
    real(wp) :: t_total, period
    if (fields_only) then
      call check_nonneg(err, 'run.duration', inp%duration, 's (0: use cycles)')
      if (inp%duration <= 0.0_wp .and. inp%cycles < 1) call bad(err, 'run.cycles = '// &
        int_str(inp%cycles)//' is not allowed: it must be >= 1 when run.duration is 0')
      if (inp%output_every < 0) call bad(err, 'run.output_every = '// &
        int_str(inp%output_every)//' is not allowed: it must be >= 0 (0: automatic)')
      if (inp%threads < 1) call bad(err, 'run.threads = '//int_str(inp%threads)// &
        ' is not allowed: it must be an integer >= 1 (the OpenMP threads of the run)')
      pl%file = trim(inp%file)
      pl%threads = inp%threads
      return
    end if
    period = 2.0_wp*pi/drive%omega
    if (inp%duration > 0.0_wp) then
      t_total = inp%duration
    else
      t_total = inp%cycles*period
    end if
    ! the run ends at its configured duration (the last sample interval may be shorter);
    ! the automatic sampling is about 100 samples per cycle, or per run if that is shorter
    if (.not. (t_total/dt < max_steps)) then
      call bad(err, 'run: '//real_str(t_total)//' s in steps of '//real_str(dt)//' s is '// &
        real_str(t_total/dt)//' steps, more than '//real_str(max_steps)// &
        '; lower run.cycles or run.duration, or raise run.dt')
      return
    end if
    ! whole steps up to the end, not one short of it: a run of 6 cycles holds 6 whole
    ! cycles (the tolerance only absorbs the rounding of t_total/dt itself)
    pl%nsteps = max(1_i8, ceiling(t_total/dt*(1.0_wp - 8.0_wp*epsilon(1.0_wp)), i8))
    if (drive%measured) then
      if (t_total > drive%signal%span*(1.0_wp + 1.0e-9_wp)) then
        call bad(err, 'excitation.signal_file '''//trim(signal_file)//''' holds '// &
          real_str(drive%signal%span)//' s of signal, the run needs '//real_str(t_total)// &
          ' s (run.cycles at the excitation frequency, or run.duration); shorten the run'// &
          ' or give a longer signal')
        return
      end if
      ! a signal exactly as long as the run: end at its last sample (within one step)
      pl%nsteps = max(1_i8, min(pl%nsteps, &
        floor(drive%signal%span/dt*(1.0_wp + 8.0_wp*epsilon(1.0_wp)), i8)))
    end if
    if (inp%output_every > 0) then
      pl%every = inp%output_every
    else
      pl%every = int(max(1.0_wp, min(real(huge(1), wp), &
        real(nint(min(period, t_total)/dt/100.0_wp, i8), wp))))
    end if
    pl%samples_real = real((pl%nsteps + pl%every - 1)/pl%every, wp) + 1.0_wp
    pl%granule_every = inp%granule_every
    if (pl%samples_real > real(huge(1), wp)) then
      if (inp%duration > 0.0_wp) then
        call bad(err, 'run.duration = '//real_str(inp%duration)//' s is not allowed: it'// &
          ' makes '//real_str(pl%samples_real)//' samples, more than '//int_str(huge(1))// &
          ' (the most a run records); lower run.duration or raise run.output_every')
      else
        call bad(err, 'run.cycles = '//int_str(inp%cycles)//' is not allowed: it makes '// &
          real_str(pl%samples_real)//' samples, more than '//int_str(huge(1))//' (the most a'// &
          ' run records); lower run.cycles or raise run.output_every')
      end if
      return
    end if
    if (pl%granule_every < 0) pl%granule_every = int(max(1.0_wp, min(real(huge(1), wp), &
      real(nint(min(period, t_total)/(pl%every*dt)/snapshots_per_cycle, i8), wp))))
    if (pl%granule_every > 0) then
      pl%snapshots_real = real(ceiling(pl%samples_real/pl%granule_every, i8), wp)
    else
      pl%snapshots_real = 0.0_wp
    end if
    pl%nsamples = int(pl%samples_real)
    pl%granule_samples = int(pl%snapshots_real)
  end subroutine make_plan

  !> The plan's quantities, in the order of `plan_info_names`.
  pure function plan_info(pl) result(info)
    type(plan_t), intent(in) :: pl
    real(wp) :: info(5)
    info = [real(pl%nsteps, wp), real(pl%every, wp), real(pl%nsamples, wp), &
      real(pl%granule_every, wp), real(pl%granule_samples, wp)]
  end function plan_info
end module gd_plan
