!> The model's parameters, derived once from a configuration: validation of every
!! field, Hertz constants and damping, the time step, the run's length, sampling,
!! memory and wall time; and the derived quantities reported to the user.
module gd_params
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, GD_UNSTABLE
  use gd_config, only: config_t, real_str, int_str, bytes_text, duration_text
  use gd_system, only: available_memory
  use gd_state, only: layout_t, make_layout, n_walls
  use gd_signal, only: signal_t, load_signal
  use gd_normal, only: effective_modulus
  use gd_damping, only: DAMPING_LINEAR, DAMPING_TSUJI, damping_memo_t
  use gd_tangential, only: FRICTION_SGN, FRICTION_REGULARIZED, FRICTION_HISTORY, &
    FRICTION_LINEAR_HISTORY, has_history, TANGENTIAL_MASS_CYLINDER, TANGENTIAL_MASS_SPHERE
  use gd_contact, only: contact_t, make_contact, contact_time, dashpot_time
  use gd_geometry, only: reduced, wall_reduced
  use gd_particles, only: particles_t, particle_set, draw_radii, granule_mass, total_mass, &
    SHAPE_CYLINDER, SHAPE_SPHERE, RADII_MONO, RADII_UNIFORM, RADII_LOGNORMAL
  use gd_walls, only: walls_t, box_walls, box_walls_3d, bore_walls, WALL_BORE, n_wall_slots_3d
  implicit none
  private
  public :: model_t, build_model, state_size, model_info, plan_text, hex_odd_count
  public :: info_names, info_units, n_info, n_series, n_energy
  public :: DRIVE_BASE, DRIVE_CONTAINER, LAYOUT_GRID, LAYOUT_HEX, LAYOUT_RANDOM
  public :: INTEGRATOR_RK4, INTEGRATOR_VERLET, CONTAINER_BOX, CONTAINER_BORE, layer_sites

  !> What moves by prescription: the base under the primary (paper Eq. 1), or the
  !! container itself (the damper on its own, docs/model.md, Sect. 9)
  integer, parameter :: DRIVE_BASE = 1, DRIVE_CONTAINER = 2
  !> The time stepper: classical RK4 (the paper, gd_rk4) or velocity Verlet (LAMMPS's
  !! fix nve with nve/sphere disc, gd_verlet)
  integer, parameter :: INTEGRATOR_RK4 = 1, INTEGRATOR_VERLET = 2
  !> The starting bed (gd_grid): the paper's square grid, a hexagonal packing, or
  !! granules placed at random (no overlap) with a seed
  integer, parameter :: LAYOUT_GRID = 1, LAYOUT_HEX = 2, LAYOUT_RANDOM = 3
  !> packing fraction of the box a 'random' layout fills [-] (cylinders, spheres)
  real(wp), parameter :: random_fill = 0.35_wp, random_fill_3d = 0.25_wp
  !> The container of spheres: a box, or a bore (a vertical cylindrical hole)
  integer, parameter :: CONTAINER_BOX = 1, CONTAINER_BORE = 2

  integer, parameter :: n_series = 11   !! columns of a sample (gd_sample names them)
  integer, parameter :: n_energy = 14   !! energy entries of a sample
  integer, parameter :: n_info = 38
  !> Automatic time step: the Hertz contact time over this many steps, the coarsest RK4 step
  !! whose xi, m_eq and E_d agree with the finest step's and whose energy ledger closes to
  !! 1e-3 on the 2, 4 and 6 kg default cases (benchmarks/bench_timestep.py)
  real(wp), parameter :: steps_per_contact = 11.0_wp
  !> Automatic velocity-Verlet step: the Hertz contact time over this many steps.  At
  !! t_c/11 a Verlet ledger closes only to 1.6e-3 - 4.1e-3 on the 1-7 kg default cases; at
  !! t_c/22 to 3.8e-4 - 1.0e-3, with xi and m_eq within two errors of RK4's at its own
  !! default step (benchmarks/bench_sweep.py --set run.integrator=verlet)
  real(wp), parameter :: verlet_steps_per_contact = 22.0_wp
  !> The stable step: the Hertz contact time over this many steps, by integrator.  Beds
  !! run stable up to t_c/1.5 under RK4 and t_c/2.5 under Verlet and blow up at coarser
  !! steps (the 2, 4 and 6 kg default cases, benchmarks/bench_timestep.py); the limit keeps
  !! stable_margin below it.
  real(wp), parameter :: rk4_measured_steps_per_contact = 1.5_wp
  real(wp), parameter :: verlet_measured_steps_per_contact = 2.5_wp
  real(wp), parameter :: stable_margin = 2.0_wp
  !> Automatic time step: the dashpot's relaxation time m_eff/c_eff over this many steps.
  !! RK4 books the dashpot's power at its stages; once c dt/m_eff is near 1 (the stable
  !! limit is 2) that quadrature departs from the kinetic energy the step removes, and
  !! the ledger over-counts dissipation (by 8 % at c dt/m_eff = 1).  At 1/10 the
  !! ledger closes to a few 1e-4 for any c (tests/test_ledger_closure.py).
  real(wp), parameter :: steps_per_dashpot = 10.0_wp
  real(wp), parameter :: max_granules = 1.0e8_wp   !! the state vector's index must fit an integer
  real(wp), parameter :: max_steps = 1.0e15_wp     !! step counter of a run
  real(wp), parameter :: cost_per_contact = 8.5e-9_wp   !! wall time of one contact evaluation [s]
  real(wp), parameter :: cost_per_step = 1.0e-6_wp      !! wall time of a step beyond its contacts [s]
  !> Automatic granule snapshots (output.granule_every < 0): about this many a cycle
  real(wp), parameter :: snapshots_per_cycle = 8.0_wp
  !> The result file (gd_hdf5): the series 8 B a value; a granule snapshot of at least
  !! compressed_snapshot_bytes deflated, one a chunk, to about compressed_fraction of its
  !! size plus chunk_overhead [B] (index entry, checksum), else 8 B a value; and a fixed
  !! part (attributes, /info, the object headers) of about file_overhead [B]
  real(wp), parameter :: compressed_snapshot_bytes = 1024.0_wp
  real(wp), parameter :: compressed_fraction = 0.9_wp, chunk_overhead = 50.0_wp
  real(wp), parameter :: file_overhead = 1.0e5_wp

  !> c_* is [N s/m] for damping_law 'linear' and [N s/m^1.25] for 'hertz'.
  character(len=*), parameter :: info_units = '- - - kg kg*m^2 kg N/m^1.5 N/m^1.5 '// &
    'N*s/m^p N*s/m^p - - s s s rad/s Hz s - - - - m/s m N/m N/m - - - B s m N*s/m N*s/m B '// &
    '- m m'
  character(len=*), parameter :: info_names = 'number columns rows particle_mass '// &
    'particle_inertia total_mass k_wall k_granule c_wall c_granule alpha_wall alpha_granule '// &
    'contact_time dt dt_stable omega frequency ramp_time nsteps output_every nsamples '// &
    'pair_capacity impact_velocity lid_height kt_wall kt_granule state_size '// &
    'granule_every granule_samples memory_estimate wall_time_estimate rest_position '// &
    'ct_wall ct_granule file_size_estimate dimension radius_min radius_max'

  !> Everything the equations of motion need, derived once from a `config_t`.
  type :: model_t
    real(wp) :: M, K, C                 !! primary mass [kg], spring [N/m], damper [N s/m]
    real(wp) :: width                   !! container inner width [m] (a bore: its diameter)
    real(wp) :: depth = 0.0_wp          !! box extent along z (spheres) [m]
    integer :: container = CONTAINER_BOX
    real(wp) :: lid = 0.0_wp            !! lid height [m] (only when has_lid)
    logical :: has_lid = .false.
    integer :: n = 0, q = 1, rows = 0   !! granules, columns, rows (spheres: layers)
    real(wp) :: mass_total = 0.0_wp     !! the granules' total mass [kg]
    integer :: layout = LAYOUT_GRID, seed = 1
    real(wp) :: bed_height = 0.0_wp     !! height of the starting bed [m]
    type(particles_t) :: p              !! the granules: radius, mass, inertia
    real(wp) :: g                       !! gravity [m/s^2]
    type(walls_t) :: walls              !! the container's walls
    type(contact_t) :: wall, gran       !! the contact laws granule-wall and granule-granule
    logical :: general = .false.        !! topology: all pairs (Verlet list) or lattice
    integer :: cap = 1                  !! capacity of the pair list
    type(layout_t) :: s                 !! where each part of the state vector is
    real(wp) :: skin = 0.0_wp           !! Verlet skin [m]
    integer :: drive = DRIVE_BASE       !! DRIVE_BASE or DRIVE_CONTAINER
    integer :: integrator = INTEGRATOR_RK4   !! INTEGRATOR_RK4 or INTEGRATOR_VERLET
    logical :: vertical = .false.       !! the primary (container) moves along y, not x
    real(wp) :: x_rest = 0.0_wp         !! container's rest position along its axis [m]
    real(wp) :: a_drive, omega, t_ramp  !! driven part's acceleration [m/s^2], [rad/s], [s]
    !> A measured acceleration of the driven part replaces the sine: the model then works
    !! in the driven part's frame (its acceleration a body force, docs/model.md, Sect. 9)
    logical :: measured = .false.
    type(signal_t) :: signal
    real(wp) :: dt, dt_stable, t_c, v_impact   !! [s], [s], [s], [m/s]
    integer(i8) :: nsteps
    integer :: every, nsamples
    integer :: granule_every = 1        !! granule snapshots every N samples (0: none)
    integer :: granule_samples = 0      !! snapshots kept over the run
    real(wp) :: settle_time
    real(wp) :: memory = 0.0_wp         !! memory the run needs [B]
    real(wp) :: file_size = 0.0_wp      !! size of the run's result file [B]
    real(wp) :: wall_estimate = 0.0_wp  !! estimated wall time on one core [s]
  end type model_t

