!> granudamp-solve: run one case from a namelist file and write the HDF5 result.
!!
!!   granudamp-solve case.nml [result.h5]
!!   granudamp-solve --version
!!
!! The output file is the second argument, or &output file = ... of the case.
!! The samples go to it as the run goes (gd_hdf5: growing datasets, SWMR), in blocks
!! of at most 1 % of the run, 16 MB of granule snapshots and 30 s of wall time
!! (GRANUDAMP_CHECKPOINT_SECONDS), each followed by the state it ends at: memory does
!! not grow with the run, and a killed run keeps every block (marked interrupted = 1);
!! `granudamp run --resume FILE` continues it.  Exit status: 0 done; 1 the run failed (the samples computed
!! so far are written); 2 bad input or usage; 3 the result file could not be written.
program granudamp_solve
  use, intrinsic :: iso_fortran_env, only: error_unit, output_unit
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t
  use gd_config, only: config_t, read_config, path_len
  use gd_params, only: model_t, build_model, state_size, model_info, plan_text, n_series, &
    n_energy, info_names, info_units
  use gd_grid, only: initial_state
  use gd_integrate, only: settle
  use gd_sample, only: series_names, series_units, energy_names, energy_units, granule_names, &
    granule_units
  use gd_run, only: advance
  use gd_hdf5, only: stream_t, open_stream, append_stream, close_stream
  use gd_version, only: version
  implicit none

  character(len=path_len) :: arg, out_path
  character(len=:), allocatable :: text
  type(config_t) :: cfg
  type(model_t) :: m
  type(error_t) :: err
  type(stream_t) :: out
  real(wp), allocatable :: y(:), series(:, :), energy(:, :), gran(:, :, :)
  integer, allocatable :: pairs(:, :)
  integer :: np
  integer(i8) :: istep
  integer :: nviol, ndone, want, done, block, most, last_pct, pct
  integer(i8) :: clock_rate, clock_start, clock_now
  real(wp) :: settle_used, seconds
  real(wp) :: checkpoint_seconds = 30.0_wp   ! GRANUDAMP_CHECKPOINT_SECONDS overrides
  real(wp), parameter :: buffer_bytes = 16.0_wp*2**20   ! granule snapshots held at once
  character(len=64) :: env
  integer :: env_status
  logical :: ok

  if (command_argument_count() < 1) call usage(2)
  call get_command_argument(1, arg)
  if (arg == '-h' .or. arg == '--help') call usage(0)
  if (arg == '-V' .or. arg == '--version') then
    write (output_unit, '(a)') 'granudamp-solve '//version
    stop 0, quiet=.true.
  end if
  call read_text(trim(arg), text)
  call read_config(text, cfg, err)
  if (err%code == 0) call build_model(cfg, m, err)
  if (err%code /= 0) call fail(trim(arg)//': '//trim(err%message), 2)
  out_path = cfg%file
  if (command_argument_count() >= 2) call get_command_argument(2, out_path)

  write (error_unit, '(a)') 'granudamp-solve: '//plan_text(m)
  flush (error_unit)
  allocate (y(state_size(m)), pairs(2, m%cap))
  call initial_state(m, y, pairs, np, err)
  if (err%code == 0) call settle(m, y, pairs, np, settle_used, err)
  if (err%code /= 0) call fail(trim(err%message), 1)
  call get_environment_variable('GRANUDAMP_CHECKPOINT_SECONDS', env, status=env_status)
  if (env_status == 0) read (env, *, iostat=env_status) checkpoint_seconds
  ! a block: at most 1 % of the run and 16 MB of snapshots; its buffers are all the
  ! memory the samples take
  most = max(1, m%nsamples/100)
  if (m%granule_every > 0) most = max(1, min(most, int(min(0.5_wp*huge(1), &
    buffer_bytes/(48.0_wp*max(m%n, 1))*m%granule_every))))
  allocate (series(most, n_series), energy(most, n_energy))
  allocate (gran(snapshots(most) + 1, m%n, 6))
  call open_stream(out, trim(out_path), text, model_info(m), info_names, info_units, &
    series_names, series_units, granule_names, granule_units, energy_names, energy_units, &
    m%n, size(y), m%cap, settle_used, trim(cfg%drive), trim(cfg%direction), ok)
  if (.not. ok) call fail('cannot write '//trim(out_path), 3)

  istep = 0; nviol = 0
  call advance(m, y, pairs, np, istep, 1, 0, 0, series(1:1, :), energy(1:1, :), &
               gran(1:snapshots(1), :, :), nviol, ndone, err)
  call keep(0, ndone)
  done = ndone
  block = 1
  last_pct = -1
  call system_clock(clock_start, clock_rate)
  do while (done < m%nsamples .and. err%code == 0)
    want = min(m%nsamples - done, block)
    call advance(m, y, pairs, np, istep, want, m%every, done, series(1:want, :), &
                 energy(1:want, :), gran(1:snapshots(done + want) - snapshots(done), :, :), &
                 nviol, ndone, err)
    call keep(done, ndone)
    done = done + ndone
    pct = 10*int(10.0_wp*done/m%nsamples)   ! progress on stderr every 10 %
    if (pct /= last_pct) then
      write (error_unit, '(a,i3,a,es10.3,a)') 'granudamp-solve: ', pct, ' %  (t = ', &
        istep*m%dt, ' s)'
      flush (error_unit)
      last_pct = pct
    end if
    ! the next block: as many samples as checkpoint_seconds take at the rate so far
    call system_clock(clock_now)
    seconds = max(real(clock_now - clock_start, wp)/real(clock_rate, wp), 1.0e-6_wp)
    block = max(1, min(most, int(min(real(most, wp), checkpoint_seconds*(done - 1)/seconds))))
  end do
  call close_stream(out, nviol, err%code /= 0, trim(err%message), ok)
  if (.not. ok) call fail('cannot write '//trim(out_path), 3)
  if (nviol > 0) write (error_unit, '(a,i0,a)') 'granudamp-solve: warning: ', nviol, &
    ' sampled overlaps between lattice non-neighbours: the lattice topology assumption failed'
  if (err%code /= 0) call fail(trim(err%message)//' (samples so far written to '// &
                               trim(out_path)//')', 1)
  write (output_unit, '(a)') trim(out_path)

contains

  !> Granule snapshots among the first k samples of the run.
  pure integer function snapshots(k)
    integer, intent(in) :: k
    snapshots = 0
    if (m%granule_every > 0) snapshots = (k + m%granule_every - 1)/m%granule_every
  end function snapshots

  !> Append the k samples just recorded (run samples from index `first`) and their
  !! snapshots, with the state they end at.
  subroutine keep(first, k)
    integer, intent(in) :: first, k
    integer :: nsnap
    nsnap = snapshots(first + k) - snapshots(first)
    call append_stream(out, series(1:k, :), energy(1:k, :), gran(1:nsnap, :, :), y, pairs, &
                       np, real(istep, wp), ok)
    if (.not. ok) call fail('cannot write '//trim(out_path), 3)
  end subroutine keep

  !> The whole file as text, lines joined by newlines.  Read line by line with
  !! non-advancing input, so a pipe or a FIFO (no size to ask for) reads as a file does.
  subroutine read_text(path, text)
    character(len=*), intent(in) :: path
    character(len=:), allocatable, intent(out) :: text
    integer :: u, ios, n
    character(len=256) :: iomsg
    character(len=4096) :: chunk
    open (newunit=u, file=path, status='old', action='read', form='formatted', &
          access='sequential', iostat=ios, iomsg=iomsg)
    if (ios /= 0) call fail('cannot open the namelist file '//path//': '//trim(iomsg), 2)
    text = ''
    do
      read (u, '(a)', advance='no', size=n, iostat=ios, iomsg=iomsg) chunk
      if (is_iostat_eor(ios)) then          ! the end of a line
        text = text//chunk(1:n)//new_line('a')
      else if (is_iostat_end(ios)) then     ! the end of the file
        text = text//chunk(1:n)
        exit
      else if (ios /= 0) then
        close (u)
        call fail('cannot read the namelist file '//path//': '//trim(iomsg), 2)
      else                                  ! a line longer than the chunk: go on
        text = text//chunk(1:n)
      end if
    end do
    close (u)
  end subroutine read_text

  subroutine usage(status)
    integer, intent(in) :: status
    write (error_unit, '(a)') 'usage: granudamp-solve case.nml [result.h5] | --help | --version'
    write (error_unit, '(a)') '  Runs one granular damper case (namelist groups &primary '// &
      '&container &granules &contact &excitation &run &output) and writes an HDF5 result.'
    stop status, quiet=.true.
  end subroutine usage

  subroutine fail(message, status)
    character(len=*), intent(in) :: message
    integer, intent(in) :: status
    write (error_unit, '(a)') 'granudamp-solve: error: '//message
    stop status, quiet=.true.
  end subroutine fail
end program granudamp_solve
