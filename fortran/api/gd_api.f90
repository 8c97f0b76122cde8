! The f2py face of the kernel: plain subroutines over explicit-shape arrays.
!
! f2py cannot wrap derived types: `gd_open` reads a case from namelist text and builds
! its model once (`read_case` and `build_model`, the same code the standalone solver
! runs), keeps it in the registry (gd_registry) and returns a handle, which every later
! call names; `gd_close` lets it go.  A measured signal is read once by the caller
! (`gd_read_signal`) and handed to `gd_open` as its samples and their spline's curvature
! (sig_dt, sig_table(ns, 2)): the model owns them, and no later call reads the file.
! What Python must know of the kernel's own definitions it asks for: the fields of a
! case (`gd_fields`), the state vector's layout (`gd_layout`), the result file's format
! (`gd_format`) and the names of columns (`gd_names`).  Errors come back as (ierr, msg),
! never as a STOP.  Types are spelled double precision / integer(kind=8) here because
! f2py reads this file.

!> Build the model of a namelist text and keep it: its handle (0 on error), its derived
!! quantities (names: gd_names('info')) and the one-line plan of its run.
!! The case's measured signal, already read: ns samples every sig_dt [s] in
!! sig_table(:, 1) [m/s^2] and their spline's curvature in sig_table(:, 2) [m/s^4]; with
!! ns = 0 the model reads the case's signal_file itself, and `read_file` says it did (1;
!! else 0): such a model holds the file as it was when opened.
subroutine gd_open(text, handle, info, plan, read_file, ierr, msg, ns, sig_dt, sig_table)
  use gd_errors, only: error_t
  use gd_model, only: case_input_t, model_t, read_case, build_model, model_info, n_info, &
    plan_text
  use gd_signal, only: signal_t, make_signal
  use gd_registry, only: register, memo
  implicit none
  character(len=*), intent(in) :: text
  integer, intent(in) :: ns
  double precision, intent(in) :: sig_dt, sig_table(ns, 2)
  integer, intent(out) :: handle
  double precision, intent(out) :: info(64)
  character(len=512), intent(out) :: plan
  integer, intent(out) :: read_file
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(case_input_t) :: inp
  type(model_t) :: m
  type(error_t) :: err
  type(signal_t) :: sig
  handle = 0; info = 0; plan = ''; read_file = 0
  call read_case(text, inp, err)
  if (err%code == 0 .and. ns > 0) then
    call make_signal(sig_dt, sig_table(:, 1), sig, sig_table(:, 2))
    call build_model(inp, m, err, memo, sig)
  else if (err%code == 0) then
    call build_model(inp, m, err, memo)
    if (m%dyn%drive%measured) read_file = 1
  end if
  if (err%code == 0) then
    info(1:n_info) = model_info(m)
    plan = plan_text(m)
    call register(m, handle)
  end if
  ierr = err%code; msg = err%message
end subroutine gd_open

!> Let go of the model of a handle.
subroutine gd_close(handle)
  use gd_registry, only: release
  implicit none
  integer, intent(in) :: handle
  call release(handle)
end subroutine gd_close

!> Space-separated names: which = 'series', 'energy', 'info', 'granules' (discs),
!! 'granules_3d' (spheres), or one of these with '_units' appended for their SI units.
subroutine gd_names(which, names)
  use gd_model, only: info_names, info_units
  use gd_sample, only: series_names, energy_names, series_units, energy_units, &
    granule_names, granule_units, granule_names_3d, granule_units_3d
  implicit none
  character(len=*), intent(in) :: which
  character(len=2048), intent(out) :: names
  select case (which)
  case ('series'); names = series_names
  case ('energy'); names = energy_names
  case ('info'); names = info_names
  case ('granules'); names = granule_names
  case ('series_units'); names = series_units
  case ('energy_units'); names = energy_units
  case ('info_units'); names = info_units
  case ('granules_units'); names = granule_units
  case ('granules_3d'); names = granule_names_3d
  case ('granules_3d_units'); names = granule_units_3d
  case default; names = ''
  end select
end subroutine gd_names

