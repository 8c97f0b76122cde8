!> A case, assembled: its namelist read by the parts that own each field, and the model
!! made of the parts each folder prepares (docs/developer.md).  Nothing here is physics:
!! `read_case` hands each namelist group to the parts that read it, `build_model`
!! prepares the parts in the order they depend on each other and puts them together,
!! and the model's derived quantities (`model_info`) and one-line plan (`plan_text`) are
!! the parts' own, gathered.
module gd_model
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t
  use gd_text, only: real_str, int_str, bytes_text, duration_text, counted
  use gd_machine, only: available_memory
  use gd_namelist, only: namelist_t, echo_t, read_namelist, claim_check, echo_text, &
    repeated_fields
  use gd_fields, only: fields_t, bad, check_nonneg
  use gd_particles, only: particles_input_t, particles_t, particle_fields, particles_namelist, &
    make_particles, particle_info_names, particle_info_units, particle_info, granule_mass, &
    total_mass, SHAPE_SPHERE
  use gd_materials, only: materials_input_t, materials_t, material_fields, &
    granule_material_namelist, wall_material_namelist, make_materials
  use gd_contact, only: contact_input_t, contact_fields, contact_namelist, contact_models, &
    contact_models_of, make_contact, contact_info_names, contact_info_units, contact_info, &
    contact_t, wall_law, torque_entries, restitution_bound
  use gd_damping, only: damping_memo_t
  use gd_tangential, only: TANGENTIAL_MASS_CYLINDER, TANGENTIAL_MASS_SPHERE
  use gd_geometry, only: reduced, wall_reduced
  use gd_container, only: container_input_t, container_fields, container_namelist, &
    make_container
  use gd_walls, only: largest_contact_radius
  use gd_state, only: make_layout
  use gd_primary, only: primary_input_t, primary_fields, primary_namelist, make_primary
  use gd_signal, only: signal_t
  use gd_drive, only: drive_input_t, drive_fields, drive_namelist, make_drive, rest_position, &
    drive_info_names, drive_info_units, drive_info
  use gd_neighbours, only: pair_list_input_t, pair_list_t, pair_list_fields, &
    pair_list_namelist, make_pair_list
  use gd_bed, only: bed_input_t, bed_t, bed_fields, bed_namelist, make_bed, bed_info_names, &
    bed_info_units, bed_info, LAYOUT_GRID
  use gd_dynamics, only: dynamics_t, dynamics_fields, gravity_namelist
  use gd_sample, only: n_series, n_energy
  use gd_step, only: step_input_t, step_t, step_fields, step_namelist, make_step, &
    step_info_names, step_info_units, step_info, INTEGRATOR_VERLET
  use gd_plan, only: plan_input_t, plan_t, plan_fields, run_plan_namelist, output_namelist, &
    make_plan, plan_info_names, plan_info_units, plan_info
  use gd_format, only: estimated_file_size
  implicit none
  private
  public :: case_input_t, model_t, groups, read_case, write_case, case_fields, build_model
  public :: model_info, info_names, info_units, n_info, plan_text

  !> The namelist groups of a case, in order
  character(len=*), parameter :: groups = 'primary container granules contact excitation run output'
  real(wp), parameter :: cost_per_contact = 8.5e-9_wp   !! wall time of one contact evaluation [s]
  real(wp), parameter :: cost_per_step = 1.0e-6_wp      !! wall time of a step beyond its contacts [s]
  character(len=*), parameter :: model_info_names = 'pair_capacity lid_height state_size '// &
    'rest_position memory_estimate wall_time_estimate file_size_estimate wall_slots '// &
    'contact_history kick_size rolling_history twisting_history'
  character(len=*), parameter :: model_info_units = '- m - m B s B - - - - -'
  character(len=*), parameter :: info_names = particle_info_names//' '//bed_info_names//' '// &
    contact_info_names//' '//step_info_names//' '//drive_info_names//' '//plan_info_names// &
    ' '//model_info_names
  character(len=*), parameter :: info_units = particle_info_units//' '//bed_info_units//' '// &
    contact_info_units//' '//step_info_units//' '//drive_info_units//' '//plan_info_units// &
    ' '//model_info_units
  integer, parameter :: n_info = 43

  !> A case as given: each part's fields.
  type :: case_input_t
    type(primary_input_t) :: primary
    type(container_input_t) :: container
    type(materials_input_t) :: materials
    type(particles_input_t) :: particles
    type(bed_input_t) :: bed
    type(contact_input_t) :: contact
    type(drive_input_t) :: drive
    type(step_input_t) :: step
    type(plan_input_t) :: plan
    type(pair_list_input_t) :: pairs
    real(wp) :: gravity = 9.81_wp              !! [m/s^2]
  end type case_input_t

  !> Everything a run needs, derived once from a case.
  type :: model_t
    type(dynamics_t) :: dyn             !! the equations of motion
    type(materials_t) :: materials
    type(bed_t) :: bed                  !! the starting bed
    type(pair_list_t) :: pl             !! the pair list
    type(step_t) :: st                  !! the stepper, its step and the settling
    type(plan_t) :: plan                !! the run's length and what it records
    integer :: lattice_q = 0            !! a lattice's columns (0: a general pair list)
    real(wp) :: memory = 0.0_wp         !! memory the run needs [B]
    real(wp) :: file_size = 0.0_wp      !! size of the run's result file [B]
    real(wp) :: wall_estimate = 0.0_wp  !! estimated wall time on one core [s]
  end type model_t