contains

  !> Length of the state vector y (gd_state).
  pure integer function state_size(m)
    type(model_t), intent(in) :: m
    state_size = m%s%size
  end function state_size

  ! ================================================================ setup

  !> Validate a configuration and derive the model (Hertz constants, damping, dt, lattice);
  !! `memo`: the dampings of restitution coefficients found before (a caller's, gd_damping);
  !! `signal`: the case's measured signal already read (the Python API reads it once per
  !! run), which the model then owns; absent, build_model reads `cfg%signal_file` itself.
  subroutine build_model(cfg, m, err, memo, signal)
    type(config_t), intent(in) :: cfg
    type(model_t), intent(out) :: m
    type(error_t), intent(inout) :: err
    type(damping_memo_t), intent(inout), optional :: memo
    type(signal_t), intent(in), optional :: signal
    real(wp) :: e_w, e_g, t_c_w, t_c_g, period, t_total, xi0, lam, dt_near
    real(wp) :: stable_divisor   !! t_c over the coarsest step at which the integrator's beds run stable
    real(wp) :: n_real, samples_real, snapshots_real, ny_real, snapshot_bytes
    real(wp) :: r, m_p, i_p             !! a granule's radius [m], mass [kg], inertia [kg m^2]
    real(wp) :: r_ref, m_ref            !! the smallest granule's radius [m] and mass [kg]
    real(wp) :: divisor                 !! m_eff over the tangential spring-mass [-]
    real(wp), allocatable :: radii(:)   !! [m]
    integer :: damping_model, friction_model, shape, distribution
    call positive('primary.mass', cfg%mass, 'kg')
    call positive('primary.stiffness', cfg%stiffness, 'N/m')
    call nonneg('primary.damping', cfg%damping, 'N s/m')
    call positive('container.width', cfg%width, 'm')
    call positive('container.youngs_modulus', cfg%wall_youngs_modulus, 'Pa')
    call poisson('container.poisson_ratio', cfg%wall_poisson_ratio)
    call positive('granules.radius', cfg%radius, 'm')
    call positive('granules.length', cfg%length, 'm')
    call positive('granules.density', cfg%density, 'kg/m^3')
    call positive('granules.youngs_modulus', cfg%youngs_modulus, 'Pa')
    call poisson('granules.poisson_ratio', cfg%poisson_ratio)
    if (cfg%columns < 1) call bad('granules.columns = '//int_str(cfg%columns)// &
      ' is not allowed: it must be an integer >= 1')
    if (cfg%number < 0) call nonneg('granules.total_mass', cfg%total_mass, 'kg')
    call nonneg('contact.k_wall', cfg%k_wall, 'N/m^1.5 (0: Hertz from the materials)')
    call nonneg('contact.k_granule', cfg%k_granule, 'N/m^1.5 (0: Hertz from the materials)')
    call restitution('contact.restitution_wall', cfg%restitution_wall)
    call restitution('contact.restitution_granule', cfg%restitution_granule)
    call nonneg('contact.mu_wall', cfg%mu_wall, '-')
    call nonneg('contact.mu_granule', cfg%mu_granule, '-')
    call positive('contact.reference_velocity', cfg%reference_velocity, 'm/s')
    call positive('contact.slip_velocity', cfg%slip_velocity, 'm/s')
    call nonneg('excitation.acceleration', cfg%acceleration, 'm/s^2')
    call nonneg('excitation.frequency', cfg%frequency, 'Hz (0: natural frequency)')
    call nonneg('excitation.ramp_cycles', cfg%ramp_cycles, 'cycles')
    call nonneg('run.dt', cfg%dt, 's (0: automatic)')
    call nonneg('run.duration', cfg%duration, 's (0: use cycles)')
    call nonneg('run.settle_time', cfg%settle_time, 's')
    call nonneg('run.gravity', cfg%gravity, 'm/s^2')
    if (cfg%duration <= 0.0_wp .and. cfg%cycles < 1) call bad('run.cycles = '// &
      int_str(cfg%cycles)//' is not allowed: it must be >= 1 when run.duration is 0')
    if (cfg%output_every < 0) call bad('run.output_every = '//int_str(cfg%output_every)// &
      ' is not allowed: it must be >= 0 (0: automatic)')
    select case (cfg%damping_law)
    case ('linear'); damping_model = DAMPING_LINEAR
    case ('hertz'); damping_model = DAMPING_TSUJI
    case default
      call bad('contact.damping_law = '''//trim(cfg%damping_law)// &
        ''' is not allowed: it must be ''linear'' or ''hertz''')
    end select
    select case (cfg%friction_law)
    case ('sgn'); friction_model = FRICTION_SGN
    case ('regularized'); friction_model = FRICTION_REGULARIZED
    case ('history'); friction_model = FRICTION_HISTORY
    case ('linear_history'); friction_model = FRICTION_LINEAR_HISTORY
    case default
      call bad('contact.friction_law = '''//trim(cfg%friction_law)// &
        ''' is not allowed: it must be ''history'', ''linear_history'' (LAMMPS), ''sgn'''// &
        ' or ''regularized''')
    end select
    select case (cfg%drive)
    case ('base'); m%drive = DRIVE_BASE
    case ('container'); m%drive = DRIVE_CONTAINER
    case default
      call bad('excitation.drive = '''//trim(cfg%drive)//''' is not allowed: it must be'// &
        ' ''base'' (the primary on a moving base) or ''container'' (prescribed container motion)')
    end select
    select case (cfg%direction)
    case ('horizontal'); m%vertical = .false.
    case ('vertical'); m%vertical = .true.
    case default
      call bad('primary.direction = '''//trim(cfg%direction)//''' is not allowed: it must be'// &
        ' ''horizontal'' (the container moves along x) or ''vertical'' (along y)')
    end select
    select case (cfg%topology)
    case ('lattice'); m%general = .false.
    case ('general'); m%general = .true.
    case default
      call bad('run.topology = '''//trim(cfg%topology)// &
        ''' is not allowed: it must be ''general'' (all pairs) or ''lattice'' (grid neighbours)')
    end select
    select case (cfg%integrator)
    case ('rk4'); m%integrator = INTEGRATOR_RK4
    case ('verlet'); m%integrator = INTEGRATOR_VERLET
    case default
      call bad('run.integrator = '''//trim(cfg%integrator)// &
        ''' is not allowed: it must be ''rk4'' (the paper) or ''verlet'' (velocity Verlet, LAMMPS)')
    end select
    call positive('contact.tangential_stiffness_ratio', cfg%tangential_stiffness_ratio, '-')
    call finite('contact.c_wall', cfg%c_wall, 'N s/m (< 0: from restitution_wall)')
    call finite('contact.c_granule', cfg%c_granule, 'N s/m (< 0: from restitution_granule)')
    call finite('container.lid_height', cfg%lid_height, 'm (<= 0: open top)')
    if (cfg%damping_law == 'hertz') then
      if (cfg%c_wall >= 0.0_wp) call bad('contact.c_wall = '//real_str(cfg%c_wall)// &
        ' is not allowed with damping_law = ''hertz'': give restitution_wall instead (c_wall < 0)')
      if (cfg%c_granule >= 0.0_wp) call bad('contact.c_granule = '//real_str(cfg%c_granule)// &
        ' is not allowed with damping_law = ''hertz'': give restitution_granule instead'// &
        ' (c_granule < 0)')
    end if
    if (err%code /= 0) return

    ! granules and layout
    select case (cfg%shape)
    case ('cylinder'); shape = SHAPE_CYLINDER
    case ('sphere'); shape = SHAPE_SPHERE
    case default
      call bad('granules.shape = '''//trim(cfg%shape)//''' is not allowed: it must be'// &
        ' ''cylinder'' (2-D, the paper''s) or ''sphere'' (3-D)')
    end select
    select case (cfg%radius_distribution)
    case ('mono'); distribution = RADII_MONO
    case ('uniform'); distribution = RADII_UNIFORM
    case ('lognormal'); distribution = RADII_LOGNORMAL
    case default
      call bad('granules.radius_distribution = '''//trim(cfg%radius_distribution)// &
        ''' is not allowed: it must be ''mono'', ''uniform'' or ''lognormal''')
    end select
    select case (cfg%container_shape)
    case ('box'); m%container = CONTAINER_BOX
    case ('bore'); m%container = CONTAINER_BORE
    case default
      call bad('container.shape = '''//trim(cfg%container_shape)//''' is not allowed: it'// &
        ' must be ''box'' or ''bore'' (a vertical cylindrical hole, spheres only)')
    end select
    if (err%code /= 0) return
    if (distribution == RADII_UNIFORM .and. .not. (cfg%radius_spread >= 0.0_wp .and. &
        cfg%radius_spread < 1.0_wp)) call bad('granules.radius_spread = '// &
      real_str(cfg%radius_spread)//' is not allowed with radius_distribution = ''uniform'':'// &
      ' it must be in [0, 1) [-]')
    if (distribution == RADII_LOGNORMAL .and. .not. (cfg%radius_spread >= 0.0_wp .and. &
        cfg%radius_spread <= 1.0_wp)) call bad('granules.radius_spread = '// &
      real_str(cfg%radius_spread)//' is not allowed with radius_distribution = ''lognormal'':'// &
      ' it must be in [0, 1] [-]')
    if (distribution == RADII_MONO .and. cfg%radius_spread /= 0.0_wp) call bad( &
      'granules.radius_spread = '//real_str(cfg%radius_spread)//' is not allowed with'// &
      ' radius_distribution = ''mono'': it must be 0 (or choose ''uniform'' or ''lognormal'')')
    call nonneg('container.depth', cfg%depth, 'm (0: equal to width)')
    if (shape == SHAPE_CYLINDER .and. m%container == CONTAINER_BORE) call bad( &
      'container.shape = ''bore'' is not allowed with granules.shape = ''cylinder'': a bore'// &
      ' holds spheres (use granules.shape = ''sphere'', or container.shape = ''box'')')
    if (shape == SHAPE_CYLINDER .and. cfg%depth /= 0.0_wp) call bad('container.depth = '// &
      real_str(cfg%depth)//' m is not allowed with granules.shape = ''cylinder'': cylinders'// &
      ' move in the plane (their length is granules.length); use 0')
    if (shape == SHAPE_SPHERE .and. cfg%topology == 'lattice') call bad('run.topology ='// &
      ' ''lattice'' is not allowed with granules.shape = ''sphere'': use ''general''')
    if (distribution /= RADII_MONO .and. cfg%topology == 'lattice') call bad('run.topology ='// &
      ' ''lattice'' is not allowed with radius_distribution = '''// &
      trim(cfg%radius_distribution)//''': use ''general''')
    if (err%code /= 0) return
    m%M = cfg%mass; m%K = cfg%stiffness; m%C = cfg%damping
    m%width = cfg%width
    m%depth = merge(cfg%depth, cfg%width, cfg%depth > 0.0_wp)
    if (m%container == CONTAINER_BORE) m%depth = cfg%width
    r = cfg%radius
    m_p = granule_mass(shape, r, cfg%length, cfg%density)
    i_p = merge(0.4_wp, 0.5_wp, shape == SHAPE_SPHERE)*m_p*cfg%radius**2
    m%g = cfg%gravity
    if (cfg%number >= 0) then
      n_real = real(cfg%number, wp)
    else
      n_real = cfg%total_mass/m_p
    end if
    if (.not. (m_p > 0.0_wp .and. i_p > 0.0_wp .and. n_real < max_granules)) then
      call bad('granules: '//trim(granule_count_text())//', more than the '// &
        real_str(max_granules)//' granules a case can hold (their state alone needs '// &
        trim(bytes_text(8.0_wp*8.0_wp*(6.0_wp + n_walls)*n_real))//' of memory; this machine has '// &
        trim(bytes_text(available_memory()))//' available); lower granules.total_mass'// &
        ' or granules.number, or raise granules.radius')
      return
    end if
    call draw_radii(distribution, r, cfg%radius_spread, cfg%seed, cfg%number, cfg%total_mass, &
                    shape, cfg%length, cfg%density, int(max_granules), radii)
    m%p = particle_set(shape, radii, cfg%length, cfg%density)
    m%n = m%p%n
    m%mass_total = total_mass(m%p)
    if (m%n > 0) r = m%p%r_max          ! the starting bed's pitch: the largest granule's
    m%q = cfg%columns
    m%seed = cfg%seed
    select case (cfg%layout)
    case ('grid'); m%layout = LAYOUT_GRID
    case ('hex'); m%layout = LAYOUT_HEX
    case ('random'); m%layout = LAYOUT_RANDOM
    case default
      call bad('granules.layout = '''//trim(cfg%layout)//''' is not allowed: it must be'// &
        ' ''grid'' (the paper''s), ''hex'' or ''random'' (with granules.seed)')
    end select
    if (m%n > 0 .and. shape == SHAPE_CYLINDER .and. cfg%width < 2.0_wp*r*min(m%q, m%n)) call bad( &
      'container.width = '//real_str(cfg%width)//' m is not allowed: '// &
      int_str(min(m%q, m%n))//' columns of radius '//real_str(r)// &
      ' m need width >= 2*radius*columns = '//real_str(2.0_wp*r*min(m%q, m%n))//' m')
    if (m%n > 0 .and. shape == SHAPE_SPHERE .and. min(m%width, m%depth) < 2.0_wp*r) call bad( &
      'container.width = '//real_str(m%width)//' m and depth = '//real_str(m%depth)// &
      ' m are not allowed: a sphere of radius '//real_str(r)//' m needs both >= '// &
      real_str(2.0_wp*r)//' m')
    if (err%code /= 0) return
    if (shape == SHAPE_SPHERE) then
      call sphere_bed_extent()
      if (err%code /= 0) return
    else
      select case (m%layout)
      case (LAYOUT_HEX)                    ! rows of q and (offset by r) q or q - 1
        m%rows = hex_rows(m%n, m%q, hex_odd_count(m%q, cfg%width, r))
        m%bed_height = 2.0_wp*r + max(m%rows - 1, 0)*sqrt(3.0_wp)*r
      case (LAYOUT_RANDOM)                 ! a box of the width filled to random_fill
        if (m%p%uniform) then
          m%bed_height = max(2.0_wp*r, m%n*pi*r**2/(random_fill*cfg%width))
        else                               ! by the granules' own areas
          m%bed_height = max(2.0_wp*r, sum(pi*m%p%radius**2)/(random_fill*cfg%width))
        end if
        m%rows = max(1, ceiling(m%bed_height/(2.0_wp*r)))
      case default
        m%rows = (m%n + m%q - 1)/m%q
        m%bed_height = 2.0_wp*r*m%rows
      end select
    end if
    m%has_lid = cfg%lid_height > 0.0_wp
    if (m%has_lid) then
      m%lid = cfg%lid_height
      if (m%n > 0 .and. m%lid < m%bed_height) call bad('container.lid_height = '// &
        real_str(m%lid)//' m is not allowed: the starting bed ('//trim(cfg%layout)//', '// &
        int_str(m%rows)//' rows) is '//real_str(m%bed_height)// &
        ' m high; use lid_height >= that (or <= 0 for an open top)')
    end if
    if (cfg%topology == 'lattice' .and. m%layout /= LAYOUT_GRID) call bad( &
      'granules.layout = '''//trim(cfg%layout)//''' is not allowed with run.topology ='// &
      ' ''lattice'' (grid neighbours): use layout = ''grid'' or topology = ''general''')
    if (err%code /= 0) return

    ! pair list: lattice = the grid neighbours for good; general = a Verlet list
    ! (cut-off 2 r_max + skin) rebuilt as the granules move, with room for 3 pairs a
    ! cylinder and 8 a sphere (beds of unequal granules: below)
    m%skin = 0.4_wp*r
    if (m%general .and. .not. m%p%uniform) then
      ! unequal granules: the pairs within the cut-off c = 2 r_max + skin of a granule in
      ! a dense bed, about half of c^3/<r^3> 0.74 (spheres) or c^2/<r^2> 0.91 (cylinders),
      ! with room for half as many again
      if (shape == SHAPE_SPHERE) then
        m%cap = max(16, 8*m%n, ceiling(1.5_wp*0.5_wp*0.74_wp*(2.0_wp*r + m%skin)**3/ &
          (sum(m%p%radius**3)/m%n)*m%n))
      else
        m%cap = max(8, 4*m%n, ceiling(1.5_wp*0.5_wp*0.91_wp*(2.0_wp*r + m%skin)**2/ &
          (sum(m%p%radius**2)/m%n)*m%n))
      end if
    else if (m%general .and. shape == SHAPE_SPHERE) then
      m%cap = max(16, 8*m%n)
    else if (m%general) then
      m%cap = max(8, 3*m%n)
    else
      m%cap = max(1, 2*m%n)
    end if
    ! a bore's walls (floor, lid, curved wall) take three history slots a sphere, a box six
    m%s = make_layout(m%n, m%cap, kick=m%integrator == INTEGRATOR_VERLET, dim=m%p%dim, &
                      wall_slots=merge(WALL_BORE, n_wall_slots_3d, m%container == CONTAINER_BORE))

    ! contacts (docs/model.md, Sects. 2 and 3), made for the smallest granule (whose
    ! contacts are the fastest and set the step; those of larger ones follow per pair,
    ! gd_contact's law_for)
    r_ref = r; m_ref = m_p
    if (m%n > 0) then
      r_ref = m%p%r_min
      m_ref = granule_mass(shape, r_ref, cfg%length, cfg%density)
    end if
    divisor = merge(TANGENTIAL_MASS_SPHERE, TANGENTIAL_MASS_CYLINDER, shape == SHAPE_SPHERE)
    e_w = effective_modulus(cfg%youngs_modulus, cfg%poisson_ratio, cfg%wall_youngs_modulus, &
      cfg%wall_poisson_ratio)
    e_g = effective_modulus(cfg%youngs_modulus, cfg%poisson_ratio, cfg%youngs_modulus, &
      cfg%poisson_ratio)
    call make_contact(damping_model, friction_model, cfg%no_tension, cfg%k_wall, e_w, &
      wall_reduced(r_ref), wall_reduced(m_ref), cfg%c_wall, cfg%restitution_wall, cfg%mu_wall, &
      cfg%slip_velocity, cfg%tangential_stiffness_ratio, cfg%reference_velocity, m%wall, memo, &
      divisor)
    call make_contact(damping_model, friction_model, cfg%no_tension, cfg%k_granule, e_g, &
      reduced(r_ref, r_ref), reduced(m_ref, m_ref), cfg%c_granule, cfg%restitution_granule, &
      cfg%mu_granule, cfg%slip_velocity, cfg%tangential_stiffness_ratio, cfg%reference_velocity, &
      m%gran, memo, divisor)
    if (shape == SHAPE_CYLINDER) then
      m%walls = box_walls(m%width, m%has_lid, m%lid)
    else if (m%container == CONTAINER_BORE) then
      m%walls = bore_walls(m%width, m%has_lid, m%lid)
    else
      m%walls = box_walls_3d(m%width, m%depth, m%has_lid, m%lid)
    end if

    ! excitation
    if (cfg%frequency > 0.0_wp) then
      m%omega = 2.0_wp*pi*cfg%frequency
    else
      m%omega = sqrt(m%K/(m%M + m%mass_total))
    end if
    period = 2.0_wp*pi/m%omega
    m%a_drive = cfg%acceleration
    m%t_ramp = cfg%ramp_cycles*period
    m%measured = len_trim(cfg%signal_file) > 0
    if (m%measured) then
      if (present(signal)) then
        m%signal = signal
      else
        call load_signal(trim(cfg%signal_file), m%signal, err)
        if (err%code /= 0) return
      end if
      m%a_drive = maxval(abs(m%signal%a))     ! the amplitude, for the impact speed below
      m%t_ramp = 0.0_wp                       ! the signal is the whole excitation
    end if
    ! a vertical primary rests at its static deflection under its own and the granules' weight
    if (m%vertical .and. m%drive == DRIVE_BASE) m%x_rest = -(m%M + m%mass_total)*m%g/m%K

    ! time step: Hertz contact time at the largest expected impact speed (docs/model.md, Sect. 5)
    xi0 = m%C/(2.0_wp*sqrt(m%K*(m%M + m%mass_total)))
    if (m%drive == DRIVE_CONTAINER) then   ! granules meet walls moving at up to a/w
      m%v_impact = max(cfg%reference_velocity, 2.0_wp*m%a_drive/m%omega)
    else                                   ! resonant amplification of the base motion
      m%v_impact = max(cfg%reference_velocity, m%a_drive/m%omega* &
        min(1.0_wp/max(2.0_wp*xi0, 1.0e-300_wp), 100.0_wp))
    end if
    t_c_w = contact_time(m%wall, m%v_impact)
    t_c_g = contact_time(m%gran, m%v_impact)
    m%t_c = min(t_c_w, t_c_g)
    ! limits with their own margin: the contacts (measured), the tangential springs
    ! (0.5/w, where RK4 is stable to 2.8/w)
    m%dt_stable = huge(1.0_wp)
    stable_divisor = merge(verlet_measured_steps_per_contact, rk4_measured_steps_per_contact, &
                     m%integrator == INTEGRATOR_VERLET)
    if (m%n > 0) m%dt_stable = m%t_c/(stable_divisor*stable_margin)
    if (has_history(m%wall%tangential) .and. m%n > 0) then  ! tangential springs
      m%dt_stable = min(m%dt_stable, 0.5_wp/sqrt(max( &
        m%wall%tangential%kt*m%wall%tangential%mass_divisor/m%wall%m_eff, &
        m%gran%tangential%kt*m%gran%tangential%mass_divisor/m%gran%m_eff)))
    end if
    ! limits near RK4's own bound: the automatic step keeps to half of them
    dt_near = huge(1.0_wp)
    if (m%wall%damping%model == DAMPING_LINEAR .and. m%n > 0) then
      if (m%wall%damping%c > 0.0_wp) dt_near = min(dt_near, 2.0_wp*m%wall%m_eff/m%wall%damping%c)
      if (m%gran%damping%c > 0.0_wp) dt_near = min(dt_near, 2.0_wp*m%gran%m_eff/m%gran%damping%c)
    end if
    dt_near = min(dt_near, period/20.0_wp)                     ! excitation
    if (m%drive == DRIVE_BASE) dt_near = min(dt_near, 2.5_wp/sqrt(m%K/m%M))   ! primary
    if (m%wall%tangential%model == FRICTION_REGULARIZED .and. m%n > 0) then
      ! tanh friction is a viscous law of slope mu*F_n/v_slip near stick; a granule pair
      ! under the weight of the rows above relaxes its slip at rate
      ! lambda = mu*F_n/v_slip*(1/m + r^2/I)*2 = 6 mu rows g/v_slip; RK4 needs lambda*dt < 2.78
      lam = 6.0_wp*max(m%wall%tangential%mu, m%gran%tangential%mu)*m%rows*max(m%g, 1.0_wp)/cfg%slip_velocity
      if (lam > 0.0_wp) dt_near = min(dt_near, 2.5_wp/lam)
    end if
    m%dt_stable = min(m%dt_stable, dt_near)
    if (cfg%dt > 0.0_wp) then
      m%dt = cfg%dt
      if (m%dt > m%dt_stable .and. .not. cfg%allow_unstable_dt) then
        call set_error(err, GD_UNSTABLE, 'run.dt = '//real_str(cfg%dt)// &
          ' s is not allowed: it is above the stable step '//real_str(m%dt_stable)// &
          ' s (the Hertz contact time '//real_str(m%t_c)//' s / '// &
          real_str(stable_divisor*stable_margin)//': beds run stable to t_c/'// &
          real_str(stable_divisor)//' under '//trim(cfg%integrator)//', kept with a margin of '// &
          real_str(stable_margin)//'; or the damping and'// &
          ' friction relaxation limits); use run.dt <= '// &
          real_str(m%dt_stable)//' or 0 for automatic')
        return
      end if
    else if (m%n > 0) then
      m%dt = min(m%t_c/merge(verlet_steps_per_contact, steps_per_contact, &
                             m%integrator == INTEGRATOR_VERLET), &
        m%dt_stable, 0.5_wp*dt_near, period/2000.0_wp, &
        dashpot_time(m%wall, m%v_impact)/steps_per_dashpot, &
        dashpot_time(m%gran, m%v_impact)/steps_per_dashpot)
    else
      m%dt = min(period/2000.0_wp, 0.5_wp*dt_near)
    end if
    if (cfg%duration > 0.0_wp) then
      t_total = cfg%duration
    else
      t_total = cfg%cycles*period
    end if
    ! the run ends at its configured duration (the last sample interval may be shorter);
    ! the automatic sampling is about 100 samples per cycle, or per run if that is shorter
    if (.not. (t_total/m%dt < max_steps)) then
      call bad('run: '//real_str(t_total)//' s in steps of '//real_str(m%dt)//' s is '// &
        real_str(t_total/m%dt)//' steps, more than '//real_str(max_steps)// &
        '; lower run.cycles or run.duration, or raise run.dt')
      return
    end if
    ! whole steps up to the end, not one short of it: a run of 6 cycles holds 6 whole
    ! cycles (the tolerance only absorbs the rounding of t_total/dt itself)
    m%nsteps = max(1_i8, ceiling(t_total/m%dt*(1.0_wp - 8.0_wp*epsilon(1.0_wp)), i8))
    if (m%measured) then
      if (t_total > m%signal%span*(1.0_wp + 1.0e-9_wp)) then
        call bad('excitation.signal_file '''//trim(cfg%signal_file)//''' holds '// &
          real_str(m%signal%span)//' s of signal, the run needs '//real_str(t_total)// &
          ' s (run.cycles at the excitation frequency, or run.duration); shorten the run'// &
          ' or give a longer signal')
        return
      end if
      ! a signal exactly as long as the run: end at its last sample (within one step)
      m%nsteps = max(1_i8, min(m%nsteps, &
        floor(m%signal%span/m%dt*(1.0_wp + 8.0_wp*epsilon(1.0_wp)), i8)))
    end if
    if (cfg%output_every > 0) then
      m%every = cfg%output_every
    else
      m%every = int(max(1.0_wp, min(real(huge(1), wp), &
        real(nint(min(period, t_total)/m%dt/100.0_wp, i8), wp))))
    end if
    samples_real = real((m%nsteps + m%every - 1)/m%every, wp) + 1.0_wp
    m%granule_every = cfg%granule_every
    if (samples_real > real(huge(1), wp)) then
      if (cfg%duration > 0.0_wp) then
        call bad('run.duration = '//real_str(cfg%duration)//' s is not allowed: it makes '// &
          real_str(samples_real)//' samples, more than '//int_str(huge(1))//' (the most a'// &
          ' run records); lower run.duration or raise run.output_every')
      else
        call bad('run.cycles = '//int_str(cfg%cycles)//' is not allowed: it makes '// &
          real_str(samples_real)//' samples, more than '//int_str(huge(1))//' (the most a'// &
          ' run records); lower run.cycles or raise run.output_every')
      end if
      return
    end if
    if (m%granule_every < 0) m%granule_every = int(max(1.0_wp, min(real(huge(1), wp), &
      real(nint(min(period, t_total)/(m%every*m%dt)/snapshots_per_cycle, i8), wp))))
    if (m%granule_every > 0) then
      snapshots_real = real(ceiling(samples_real/m%granule_every, i8), wp)
    else
      snapshots_real = 0.0_wp
    end if
    m%settle_time = cfg%settle_time
    ! memory of a run streamed to its file (granudamp-solve, granudamp run): state, RK4
    ! stages and scratch, pair list; the series (Python keeps them, twice while it hands
    ! them over) and one block of granule snapshots, at most 16 MB (twice)  [B]
    ny_real = real(state_size(m), wp)
    m%memory = 8.0_wp*(8.0_wp*ny_real + 2.0_wp*m%cap + 2.0_wp*samples_real*(n_series + n_energy)) + &
      2.0_wp*min(8.0_wp*m%s%columns*m%n*snapshots_real, 16.0_wp*2**20)
    if (samples_real > real(huge(1), wp) .or. m%memory > available_memory()) then
      call bad('this case needs about '//trim(bytes_text(m%memory))//' of memory ('// &
        int_str(m%n)//' granules, '//real_str(samples_real)//' samples, '// &
        real_str(snapshots_real)//' granule snapshots) and this machine has '// &
        trim(bytes_text(available_memory()))//' available; lower granules.total_mass or'// &
        ' granules.number, or run.cycles or run.duration, or raise run.output_every or'// &
        ' output.granule_every')
      return
    end if
    m%nsamples = int(samples_real)
    m%granule_samples = int(snapshots_real)
    ! the result file: the series and energy columns, the granule snapshots (6 arrays in
    ! 2-D, 9 in 3-D),
    ! the two state slots, the fixed part  [B]
    snapshot_bytes = 8.0_wp*m%n
    if (snapshot_bytes >= compressed_snapshot_bytes) snapshot_bytes = &
      compressed_fraction*snapshot_bytes + chunk_overhead
    m%file_size = file_overhead + 8.0_wp*samples_real*(n_series + n_energy) + &
      m%s%columns*snapshots_real*snapshot_bytes + 16.0_wp*ny_real + 16.0_wp*m%cap
    ! wall time: a step's own cost and its contact evaluations (pairs ~ 1.8n, walls 3n, 4
    ! stages a RK4 step; a Verlet step, one evaluation and its power pass, costs about
    ! 1.4 of them; benchmarks/bench_kernel.py); the pair list's rebuilds (O(n), when a
    ! granule has moved half the skin) are rare and cost about one evaluation  [s]
    m%wall_estimate = (real(m%nsteps, wp) + m%settle_time/m%dt)*(cost_per_step + &
      merge(1.4_wp, 4.0_wp, m%integrator == INTEGRATOR_VERLET)*merge(14.0_wp, 4.5_wp, m%p%dim == 3)* &
      m%n*cost_per_contact)

  contains

    subroutine bad(message)
      character(len=*), intent(in) :: message
      call set_error(err, GD_BAD_INPUT, message)
    end subroutine bad
    !> Spheres: the starting bed's layers (rows) and height [m] (docs/model.md, Sect. 12).
    subroutine sphere_bed_extent()
      integer :: even, odd, left
      real(wp), allocatable :: xs(:), zs(:)
      real(wp) :: area
      if (m%layout == LAYOUT_RANDOM) then
        ! the centres reach a floor area less one radius at every wall, and a height of
        ! the bed's less 2r: that space filled to random_fill_3d by the spheres' volume
        area = (m%width - 2.0_wp*r)*(m%depth - 2.0_wp*r)
        if (m%container == CONTAINER_BORE) area = pi*(0.5_wp*m%width - r)**2
        area = max(area, (2.0_wp*r)**2)
        m%bed_height = 2.0_wp*r + sum(4.0_wp/3.0_wp*pi*m%p%radius**3)/(random_fill_3d*area)
        m%rows = max(1, ceiling(m%bed_height/(2.0_wp*r)))
        return
      end if
      call layer_sites(m, .false., xs, zs, even)
      call layer_sites(m, m%layout == LAYOUT_HEX, xs, zs, odd)
      if (even < 1 .or. odd < 1) then
        call bad('container.width = '//real_str(m%width)//' m holds no layer of spheres of'// &
          ' radius '//real_str(r)//' m; widen the container')
        return
      end if
      m%rows = 0; left = m%n
      do while (left > 0)
        left = left - merge(even, odd, mod(m%rows, 2) == 0)
        m%rows = m%rows + 1
      end do
      m%bed_height = 2.0_wp*r + max(m%rows - 1, 0)*merge(sqrt(2.0_wp), 2.0_wp, &
        m%layout == LAYOUT_HEX)*r
    end subroutine sphere_bed_extent
    function granule_count_text() result(s)
      character(len=200) :: s
      if (cfg%number >= 0) then
        s = 'number = '//int_str(cfg%number)
      else
        s = 'total_mass = '//real_str(cfg%total_mass)//' kg is '//real_str(n_real)// &
          ' granules of '//real_str(m_p)//' kg'
      end if
    end function granule_count_text
    subroutine positive(field, x, unit)
      character(len=*), intent(in) :: field, unit
      real(wp), intent(in) :: x
      if (.not. (x > 0.0_wp .and. x <= huge(x))) call bad(field//' = '//real_str(x)// &
        ' is not allowed: it must be a finite number > 0 ['//unit//']')
    end subroutine positive
    subroutine nonneg(field, x, unit)
      character(len=*), intent(in) :: field, unit
      real(wp), intent(in) :: x
      if (.not. (x >= 0.0_wp .and. x <= huge(x))) call bad(field//' = '//real_str(x)// &
        ' is not allowed: it must be a finite number >= 0 ['//unit//']')
    end subroutine nonneg
    subroutine finite(field, x, unit)
      character(len=*), intent(in) :: field, unit
      real(wp), intent(in) :: x
      if (.not. abs(x) <= huge(x)) call bad(field//' = '//real_str(x)// &
        ' is not allowed: it must be a finite number ['//unit//']')
    end subroutine finite
    subroutine poisson(field, x)
      character(len=*), intent(in) :: field
      real(wp), intent(in) :: x
      if (.not. (x >= 0.0_wp .and. x < 0.5_wp)) call bad(field//' = '//real_str(x)// &
        ' is not allowed: it must be in [0, 0.5)')
    end subroutine poisson
    subroutine restitution(field, x)
      character(len=*), intent(in) :: field
      real(wp), intent(in) :: x
      if (.not. (x > 0.0_wp .and. x <= 1.0_wp)) call bad(field//' = '//real_str(x)// &
        ' is not allowed: it must be in (0, 1]')
    end subroutine restitution
  end subroutine build_model

  !> The sites (x, z) [m] of one layer of a starting bed of spheres, in the container's
  !! frame (docs/model.md, Sect. 12): a square lattice of pitch 2 r_max, in a box
  !! min(columns, what fits) along x by what fits along z, centred; in a bore the
  !! lattice's sites whose sphere fits inside it.  `shifted` (the odd layers of 'hex'):
  !! the lattice moved by (r, r), with one site fewer along an axis where it does not fit.
  pure subroutine layer_sites(m, shifted, xs, zs, count)
    type(model_t), intent(in) :: m
    logical, intent(in) :: shifted
    real(wp), allocatable, intent(out) :: xs(:), zs(:)
    integer, intent(out) :: count
    real(wp) :: r, shift, x0, z0, xc, zc, reach
    integer :: nx, nz, a, b, span
    r = m%p%r_max
    shift = merge(r, 0.0_wp, shifted)
    count = 0
    if (m%container == CONTAINER_BORE) then
      reach = 0.5_wp*m%width - r          ! the farthest a centre may be from the axis
      span = int(0.5_wp*m%width/(2.0_wp*r)) + 1
      allocate (xs((2*span + 1)**2), zs((2*span + 1)**2))
      do b = -span, span
        do a = -span, span
          xc = shift + 2.0_wp*r*a; zc = shift + 2.0_wp*r*b
          if (xc*xc + zc*zc > reach*reach .or. reach < 0.0_wp) cycle
          count = count + 1
          xs(count) = 0.5_wp*m%width + xc; zs(count) = 0.5_wp*m%width + zc
        end do
      end do
      return
    end if
    call row(m%width, min(max(m%q, 1), int(m%width/(2.0_wp*r))), x0, nx)
    call row(m%depth, int(m%depth/(2.0_wp*r)), z0, nz)
    allocate (xs(max(nx, 0)*max(nz, 0)), zs(max(nx, 0)*max(nz, 0)))
    do b = 1, nz
      do a = 1, nx
        count = count + 1
        xs(count) = x0 + r + 2.0_wp*r*(a - 1)
        zs(count) = z0 + r + 2.0_wp*r*(b - 1)
      end do
    end do
  contains
    !> Along an extent [m] holding `full` sites: where this layer's first site's sphere
    !! starts [m] and how many it has; 'hex' layers are centred together, the odd ones
    !! r further on (2-D's hexagonal rows, hex_odd_count, the same way).
    pure subroutine row(extent, full, start, sites)
      real(wp), intent(in) :: extent
      integer, intent(in) :: full
      real(wp), intent(out) :: start
      integer, intent(out) :: sites
      integer :: odd_sites
      real(wp) :: span
      if (m%layout /= LAYOUT_HEX) then
        sites = full; start = 0.5_wp*(extent - 2.0_wp*r*full)
        return
      end if
      odd_sites = full
      if (extent < 2.0_wp*r*full + r) odd_sites = full - 1
      span = 2.0_wp*r*full + merge(r, 0.0_wp, odd_sites == full)
      start = 0.5_wp*(extent - span) + shift
      sites = merge(odd_sites, full, shifted)
    end subroutine row
  end subroutine layer_sites

  !> Granules in an offset row of a hexagonal packing: q if q of them fit shifted by r.
  pure integer function hex_odd_count(q, width, r) result(k)
    integer, intent(in) :: q
    real(wp), intent(in) :: width, r
    k = q
    if (width < 2.0_wp*r*q + r) k = max(q - 1, 1)
  end function hex_odd_count

  !> Rows of a hexagonal packing of n granules, q in even rows and q_odd in odd ones.
  pure integer function hex_rows(n, q, q_odd) result(rows)
    integer, intent(in) :: n, q, q_odd
    integer :: left
    rows = 0; left = n
    do while (left > 0)
      left = left - merge(q, q_odd, mod(rows, 2) == 0)
      rows = rows + 1
    end do
  end function hex_rows

  !> Derived quantities, in the order of `info_names` (SI units).
  function model_info(m) result(info)
    type(model_t), intent(in) :: m
    real(wp) :: info(n_info)
    info = [real(m%n, wp), real(m%q, wp), real(m%rows, wp), m%p%m_max, m%p%i_max, &
      m%mass_total, m%wall%normal%k, m%gran%normal%k, m%wall%damping%c, m%gran%damping%c, &
      m%wall%damping%alpha, m%gran%damping%alpha, m%t_c, m%dt, &
      m%dt_stable, m%omega, m%omega/(2.0_wp*pi), m%t_ramp, real(m%nsteps, wp), &
      real(m%every, wp), real(m%nsamples, wp), real(m%cap, wp), m%v_impact, &
      merge(m%lid, 0.0_wp, m%has_lid), m%wall%tangential%kt, m%gran%tangential%kt, real(state_size(m), wp), &
      real(m%granule_every, wp), real(m%granule_samples, wp), m%memory, m%wall_estimate, &
      m%x_rest, m%wall%tangential%ct, m%gran%tangential%ct, m%file_size, real(m%p%dim, wp), &
      m%p%r_min, m%p%r_max]
  end function model_info

  !> What a run is about to do, in one line: granules, steps, samples, memory, the size of
  !! its result file, wall time.
  function plan_text(m) result(s)
    type(model_t), intent(in) :: m
    character(len=:), allocatable :: s, scheme
    scheme = 'RK4'
    if (m%integrator == INTEGRATOR_VERLET) scheme = 'Verlet'
    s = int_str(m%n)//' granules, '//real_str(real(m%nsteps, wp))//' '//scheme//' steps of '// &
      real_str(m%dt)//' s ('//real_str(m%nsteps*m%dt)//' s at '// &
      real_str(m%omega/(2.0_wp*pi))//' Hz), '//int_str(m%nsamples)//' samples, '// &
      int_str(m%granule_samples)//' granule snapshots, memory about '//bytes_text(m%memory)// &
      ', result file about '//bytes_text(m%file_size)//'; estimated wall time '// &
      duration_text(m%wall_estimate)//' on one core'
  end function plan_text

end module gd_params
