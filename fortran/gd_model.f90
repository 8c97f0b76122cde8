!> The granular damper model: parameters derived from a configuration,
!! initial layout, equations of motion with the energy ledger, RK4 and sampling.
!!
!! State vector y (length 2 + 6n + 6), SI units:
!!   y(1) = x_m [m], y(2) = xd_m [m/s],
!!   z_h(n) [m], z_v(n) [m], theta(n) [rad], v_h(n) [m/s], v_v(n) [m/s], omega(n) [rad/s],
!!   ledger(6) [J] = work input by the base, dissipation by the primary damper,
!!   normal damping at walls, normal damping between granules, friction at walls,
!!   friction between granules.  The ledger is integrated by the same RK4 stages.
module gd_model
  use gd_kinds, only: wp, i8, pi
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, GD_UNSTABLE, GD_BLOWUP
  use gd_config, only: config_t, real_str, int_str, bytes_text, duration_text
  use gd_system, only: available_memory
  use gd_contact, only: contact_t, normal_force, friction_force, effective_modulus, &
    hertz_stiffness, collision, damping_for_restitution, LAW_LINEAR, LAW_HERTZ, &
    FRICTION_SGN, FRICTION_REGULARIZED, FRICTION_HISTORY, tangential_force, project_history
  implicit none
  private
  public :: model_t, build_model, state_size, initial_state, rk4_step, integrate, settle
  public :: record_sample, rebuild_pairs
  public :: series_names, energy_names, info_names, series_units, energy_units, info_units
  public :: granule_names, granule_units, model_info, plan_text
  public :: n_series, n_energy, n_ledger, n_info

  integer, parameter :: n_ledger = 6
  integer, parameter :: n_series = 8
  integer, parameter :: n_energy = 14
  integer, parameter :: n_info = 31
  !> Automatic time step: the Hertz contact time over this many steps (benchmarks/bench_timestep.py)
  real(wp), parameter :: steps_per_contact = 50.0_wp
  real(wp), parameter :: max_granules = 1.0e8_wp   !! the state vector's index must fit an integer
  real(wp), parameter :: max_steps = 1.0e15_wp     !! step counter of a run
  real(wp), parameter :: cost_per_contact = 8.5e-9_wp   !! wall time of one contact evaluation [s]
  real(wp), parameter :: cost_per_step = 1.0e-6_wp      !! wall time of a step beyond its contacts [s]
  real(wp), parameter :: cost_per_distance = 2.0e-9_wp  !! one pair distance of the search [s]

  !> Names (and order) of the sampled columns; the units are in `series_units`.
  character(len=*), parameter :: series_names = 't x_b xd_b xdd_b x_m xd_m xdd_m F_gx'
  character(len=*), parameter :: energy_names = 'input dissipated stored primary_damper '// &
    'normal_wall normal_granule friction_wall friction_granule kinetic_primary '// &
    'kinetic_translation kinetic_rotation spring gravity contact'
  character(len=*), parameter :: series_units = 's m m/s m/s^2 m m/s m/s^2 N'
  character(len=*), parameter :: energy_units = 'J J J J J J J J J J J J J J'
  character(len=*), parameter :: granule_names = 'z_h z_v theta v_h v_v omega'
  character(len=*), parameter :: granule_units = 'm m rad m/s m/s rad/s'
  !> c_* is [N s/m] for damping_law 'linear' and [N s/m^1.25] for 'hertz'.
  character(len=*), parameter :: info_units = '- - - kg kg*m^2 kg N/m^1.5 N/m^1.5 '// &
    'N*s/m^p N*s/m^p - - s s s rad/s Hz s - - - - m/s m N/m N/m - - - B s'
  character(len=*), parameter :: info_names = 'number columns rows particle_mass '// &
    'particle_inertia total_mass k_wall k_granule c_wall c_granule alpha_wall alpha_granule '// &
    'contact_time dt dt_stable omega frequency ramp_time nsteps output_every nsamples '// &
    'pair_capacity impact_velocity lid_height kt_wall kt_granule state_size '// &
    'granule_every granule_samples memory_estimate wall_time_estimate'

  !> Everything the equations of motion need, derived once from a `config_t`.
  type :: model_t
    real(wp) :: M, K, C                 !! primary mass [kg], spring [N/m], damper [N s/m]
    real(wp) :: width                   !! container inner width [m]
    real(wp) :: lid = 0.0_wp            !! lid height [m] (only when has_lid)
    logical :: has_lid = .false.
    integer :: n = 0, q = 1, rows = 0   !! granules, columns, rows
    real(wp) :: r, m_p, I_p, g          !! [m], [kg], [kg m^2], [m/s^2]
    type(contact_t) :: wall, gran
    logical :: general = .false.        !! topology: all pairs (Verlet list) or lattice
    integer :: cap = 1                  !! capacity of the pair list
    real(wp) :: skin = 0.0_wp           !! Verlet skin [m]
    real(wp) :: a_b, omega, t_ramp      !! [m/s^2], [rad/s], [s]
    real(wp) :: dt, dt_stable, t_c, v_impact   !! [s], [s], [s], [m/s]
    integer(i8) :: nsteps
    integer :: every, nsamples
    integer :: granule_every = 1        !! granule snapshots every N samples (0: none)
    integer :: granule_samples = 0      !! snapshots kept over the run
    real(wp) :: settle_time
    real(wp) :: memory = 0.0_wp         !! memory the run needs [B]
    real(wp) :: wall_estimate = 0.0_wp  !! estimated wall time on one core [s]
  end type model_t

