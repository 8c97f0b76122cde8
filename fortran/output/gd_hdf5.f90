!> The granudamp result file written through the HDF5 Fortran API (standalone solver),
!! as the run goes, in the format gd_format defines for both writers (its layout there).
!!
!! `open_stream` creates the file in the HDF5 1.10 format with every dataset, then
!! switches it to single-writer / multiple-reader mode (SWMR); `append_stream` extends
!! the datasets by a block of samples, writes the state they end at into the slot not
!! in use, flushes, and only then makes it current (flushed again): a two-phase commit,
!! so a run killed at any moment keeps whole samples up to the current slot's count;
!! `close_stream` closes it and reopens it to set the final attributes.
!!
!! Faults: `lock_output` takes the output's advisory lock OUT.lock (flock, the lock
!! granudamp.safefile takes in Python: the two front ends exclude each other; C in
!! gd_os.c); `append_stream` first checks that the disk and the file-size limit have
!! room for the block, and stops at the first failed HDF5 call without making the
!! block current, so a full disk leaves every committed sample readable and resumable.
!! After a failed write HDF5 cannot close the file (each try writes again; at exit it
!! crashes): the solver then ends through `exit_now`, which skips HDF5's exit handlers.
!! Signals (gd_os.c): `note_stop_signals` makes SIGINT, SIGTERM and SIGHUP only noted
!! from the file's opening on; `stop_signal` tells the one noted (0: none), which the
!! run loop reads between kernel chunks to stop, keep its samples and close the file.
!! The note is the OS layer's process state; nothing of it is kept here.
module gd_hdf5
  use hdf5
  use, intrinsic :: iso_c_binding, only: c_int, c_int64_t, c_char, c_double, c_null_char
  use gd_kinds, only: wp
  use gd_format, only: format_name, format_version, chunk_bytes, compressed_snapshot_bytes, &
    gzip_level, margin_bytes, reader_wait
  implicit none
  private
  public :: stream_t, open_stream, append_stream, close_stream
  public :: lock_output, release_output, exit_now, os_reason, path_exists, same_path
  public :: note_stop_signals, stop_signal

  !> An open result file and its growing datasets.
  type :: stream_t
    character(len=:), allocatable :: path
    integer(hid_t) :: fid = -1
    integer(hid_t), allocatable :: series(:), energy(:), gran(:)
    integer(hid_t) :: y = -1, istep = -1, pairs = -1, npairs = -1, samples_at = -1
    integer(hid_t) :: snapshots_at = -1, current = -1
    integer :: n = 0                          !! granules
    integer :: slot = 0                       !! the state slot the next block writes
    integer(hsize_t) :: samples = 0, snapshots = 0
    integer(hsize_t) :: committed = 0         !! samples up to the current slot
    integer :: os_error = 0                   !! errno of the failure (0: none known)
    logical :: held_by_reader = .false.       !! the failure: a reader held the file open
  end type stream_t

  interface
    !> herr_t H5Fstart_swmr_write(hid_t file_id): the Fortran API of HDF5 1.10 lacks it
    integer(c_int) function h5f_start_swmr_write(file_id) bind(c, name='H5Fstart_swmr_write')
      import :: c_int, c_int64_t
      integer(c_int64_t), value :: file_id          !! hid_t: int64_t since HDF5 1.10
    end function h5f_start_swmr_write
    integer(c_int) function gd_lock_acquire(path, holder) bind(c, name='gd_lock_acquire')
      import :: c_int, c_char
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int), intent(out) :: holder
    end function gd_lock_acquire
    subroutine gd_lock_release(fd, path) bind(c, name='gd_lock_release')
      import :: c_int, c_char
      integer(c_int), value :: fd
      character(kind=c_char), intent(in) :: path(*)
    end subroutine gd_lock_release
    integer(c_int) function gd_room(path, nbytes, reason) bind(c, name='gd_room')
      import :: c_int, c_char, c_double
      character(kind=c_char), intent(in) :: path(*)
      real(c_double), value :: nbytes
      integer(c_int), intent(out) :: reason
    end function gd_room
    integer(c_int) function gd_errno() bind(c, name='gd_errno')
      import :: c_int
    end function gd_errno
    integer(c_int) function gd_retry_while_held(path, since, limit) &
        bind(c, name='gd_retry_while_held')
      import :: c_int, c_double, c_char
      character(kind=c_char), intent(in) :: path(*)
      real(c_double), intent(inout) :: since
      real(c_double), value :: limit
    end function gd_retry_while_held
    subroutine gd_clear_errno() bind(c, name='gd_clear_errno')
    end subroutine gd_clear_errno
    integer(c_int) function gd_pid() bind(c, name='gd_pid')
      import :: c_int
    end function gd_pid
    integer(c_int) function gd_rename(from, to) bind(c, name='gd_rename')
      import :: c_int, c_char
      character(kind=c_char), intent(in) :: from(*), to(*)
    end function gd_rename
    subroutine gd_remove_stale_parts(path) bind(c, name='gd_remove_stale_parts')
      import :: c_char
      character(kind=c_char), intent(in) :: path(*)
    end subroutine gd_remove_stale_parts
    subroutine gd_strerror(e, buf, n) bind(c, name='gd_strerror')
      import :: c_int, c_char
      integer(c_int), value :: e, n
      character(kind=c_char), intent(out) :: buf(*)
    end subroutine gd_strerror
    integer(c_int) function gd_exists(path) bind(c, name='gd_exists')
      import :: c_int, c_char
      character(kind=c_char), intent(in) :: path(*)
    end function gd_exists
    integer(c_int) function gd_same_file(a, b) bind(c, name='gd_same_file')
      import :: c_int, c_char
      character(kind=c_char), intent(in) :: a(*), b(*)
    end function gd_same_file
    subroutine gd_exit_now(status) bind(c, name='gd_exit_now')
      import :: c_int
      integer(c_int), value :: status
    end subroutine gd_exit_now
    subroutine gd_note_stop_signals() bind(c, name='gd_note_stop_signals')
    end subroutine gd_note_stop_signals
    integer(c_int) function gd_stop_signal() bind(c, name='gd_stop_signal')
      import :: c_int
    end function gd_stop_signal
  end interface