!> Every field of a case as the kernel reads it, a line each:
!! `group|name|unit|allowed|what it depends on|meaning`.
subroutine gd_fields(out)
  use gd_fields, only: fields_t, fields_text
  use gd_model, only: case_fields
  implicit none
  character(len=65536), intent(out) :: out
  type(fields_t) :: fl
  call case_fields(fl)
  out = fields_text(fl)
end subroutine gd_fields

!> The result file's format, a line each: `key value` (gd_format).
subroutine gd_format(out)
  use gd_format, only: format_text
  implicit none
  character(len=4096), intent(out) :: out
  out = format_text()
end subroutine gd_format

!> Every field with its value after reading `text` (defaults where absent), and in
!! `notes` a line for each field `text` gives more than once in its group.
subroutine gd_echo(text, out, notes, ierr, msg)
  use gd_errors, only: error_t
  use gd_model, only: case_input_t, read_case, write_case
  use gd_text, only: int_str
  implicit none
  character(len=*), intent(in) :: text
  character(len=16384), intent(out) :: out
  character(len=4096), intent(out) :: notes
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(case_input_t) :: inp
  type(error_t) :: err
  character(len=:), allocatable :: buf, said
  integer :: cut, more, i
  out = ''
  call read_case(text, inp, err, said)
  if (len(said) <= len(notes)) then
    notes = said
  else                        ! whole lines that fit, and how many more there are
    cut = index(said(1:len(notes) - 80), new_line('a'), back=.true.)
    more = 1
    do i = cut + 1, len(said)
      if (said(i:i) == new_line('a')) more = more + 1
    end do
    notes = said(1:cut)//int_str(more)//' more fields are given more than once (the last '// &
      'value of each holds)'
  end if
  if (err%code == 0) then
    call write_case(inp, buf)
    out = buf
  end if
  ierr = err%code; msg = err%message
end subroutine gd_echo

!> The state vector's layout for n granules moving in dim dimensions, a pair list of cap
!! slots, wall_slots wall history slots a granule, `rolling` and `twisting` entries of
!! those springs a contact and, with kick = 1, velocity Verlet's kick block (info's
!! number, dimension, pair_capacity, wall_slots, rolling_history, twisting_history and
!! kick_size > 0): the names of its `nblocks` blocks (gd_state's `block_names`), each
!! block's first index (1-based) and length, the entries of one contact's slip spring
!! (`hist`), the names of the `nparts` parts of a contact's torque record (gd_state's
!! `torque_parts`) with each one's first entry in the record (1-based) and length, the
!! record's entries `n_torque`, the size, and the units attribute the result file gives
!! it (gd_format).
subroutine gd_layout(n, cap, dim, wall_slots, kick, rolling, twisting, names, nblocks, first, &
                     length, hist, parts, nparts, part_first, part_length, n_torque, size, units)
  use gd_text, only: word_count
  use gd_state, only: layout_t, make_layout, block_names, layout_blocks, torque_parts
  use gd_format, only: state_units
  implicit none
  integer, intent(in) :: n, cap, dim, wall_slots, kick, rolling, twisting
  character(len=512), intent(out) :: names, units, parts
  integer, intent(out) :: nblocks, first(32), length(32), hist, size
  integer, intent(out) :: nparts, part_first(8), part_length(8), n_torque
  type(layout_t) :: s
  character(len=:), allocatable :: part_names
  s = make_layout(n, cap, kick=kick == 1, dim=dim, wall_slots=wall_slots, rolling=rolling, &
                  twisting=twisting)
  names = block_names(s)
  nblocks = word_count(block_names(s))
  first = 0; length = 0
  call layout_blocks(s, first, length)
  hist = s%hist
  part_first = 0; part_length = 0
  call torque_parts(s, part_names, part_first, part_length, nparts)
  parts = part_names
  n_torque = s%n_torque
  size = s%size
  units = state_units(s)
end subroutine gd_layout

