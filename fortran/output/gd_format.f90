!> The result file's format, defined once for both of its writers: the standalone
!! solver through the HDF5 Fortran library (gd_hdf5) and the Python API through h5py
!! (granudamp.resultfile, which reads these values from the kernel: `format_text`).
!!
!!   /            attrs: namelist (the case as given), format, writer, format_version,
!!                       drive, direction, settle_time_used [s], settle_kinetic_ratio [-]
!!                       (the granules' kinetic energy when settling ended over
!!                       sum(m_i g r_i): above 0.1 the bed was still moving), interrupted
!!                       (1 until the run has ended), error, lattice_violations
!!   /info/<name>      scalar derived quantities (units attribute)
!!   /series/<name>    1-D [sample], extendible
!!   /energy/<name>    1-D [sample], extendible, J
!!   /granules/<name>  2-D [snapshot, granule], extendible: the kernel's snapshot columns,
!!                     six for discs (2-D), nine for spheres (3-D); /info/dimension says
!!   /particles/<name> 1-D [granule]: radius [m], mass [kg], inertia [kg m^2] of each granule
!!   /state/           the state the samples end at (resuming), in two slots written in
!!                     turn: y [2, size] (its blocks: the state layout's, gd_state),
!!                     istep [2], pairs [2, capacity, 2] (1-based), npairs [2], samples [2]
!!                     and snapshots [2] it comes after; current: the slot to read (-1:
!!                     none yet)
!! Every dataset carries a `units` attribute.  Every dataset but the scalars (/info,
!! /state/current) is chunked with a Fletcher32 checksum.  The granule snapshots of a bed
!! of compressed_snapshot_bytes/8 granules or more are byte-shuffled and deflated at
!! gzip_level, one snapshot a chunk; growing datasets are chunked chunk_bytes at a time.
module gd_format
  use gd_kinds, only: wp
  use gd_text, only: int_str, real_str
  use gd_state, only: layout_t, block_names
  implicit none
  private
  public :: format_name, format_version, chunk_bytes, compressed_snapshot_bytes, gzip_level
  public :: margin_bytes, reader_wait, particle_names, particle_units, state_units, format_text
  public :: estimated_file_size

  character(len=*), parameter :: format_name = 'granudamp-result'
  real(wp), parameter :: format_version = 2.0_wp
  integer, parameter :: chunk_bytes = 4096     !! size of an uncompressed growing chunk [B]
  !> a granule snapshot of at least this size [B] is compressed, a chunk on its own
  integer, parameter :: compressed_snapshot_bytes = 1024
  integer, parameter :: gzip_level = 1         !! (9 shrinks DEM doubles 1 % more, slower)
  real(wp), parameter :: margin_bytes = 1048576.0_wp  !! room kept for metadata [B]
  !> longest the reopen at a run's end waits for readers holding the file open [s]
  !! (granudamp.safefile.READER_WAIT)
  real(wp), parameter :: reader_wait = 10.0_wp
  !> the type of the integers in /state (pairs, npairs, samples, snapshots, current): the
  !! kernel's default integer, H5T_NATIVE_INTEGER
  character(len=*), parameter :: state_integers = 'int32'
  character(len=*), parameter :: particle_names = 'radius mass inertia'
  character(len=*), parameter :: particle_units = 'm kg kg*m^2'
  !> The file's size (`estimated_file_size`): a deflated snapshot shrinks to about
  !! compressed_fraction of its size plus chunk_overhead [B] (index entry, checksum); the
  !! fixed part (attributes, /info, the object headers) is about file_overhead [B]
  real(wp), parameter :: compressed_fraction = 0.9_wp, chunk_overhead = 50.0_wp
  real(wp), parameter :: file_overhead = 1.0e5_wp

contains

  !> The units attribute of /state/y: its blocks, in order.
  function state_units(s) result(text)
    type(layout_t), intent(in) :: s
    character(len=:), allocatable :: text, names
    names = block_names(s)
    names = names(1:index(names, ' kick') - 1)
    text = 'SI ('//names//')'
  end function state_units

  !> The format's values as 'key value' lines, for the Python writer.
  function format_text() result(text)
    character(len=:), allocatable :: text
    character(len=1), parameter :: nl = new_line('a')
    text = 'format '//format_name//nl//'format_version '//real_str(format_version)//nl// &
      'chunk_bytes '//int_str(chunk_bytes)//nl// &
      'compressed_snapshot_bytes '//int_str(compressed_snapshot_bytes)//nl// &
      'gzip_level '//int_str(gzip_level)//nl//'margin_bytes '//real_str(margin_bytes)//nl// &
      'particle_names '//particle_names//nl//'particle_units '//particle_units//nl// &
      'state_integers '//state_integers//nl
  end function format_text

  !> The size of a run's result file [B]: the series and energy columns (n_columns a
  !! sample) of `samples` samples, `snapshots` granule snapshots of n granules in
  !! `granule_columns` columns, the two state slots of ny entries and cap pairs, the fixed
  !! part.
  pure real(wp) function estimated_file_size(samples, n_columns, snapshots, n, granule_columns, &
                                             ny, cap) result(bytes)
    real(wp), intent(in) :: samples, snapshots, ny
    integer, intent(in) :: n_columns, n, granule_columns, cap
    real(wp) :: snapshot_bytes
    snapshot_bytes = 8.0_wp*n
    if (snapshot_bytes >= compressed_snapshot_bytes) snapshot_bytes = &
      compressed_fraction*snapshot_bytes + chunk_overhead
    bytes = file_overhead + 8.0_wp*samples*n_columns + &
      granule_columns*snapshots*snapshot_bytes + 16.0_wp*ny + 16.0_wp*cap
  end function estimated_file_size
end module gd_format