contains

  !> Length of y: primary, granules, ledger, wall slip springs (4 a granule), pair slip springs.
  pure integer function state_size(m)
    type(model_t), intent(in) :: m
    state_size = 2 + 6*m%n + n_ledger + 4*m%n + m%cap
  end function state_size

  ! ================================================================ setup

  !> Validate a configuration and derive the model (Hertz constants, damping, dt, lattice).
  subroutine build_model(cfg, m, err)
    type(config_t), intent(in) :: cfg
    type(model_t), intent(out) :: m
    type(error_t), intent(inout) :: err
    real(wp) :: e_w, e_g, t_c_w, t_c_g, period, t_total, xi0, lam
    real(wp) :: n_real, samples_real, snapshots_real, ny_real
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
    call nonneg('excitation.base_acceleration', cfg%base_acceleration, 'm/s^2')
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
    case ('linear'); m%wall%damping_law = LAW_LINEAR
    case ('hertz'); m%wall%damping_law = LAW_HERTZ
    case default
      call bad('contact.damping_law = '''//trim(cfg%damping_law)// &
        ''' is not allowed: it must be ''linear'' or ''hertz''')
    end select
    select case (cfg%friction_law)
    case ('sgn'); m%wall%friction_law = FRICTION_SGN
    case ('regularized'); m%wall%friction_law = FRICTION_REGULARIZED
    case ('history'); m%wall%friction_law = FRICTION_HISTORY
    case default
      call bad('contact.friction_law = '''//trim(cfg%friction_law)// &
        ''' is not allowed: it must be ''history'', ''sgn'' or ''regularized''')
    end select
    select case (cfg%topology)
    case ('lattice'); m%general = .false.
    case ('general'); m%general = .true.
    case default
      call bad('run.topology = '''//trim(cfg%topology)// &
        ''' is not allowed: it must be ''general'' (all pairs) or ''lattice'' (grid neighbours)')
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
    m%M = cfg%mass; m%K = cfg%stiffness; m%C = cfg%damping
    m%width = cfg%width
    m%r = cfg%radius
    m%m_p = cfg%density*pi*cfg%radius**2*cfg%length
    m%I_p = 0.5_wp*m%m_p*cfg%radius**2
    m%g = cfg%gravity
    if (cfg%number >= 0) then
      n_real = real(cfg%number, wp)
    else
      n_real = cfg%total_mass/m%m_p
    end if
    if (.not. (m%m_p > 0.0_wp .and. m%I_p > 0.0_wp .and. n_real < max_granules)) then
      call bad('granules: '//trim(granule_count_text())//', more than the '// &
        real_str(max_granules)//' granules a case can hold (their state alone needs '// &
        trim(bytes_text(8.0_wp*8.0_wp*16.0_wp*n_real))//' of memory; this machine has '// &
        trim(bytes_text(available_memory()))//' available); lower granules.total_mass'// &
        ' or granules.number, or raise granules.radius')
      return
    end if
    m%n = nint(n_real)
    m%q = cfg%columns
    m%rows = (m%n + m%q - 1)/m%q
    if (m%n > 0 .and. cfg%width < 2.0_wp*cfg%radius*min(m%q, m%n)) call bad( &
      'container.width = '//real_str(cfg%width)//' m is not allowed: '// &
      int_str(min(m%q, m%n))//' columns of radius '//real_str(cfg%radius)// &
      ' m need width >= 2*radius*columns = '//real_str(2.0_wp*cfg%radius*min(m%q, m%n))//' m')
    m%has_lid = cfg%lid_height > 0.0_wp
    if (m%has_lid) then
      m%lid = cfg%lid_height
      if (m%n > 0 .and. m%lid < 2.0_wp*m%r*m%rows) call bad('container.lid_height = '// &
        real_str(m%lid)//' m is not allowed: '//int_str(m%rows)// &
        ' rows need lid_height >= 2*radius*rows = '//real_str(2.0_wp*m%r*m%rows)// &
        ' m (or <= 0 for an open top)')
    end if
    if (err%code /= 0) return

    ! pair list: lattice = the grid neighbours for good; general = a Verlet list
    ! (cut-off 2r + skin) rebuilt as the granules move, with room for 3 pairs a granule
    m%skin = 0.4_wp*m%r
    if (m%general) then
      m%cap = max(8, 3*m%n)
    else
      m%cap = max(1, 2*m%n)
    end if

    ! contacts (MODEL.md Sect. 2)
    m%gran%damping_law = m%wall%damping_law; m%gran%friction_law = m%wall%friction_law
    m%wall%no_tension = cfg%no_tension; m%gran%no_tension = cfg%no_tension
    m%wall%mu = cfg%mu_wall; m%gran%mu = cfg%mu_granule
    m%wall%v_slip = cfg%slip_velocity; m%gran%v_slip = cfg%slip_velocity
    m%wall%m_eff = m%m_p; m%gran%m_eff = 0.5_wp*m%m_p
    e_w = effective_modulus(cfg%youngs_modulus, cfg%poisson_ratio, cfg%wall_youngs_modulus, &
      cfg%wall_poisson_ratio)
    e_g = effective_modulus(cfg%youngs_modulus, cfg%poisson_ratio, cfg%youngs_modulus, &
      cfg%poisson_ratio)
    m%wall%k = merge(cfg%k_wall, hertz_stiffness(e_w, m%r), cfg%k_wall > 0.0_wp)
    m%gran%k = merge(cfg%k_granule, hertz_stiffness(e_g, 0.5_wp*m%r), cfg%k_granule > 0.0_wp)
    call set_damping(m%wall, cfg%c_wall, cfg%restitution_wall)
    call set_damping(m%gran, cfg%c_granule, cfg%restitution_granule)
    call set_tangential(m%wall, cfg%restitution_wall)
    call set_tangential(m%gran, cfg%restitution_granule)

    ! excitation
    if (cfg%frequency > 0.0_wp) then
      m%omega = 2.0_wp*pi*cfg%frequency
    else
      m%omega = sqrt(m%K/(m%M + m%n*m%m_p))
    end if
    period = 2.0_wp*pi/m%omega
    m%a_b = cfg%base_acceleration
    m%t_ramp = cfg%ramp_cycles*period

    ! time step: Hertz contact time at the largest expected impact speed (MODEL.md Sect. 4)
    xi0 = m%C/(2.0_wp*sqrt(m%K*(m%M + m%n*m%m_p)))
    m%v_impact = max(cfg%reference_velocity, m%a_b/m%omega*min(1.0_wp/max(2.0_wp*xi0, 1.0e-300_wp), &
      100.0_wp))
    t_c_w = contact_time(m%wall, m%v_impact)
    t_c_g = contact_time(m%gran, m%v_impact)
    m%t_c = min(t_c_w, t_c_g)
    m%dt_stable = huge(1.0_wp)
    if (m%n > 0) m%dt_stable = m%t_c/10.0_wp
    if (m%wall%damping_law == LAW_LINEAR .and. m%n > 0) then
      if (m%wall%c > 0.0_wp) m%dt_stable = min(m%dt_stable, 2.0_wp*m%wall%m_eff/m%wall%c)
      if (m%gran%c > 0.0_wp) m%dt_stable = min(m%dt_stable, 2.0_wp*m%gran%m_eff/m%gran%c)
    end if
    m%dt_stable = min(m%dt_stable, 2.5_wp/sqrt(m%K/m%M), period/20.0_wp)  ! primary, excitation
    if (m%wall%friction_law == FRICTION_HISTORY .and. m%n > 0) then  ! tangential springs
      m%dt_stable = min(m%dt_stable, 0.5_wp/sqrt(max(m%wall%kt*3.0_wp/m%wall%m_eff, &
        m%gran%kt*3.0_wp/m%gran%m_eff)))
    end if
    if (m%wall%friction_law == FRICTION_REGULARIZED .and. m%n > 0) then
      ! tanh friction is a viscous law of slope mu*F_n/v_slip near stick; a granule pair
      ! under the weight of the rows above relaxes its slip at rate
      ! lambda = mu*F_n/v_slip*(1/m + r^2/I)*2 = 6 mu rows g/v_slip; RK4 needs lambda*dt < 2.78
      lam = 6.0_wp*max(m%wall%mu, m%gran%mu)*m%rows*max(m%g, 1.0_wp)/cfg%slip_velocity
      if (lam > 0.0_wp) m%dt_stable = min(m%dt_stable, 2.5_wp/lam)
    end if
    if (cfg%dt > 0.0_wp) then
      m%dt = cfg%dt
      if (m%dt > m%dt_stable) then
        call set_error(err, GD_UNSTABLE, 'run.dt = '//real_str(cfg%dt)// &
          ' s is not allowed: it is above the stable step '//real_str(m%dt_stable)// &
          ' s (Hertz contact time '//real_str(m%t_c)//' s / 10, or the damping and'// &
          ' friction relaxation limits); use run.dt <= '// &
          real_str(m%dt_stable)//' or 0 for automatic')
        return
      end if
    else if (m%n > 0) then
      m%dt = min(m%t_c/steps_per_contact, 0.5_wp*m%dt_stable, period/2000.0_wp)
    else
      m%dt = min(period/2000.0_wp, 0.5_wp*m%dt_stable)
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
    m%nsteps = max(1_i8, nint(t_total/m%dt, i8))
    if (cfg%output_every > 0) then
      m%every = cfg%output_every
    else
      m%every = int(max(1.0_wp, min(real(huge(1), wp), &
        real(nint(min(period, t_total)/m%dt/100.0_wp, i8), wp))))
    end if
    samples_real = real((m%nsteps + m%every - 1)/m%every, wp) + 1.0_wp
    if (cfg%granule_every < 0) call bad('output.granule_every = '// &
      int_str(cfg%granule_every)//' is not allowed: it must be >= 0 (0: no granule snapshots)')
    m%granule_every = cfg%granule_every
    if (m%granule_every > 0) then
      snapshots_real = real(ceiling(samples_real/m%granule_every), wp)
    else
      snapshots_real = 0.0_wp
    end if
    m%settle_time = cfg%settle_time
    ! memory: state, RK4 stages and scratch, pair list; samples (Python keeps a second copy
    ! of the granule snapshots while it hands them over)  [B]
    ny_real = 2.0_wp + 16.0_wp*m%n + n_ledger + m%cap
    m%memory = 8.0_wp*(8.0_wp*ny_real + 2.0_wp*m%cap + samples_real*(n_series + n_energy) + &
      2.0_wp*6.0_wp*m%n*snapshots_real)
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
    ! wall time: a step's own cost, its contact evaluations (pairs ~ 1.8n, walls 3n, 4
    ! stages a step; benchmarks/bench_kernel.py) and the brute-force pair search at each
    ! sample (n^2/2 distances)  [s]
    m%wall_estimate = (real(m%nsteps, wp) + m%settle_time/m%dt)*(cost_per_step + &
      4.0_wp*4.5_wp*m%n*cost_per_contact) + samples_real*0.5_wp*real(m%n, wp)**2*cost_per_distance

  contains

    !> c from a linear c, or from the restitution coefficient (MODEL.md Sect. 2).
    subroutine set_damping(cp, c_given, e)
      type(contact_t), intent(inout) :: cp
      real(wp), intent(in) :: c_given, e
      real(wp) :: length_scale, time_scale
      if (cp%damping_law == LAW_HERTZ) then
        cp%alpha = cached_alpha(e, 0.25_wp, cp%no_tension)
        cp%c = cp%alpha*sqrt(cp%m_eff*cp%k)
      else if (c_given >= 0.0_wp) then
        cp%c = c_given
        length_scale = (cp%m_eff*cfg%reference_velocity**2/cp%k)**0.4_wp
        time_scale = length_scale/cfg%reference_velocity
        cp%alpha = cp%c*time_scale/cp%m_eff
      else
        cp%alpha = cached_alpha(e, 0.0_wp, cp%no_tension)
        length_scale = (cp%m_eff*cfg%reference_velocity**2/cp%k)**0.4_wp
        time_scale = length_scale/cfg%reference_velocity
        cp%c = cp%alpha*cp%m_eff/time_scale
      end if
    end subroutine set_damping

    !> 'history' friction: k_t = ratio * (tangent normal stiffness at the peak of an impact
    !! at reference_velocity); c_t gives the tangential spring-mass (m_eff/3: translation
    !! and rotation of cylinders) the damping ratio of a linear spring with restitution e.
    subroutine set_tangential(cp, e)
      type(contact_t), intent(inout) :: cp
      real(wp), intent(in) :: e
      real(wp) :: d_peak, zeta
      d_peak = (1.25_wp*cp%m_eff*cfg%reference_velocity**2/cp%k)**0.4_wp
      cp%kt = cfg%tangential_stiffness_ratio*1.5_wp*cp%k*sqrt(d_peak)
      zeta = -log(e)/sqrt(pi**2 + log(e)**2)
      cp%ct = 2.0_wp*zeta*sqrt(cp%kt*cp%m_eff/3.0_wp)
    end subroutine set_tangential

    subroutine bad(message)
      character(len=*), intent(in) :: message
      call set_error(err, GD_BAD_INPUT, message)
    end subroutine bad
    function granule_count_text() result(s)
      character(len=200) :: s
      if (cfg%number >= 0) then
        s = 'number = '//int_str(cfg%number)
      else
        s = 'total_mass = '//real_str(cfg%total_mass)//' kg is '//real_str(n_real)// &
          ' granules of '//real_str(m%m_p)//' kg'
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

  !> Hertz contact time at impact speed v: t_c = s_c*(m_eff/k)^0.4*v^-0.2, undamped
  !! (s_c = 3.2181 from `collision`; = 2.87*(m^2/(R E^2 v))^(1/5) for k = 4/3 E sqrt(R)).
  function contact_time(cp, v) result(t_c)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: t_c
    real(wp), save :: s_c = -1.0_wp
    real(wp) :: e
    if (s_c < 0.0_wp) call collision(0.0_wp, 0.0_wp, .false., e, s_c)
    t_c = s_c*(cp%m_eff/cp%k)**0.4_wp*v**(-0.2_wp)
  end function contact_time

  !> `damping_for_restitution` with a small memo: every kernel call rebuilds the model.
  function cached_alpha(e, p, no_tension) result(a)
    real(wp), intent(in) :: e, p
    logical, intent(in) :: no_tension
    real(wp) :: a
    integer, parameter :: nmemo = 8
    real(wp), save :: memo_e(nmemo) = -1.0_wp, memo_p(nmemo) = -1.0_wp, memo_a(nmemo) = 0.0_wp
    logical, save :: memo_nt(nmemo) = .false.
    integer, save :: next = 1
    integer :: i
    do i = 1, nmemo
      if (memo_e(i) == e .and. memo_p(i) == p .and. (memo_nt(i) .eqv. no_tension)) then
        a = memo_a(i)
        return
      end if
    end do
    a = damping_for_restitution(e, p, no_tension)
    memo_e(next) = e; memo_p(next) = p; memo_nt(next) = no_tension; memo_a(next) = a
    next = mod(next, nmemo) + 1
  end function cached_alpha

  !> Derived quantities, in the order of `info_names` (SI units).
  function model_info(m) result(info)
    type(model_t), intent(in) :: m
    real(wp) :: info(n_info)
    info = [real(m%n, wp), real(m%q, wp), real(m%rows, wp), m%m_p, m%I_p, m%n*m%m_p, &
      m%wall%k, m%gran%k, m%wall%c, m%gran%c, m%wall%alpha, m%gran%alpha, m%t_c, m%dt, &
      m%dt_stable, m%omega, m%omega/(2.0_wp*pi), m%t_ramp, real(m%nsteps, wp), &
      real(m%every, wp), real(m%nsamples, wp), real(m%cap, wp), m%v_impact, &
      merge(m%lid, 0.0_wp, m%has_lid), m%wall%kt, m%gran%kt, real(state_size(m), wp), &
      real(m%granule_every, wp), real(m%granule_samples, wp), m%memory, m%wall_estimate]
  end function model_info

  !> What a run is about to do, in one line: granules, steps, samples, memory, wall time.
  function plan_text(m) result(s)
    type(model_t), intent(in) :: m
    character(len=:), allocatable :: s
    s = int_str(m%n)//' granules, '//real_str(real(m%nsteps, wp))//' RK4 steps of '// &
      real_str(m%dt)//' s ('//real_str(m%nsteps*m%dt)//' s at '// &
      real_str(m%omega/(2.0_wp*pi))//' Hz), '//int_str(m%nsamples)//' samples, '// &
      int_str(m%granule_samples)//' granule snapshots, about '//bytes_text(m%memory)// &
      '; estimated wall time '//duration_text(m%wall_estimate)//' on one core'
  end function plan_text

  !> The paper's grid: rows from the bottom, q columns centred in the container,
  !! pitch 2r, no overlap; everything at rest; ledger and slip springs zero.
  !! The pair list starts as the grid neighbours (lattice) or all near pairs (general).
  subroutine initial_state(m, y, pairs, np, err)
    type(model_t), intent(in) :: m
    real(wp), intent(out) :: y(:)
    integer, intent(out) :: pairs(:, :)   !! (2, cap)
    integer, intent(out) :: np
    type(error_t), intent(inout) :: err
    integer :: k, i, j, n
    real(wp) :: x0
    n = m%n
    y = 0.0_wp
    pairs = 0
    x0 = 0.5_wp*(m%width - 2.0_wp*m%r*min(m%q, max(n, 1)))
    do k = 1, n
      i = (k - 1)/m%q + 1; j = mod(k - 1, m%q) + 1
      y(2 + k) = x0 + m%r + 2.0_wp*m%r*(j - 1)
      y(2 + n + k) = m%r + 2.0_wp*m%r*(i - 1)
    end do
    np = 0
    if (m%general) then
      call rebuild_pairs(m, y, pairs, np, err)
    else
      do k = 1, n          ! right and upper grid neighbour, in sorted order
        j = mod(k - 1, m%q) + 1
        if (j < m%q .and. k + 1 <= n) call add(k, k + 1)
        if (k + m%q <= n) call add(k, k + m%q)
      end do
    end if
  contains
    subroutine add(a, b)
      integer, intent(in) :: a, b
      np = np + 1
      pairs(:, np) = [a, b]
    end subroutine add
  end subroutine initial_state

  !> Verlet list: every pair closer than 2r + skin, sorted (i < j); the slip springs of
  !! pairs still listed are carried over, those of dropped pairs (apart, so open) are
  !! released into the friction ledger.
  subroutine rebuild_pairs(m, y, pairs, np, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :)
    integer, intent(inout) :: np
    type(error_t), intent(inout) :: err
    integer :: newp(2, m%cap), i, j, k, ko, n, ohp, oled
    real(wp) :: newh(m%cap), cut2, shed
    n = m%n
    ohp = 2 + 10*n + n_ledger; oled = 2 + 6*n
    cut2 = (2.0_wp*m%r + m%skin)**2
    k = 0; ko = 1; shed = 0.0_wp
    do i = 1, n - 1
      do j = i + 1, n
        if ((y(2 + i) - y(2 + j))**2 + (y(2 + n + i) - y(2 + n + j))**2 >= cut2) cycle
        k = k + 1
        if (k > m%cap) then
          call set_error(err, GD_BLOWUP, 'the neighbour list overflowed ('// &
            int_str(m%cap)//' pairs): granules are packed denser than a 2-D crystal')
          return
        end if
        newp(:, k) = [i, j]
        newh(k) = 0.0_wp
        do while (ko <= np)
          if (pairs(1, ko) > i .or. (pairs(1, ko) == i .and. pairs(2, ko) >= j)) exit
          shed = shed + 0.5_wp*m%gran%kt*y(ohp + ko)**2
          ko = ko + 1
        end do
        if (ko <= np) then
          if (pairs(1, ko) == i .and. pairs(2, ko) == j) then
            newh(k) = y(ohp + ko); ko = ko + 1
          end if
        end if
      end do
    end do
    do while (ko <= np)
      shed = shed + 0.5_wp*m%gran%kt*y(ohp + ko)**2
      ko = ko + 1
    end do
    np = k
    pairs(:, 1:k) = newp(:, 1:k)
    pairs(:, k + 1:) = 0
    y(ohp + 1:ohp + m%cap) = 0.0_wp
    y(ohp + 1:ohp + k) = newh(1:k)
    y(oled + 6) = y(oled + 6) + shed
  end subroutine rebuild_pairs

  ! ================================================================ dynamics

  !> Base motion x_b = -(a_b/w^2) R(t) sin(w t) with a quintic ramp R (C2), and its
  !! exact first and second derivatives.  [m], [m/s], [m/s^2]
  pure subroutine base_motion(m, t, xb, vb, ab)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(out) :: xb, vb, ab
    real(wp) :: x0, s, c, rr, r1, r2, tau, w
    w = m%omega
    x0 = m%a_b/w**2
    s = sin(w*t); c = cos(w*t)
    if (m%t_ramp > 0.0_wp .and. t < m%t_ramp) then
      tau = max(t, 0.0_wp)/m%t_ramp
      rr = tau**3*(10.0_wp - 15.0_wp*tau + 6.0_wp*tau**2)
      r1 = 30.0_wp*tau**2*(1.0_wp - tau)**2/m%t_ramp
      r2 = 60.0_wp*tau*(1.0_wp - tau)*(1.0_wp - 2.0_wp*tau)/m%t_ramp**2
    else
      rr = 1.0_wp; r1 = 0.0_wp; r2 = 0.0_wp
    end if
    xb = -x0*rr*s
    vb = -x0*(r1*s + rr*w*c)
    ab = -x0*(r2*s + 2.0_wp*r1*w*c - rr*w*w*s)
  end subroutine base_motion

  !> Time derivative of the state (MODEL.md Sect. 3), the ledger rates and slip rates.
  !!
  !! Lever arms: friction acts at the contact point, a distance d/2 = r - delta/2 from
  !! each centre of a granule pair and r - delta from the centre at a wall.  (MODEL.md
  !! writes r; with r the pair's angular momentum drifts at the rate -delta*F_t, with
  !! the true arm it is conserved exactly, and slip and torque use the same arm so the
  !! friction power stays -F_t s.)
  !! With `fixed` the container is held at rest and the base is still (settling).
  !! With `project` (first RK4 stage only) the slip springs in y are first brought
  !! back within their Coulomb caps, and the energy they shed is added to the ledger in y.
  !! diag = [F_gx [N], contact elastic energy [J], largest overlap [m], its granule, xdd_m [m/s^2]]
  !! (Not `pure` only because its internal wall_contact updates the host's tallies.)
  subroutine rhs(m, t, y, dy, pairs, np, fixed, project, diag)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    real(wp), intent(out) :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out) :: diag(5)
    real(wp) :: fx(m%n), fy(m%n), tq(m%n)
    real(wp) :: xm, vm, xb, vb, ab, x, xd, fc, p_nw, p_ng, p_fw, p_fg, u_el, dmax
    real(wp) :: dx, dz, d2, d, nx, ny, delta, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk
    real(wp) :: r, two_r, am, pw, dxi, shed_w, shed_g, shed, arm
    integer :: n, k, i, j, imax, h
    integer :: ozh, ozv, oth, ovh, ovv, ow, oled, ohw, ohp

    n = m%n; r = m%r; two_r = 2.0_wp*r
    ozh = 2; ozv = 2 + n; oth = 2 + 2*n; ovh = 2 + 3*n; ovv = 2 + 4*n; ow = 2 + 5*n
    oled = 2 + 6*n; ohw = oled + n_ledger; ohp = ohw + 4*n
    xm = y(1); vm = y(2)
    if (fixed) then
      xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
    else
      call base_motion(m, t, xb, vb, ab)
    end if
    fx = 0.0_wp; fy = -m%m_p*m%g; tq = 0.0_wp
    fc = 0.0_wp; p_nw = 0.0_wp; p_ng = 0.0_wp; p_fw = 0.0_wp; p_fg = 0.0_wp
    u_el = 0.0_wp; dmax = 0.0_wp; imax = 0; shed_w = 0.0_wp; shed_g = 0.0_wp
    dy(ohw + 1:) = 0.0_wp

    ! granule - granule
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k); h = ohp + k
      dx = y(ozh + i) - y(ozh + j); dz = y(ozv + i) - y(ozv + j)
      d2 = dx*dx + dz*dz
      if (d2 >= two_r*two_r) then
        if (project .and. y(h) /= 0.0_wp) then
          call project_history(m%gran, 0.0_wp, .false., y(h), shed); shed_g = shed_g + shed
        end if
        cycle
      end if
      d = sqrt(d2)
      nx = dx/d; ny = dz/d
      delta = two_r - d
      dvx = y(ovh + i) - y(ovh + j); dvy = y(ovv + i) - y(ovv + j)
      ddelta = -(dvx*nx + dvy*ny)
      call normal_force(m%gran, delta, ddelta, fn, fel)
      arm = 0.5_wp*d              ! centre to contact point (mid-overlap): conserves L exactly
      s = -dvx*ny + dvy*nx - arm*(y(ow + i) + y(ow + j))   ! slip along t = (-n_y, n_x)
      if (project) then
        call project_history(m%gran, fn, .true., y(h), shed); shed_g = shed_g + shed
      end if
      call tangential_force(m%gran, fn, s, y(h), ft, pw, dxi)
      dy(h) = dxi
      fxk = fn*nx - ft*ny; fyk = fn*ny + ft*nx
      fx(i) = fx(i) + fxk; fy(i) = fy(i) + fyk
      fx(j) = fx(j) - fxk; fy(j) = fy(j) - fyk
      tq(i) = tq(i) - arm*ft; tq(j) = tq(j) - arm*ft
      p_ng = p_ng + (fn - fel)*ddelta
      p_fg = p_fg + pw
      u_el = u_el + 0.4_wp*fel*delta
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end do

    ! granule - container: slots 1 bottom, 2 lid, 3 left wall, 4 right wall
    do i = 1, n
      h = ohw + 4*(i - 1)
      ! bottom, normal +y, contact point (0, -r)
      delta = r - y(ozv + i)
      if (delta > 0.0_wp) then
        ddelta = -y(ovv + i)
        arm = r - delta             ! centre to the wall surface
        s = y(ovh + i) + arm*y(ow + i) - vm
        call wall_contact(h + 1)
        fy(i) = fy(i) + fn; fx(i) = fx(i) + ft; tq(i) = tq(i) + arm*ft
        fc = fc - ft
      else if (project .and. y(h + 1) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(h + 1), shed); shed_w = shed_w + shed
      end if
      ! lid, normal -y, contact point (0, +r)
      if (m%has_lid) then
        delta = r - (m%lid - y(ozv + i))
        if (delta > 0.0_wp) then
          ddelta = y(ovv + i)
          arm = r - delta
          s = y(ovh + i) - arm*y(ow + i) - vm
          call wall_contact(h + 2)
          fy(i) = fy(i) - fn; fx(i) = fx(i) + ft; tq(i) = tq(i) - arm*ft
          fc = fc - ft
        else if (project .and. y(h + 2) /= 0.0_wp) then
          call project_history(m%wall, 0.0_wp, .false., y(h + 2), shed); shed_w = shed_w + shed
        end if
      end if
      ! left wall, normal +x, contact point (-r, 0)
      delta = r - (y(ozh + i) - xm)
      if (delta > 0.0_wp) then
        ddelta = -(y(ovh + i) - vm)
        arm = r - delta
        s = y(ovv + i) - arm*y(ow + i)
        call wall_contact(h + 3)
        fx(i) = fx(i) + fn; fy(i) = fy(i) + ft; tq(i) = tq(i) - arm*ft
        fc = fc - fn
      else if (project .and. y(h + 3) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(h + 3), shed); shed_w = shed_w + shed
      end if
      ! right wall, normal -x, contact point (+r, 0)
      delta = r - (xm + m%width - y(ozh + i))
      if (delta > 0.0_wp) then
        ddelta = y(ovh + i) - vm
        arm = r - delta
        s = y(ovv + i) + arm*y(ow + i)
        call wall_contact(h + 4)
        fx(i) = fx(i) - fn; fy(i) = fy(i) + ft; tq(i) = tq(i) + arm*ft
        fc = fc + fn
      else if (project .and. y(h + 4) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(h + 4), shed); shed_w = shed_w + shed
      end if
    end do

    ! primary system, paper Eq. 1
    x = xm - xb; xd = vm - vb
    am = (-m%K*x - m%C*xd + fc)/m%M
    if (fixed) then
      dy(1) = 0.0_wp; dy(2) = 0.0_wp
    else
      dy(1) = vm; dy(2) = am
    end if
    dy(ozh + 1:ozh + n) = y(ovh + 1:ovh + n)
    dy(ozv + 1:ozv + n) = y(ovv + 1:ovv + n)
    dy(oth + 1:oth + n) = y(ow + 1:ow + n)
    dy(ovh + 1:ovh + n) = fx/m%m_p
    dy(ovv + 1:ovv + n) = fy/m%m_p
    dy(ow + 1:ow + n) = tq/m%I_p
    ! ledger: W_in = -int (K x + C xd) xd_b dt, then the dissipations
    dy(oled + 1) = -(m%K*x + m%C*xd)*vb
    dy(oled + 2) = m%C*xd*xd
    dy(oled + 3) = p_nw
    dy(oled + 4) = p_ng
    dy(oled + 5) = p_fw
    dy(oled + 6) = p_fg
    if (project) then
      y(oled + 5) = y(oled + 5) + shed_w
      y(oled + 6) = y(oled + 6) + shed_g
    end if
    diag = [fc, u_el, dmax, real(imax, wp), am]

  contains
    !> Normal and friction force of one wall contact (delta, ddelta, s set by the caller).
    subroutine wall_contact(slot)
      integer, intent(in) :: slot
      call normal_force(m%wall, delta, ddelta, fn, fel)
      if (project) then
        call project_history(m%wall, fn, .true., y(slot), shed); shed_w = shed_w + shed
      end if
      call tangential_force(m%wall, fn, s, y(slot), ft, pw, dxi)
      dy(slot) = dxi
      p_nw = p_nw + (fn - fel)*ddelta     ! normal damping power (F_n - k delta^1.5) ddelta >= 0
      p_fw = p_fw + pw
      u_el = u_el + 0.4_wp*fel*delta      ! (2/5) k delta^2.5
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end subroutine wall_contact
  end subroutine rhs

  !> One classical fourth-order Runge-Kutta step of length m%dt from time t.
  subroutine rk4_step(m, t, y, pairs, np, work, fixed)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(inout) :: work(:, :)   !! (size(y), 4) scratch
    logical, intent(in) :: fixed
    real(wp) :: h, diag(5)
    h = m%dt
    associate (k1 => work(:, 1), k2 => work(:, 2), k3 => work(:, 3), yt => work(:, 4))
      call rhs(m, t, y, k1, pairs, np, fixed, .true., diag)
      yt = y + 0.5_wp*h*k1
      call rhs(m, t + 0.5_wp*h, yt, k2, pairs, np, fixed, .false., diag)
      k1 = k1 + 2.0_wp*k2                     ! k1 now holds k1 + 2 k2
      yt = y + 0.5_wp*h*k2
      call rhs(m, t + 0.5_wp*h, yt, k3, pairs, np, fixed, .false., diag)
      k1 = k1 + 2.0_wp*k3
      yt = y + h*k3
      call rhs(m, t + h, yt, k2, pairs, np, fixed, .false., diag) ! k2 now holds k4
      y = y + h/6.0_wp*(k1 + k2)
    end associate
  end subroutine rk4_step

  !> `nsteps` RK4 steps from step `istep` (t = istep*dt); a general pair list is
  !! rebuilt before any granule can have closed the skin (relative speed bound x 2).
  subroutine integrate(m, y, pairs, np, istep, nsteps, fixed, work, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    integer(i8), intent(inout) :: istep
    integer, intent(in) :: nsteps
    logical, intent(in) :: fixed
    real(wp), intent(inout) :: work(:, :)
    type(error_t), intent(inout) :: err
    integer :: k, since, valid
    since = 0; valid = huge(1)
    do k = 1, nsteps
      if (m%general .and. since >= valid .or. m%general .and. k == 1) then
        call rebuild_pairs(m, y, pairs, np, err)
        if (err%code /= 0) return
        valid = steps_valid()
        since = 0
      end if
      if (fixed) then
        call rk4_step(m, 0.0_wp, y, pairs, np, work, fixed)
      else
        call rk4_step(m, istep*m%dt, y, pairs, np, work, fixed)
        istep = istep + 1
      end if
      since = since + 1
    end do
  contains
    !> Steps until two granules moving at twice the fastest speed could close the skin.
    integer function steps_valid()
      real(wp) :: vmax
      integer :: n
      n = m%n
      vmax = sqrt(maxval(y(3 + 3*n:2 + 4*n)**2 + y(3 + 4*n:2 + 5*n)**2))
      vmax = max(4.0_wp*vmax, 1.0e-3_wp)   ! two granules, each up to twice as fast
      steps_valid = max(1, int(min(real(huge(1)/2, wp), m%skin/(vmax*m%dt))))
    end function steps_valid
  end subroutine integrate

  !> Settle under gravity in the resting container (MODEL.md Sect. 4); ledger reset.
  !!
  !! Done when the granules' kinetic energy has stayed below 1e-8 of n m_p g r for a
  !! whole `settle_window`, checked 40 times a window: a bed still ringing in its
  !! slowest mode passes through low kinetic energy twice a period but cannot stay
  !! there for two periods, so it cannot stop on a turning point.  At most settle_time.
  subroutine settle(m, y, pairs, np, t_used, err)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:)
    integer, intent(inout) :: pairs(:, :), np
    real(wp), intent(out) :: t_used   !! settling time actually used [s]
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: work(:, :)
    integer(i8) :: kmax, k, quiet, dummy
    integer :: check
    real(wp) :: tol, window
    t_used = 0.0_wp
    if (m%n == 0 .or. m%settle_time <= 0.0_wp) return
    allocate (work(size(y), 4))
    kmax = max(1_i8, nint(m%settle_time/m%dt, i8))
    window = settle_window(m)
    check = int(max(1_i8, min(kmax, nint(window/40.0_wp/m%dt, i8))))
    tol = 1.0e-8_wp*m%n*m%m_p*max(m%g, 1.0_wp)*m%r
    k = 0; quiet = 0; dummy = 0
    do while (k < kmax)
      call integrate(m, y, pairs, np, dummy, int(min(int(check, i8), kmax - k)), .true., work, err)
      if (err%code /= 0) return
      k = k + check
      if (kinetic_granules(m, y) < tol) then
        quiet = quiet + check
      else
        quiet = 0
      end if
      if (quiet*m%dt >= window) exit
    end do
    t_used = min(k, kmax)*m%dt
    y(1:2) = 0.0_wp
    y(3 + 6*m%n:2 + 6*m%n + n_ledger) = 0.0_wp
  end subroutine settle

  !> Twice the period of the bed's slowest vertical mode [s]: a column of `rows` granules
  !! on the Hertz contact stiffness at the top (the softest, under one granule's weight),
  !! period (2 rows + 1) pi sqrt(m_p/k_lin) of a fixed-free chain; at least 2 ms,
  !! at most a quarter of settle_time.
  pure real(wp) function settle_window(m) result(w)
    type(model_t), intent(in) :: m
    real(wp) :: delta, k_lin
    delta = (m%m_p*max(m%g, 1.0_wp)/m%gran%k)**(2.0_wp/3.0_wp)
    k_lin = 1.5_wp*m%gran%k*sqrt(delta)
    w = 2.0_wp*(2.0_wp*m%rows + 1.0_wp)*pi*sqrt(m%m_p/k_lin)
    w = min(max(w, 2.0e-3_wp), 0.25_wp*m%settle_time)
  end function settle_window

  pure real(wp) function kinetic_granules(m, y)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: y(:)
    integer :: n
    n = m%n
    kinetic_granules = 0.5_wp*m%m_p*(sum(y(3 + 3*n:2 + 5*n)**2)) + &
      0.5_wp*m%I_p*sum(y(3 + 5*n:2 + 6*n)**2)
  end function kinetic_granules

  !> One sample: the series row, the energy row and the granule rows at time t.
  !! Fails (GD_BLOWUP) on a non-finite state or an overlap above r/2; counts
  !! overlaps of lattice non-neighbours (the lattice assumption has failed).
  subroutine record_sample(m, t, y, pairs, np, series, energy, gran, n_violations, err)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(in) :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(out) :: series(n_series)
    real(wp), intent(out) :: energy(n_energy)
    real(wp), intent(out) :: gran(:, :)       !! (n, 6): z_h z_v theta v_h v_v omega
    integer, intent(inout) :: n_violations
    type(error_t), intent(inout) :: err
    real(wp) :: yc(size(y)), dy(size(y)), diag(5), xb, vb, ab, ledger(n_ledger), stored(6)
    integer :: n, i, a, b, ohw
    n = m%n; ohw = 2 + 6*n + n_ledger
    if (.not. all(abs(y) <= huge(1.0_wp))) then
      do i = 1, n
        if (.not. all(abs(y(2 + i:2 + 5*n + i:n)) <= huge(1.0_wp))) exit
      end do
      if (i <= n) then
        call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
          ' s: the state of granule '//int_str(i)//' is not finite; reduce run.dt'// &
          ' or check the contact constants')
      else
        call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
          ' s: the primary system state is not finite; reduce run.dt')
      end if
      return
    end if
    ! Report the state as the next step will see it: slip springs brought within their
    ! caps, the energy they shed booked as friction (so the friction ledger never runs
    ! backwards between samples while a spring waits for its projection).
    yc = y
    call rhs(m, t, yc, dy, pairs, np, .false., .true., diag)
    if (diag(3) > 0.5_wp*m%r) then
      call set_error(err, GD_BLOWUP, 'the run blew up at t = '//real_str(t)// &
        ' s: granule '//int_str(nint(diag(4)))//' overlaps by '//real_str(diag(3))// &
        ' m, more than radius/2; reduce run.dt or raise the contact stiffness')
      return
    end if
    call base_motion(m, t, xb, vb, ab)
    series = [t, xb, vb, ab, y(1), y(2), diag(5), diag(1)]
    ledger = yc(3 + 6*n:2 + 6*n + n_ledger)
    stored(1) = 0.5_wp*m%M*y(2)**2
    stored(2) = 0.5_wp*m%m_p*(sum(y(3 + 3*n:2 + 5*n)**2))
    stored(3) = 0.5_wp*m%I_p*sum(y(3 + 5*n:2 + 6*n)**2)
    stored(4) = 0.5_wp*m%K*(y(1) - xb)**2
    stored(5) = m%m_p*m%g*sum(y(3 + n:2 + 2*n))
    stored(6) = diag(2) + 0.5_wp*m%wall%kt*sum(yc(ohw + 1:ohw + 4*n)**2) + &
      0.5_wp*m%gran%kt*sum(yc(ohw + 4*n + 1:ohw + 4*n + np)**2)
    energy = [ledger(1), sum(ledger(2:)), sum(stored), ledger(2:), stored]
    do i = 1, 6
      gran(:, i) = y(3 + (i - 1)*n:2 + i*n)
    end do
    if (m%general) return
    ! lattice check: any overlapping pair that is not a grid neighbour
    do a = 1, n - 1
      do b = a + 1, n
        if ((y(2 + a) - y(2 + b))**2 + (y(2 + n + a) - y(2 + n + b))**2 >= 4.0_wp*m%r**2) cycle
        if (neighbours(a, b)) cycle
        n_violations = n_violations + 1
      end do
    end do
  contains
    pure logical function neighbours(a, b)
      integer, intent(in) :: a, b
      integer :: ia, ja, ib, jb
      ia = (a - 1)/m%q; ja = mod(a - 1, m%q); ib = (b - 1)/m%q; jb = mod(b - 1, m%q)
      neighbours = (ia == ib .and. abs(ja - jb) == 1) .or. (ja == jb .and. abs(ia - ib) == 1)
    end function neighbours
  end subroutine record_sample
end module gd_model