contains

  !> Every field of a case, group by group, as the parts that own them describe them.
  subroutine case_fields(fl)
    type(fields_t), intent(inout) :: fl
    call primary_fields(fl)
    call container_fields(fl)
    call particle_fields(fl)
    call material_fields(fl)     ! (of &container and of &granules: after their own fields)
    call bed_fields(fl)
    call contact_fields(fl)
    call drive_fields(fl)
    call step_fields(fl)
    call plan_fields(fl)
    call pair_list_fields(fl)
    call dynamics_fields(fl)
  end subroutine case_fields

  !> Read a case from namelist text (lines separated by newline characters): each group
  !! by the parts that own its fields, in the groups' order; absent groups and fields
  !! keep their defaults; an unknown group or name is an error.  `notes`: a line for each
  !! field given more than once in its group, the last value holding (gd_namelist's
  !! `repeated_fields`; '' if none), for the caller to warn of.
  subroutine read_case(text, inp, err, notes)
    character(len=*), intent(in) :: text
    type(case_input_t), intent(out) :: inp
    type(error_t), intent(inout) :: err
    character(len=:), allocatable, intent(out), optional :: notes
    type(namelist_t) :: nml
    if (present(notes)) notes = ''
    call read_namelist(text, groups, nml, err)
    if (err%code /= 0) return
    if (present(notes)) notes = repeated_fields(nml)
    call primary_namelist(inp%primary, err, nml=nml)
    call claim_check(nml, 'primary', err)
    call container_namelist(inp%container, err, nml=nml)
    call wall_material_namelist(inp%materials, err, nml=nml)
    call claim_check(nml, 'container', err)
    call particles_namelist(inp%particles, err, nml=nml)
    call granule_material_namelist(inp%materials, err, nml=nml)
    call bed_namelist(inp%bed, err, nml=nml)
    call claim_check(nml, 'granules', err)
    call contact_namelist(inp%contact, err, nml=nml)
    call claim_check(nml, 'contact', err)
    call drive_namelist(inp%drive, err, nml=nml)
    call claim_check(nml, 'excitation', err)
    call step_namelist(inp%step, err, nml=nml)
    call run_plan_namelist(inp%plan, err, nml=nml)
    call pair_list_namelist(inp%pairs, err, nml=nml)
    call gravity_namelist(inp%gravity, err, nml=nml)
    call claim_check(nml, 'run', err)
    call output_namelist(inp%plan, err, nml=nml)
    call claim_check(nml, 'output', err)
  end subroutine read_case

  !> Every field of the case, with its value, as namelist text.
  subroutine write_case(inp, text)
    type(case_input_t), intent(in) :: inp
    character(len=:), allocatable, intent(out) :: text
    type(case_input_t) :: c
    type(echo_t) :: echo
    type(error_t) :: err
    c = inp
    call primary_namelist(c%primary, err, echo=echo)
    call container_namelist(c%container, err, echo=echo)
    call wall_material_namelist(c%materials, err, echo=echo)
    call particles_namelist(c%particles, err, echo=echo)
    call granule_material_namelist(c%materials, err, echo=echo)
    call bed_namelist(c%bed, err, echo=echo)
    call contact_namelist(c%contact, err, echo=echo)
    call drive_namelist(c%drive, err, echo=echo)
    call step_namelist(c%step, err, echo=echo)
    call run_plan_namelist(c%plan, err, echo=echo)
    call pair_list_namelist(c%pairs, err, echo=echo)
    call gravity_namelist(c%gravity, err, echo=echo)
    call output_namelist(c%plan, err, echo=echo)
    text = echo_text(echo, groups)
  end subroutine write_case

  !> The model of a case: each part made and checked, in the order the parts depend on
  !! each other; `memo`: the dampings of restitution coefficients found before (a
  !! caller's, gd_damping); `signal`: the case's measured signal already read (the Python
  !! API reads it once per run), which the model then owns; absent, the drive reads the
  !! case's signal_file itself.
  subroutine build_model(inp, m, err, memo, signal)
    type(case_input_t), intent(in) :: inp
    type(model_t), intent(out) :: m
    type(error_t), intent(inout) :: err
    type(damping_memo_t), intent(inout), optional :: memo
    type(signal_t), intent(in), optional :: signal
    type(contact_models) :: models
    real(wp) :: r_ref, m_ref, divisor, m_total, samples, snapshots, ny, r_c, e_max
    type(contact_t) :: step_wall     !! the wall contact that sets the step: the stiffest
    character(len=:), allocatable :: what
    integer :: n_roll, n_twist
    associate (dyn => m%dyn, p => m%dyn%p)
      call make_primary(inp%primary, dyn%primary, err)
      call make_materials(inp%materials, m%materials, err)
      call make_particles(inp%particles, p, err)
      models = contact_models_of(inp%contact, err)
      call make_plan(inp%plan, m%plan, err, .true.)
      call make_step(inp%step, m%st, err, .true.)
      call check_nonneg(err, 'run.gravity', inp%gravity, 'm/s^2')
      if (err%code /= 0) return
      call make_container(inp%container, p, dyn%box, err)
      if (err%code /= 0) return
      call make_bed(inp%bed, p, dyn%box, m%bed, err)
      if (err%code /= 0) return
      call make_pair_list(inp%pairs, p, m%bed%layout == LAYOUT_GRID, m%bed%name, m%pl, err)
      if (err%code /= 0) return
      if (.not. m%pl%general) m%lattice_q = m%bed%q
      ! a bore's walls (floor, lid, curved wall) take three history slots a sphere, a box six;
      ! a contact's record holds the springs of the torque laws the case has
      call torque_entries(models, p%dim, n_roll, n_twist)
      dyn%s = make_layout(p%n, m%pl%cap, kick=m%st%integrator == INTEGRATOR_VERLET, dim=p%dim, &
                          wall_slots=dyn%box%wall_slots, rolling=n_roll, twisting=n_twist)
      ! contacts (docs/model.md, Sects. 2 and 3), made for the smallest granule (whose
      ! contacts are the fastest and set the step; those of larger ones follow per pair,
      ! gd_contact's law_for)
      r_ref = p%radius_given
      m_ref = granule_mass(p%shape, p%radius_given, inp%particles%length, inp%particles%density)
      if (p%n > 0) then
        r_ref = p%r_min
        m_ref = granule_mass(p%shape, r_ref, inp%particles%length, inp%particles%density)
      end if
      divisor = merge(TANGENTIAL_MASS_SPHERE, TANGENTIAL_MASS_CYLINDER, p%shape == SHAPE_SPHERE)
      call make_contact(inp%contact, .true., m%materials, wall_reduced(r_ref), &
                        wall_reduced(m_ref), divisor, dyn%wall, err, memo, models, p%dim)
      call make_contact(inp%contact, .false., m%materials, reduced(r_ref, r_ref), &
                        reduced(m_ref, m_ref), divisor, dyn%gran, err, memo, models, p%dim)
      m_total = total_mass(p)
      call make_drive(inp%drive, dyn%primary, m_total, dyn%drive, err, signal)
      if (err%code /= 0) return
      dyn%g = inp%gravity
      dyn%primary%x_rest = rest_position(dyn%primary, dyn%drive, m_total, dyn%g)
      step_wall = dyn%wall            ! a curved wall's contact may be stiffer than a plane's
      r_c = largest_contact_radius(dyn%box%walls, r_ref)
      if (r_c /= wall_reduced(r_ref)) step_wall = wall_law(dyn%wall, r_c)
      ! the step: from the case's impacts (the largest restitution bounds how fast a
      ! granule leaves a wall), its dashpots and friction (docs/model.md, Sect. 5)
      e_max = max(restitution_bound(dyn%wall, inp%contact%damping%restitution_wall), &
                  restitution_bound(dyn%gran, inp%contact%damping%restitution_granule))
      call make_step(inp%step, m%st, err, .false., step_wall, dyn%gran, p%n, m_total, p%m_max, &
                     m%bed%rows, p%shape == SHAPE_SPHERE, e_max, dyn%primary, dyn%drive, dyn%g)
      if (err%code /= 0) return
      call make_plan(inp%plan, m%plan, err, .false., m%st%dt, dyn%drive, inp%drive%signal_file)
      if (err%code /= 0) return
      ! memory of a run streamed to its file (granudamp-solve, granudamp run): state, RK4
      ! stages and scratch, pair list; the series (Python keeps them, twice while it hands
      ! them over) and one block of granule snapshots, at most 16 MB (twice)  [B]
      samples = m%plan%samples_real; snapshots = m%plan%snapshots_real
      ny = real(dyn%s%size, wp)
      m%memory = 8.0_wp*(8.0_wp*ny + 2.0_wp*m%pl%cap + 2.0_wp*samples*(n_series + n_energy)) + &
        2.0_wp*min(8.0_wp*dyn%s%columns*p%n*snapshots, 16.0_wp*2**20)
      if (m%memory > available_memory()) then
        what = counted(p%n, 'granule')//', '//real_str(samples)//' samples, '// &
          real_str(snapshots)//' granule snapshots'
        call bad(err, 'this case needs about '//trim(bytes_text(m%memory))//' of memory ('// &
          what//') and this machine has '//trim(bytes_text(available_memory()))// &
          ' available; lower granules.total_mass or granules.number, or run.cycles or'// &
          ' run.duration, or raise run.output_every or output.granule_every')
        return
      end if
      ! the result file: the series and energy columns, the granule snapshots (6 arrays in
      ! 2-D, 9 in 3-D), the two state slots, the fixed part  [B]
      m%file_size = estimated_file_size(samples, n_series + n_energy, snapshots, p%n, &
                                        dyn%s%columns, ny, m%pl%cap)
      ! wall time: a step's own cost and its contact evaluations (pairs ~ 1.8n, walls 3n, 4
      ! stages a RK4 step; a Verlet step, one evaluation and its power pass, costs about
      ! 1.4 of them; benchmarks/bench_kernel.py); the pair list's rebuilds (O(n), when a
      ! granule has moved half the skin) are rare and cost about one evaluation  [s]
      m%wall_estimate = (real(m%plan%nsteps, wp) + m%st%settle_time/m%st%dt)*(cost_per_step + &
        merge(1.4_wp, 4.0_wp, m%st%integrator == INTEGRATOR_VERLET)* &
        merge(14.0_wp, 4.5_wp, p%dim == 3)*p%n*cost_per_contact)
    end associate
  end subroutine build_model

  !> Derived quantities, in the order of `info_names` (SI units).
  function model_info(m) result(info)
    type(model_t), intent(in) :: m
    real(wp) :: info(n_info)
    associate (dyn => m%dyn)
      info = [particle_info(dyn%p), bed_info(m%bed), contact_info(dyn%wall, dyn%gran), &
        step_info(m%st), drive_info(dyn%drive), plan_info(m%plan), real(m%pl%cap, wp), &
        merge(dyn%box%lid, 0.0_wp, dyn%box%has_lid), real(dyn%s%size, wp), dyn%primary%x_rest, &
        m%memory, m%wall_estimate, m%file_size, real(dyn%s%wall_slots, wp), &
        real(dyn%s%hist, wp), real(dyn%s%n_kick, wp), real(dyn%s%n_roll, wp), &
        real(dyn%s%n_twist, wp)]
    end associate
  end function model_info

  !> What a run is about to do, in one line: granules, steps, samples, memory, the size of
  !! its result file, wall time.
  function plan_text(m) result(s)
    type(model_t), intent(in) :: m
    character(len=:), allocatable :: s, scheme
    scheme = 'RK4'
    if (m%st%integrator == INTEGRATOR_VERLET) scheme = 'Verlet'
    s = counted(m%dyn%p%n, 'granule')//', '//real_str(real(m%plan%nsteps, wp))//' '//scheme// &
      ' steps of '//real_str(m%st%dt)//' s ('//real_str(m%plan%nsteps*m%st%dt)//' s at '// &
      real_str(m%dyn%drive%omega/(2.0_wp*pi))//' Hz), '//counted(m%plan%nsamples, 'sample')// &
      ', '//counted(m%plan%granule_samples, 'granule snapshot')//', memory about '// &
      bytes_text(m%memory)//', result file about '//bytes_text(m%file_size)// &
      '; estimated wall time '//duration_text(m%wall_estimate)//' on one core'
  end function plan_text
end module gd_model
