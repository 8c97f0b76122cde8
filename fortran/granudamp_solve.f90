!> granudamp-solve: run one case from a namelist file and write the HDF5 result.
!!
!!   granudamp-solve case.nml [result.h5]
!!
!! The output file is the second argument, or &output file = ... of the case.
!! While the run goes on, the samples computed so far are written to it every
!! 30 s of wall time (GRANUDAMP_CHECKPOINT_SECONDS; marked interrupted = 1, through a temporary file renamed
!! over it), so a killed run keeps them; `granudamp run --resume FILE`
!! continues it.  Exit status: 0 done; 1 the run failed (the samples computed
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
  use gd_hdf5, only: write_result
  implicit none

  character(len=path_len) :: arg, out_path
  character(len=:), allocatable :: text
  type(config_t) :: cfg
  type(model_t) :: m
  type(error_t) :: err
  real(wp), allocatable :: y(:), series(:, :), energy(:, :), gran(:, :, :)
  integer, allocatable :: pairs(:, :)
  integer :: np
  integer(i8) :: istep
  integer :: nviol, ndone, done, chunk, nxt, last_pct, pct
  integer(i8) :: clock_rate, clock_last, clock_now
  real(wp) :: settle_used
  real(wp) :: checkpoint_seconds = 30.0_wp   ! GRANUDAMP_CHECKPOINT_SECONDS overrides
  character(len=64) :: env
  integer :: env_status
  logical :: ok

  if (command_argument_count() < 1) call usage(2)
  call get_command_argument(1, arg)
  if (arg == '-h' .or. arg == '--help') call usage(0)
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
  allocate (series(m%nsamples, n_series), energy(m%nsamples, n_energy))
  allocate (gran(m%granule_samples, m%n, 6))

  istep = 0; nviol = 0
  call advance(m, y, pairs, np, istep, 1, 0, 0, series(1:1, :), energy(1:1, :), &
               gran(1:min(1, m%granule_samples), :, :), nviol, ndone, err)
  done = ndone
  chunk = max(1, m%nsamples/100)
  last_pct = -1
  call system_clock(clock_last, clock_rate)
  call get_environment_variable('GRANUDAMP_CHECKPOINT_SECONDS', env, status=env_status)
  if (env_status == 0) read (env, *, iostat=env_status) checkpoint_seconds
  do while (done < m%nsamples .and. err%code == 0)
    nxt = min(m%nsamples, done + chunk)
    call advance(m, y, pairs, np, istep, nxt - done, m%every, done, series(done + 1:nxt, :), &
                 energy(done + 1:nxt, :), gran(snapshots(done) + 1:snapshots(nxt), :, :), nviol, &
                 ndone, err)
    done = done + ndone
    pct = 10*int(10.0_wp*done/m%nsamples)   ! progress on stderr every 10 %
    if (pct /= last_pct) then
      write (error_unit, '(a,i3,a,es10.3,a)') 'granudamp-solve: ', pct, ' %  (t = ', &
        istep*m%dt, ' s)'
      flush (error_unit)
      last_pct = pct
    end if
    call system_clock(clock_now)
    if (done < m%nsamples .and. err%code == 0 .and. &
        real(clock_now - clock_last, wp) > checkpoint_seconds*real(clock_rate, wp)) then
      call save(.true., '')
      clock_last = clock_now
    end if
  end do
  call save(err%code /= 0, trim(err%message))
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

  !> Write the samples so far to a temporary file, then rename it over out_path.
  subroutine save(partial, message)
    logical, intent(in) :: partial
    character(len=*), intent(in) :: message
    integer :: status
    call write_result(trim(out_path)//'.part', text, model_info(m), info_names, info_units, &
      series(1:done, :), series_names, series_units, gran(1:snapshots(done), :, :), granule_names, &
      granule_units, energy(1:done, :), energy_names, energy_units, y, pairs(:, 1:np), &
      real(istep, wp), settle_used, nviol, partial, message, trim(cfg%drive), &
      trim(cfg%direction), ok)
    if (.not. ok) call fail('cannot write '//trim(out_path)//'.part', 3)
    call execute_command_line('mv -f "'//trim(out_path)//'.part" "'//trim(out_path)//'"', &
      exitstat=status)
    if (status /= 0) call fail('cannot rename '//trim(out_path)//'.part to '//trim(out_path), 3)
  end subroutine save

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
    write (error_unit, '(a)') 'usage: granudamp-solve case.nml [result.h5]'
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