contains

  !> Create the file with its attributes, /info, /particles (each granule's radius [m],
  !! mass [kg] and moment of inertia [kg m^2]) and empty growing datasets; SWMR on.
  subroutine open_stream(st, path, namelist_text, info, info_names, info_units, &
                         series_names, series_units, gran_names, gran_units, energy_names, &
                         energy_units, n, ny, cap, settle_used, settle_moving, drive, &
                         direction, radius, mass, inertia, dim, state_units, ok)
    type(stream_t), intent(out) :: st
    character(len=*), intent(in) :: path, namelist_text, drive, direction
    real(wp), intent(in) :: info(:), settle_used   !! [s]
    real(wp), intent(in) :: settle_moving   !! the kinetic ratio settling ended at [-]
    real(wp), intent(in) :: radius(:), mass(:), inertia(:)
    integer, intent(in) :: dim            !! dimensions of the motion: 2 (discs), 3 (spheres)
    character(len=*), intent(in) :: state_units   !! the units attribute of /state/y (gd_format)
    character(len=*), intent(in) :: info_names, info_units, series_names, series_units
    character(len=*), intent(in) :: gran_names, gran_units, energy_names, energy_units
    integer, intent(in) :: n, ny, cap
    logical, intent(out) :: ok
    integer(hid_t) :: fapl, gid
    integer :: h, i, ns, ne, ng
    integer(hsize_t) :: rows
    logical :: compress
    character(len=:), allocatable :: made
    character(len=24) :: pid
    ns = words(series_names); ne = words(energy_names); ng = words(gran_names)
    allocate (st%series(ns), st%energy(ne), st%gran(ng))
    st%path = path; st%n = n
    call h5open_f(h)
    call h5eset_auto_f(0, h)        ! failures are reported in one line, not as a stack
    ok = room(st, margin_bytes)
    if (.not. ok) return
    call h5pcreate_f(H5P_FILE_ACCESS_F, fapl, h)
    ! HDF5 1.10's objects (SWMR needs them), which ParaView's and VTK's HDF5 read
    call h5pset_libver_bounds_f(fapl, H5F_LIBVER_V110_F, H5F_LIBVER_LATEST_F, h)
    ! made under a part name and renamed into place once SWMR writing has begun: a reader
    ! that opened the file in between would hold HDF5's lock where the writer must take
    ! it (at the creation, and as HDF5 1.10 starts SWMR writing, unlocking and locking);
    ! the parts a writer killed before its rename left go now (a live writer's stay)
    call gd_remove_stale_parts(path//c_null_char)
    write (pid, '(i0)') gd_pid()
    made = path//'.'//trim(pid)//'.part'
    call h5fcreate_f(made, H5F_ACC_TRUNC_F, st%fid, h, access_prp=fapl)
    if (h /= 0) st%os_error = gd_errno()
    call h5pclose_f(fapl, i)
    ok = h == 0
    if (.not. ok) then
      call into_place()
      return
    end if
    call attr_string(st%fid, 'namelist', namelist_text)
    call attr_string(st%fid, 'format', format_name)
    call attr_string(st%fid, 'writer', 'granudamp-solve')
    call attr_string(st%fid, 'error', '')
    call attr_string(st%fid, 'drive', drive)
    call attr_string(st%fid, 'direction', direction)
    call attr_real(st%fid, 'format_version', format_version)
    call attr_real(st%fid, 'interrupted', 1.0_wp)
    call attr_real(st%fid, 'settle_time_used', settle_used)
    call attr_real(st%fid, 'settle_kinetic_ratio', settle_moving)
    call attr_real(st%fid, 'lattice_violations', 0.0_wp)

    call h5gcreate_f(st%fid, 'info', gid, h)
    do i = 1, size(info)
      call dset_scalar(gid, word(info_names, i), info(i), word(info_units, i))
    end do
    call h5gclose_f(gid, h)

    rows = chunk_bytes/8
    call h5gcreate_f(st%fid, 'series', gid, h)
    do i = 1, ns
      call growing(gid, word(series_names, i), [0_hsize_t], [rows], word(series_units, i), &
                   .false., st%series(i))
    end do
    call h5gclose_f(gid, h)
    call h5gcreate_f(st%fid, 'energy', gid, h)
    do i = 1, ne
      call growing(gid, word(energy_names, i), [0_hsize_t], [rows], word(energy_units, i), &
                   .false., st%energy(i))
    end do
    call h5gclose_f(gid, h)
    compress = 8*n >= compressed_snapshot_bytes
    rows = max(1_hsize_t, int(chunk_bytes/(8*max(n, 1)), hsize_t))
    if (compress) rows = 1
    call h5gcreate_f(st%fid, 'granules', gid, h)
    do i = 1, ng          ! Fortran (granule, snapshot) = file [snapshot, granule]
      call growing(gid, word(gran_names, i), [int(n, hsize_t), 0_hsize_t], &
                   [int(max(n, 1), hsize_t), rows], word(gran_units, i), compress, st%gran(i))
    end do
    call h5gclose_f(gid, h)
    call h5gcreate_f(st%fid, 'particles', gid, h)
    call vector(gid, 'radius', radius, 'm')
    call vector(gid, 'mass', mass, 'kg')
    call vector(gid, 'inertia', inertia, 'kg*m^2')
    call h5gclose_f(gid, h)

    call h5gcreate_f(st%fid, 'state', gid, h)
    call fixed(gid, 'y', [int(ny, hsize_t), 2_hsize_t], H5T_NATIVE_DOUBLE, state_units, st%y)
    call fixed(gid, 'istep', [2_hsize_t], H5T_NATIVE_DOUBLE, '-', st%istep)
    call fixed(gid, 'pairs', [2_hsize_t, int(cap, hsize_t), 2_hsize_t], H5T_NATIVE_INTEGER, &
      '- (1-based)', st%pairs)
    call fixed(gid, 'npairs', [2_hsize_t], H5T_NATIVE_INTEGER, '-', st%npairs)
    call fixed(gid, 'samples', [2_hsize_t], H5T_NATIVE_INTEGER, '-', st%samples_at)
    call fixed(gid, 'snapshots', [2_hsize_t], H5T_NATIVE_INTEGER, '-', st%snapshots_at)
    call fixed(gid, 'current', [integer(hsize_t) ::], H5T_NATIVE_INTEGER, '-', st%current)
    call h5dwrite_f(st%current, H5T_NATIVE_INTEGER, -1, [1_hsize_t], h)
    call h5gclose_f(gid, h)
    call h5fflush_f(st%fid, H5F_SCOPE_GLOBAL_F, h)
    if (h /= 0) then
      st%os_error = gd_errno(); ok = .false.
      call into_place()
      return
    end if
    ok = h5f_start_swmr_write(int(st%fid, c_int64_t)) >= 0
    if (.not. ok) st%os_error = gd_errno()
    call into_place()
  contains
    !> The file made under its part name takes its own name (also after a failure, which
    !! is then said of that name).
    subroutine into_place()
      if (.not. path_exists(made)) return
      if (gd_rename(made//c_null_char, path//c_null_char) /= 0 .and. ok) then
        st%os_error = gd_errno(); ok = .false.
      end if
    end subroutine into_place
  end subroutine open_stream

  !> Append a block of samples and the granule snapshots among them, write the state
  !! they end at, flush.  series (k, n_series), energy (k, n_energy), gran (s, n, columns):
  !! the snapshot columns in the order of the names open_stream was given.
  subroutine append_stream(st, series, energy, gran, y, pairs, np, istep, ok)
    type(stream_t), intent(inout) :: st
    real(wp), intent(in) :: series(:, :), energy(:, :), gran(:, :, :), y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in) :: istep
    logical, intent(out) :: ok
    integer(hsize_t) :: k, s
    integer :: i, h
    real(wp), allocatable :: gt(:, :)
    integer, allocatable :: pslot(:, :)
    k = size(series, 1); s = size(gran, 1)
    ok = room(st, block_bytes(st, k, s) + margin_bytes)
    if (.not. ok) return
    ok = .false.
    do i = 1, size(st%series)
      call extend_1d(st%series(i), st%samples, series(:, i), h)
      if (failed(h)) return
    end do
    do i = 1, size(st%energy)
      call extend_1d(st%energy(i), st%samples, energy(:, i), h)
      if (failed(h)) return
    end do
    if (s > 0) then
      allocate (gt(st%n, s))
      do i = 1, size(st%gran)
        gt = transpose(gran(:, :, i))
        call extend_2d(st%gran(i), st%snapshots, gt, h)
        if (failed(h)) return
      end do
    end if
    st%samples = st%samples + k; st%snapshots = st%snapshots + s
    ! the state into the slot not in use; flushed with the samples; then made current --
    ! only if every write before it succeeded
    call slot_real(st%y, st%slot, y, h)
    if (failed(h)) return
    call slot_real(st%istep, st%slot, [istep], h)
    if (failed(h)) return
    allocate (pslot(2, size(pairs, 2)))
    pslot = 0; pslot(:, 1:np) = pairs(:, 1:np)
    call slot_int(st%pairs, st%slot, pslot, h)
    if (failed(h)) return
    call slot_int(st%npairs, st%slot, reshape([np], [1, 1]), h)
    if (failed(h)) return
    call slot_int(st%samples_at, st%slot, reshape([int(st%samples)], [1, 1]), h)
    if (failed(h)) return
    call slot_int(st%snapshots_at, st%slot, reshape([int(st%snapshots)], [1, 1]), h)
    if (failed(h)) return
    call h5fflush_f(st%fid, H5F_SCOPE_GLOBAL_F, h)
    if (failed(h)) return
    call h5dwrite_f(st%current, H5T_NATIVE_INTEGER, st%slot, [1_hsize_t], h)
    if (failed(h)) return
    call h5fflush_f(st%fid, H5F_SCOPE_GLOBAL_F, h)
    if (failed(h)) return
    st%slot = 1 - st%slot
    st%committed = st%samples
    ok = .true.

  contains

    !> Did the HDF5 call fail?  (Its errno is kept for the message.)
    logical function failed(status)
      integer, intent(in) :: status
      failed = status /= 0
      if (failed .and. st%os_error == 0) st%os_error = gd_errno()
    end function failed
  end subroutine append_stream

  !> Close the file, reopen it and set the final attributes (a reader that holds the
  !! file open meanwhile is waited for, up to reader_wait).
  subroutine close_stream(st, violations, interrupted, error_text, ok)
    type(stream_t), intent(inout) :: st
    integer, intent(in) :: violations
    logical, intent(in) :: interrupted
    character(len=*), intent(in) :: error_text
    logical, intent(out) :: ok
    integer :: i, h
    real(c_double) :: since
    integer(c_int) :: held
    ok = room(st, margin_bytes)
    if (.not. ok) return
    do i = 1, size(st%series)
      call h5dclose_f(st%series(i), h)
    end do
    do i = 1, size(st%energy)
      call h5dclose_f(st%energy(i), h)
    end do
    do i = 1, size(st%gran)
      call h5dclose_f(st%gran(i), h)
    end do
    call h5dclose_f(st%y, h); call h5dclose_f(st%istep, h)
    call h5dclose_f(st%pairs, h); call h5dclose_f(st%npairs, h)
    call h5dclose_f(st%samples_at, h); call h5dclose_f(st%snapshots_at, h)
    call h5dclose_f(st%current, h)
    call h5fclose_f(st%fid, h)
    if (h /= 0) then
      st%os_error = gd_errno(); ok = .false.; return
    end if
    since = -1.0_c_double           ! a reader holding the file (HDF5's lock) is waited for
    do
      call gd_clear_errno()
      call h5fopen_f(st%path, H5F_ACC_RDWR_F, st%fid, h)
      if (h == 0) exit
      held = gd_retry_while_held(st%path//c_null_char, since, real(reader_wait, c_double))
      if (held /= 1) exit
    end do
    ok = h == 0
    if (.not. ok) then
      st%os_error = gd_errno(); st%held_by_reader = held == 2
      return
    end if
    call attr_real(st%fid, 'interrupted', merge(1.0_wp, 0.0_wp, interrupted))
    call attr_real(st%fid, 'lattice_violations', real(violations, wp))
    call attr_string(st%fid, 'error', error_text)
    call h5fclose_f(st%fid, h)
    ok = h == 0
    if (.not. ok) then
      st%os_error = gd_errno(); return
    end if
    call h5close_f(h)
  end subroutine close_stream

  !> Bytes a block of k samples and s snapshots may add to the file: every chunk it
  !! starts, whole (chunks are allocated whole).
  real(wp) function block_bytes(st, k, s)
    type(stream_t), intent(in) :: st
    integer(hsize_t), intent(in) :: k, s
    integer(hsize_t) :: rows, grows
    rows = chunk_bytes/8
    grows = max(1_hsize_t, int(chunk_bytes/(8*max(st%n, 1)), hsize_t))
    block_bytes = real(size(st%series) + size(st%energy), wp)* &
      real(chunks(st%samples, k, rows)*rows*8, wp) + real(size(st%gran), wp)* &
      real(chunks(st%snapshots, s, grows)*grows*max(st%n, 1)*8, wp)
  end function block_bytes

  !> Chunks of `per` rows begun by rows [at, at + add).
  pure integer(hsize_t) function chunks(at, add, per)
    integer(hsize_t), intent(in) :: at, add, per
    chunks = (at + add + per - 1)/per - (at + per - 1)/per
  end function chunks

  !> Is there room for nbytes more in the file (the disk, the file-size limit)?
  logical function room(st, nbytes)
    type(stream_t), intent(inout) :: st
    real(wp), intent(in) :: nbytes
    integer(c_int) :: reason
    room = gd_room(st%path//c_null_char, real(nbytes, c_double), reason) /= 0
    if (.not. room) st%os_error = reason
  end function room

  !> Take the advisory lock PATH.lock of the output `path` (see the module).  fd >= 0:
  !! held; -1: another process holds it (holder: its pid, 0 unknown); -2: it cannot be
  !! made (holder: the errno).
  subroutine lock_output(path, fd, holder)
    character(len=*), intent(in) :: path
    integer, intent(out) :: fd, holder
    integer(c_int) :: h
    fd = gd_lock_acquire(path//'.lock'//c_null_char, h)
    holder = h
  end subroutine lock_output

  !> Release the lock taken by lock_output (fd < 0: none).
  subroutine release_output(path, fd)
    character(len=*), intent(in) :: path
    integer, intent(inout) :: fd
    if (fd >= 0) call gd_lock_release(int(fd, c_int), path//'.lock'//c_null_char)
    fd = -1
  end subroutine release_output

  !> The operating system's words for errno e ('' for 0).
  function os_reason(e) result(text)
    integer, intent(in) :: e
    character(len=:), allocatable :: text
    character(kind=c_char, len=200) :: buf
    if (e == 0) then
      text = ''
      return
    end if
    call gd_strerror(int(e, c_int), buf, int(len(buf), c_int))
    text = trim(buf)
  end function os_reason

  !> Does anything exist at `path`?
  logical function path_exists(path)
    character(len=*), intent(in) :: path
    path_exists = gd_exists(path//c_null_char) /= 0
  end function path_exists

  !> Do the two paths name one file?
  logical function same_path(a, b)
    character(len=*), intent(in) :: a, b
    same_path = gd_same_file(a//c_null_char, b//c_null_char) /= 0
  end function same_path

  !> From now on SIGINT, SIGTERM and SIGHUP are only noted (see the module), a second one
  !! of the kind ends the process.
  subroutine note_stop_signals()
    call gd_note_stop_signals()
  end subroutine note_stop_signals

  !> The signal noted since note_stop_signals (2 SIGINT, 15 SIGTERM, 1 SIGHUP), 0 if none.
  integer function stop_signal()
    stop_signal = int(gd_stop_signal())
  end function stop_signal

  !> End the process with `status` now, skipping HDF5's exit handlers (see the module).
  subroutine exit_now(status)
    integer, intent(in) :: status
    call gd_exit_now(int(status, c_int))
  end subroutine exit_now

  !> Select slot `slot` (0 or 1: the last Fortran dimension) of a state dataset in its
  !! file space, and a memory space of `count` values to write into it.
  subroutine select_slot(dset, slot, count, fspace, mspace, h)
    integer(hid_t), intent(in) :: dset
    integer, intent(in) :: slot
    integer(hsize_t), intent(in) :: count
    integer(hid_t), intent(out) :: fspace, mspace
    integer, intent(out) :: h
    integer(hsize_t) :: dims(3), maxd(3), offset(3), sel(3)
    integer :: rank
    call h5dget_space_f(dset, fspace, h)
    call h5sget_simple_extent_ndims_f(fspace, rank, h)
    call h5sget_simple_extent_dims_f(fspace, dims(1:rank), maxd(1:rank), h)
    offset = 0; sel(1:rank) = dims(1:rank)
    offset(rank) = int(slot, hsize_t); sel(rank) = 1
    call h5sselect_hyperslab_f(fspace, H5S_SELECT_SET_F, offset(1:rank), sel(1:rank), h)
    call h5screate_simple_f(1, [count], mspace, h)
  end subroutine select_slot

  !> Close a write's memory and file spaces; h keeps the write's failure, if any.
  subroutine close_spaces(mspace, fspace, h)
    integer(hid_t), intent(in) :: mspace, fspace
    integer, intent(inout) :: h
    integer :: h1, h2
    call h5sclose_f(mspace, h1); call h5sclose_f(fspace, h2)
    if (h == 0) h = merge(0, -1, h1 == 0 .and. h2 == 0)
  end subroutine close_spaces

  !> Write the slot `slot` of a real state dataset.
  subroutine slot_real(dset, slot, values, h)
    integer(hid_t), intent(in) :: dset
    integer, intent(in) :: slot
    real(wp), intent(in) :: values(:)
    integer, intent(out) :: h
    integer(hid_t) :: fspace, mspace
    call select_slot(dset, slot, size(values, kind=hsize_t), fspace, mspace, h)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, [size(values, kind=hsize_t)], h, &
                    mspace, fspace)
    call close_spaces(mspace, fspace, h)
  end subroutine slot_real

  !> Write the slot `slot` of an integer state dataset (values: its leading dimensions).
  subroutine slot_int(dset, slot, values, h)
    integer(hid_t), intent(in) :: dset
    integer, intent(in) :: slot
    integer, intent(in) :: values(:, :)
    integer, intent(out) :: h
    integer(hid_t) :: fspace, mspace
    call select_slot(dset, slot, size(values, kind=hsize_t), fspace, mspace, h)
    call h5dwrite_f(dset, H5T_NATIVE_INTEGER, values, [size(values, kind=hsize_t)], h, &
                    mspace, fspace)
    call close_spaces(mspace, fspace, h)
  end subroutine slot_int

  !> Write values at rows [at, at + size) of a 1-D growing dataset.
  subroutine extend_1d(dset, at, values, h)
    integer(hid_t), intent(in) :: dset
    integer(hsize_t), intent(in) :: at
    real(wp), intent(in) :: values(:)
    integer, intent(out) :: h
    integer(hid_t) :: fspace, mspace
    integer(hsize_t) :: k(1)
    k = size(values, kind=hsize_t)
    call h5dset_extent_f(dset, [at + k(1)], h)
    if (k(1) == 0 .or. h /= 0) return
    call h5dget_space_f(dset, fspace, h)
    call h5sselect_hyperslab_f(fspace, H5S_SELECT_SET_F, [at], k, h)
    call h5screate_simple_f(1, k, mspace, h)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, k, h, mspace, fspace)
    call close_spaces(mspace, fspace, h)
  end subroutine extend_1d

  !> Write columns [at, at + size(values, 2)) of a (n, growing) dataset.
  subroutine extend_2d(dset, at, values, h)
    integer(hid_t), intent(in) :: dset
    integer(hsize_t), intent(in) :: at
    real(wp), intent(in) :: values(:, :)
    integer, intent(out) :: h
    integer(hid_t) :: fspace, mspace
    integer(hsize_t) :: k(2)
    k = shape(values, kind=hsize_t)
    call h5dset_extent_f(dset, [k(1), at + k(2)], h)
    if (k(2) == 0 .or. h /= 0) return
    call h5dget_space_f(dset, fspace, h)
    call h5sselect_hyperslab_f(fspace, H5S_SELECT_SET_F, [0_hsize_t, at], k, h)
    call h5screate_simple_f(2, k, mspace, h)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, k, h, mspace, fspace)
    call close_spaces(mspace, fspace, h)
  end subroutine extend_2d

  !> A chunked dataset of doubles that grows along its last (Fortran) dimension, with a
  !! Fletcher32 checksum (last: it checks the bytes in the file), byte-shuffled and
  !! deflated if `compress` (each chunk must then be written once, whole); kept open.
  subroutine growing(loc, name, dims, chunk, units, compress, dset)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    integer(hsize_t), intent(in) :: dims(:), chunk(:)
    logical, intent(in) :: compress
    integer(hid_t), intent(out) :: dset
    integer(hid_t) :: space, dcpl
    integer(hsize_t) :: maxdims(size(dims))
    integer :: h
    ! along the last dimension only: an extensible-array chunk index, whose appends SWMR
    ! does not leave stale (a fixed dimension of 0, which no chunk fits: all unlimited)
    maxdims = dims
    maxdims(size(dims)) = H5S_UNLIMITED_F
    if (any(dims(:size(dims) - 1) == 0)) maxdims = H5S_UNLIMITED_F
    call h5screate_simple_f(size(dims), dims, space, h, maxdims)
    call h5pcreate_f(H5P_DATASET_CREATE_F, dcpl, h)
    call h5pset_chunk_f(dcpl, size(dims), chunk, h)
    if (compress) then
      call h5pset_shuffle_f(dcpl, h)
      call h5pset_deflate_f(dcpl, gzip_level, h)
    end if
    call h5pset_fletcher32_f(dcpl, h)
    call h5dcreate_f(loc, name, H5T_NATIVE_DOUBLE, space, dset, h, dcpl)
    call h5pclose_f(dcpl, h)
    call h5sclose_f(space, h)
    call attr_string(dset, 'units', units)
  end subroutine growing

  !> A dataset of fixed shape (rank 0: scalar), kept open to be overwritten; an array is
  !! chunked a slot (its last Fortran dimension) a chunk, with a Fletcher32 checksum.
  subroutine fixed(loc, name, dims, dtype, units, dset)
    integer(hid_t), intent(in) :: loc, dtype
    character(len=*), intent(in) :: name, units
    integer(hsize_t), intent(in) :: dims(:)
    integer(hid_t), intent(out) :: dset
    integer(hid_t) :: space, dcpl
    integer(hsize_t) :: chunk(size(dims))
    integer :: h
    call h5pcreate_f(H5P_DATASET_CREATE_F, dcpl, h)
    if (size(dims) == 0) then
      call h5screate_f(H5S_SCALAR_F, space, h)
    else
      call h5screate_simple_f(size(dims), dims, space, h)
      if (product(dims) > 0) then       ! (an empty one has nothing to check)
        chunk = dims; chunk(size(dims)) = 1
        call h5pset_chunk_f(dcpl, size(dims), chunk, h)
        call h5pset_fletcher32_f(dcpl, h)
      end if
    end if
    call h5dcreate_f(loc, name, dtype, space, dset, h, dcpl)
    call h5pclose_f(dcpl, h)
    call h5sclose_f(space, h)
    call attr_string(dset, 'units', units)
  end subroutine fixed

  !> A 1-D dataset of doubles written once, whole: one chunk with a Fletcher32 checksum
  !! (none for an empty one), as granudamp.resultfile's `_dataset` makes it.
  subroutine vector(loc, name, values, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    real(wp), intent(in) :: values(:)
    integer(hid_t) :: space, dcpl, dset
    integer(hsize_t) :: dims(1)
    integer :: h
    dims = size(values, kind=hsize_t)
    call h5pcreate_f(H5P_DATASET_CREATE_F, dcpl, h)
    call h5screate_simple_f(1, dims, space, h)
    if (dims(1) > 0) then
      call h5pset_chunk_f(dcpl, 1, dims, h)
      call h5pset_fletcher32_f(dcpl, h)
    end if
    call h5dcreate_f(loc, name, H5T_NATIVE_DOUBLE, space, dset, h, dcpl)
    if (dims(1) > 0) call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, dims, h)
    call attr_string(dset, 'units', units)
    call h5dclose_f(dset, h)
    call h5pclose_f(dcpl, h)
    call h5sclose_f(space, h)
  end subroutine vector

  !> The number of blank-separated words of s.
  pure integer function words(s)
    character(len=*), intent(in) :: s
    integer :: k
    logical :: inside
    words = 0; inside = .false.
    do k = 1, len(s)
      if (s(k:k) /= ' ' .and. .not. inside) words = words + 1
      inside = s(k:k) /= ' '
    end do
  end function words

  !> The i-th blank-separated word of s.
  function word(s, i) result(w)
    character(len=*), intent(in) :: s
    integer, intent(in) :: i
    character(len=:), allocatable :: w
    integer :: k, a, b
    a = 1; b = 0
    do k = 1, i
      a = b + verify(s(b + 1:), ' ')
      b = a + scan(s(a:)//' ', ' ') - 2
    end do
    w = s(a:b)
  end function word

  !> A string attribute (replacing one of that name).
  subroutine attr_string(loc, name, value)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, value
    integer(hid_t) :: atype, space, attr
    integer(hsize_t), parameter :: dims(1) = [1]
    integer :: h
    logical :: there
    call h5aexists_f(loc, name, there, h)
    if (there) call h5adelete_f(loc, name, h)
    call h5tcopy_f(H5T_FORTRAN_S1, atype, h)
    call h5tset_size_f(atype, int(max(len(value), 1), size_t), h)
    call h5tset_strpad_f(atype, H5T_STR_NULLPAD_F, h)
    call h5screate_f(H5S_SCALAR_F, space, h)
    call h5acreate_f(loc, name, atype, space, attr, h)
    if (len(value) > 0) then
      call h5awrite_f(attr, atype, value, dims, h)
    else
      call h5awrite_f(attr, atype, ' ', dims, h)
    end if
    call h5aclose_f(attr, h)
    call h5sclose_f(space, h)
    call h5tclose_f(atype, h)
  end subroutine attr_string

  !> A real attribute (replacing one of that name).
  subroutine attr_real(loc, name, value)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name
    real(wp), intent(in) :: value
    integer(hid_t) :: space, attr
    integer(hsize_t), parameter :: dims(1) = [1]
    integer :: h
    logical :: there
    call h5aexists_f(loc, name, there, h)
    if (there) call h5adelete_f(loc, name, h)
    call h5screate_f(H5S_SCALAR_F, space, h)
    call h5acreate_f(loc, name, H5T_NATIVE_DOUBLE, space, attr, h)
    call h5awrite_f(attr, H5T_NATIVE_DOUBLE, value, dims, h)
    call h5aclose_f(attr, h)
    call h5sclose_f(space, h)
  end subroutine attr_real

  subroutine dset_scalar(loc, name, value, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    real(wp), intent(in) :: value
    integer(hid_t) :: dset
    integer :: h
    call fixed(loc, name, [integer(hsize_t) ::], H5T_NATIVE_DOUBLE, units, dset)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, value, [1_hsize_t], h)
    call h5dclose_f(dset, h)
  end subroutine dset_scalar
end module gd_hdf5
