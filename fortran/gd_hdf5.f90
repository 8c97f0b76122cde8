!> The granudamp result file written through the HDF5 Fortran API (standalone
!! solver only).  Layout, shared with `granudamp.result.Result.to_hdf5`:
!!   /            attrs: namelist (input text), format, writer, interrupted, error, drive,
!!                       direction,
!!                       settle_time_used [s], lattice_violations
!!   /info/<name>      scalar derived quantities (units attribute)
!!   /series/<name>    1-D [sample]
!!   /granules/<name>  2-D [sample, granule]
!!   /energy/<name>    1-D [sample], J
!!   /state/y, /state/istep, /state/pairs   final state, step counter, pair list (resuming)
!! Every dataset carries a `units` attribute.
module gd_hdf5
  use hdf5
  use gd_kinds, only: wp
  implicit none
  private
  public :: write_result

contains

  subroutine write_result(path, namelist_text, info, info_names, info_units, series, &
                          series_names, series_units, gran, gran_names, gran_units, energy, &
                          energy_names, energy_units, y, pairs, istep, settle_used, &
                          violations, interrupted, error_text, drive, direction, ok)
    character(len=*), intent(in) :: path, namelist_text, error_text
    character(len=*), intent(in) :: drive      !! excitation.drive: 'base' | 'container'
    character(len=*), intent(in) :: direction  !! primary.direction: 'horizontal' | 'vertical'
    real(wp), intent(in) :: info(:), series(:, :), gran(:, :, :), energy(:, :), y(:)
    character(len=*), intent(in) :: info_names, info_units, series_names, series_units
    character(len=*), intent(in) :: gran_names, gran_units, energy_names, energy_units
    integer, intent(in) :: pairs(:, :)   !! (2, pairs in use), 1-based
    real(wp), intent(in) :: istep, settle_used
    integer, intent(in) :: violations
    logical, intent(in) :: interrupted
    logical, intent(out) :: ok
    integer(hid_t) :: fid, gid
    integer :: h, i, nsamp, n
    real(wp), allocatable :: gt(:, :)

    nsamp = size(series, 1); n = size(gran, 2)
    call h5open_f(h)
    call h5fcreate_f(path, H5F_ACC_TRUNC_F, fid, h)
    ok = h == 0
    if (.not. ok) return
    call attr_string(fid, 'namelist', namelist_text)
    call attr_string(fid, 'format', 'granudamp-result')
    call attr_string(fid, 'writer', 'granudamp-solve')
    call attr_string(fid, 'error', error_text)
    call attr_string(fid, 'drive', drive)
    call attr_string(fid, 'direction', direction)
    call attr_real(fid, 'format_version', 1.0_wp)
    call attr_real(fid, 'interrupted', merge(1.0_wp, 0.0_wp, interrupted))
    call attr_real(fid, 'settle_time_used', settle_used)
    call attr_real(fid, 'lattice_violations', real(violations, wp))

    call h5gcreate_f(fid, 'info', gid, h)
    do i = 1, size(info)
      call dset_scalar(gid, word(info_names, i), info(i), word(info_units, i))
    end do
    call h5gclose_f(gid, h)

    call h5gcreate_f(fid, 'series', gid, h)
    do i = 1, size(series, 2)
      call dset_1d(gid, word(series_names, i), series(:, i), word(series_units, i))
    end do
    call h5gclose_f(gid, h)

    call h5gcreate_f(fid, 'granules', gid, h)
    allocate (gt(n, nsamp))
    do i = 1, size(gran, 3)
      gt = transpose(gran(:, :, i))   ! Fortran (granule, sample) = file [sample, granule]
      call dset_2d(gid, word(gran_names, i), gt, word(gran_units, i))
    end do
    call h5gclose_f(gid, h)

    call h5gcreate_f(fid, 'energy', gid, h)
    do i = 1, size(energy, 2)
      call dset_1d(gid, word(energy_names, i), energy(:, i), word(energy_units, i))
    end do
    call h5gclose_f(gid, h)

    call h5gcreate_f(fid, 'state', gid, h)
    call dset_1d(gid, 'y', y, 'SI (x_m v_m z_h z_v theta v_h v_v omega ledger impulse ref_h ref_v xi_wall xi_pair)')
    call dset_scalar(gid, 'istep', istep, '-')
    call dset_2d_int(gid, 'pairs', pairs, '- (1-based)')
    call h5gclose_f(gid, h)

    call h5fclose_f(fid, h)
    ok = ok .and. h == 0
    call h5close_f(h)
  end subroutine write_result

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

  subroutine attr_string(loc, name, value)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, value
    integer(hid_t) :: atype, space, attr
    integer(hsize_t), parameter :: dims(1) = [1]
    integer :: h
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

  subroutine attr_real(loc, name, value)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name
    real(wp), intent(in) :: value
    integer(hid_t) :: space, attr
    integer(hsize_t), parameter :: dims(1) = [1]
    integer :: h
    call h5screate_f(H5S_SCALAR_F, space, h)
    call h5acreate_f(loc, name, H5T_NATIVE_DOUBLE, space, attr, h)
    call h5awrite_f(attr, H5T_NATIVE_DOUBLE, value, dims, h)
    call h5aclose_f(attr, h)
    call h5sclose_f(space, h)
  end subroutine attr_real

  !> Create a dataset of the given shape (rank 0: scalar) and type.
  subroutine create(loc, name, dims, dtype, dset, space)
    integer(hid_t), intent(in) :: loc, dtype
    character(len=*), intent(in) :: name
    integer(hsize_t), intent(in) :: dims(:)
    integer(hid_t), intent(out) :: dset, space
    integer :: h
    if (size(dims) == 0) then
      call h5screate_f(H5S_SCALAR_F, space, h)
    else
      call h5screate_simple_f(size(dims), dims, space, h)
    end if
    call h5dcreate_f(loc, name, dtype, space, dset, h)
  end subroutine create

  !> Attach the units and close.
  subroutine finish(dset, space, units)
    integer(hid_t), intent(in) :: dset, space
    character(len=*), intent(in) :: units
    integer :: h
    call attr_string(dset, 'units', units)
    call h5dclose_f(dset, h)
    call h5sclose_f(space, h)
  end subroutine finish

  subroutine dset_scalar(loc, name, value, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    real(wp), intent(in) :: value
    integer(hid_t) :: space, dset
    integer(hsize_t) :: none(0)
    integer :: h
    call create(loc, name, none, H5T_NATIVE_DOUBLE, dset, space)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, value, [1_hsize_t], h)
    call finish(dset, space, units)
  end subroutine dset_scalar

  subroutine dset_1d(loc, name, values, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    real(wp), intent(in) :: values(:)
    integer(hid_t) :: space, dset
    integer :: h
    call create(loc, name, shape(values, kind=hsize_t), H5T_NATIVE_DOUBLE, dset, space)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, shape(values, kind=hsize_t), h)
    call finish(dset, space, units)
  end subroutine dset_1d

  subroutine dset_2d(loc, name, values, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    real(wp), intent(in) :: values(:, :)
    integer(hid_t) :: space, dset
    integer :: h
    call create(loc, name, shape(values, kind=hsize_t), H5T_NATIVE_DOUBLE, dset, space)
    call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, shape(values, kind=hsize_t), h)
    call finish(dset, space, units)
  end subroutine dset_2d

  subroutine dset_2d_int(loc, name, values, units)
    integer(hid_t), intent(in) :: loc
    character(len=*), intent(in) :: name, units
    integer, intent(in) :: values(:, :)
    integer(hid_t) :: space, dset
    integer :: h
    call create(loc, name, shape(values, kind=hsize_t), H5T_NATIVE_INTEGER, dset, space)
    call h5dwrite_f(dset, H5T_NATIVE_INTEGER, values, shape(values, kind=hsize_t), h)
    call finish(dset, space, units)
  end subroutine dset_2d_int
end module gd_hdf5