!> The initial bed (docs/model.md, Sect. 1), unsettled, and its pair list.
subroutine gd_initial_state(handle, ny, cap, y, pairs, np, ierr, msg)
  use gd_errors, only: error_t
  use gd_model, only: model_t
  use gd_bed, only: initial_state
  use gd_run, only: use_threads
  use gd_registry, only: lookup, check_sizes
  implicit none
  integer, intent(in) :: handle
  integer, intent(in) :: ny, cap
  double precision, intent(out) :: y(ny)
  integer, intent(out) :: pairs(2, cap)
  integer, intent(out) :: np
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(model_t), pointer :: m
  type(error_t) :: err
  y = 0; pairs = 0; np = 0
  m => lookup(handle)
  call check_sizes(m, handle, ny, cap, err)
  if (err%code == 0) call use_threads(m%plan)
  if (err%code == 0) call initial_state(m%bed, m%dyn%p, m%dyn%box, m%dyn%primary, m%dyn%s, &
                                        m%pl, m%dyn%gran, y, pairs, np, err)
  ierr = err%code; msg = err%message
end subroutine gd_initial_state

!> Settle the granules under gravity in the resting container (docs/model.md, Sect. 5):
!! t_used [s] the settling time used, `moving` [-] the bed's kinetic energy at the end over
!! sum(m_i g r_i), `note` one line when the bed was still moving then (blank otherwise).
subroutine gd_settle(handle, ny, cap, y, pairs, np, t_used, moving, note, ierr, msg)
  use gd_errors, only: error_t
  use gd_model, only: model_t
  use gd_integrate, only: settle, settle_note
  use gd_run, only: use_threads
  use gd_registry, only: lookup, check_sizes
  implicit none
  integer, intent(in) :: handle
  integer, intent(in) :: ny, cap
  double precision, intent(inout) :: y(ny)
  integer, intent(inout) :: pairs(2, cap)
  integer, intent(inout) :: np
  double precision, intent(out) :: t_used, moving
  character(len=512), intent(out) :: note
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(model_t), pointer :: m
  type(error_t) :: err
  logical :: at_rest
  t_used = 0; moving = 0; note = ''
  m => lookup(handle)
  call check_sizes(m, handle, ny, cap, err)
  if (err%code == 0) call use_threads(m%plan)
  if (err%code == 0) call settle(m%dyn, m%st, m%pl, y, pairs, np, t_used, moving, at_rest, err)
  if (err%code == 0) note = settle_note(m%st, at_rest, moving)
  ierr = err%code; msg = err%message
end subroutine gd_settle

!> The granules' kinetic energy in the state y (translation and rotation) over
!! sum(m_i g r_i), g at least 1 m/s^2 [-]: settling's measure of a bed still moving.
subroutine gd_kinetic_ratio(handle, ny, y, ratio, ierr, msg)
  use gd_errors, only: error_t
  use gd_model, only: model_t
  use gd_integrate, only: kinetic_ratio
  use gd_registry, only: lookup, check_sizes
  implicit none
  integer, intent(in) :: handle
  integer, intent(in) :: ny
  double precision, intent(in) :: y(ny)
  double precision, intent(out) :: ratio
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(model_t), pointer :: m
  type(error_t) :: err
  ratio = 0
  m => lookup(handle)
  call check_sizes(m, handle, ny, err=err)      ! (the state only: no pair list here)
  if (err%code == 0) ratio = kinetic_ratio(m%dyn, y)
  ierr = err%code; msg = err%message
end subroutine gd_kinetic_ratio

