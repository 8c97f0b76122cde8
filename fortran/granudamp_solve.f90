!> granudamp-solve: run one case from a namelist file and write the HDF5 result.
!!
!!   granudamp-solve case.nml [result.h5] [--overwrite]
!!   granudamp-solve --version
!!
!! The output file is the second argument, or &output file = ... of the case.  An
!! existing output is replaced only with --overwrite (an interrupted run in it is
!! continued by `granudamp run --resume FILE` instead), and never the namelist itself.
!! The output is locked while the run writes it (FILE.lock, the lock `granudamp run`
!! takes too): a second writer is refused.  A full disk stops the run between two
!! blocks: every block written before stays readable and resumable.
!! The samples go to it as the run goes (gd_hdf5: growing datasets, SWMR), in blocks
!! of at most 1 % of the run, 16 MB of granule snapshots and 30 s of wall time
!! (GRANUDAMP_CHECKPOINT_SECONDS), each followed by the state it ends at: memory does
!! not grow with the run, and a killed run keeps every block (marked interrupted = 1);
!! `granudamp run --resume FILE` continues it.  Exit status: 0 done; 1 the run failed (the
!! samples computed so far are written); 2 bad input or usage (an existing output
!! without --overwrite too); 3 the result file could not be written (a full disk, no
!! permission, another process writing it); 130 after Ctrl-C (143 after SIGTERM, 129
!! after SIGHUP).
!! Ctrl-C, SIGTERM or SIGHUP: the run stops at the end of the kernel chunk it is in
!! (chunks of about 0.25 s of wall time; a block is several), writes the samples it has
!! computed with the state they end at, closes the file cleanly (marked interrupted = 1,
!! as `granudamp run` marks an interrupted run) and says so in one line with the command
!! that continues it.  A second signal of the kind, any time after the first, ends it at
!! once (as kill -9: the committed blocks kept, a stale OUT.lock left).
program granudamp_solve
  use, intrinsic :: iso_fortran_env, only: error_unit, output_unit
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t
  use gd_model, only: case_input_t, model_t, read_case, build_model, model_info, plan_text, &
    info_names, info_units
  use gd_bed, only: initial_state
  use gd_integrate, only: settle, settle_note
  use gd_sample, only: series_names, series_units, energy_names, energy_units, granule_names, &
    granule_units, granule_names_3d, granule_units_3d, n_series, n_energy
  use gd_run, only: advance, use_threads
  use gd_hdf5, only: stream_t, open_stream, append_stream, close_stream, lock_output, &
    release_output, exit_now, os_reason, path_exists, same_path, note_stop_signals, stop_signal
  use gd_version, only: version, build_cpu
  use gd_format, only: state_units, reader_wait
  implicit none

  character(len=:), allocatable :: arg, out_path, text, notes
  character(len=:), allocatable :: word_arg
  character(len=:), allocatable :: column_names, column_units   ! the granule snapshots' columns
  type(case_input_t) :: cfg
  type(model_t) :: m
  type(error_t) :: err
  type(stream_t) :: out
  real(wp), allocatable :: y(:), series(:, :), energy(:, :), gran(:, :, :)
  integer, allocatable :: pairs(:, :)
  integer :: np
  integer(i8) :: istep
  integer :: nviol, ndone, want, done, block, most, last_pct, pct
  integer :: got, part, chunk, sig
  integer :: ios                ! a write to stderr that failed (a closed pipe): not fatal
  integer(i8) :: clock_rate, clock_start, clock_now, clock_chunk
  real(wp) :: settle_used, settle_moving, seconds
  real(wp), parameter :: chunk_seconds = 0.25_wp   ! a kernel call: how soon a signal is seen
  real(wp) :: checkpoint_seconds = 30.0_wp   ! GRANUDAMP_CHECKPOINT_SECONDS overrides
  real(wp), parameter :: buffer_bytes = 16.0_wp*2**20   ! granule snapshots held at once
  character(len=64) :: env
  character(len=:), allocatable :: note
  integer :: env_status
  integer :: lock_fd = -1, holder, iarg, npos
  logical :: ok, overwrite = .false.
  logical :: stopped            ! a signal stopped the run before its end
  logical :: settle_rested     ! settling ended by its test of rest

  ! arguments: the namelist, the output (optional), --overwrite anywhere
  npos = 0
  do iarg = 1, command_argument_count()
    call argument(iarg, word_arg)
    if (word_arg == '-h' .or. word_arg == '--help') call usage(0)
    if (word_arg == '-V' .or. word_arg == '--version') then
      write (output_unit, '(a)') 'granudamp-solve '//version//' (kernel built for cpu='// &
                                 build_cpu//')'
      stop 0, quiet=.true.
    end if
    if (word_arg == '--overwrite') then
      overwrite = .true.
    else if (len(word_arg) > 1 .and. word_arg(1:min(1, len(word_arg))) == '-') then
      ! a misspelt option is not a file name (--overwrit would be written as the output)
      call fail('unknown option '''//word_arg//''' (allowed: --overwrite, --help, '// &
                '--version; a file whose name begins with - is given as ./'//word_arg// &
                '): usage: granudamp-solve case.nml [result.h5] [--overwrite]', 2)
    else if (npos == 0) then
      arg = word_arg; npos = 1
    else if (npos == 1) then
      out_path = word_arg; npos = 2
    else
      call fail('too many arguments ('//word_arg//'): usage: granudamp-solve case.nml '// &
                '[result.h5] [--overwrite]', 2)
    end if
  end do
  if (npos == 0) call usage(2)
  call read_text(arg, text)
  call read_case(text, cfg, err, notes)
  if (err%code == 0) call say_notes(notes)
  if (err%code == 0) call build_model(cfg, m, err)
  if (err%code /= 0) call fail(arg//': '//trim(err%message), 2)
  if (npos < 2) out_path = m%plan%file
  if (len(out_path) == 0) call fail('no output file: give one after the namelist or set '// &
                                    '&output file', 2)
  if (same_path(out_path, arg)) call fail(out_path//' is the namelist this run reads: '// &
                                          'writing it would destroy it; choose another output', 2)
  call lock_output(out_path, lock_fd, holder)
  if (lock_fd == -1) then
    if (holder > 0) then
      call fail(out_path//' is being written by process '//itoa(holder)//' (lock '// &
                out_path//'.lock): wait for it to finish or stop it, or choose another '// &
                'output', 3)
    else
      call fail(out_path//' is being written by another process (lock '//out_path// &
                '.lock): wait for it to finish or stop it, or choose another output', 3)
    end if
  end if
  if (lock_fd < 0) call fail('cannot write '//out_path//': '//os_reason(holder)// &
                             ' (creating its lock '//out_path//'.lock)', 3)
  if (path_exists(out_path) .and. .not. overwrite) &
    call fail(out_path//' exists; it is not replaced without --overwrite (an interrupted '// &
              'run in it continues with granudamp run --resume '//out_path// &
              '), or choose another output', 2)

  write (error_unit, '(a)') 'granudamp-solve: '//plan_text(m)
  flush (error_unit)
  allocate (y(m%dyn%s%size), pairs(2, m%pl%cap))
  call use_threads(m%plan)      ! run.threads, for every step of the run below
  call initial_state(m%bed, m%dyn%p, m%dyn%box, m%dyn%primary, m%dyn%s, m%pl, m%dyn%gran, y, &
                     pairs, np, err)
  if (err%code == 0) call settle(m%dyn, m%st, m%pl, y, pairs, np, settle_used, settle_moving, &
                                 settle_rested, err)
  if (err%code /= 0) call fail(trim(err%message), 1)
  note = settle_note(m%st, settle_rested, settle_moving)
  if (len(note) > 0) write (error_unit, '(a)') 'granudamp-solve: warning: '//note
  call get_environment_variable('GRANUDAMP_CHECKPOINT_SECONDS', env, status=env_status)
  if (env_status == 0) read (env, *, iostat=env_status) checkpoint_seconds
  ! a block: at most 1 % of the run and 16 MB of snapshots; its buffers are all the
  ! memory the samples take
  most = max(1, m%plan%nsamples/100)
  if (m%plan%granule_every > 0) most = max(1, min(most, int(min(0.5_wp*huge(1), &
    buffer_bytes/(8.0_wp*m%dyn%s%columns*max(m%dyn%p%n, 1))*m%plan%granule_every))))
  allocate (series(most, n_series), energy(most, n_energy))
  allocate (gran(snapshots(most) + 1, m%dyn%p%n, m%dyn%s%columns))
  column_names = granule_names; column_units = granule_units
  if (m%dyn%p%dim == 3) then
    column_names = granule_names_3d; column_units = granule_units_3d
  end if
  call note_stop_signals()      ! from here a signal stops the run between two chunks
  call open_stream(out, out_path, text, model_info(m), info_names, info_units, &
    series_names, series_units, column_names, column_units, energy_names, energy_units, &
    m%dyn%p%n, size(y), m%pl%cap, settle_used, settle_moving, trim(cfg%drive%drive), &
    trim(cfg%primary%direction), m%dyn%p%radius, m%dyn%p%mass, m%dyn%p%inertia, m%dyn%p%dim, &
    state_units(m%dyn%s), ok)
  if (.not. ok) call fail_output()

  istep = 0; nviol = 0
  call advance(m%dyn, m%st, m%pl, m%plan, m%lattice_q, y, pairs, np, istep, 1, 0, 0, &
               series(1:1, :), energy(1:1, :), gran(1:snapshots(1), :, :), nviol, ndone, err)
  call keep(0, ndone)
  done = ndone
  stopped = stop_signal() /= 0 .and. done < m%plan%nsamples
  block = 1
  chunk = 1
  last_pct = -1
  call system_clock(clock_start, clock_rate)
  do while (done < m%plan%nsamples .and. err%code == 0 .and. .not. stopped)
    want = min(m%plan%nsamples - done, block)
    ! the block (written at once) in kernel chunks of about chunk_seconds, a signal
    ! looked at after each
    got = 0
    do while (got < want .and. err%code == 0)
      part = min(want - got, chunk)
      call system_clock(clock_chunk)
      call advance(m%dyn, m%st, m%pl, m%plan, m%lattice_q, y, pairs, np, istep, part, &
                   m%plan%every, done + got, series(got + 1:got + part, :), &
                   energy(got + 1:got + part, :), &
                   gran(snapshots(done + got) - snapshots(done) + 1: &
                        snapshots(done + got + part) - snapshots(done), :, :), nviol, ndone, err)
      got = got + ndone
      call system_clock(clock_now)
      seconds = max(real(clock_now - clock_chunk, wp)/real(clock_rate, wp), 1.0e-6_wp)
      ! the next chunk from the samples this one timed (a block's tail may be shorter)
      if (ndone > 0) chunk = max(1, min(4*chunk, int(min(real(most, wp), &
                                       ndone*chunk_seconds/seconds))))
      if (ndone < part .or. stop_signal() /= 0) exit
    end do
    call keep(done, got)
    done = done + got
    stopped = stop_signal() /= 0 .and. done < m%plan%nsamples
    pct = 10*int(10.0_wp*done/m%plan%nsamples)   ! progress on stderr every 10 %
    if (pct /= last_pct .and. .not. stopped) then   ! (stderr may be gone: not fatal)
      write (error_unit, '(a,i3,a,es10.3,a)', iostat=ios) 'granudamp-solve: ', pct, &
        ' %  (t = ', istep*m%st%dt, ' s)'
      flush (error_unit, iostat=ios)
      last_pct = pct
    end if
    ! the next block: as many samples as checkpoint_seconds take at the rate so far
    call system_clock(clock_now)
    seconds = max(real(clock_now - clock_start, wp)/real(clock_rate, wp), 1.0e-6_wp)
    block = max(1, min(most, int(min(real(most, wp), checkpoint_seconds*(done - 1)/seconds))))
  end do
  call close_stream(out, nviol, err%code /= 0 .or. stopped, trim(err%message), ok)
  if (.not. ok) call fail_output()
  call release_output(out_path, lock_fd)
  if (nviol > 0) write (error_unit, '(a,i0,a)') 'granudamp-solve: warning: ', nviol, &
    ' sampled overlaps between lattice non-neighbours: the lattice topology assumption failed'
  if (err%code /= 0) call fail(trim(err%message)//' (samples so far written to '// &
                               out_path//')', 1)
  if (stopped) then
    sig = stop_signal()
    write (error_unit, '(a)', iostat=ios) 'granudamp-solve: interrupted ('// &
      signal_name(sig)//') at t = '//ftoa(istep*m%st%dt)//' s, after '//itoa(done)// &
      ' of '//itoa(m%plan%nsamples)//' samples: '//out_path//' keeps them (closed, '// &
      'marked interrupted); continue with granudamp run --resume '//out_path
    flush (error_unit, iostat=ios)
    stop 128 + sig, quiet=.true.
  end if
  write (output_unit, '(a)') out_path

contains

  !> Granule snapshots among the first k samples of the run.
  pure integer function snapshots(k)
    integer, intent(in) :: k
    snapshots = 0
    if (m%plan%granule_every > 0) snapshots = (k + m%plan%granule_every - 1)/m%plan%granule_every
  end function snapshots

  !> Append the k samples just recorded (run samples from index `first`) and their
  !! snapshots, with the state they end at.
  subroutine keep(first, k)
    integer, intent(in) :: first, k
    integer :: nsnap
    nsnap = snapshots(first + k) - snapshots(first)
    call append_stream(out, series(1:k, :), energy(1:k, :), gran(1:nsnap, :, :), y, pairs, &
                       np, real(istep, wp), ok)
    if (.not. ok) call fail_output()
  end subroutine keep

  !> The output could not be written: one line naming it and the reason, what is kept,
  !! exit 3 -- without HDF5's exit handlers, which would write to the file again.
  subroutine fail_output()
    character(len=:), allocatable :: why, kept
    integer :: u, ios
    why = os_reason(out%os_error)
    if (out%held_by_reader) why = 'another process has held it open to read for over '// &
      itoa(nint(reader_wait))//' s (HDF5''s lock): close that reader'
    if (len(why) == 0) why = 'the HDF5 library failed to write it'
    if (out%committed > 0) then
      kept = '; its '//itoa(int(out%committed))//' samples before the failure are kept '// &
        '(granudamp run --resume '//out_path//' continues from them)'
    else                        ! nothing to keep: no file that holds no sample
      kept = ''
      open (newunit=u, file=out_path, status='old', iostat=ios)
      if (ios == 0) close (u, status='delete', iostat=ios)
      if (ios == 0 .and. .not. path_exists(out_path)) kept = '; nothing was written, '// &
        'the file is removed'
    end if
    write (error_unit, '(a)') 'granudamp-solve: error: cannot write '//out_path//': '// &
      why//kept
    flush (error_unit)
    flush (output_unit)
    call release_output(out_path, lock_fd)
    call exit_now(3)
  end subroutine fail_output

  !> Command-line argument i, whole (any length).
  subroutine argument(i, value)
    integer, intent(in) :: i
    character(len=:), allocatable, intent(out) :: value
    integer :: n
    call get_command_argument(i, length=n)
    allocate (character(len=n) :: value)
    if (n > 0) call get_command_argument(i, value)
  end subroutine argument

  !> The name of signal `sig` (those the run stops on).
  pure function signal_name(sig) result(s)
    integer, intent(in) :: sig
    character(len=:), allocatable :: s
    select case (sig)
    case (1); s = 'SIGHUP'
    case (2); s = 'SIGINT'
    case (15); s = 'SIGTERM'
    case default; s = 'signal '//itoa(sig)
    end select
  end function signal_name

  !> A time [s] to the microsecond, with its leading zero (0.476096).
  pure function ftoa(x) result(s)
    real(wp), intent(in) :: x
    character(len=:), allocatable :: s
    character(len=32) :: buf
    write (buf, '(f0.6)') x
    s = trim(adjustl(buf))
    if (s(1:1) == '.') s = '0'//s
  end function ftoa

  pure function itoa(i) result(s)
    integer, intent(in) :: i
    character(len=:), allocatable :: s
    character(len=24) :: buf
    write (buf, '(i0)') i
    s = trim(buf)
  end function itoa

  !> The whole file as text, lines joined by newlines.  Read line by line with
  !! non-advancing input, so a pipe or a FIFO (no size to ask for) reads as a file does.
  !> Each line of `notes` (joined by new_line) as a warning of one line.
  subroutine say_notes(notes)
    character(len=*), intent(in) :: notes
    integer :: a, b
    a = 1
    do while (a <= len(notes))
      b = index(notes(a:), new_line('a'))
      b = merge(len(notes), a + b - 2, b == 0)
      if (b >= a) write (error_unit, '(a)') 'granudamp-solve: warning: '//notes(a:b)
      a = b + 2
    end do
    flush (error_unit)
  end subroutine say_notes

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
    write (error_unit, '(a)') 'usage: granudamp-solve case.nml [result.h5] [--overwrite] | --help | --version'
    write (error_unit, '(a)') '  Runs one granular damper case (namelist groups &primary '// &
      '&container &granules &contact &excitation &run &output) and writes an HDF5 result.'
    stop status, quiet=.true.
  end subroutine usage

  subroutine fail(message, status)
    character(len=*), intent(in) :: message
    integer, intent(in) :: status
    write (error_unit, '(a)') 'granudamp-solve: error: '//message
    if (lock_fd >= 0) call release_output(out_path, lock_fd)
    stop status, quiet=.true.
  end subroutine fail
end program granudamp_solve