!> Advance `nsamp` samples of `every` steps each from step `istep`, keeping the
!! granule snapshots of the samples from index `sample0` on into `gran`; see gd_run.
subroutine gd_advance(handle, ny, cap, n, nsamp, ngran, ncol, every, sample0, y, pairs, np, istep, &
                      series, energy, gran, n_violations, ndone, ierr, msg)
  use gd_kinds, only: i8
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_model, only: model_t
  use gd_run, only: advance, use_threads
  use gd_registry, only: lookup, check_sizes
  implicit none
  integer, intent(in) :: handle
  integer, intent(in) :: ny, cap, n, nsamp, ngran, ncol, every, sample0
  double precision, intent(inout) :: y(ny)
  integer, intent(inout) :: pairs(2, cap)
  integer, intent(inout) :: np
  integer(kind=8), intent(inout) :: istep
  double precision, intent(inout) :: series(nsamp, 11)
  double precision, intent(inout) :: energy(nsamp, 14)
  double precision, intent(inout) :: gran(ngran, n, ncol)
  integer, intent(inout) :: n_violations
  integer, intent(out) :: ndone
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(model_t), pointer :: m
  type(error_t) :: err
  integer(i8) :: step
  ndone = 0
  m => lookup(handle)
  call check_sizes(m, handle, ny, cap, err)
  if (err%code == 0) then
    if (n /= m%dyn%p%n .or. ncol /= m%dyn%s%columns) call set_error(err, GD_BAD_INPUT, &
      'the granule arrays have the wrong size for this case')
  end if
  if (err%code == 0) then
    step = istep
    call use_threads(m%plan)
    call advance(m%dyn, m%st, m%pl, m%plan, m%lattice_q, y, pairs, np, step, nsamp, every, &
                 sample0, series, energy, gran, n_violations, ndone, err)
    istep = step
  end if
  ierr = err%code; msg = err%message
end subroutine gd_advance

!> The OpenMP threads the kernel's parallel passes use now: the run.threads of the model
!! the last gd_initial_state, gd_settle or gd_advance stepped (each sets them first).
subroutine gd_threads(threads)
  use gd_run, only: kernel_threads
  implicit none
  integer, intent(out) :: threads
  threads = kernel_threads()
end subroutine gd_threads

!> End the kernel's OpenMP threads (gd_run's release_threads: before this process forks;
!! its next parallel region starts them again).  status: 0, or OpenMP's refusal.
subroutine gd_release_threads(status)
  use gd_run, only: release_threads
  implicit none
  integer, intent(out) :: status
  status = release_threads()
end subroutine gd_release_threads

!> Each granule's radius [m], mass [kg] and moment of inertia [kg m^2] of the model of a
!! handle (n: its granules, info's 'number').
subroutine gd_particles(handle, n, radius, mass, inertia, ierr, msg)
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_model, only: model_t
  use gd_registry, only: lookup
  use gd_text, only: int_str
  implicit none
  integer, intent(in) :: handle, n
  double precision, intent(out) :: radius(n), mass(n), inertia(n)
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(model_t), pointer :: m
  type(error_t) :: err
  radius = 0; mass = 0; inertia = 0
  m => lookup(handle)
  if (.not. associated(m)) then
    call set_error(err, GD_BAD_INPUT, 'no model is open under handle '//int_str(handle))
  else if (n /= m%dyn%p%n) then
    call set_error(err, GD_BAD_INPUT, 'the case has '//int_str(m%dyn%p%n)//' granules, not '// &
      int_str(n))
  else
    radius = m%dyn%p%radius; mass = m%dyn%p%mass; inertia = m%dyn%p%inertia
  end if
  ierr = err%code; msg = err%message
end subroutine gd_particles

!> Parse the text of a CSV signal file (`name`: the file, for messages; gd_signal's
!! rules): `ns` samples every dt [s], the first at t = 0, in table(1:ns, 1) [m/s^2] and
!! their spline's curvature in table(1:ns, 2) [m/s^4]; cap >= the lines of the text.
subroutine gd_read_signal(content, name, cap, table, ns, dt, ierr, msg)
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_signal, only: signal_t, parse_signal
  implicit none
  character(len=*), intent(in) :: content, name
  integer, intent(in) :: cap
  double precision, intent(out) :: table(cap, 2)
  integer, intent(out) :: ns
  double precision, intent(out) :: dt
  integer, intent(out) :: ierr
  character(len=512), intent(out) :: msg
  type(signal_t) :: sig
  type(error_t) :: err
  table = 0; ns = 0; dt = 0
  call parse_signal(content, name, sig, err)
  if (err%code == 0 .and. size(sig%a) > cap) call set_error(err, GD_BAD_INPUT, &
    'excitation.signal_file '''//name//''' holds more samples than lines')
  if (err%code == 0) then
    ns = size(sig%a)
    table(1:ns, 1) = sig%a
    table(1:ns, 2) = sig%curvature
    dt = sig%dt
  end if
  ierr = err%code; msg = err%message
end subroutine gd_read_signal
