!> The time step (&run dt, integrator, allow_unstable_dt, settle_time): which stepper,
!! its step, the stable step it may not exceed, and the settling before the excitation
!! (docs/model.md, Sect. 5; docs/performance.md, "The automatic step").
!!
!! The automatic step is the smallest of the limits the case's own physics sets, each a
!! time scale over the number of steps it needs (measured by
!! benchmarks/bench_autostep.py): the Hertz contact time t_c at the largest impact speed
!! v* the drive and gravity can produce, the dashpots' relaxation, under RK4 the limits
!! of the 'regularized' and 'sgn' friction laws at the largest normal force, the stable
!! step, the excitation's period.  The stable step is t_c over the measured limit with a
!! margin, or lower where the tangential springs, dashpots or friction relax faster.
module gd_step
  use gd_kinds, only: wp, pi
  use gd_errors, only: error_t, set_error, GD_UNSTABLE, msg_len
  use gd_text, only: lower, real_str
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_nonneg
  use gd_contact, only: contact_t, contact_time, dashpot_time, peak_force
  use gd_damping, only: DAMPING_LINEAR
  use gd_tangential, only: has_history, slip_spring_at, FRICTION_REGULARIZED, FRICTION_SGN, &
    FRICTION_MINDLIN
  use gd_normal, only: static_overlap, stiffness_at
  use gd_rolling, only: ROLLING_SDS
  use gd_twisting, only: TWISTING_SDS
  use gd_primary, only: primary_t
  use gd_drive, only: drive_t, DRIVE_CONTAINER, DRIVE_BASE
  implicit none
  private
  public :: step_input_t, step_t, step_fields, step_namelist, make_step
  public :: step_info_names, step_info_units, step_info, INTEGRATOR_RK4, INTEGRATOR_VERLET

  !> The time stepper: classical RK4 (the paper, gd_rk4) or velocity Verlet (LAMMPS's
  !! fix nve with nve/sphere disc, gd_verlet)
  integer, parameter :: INTEGRATOR_RK4 = 1, INTEGRATOR_VERLET = 2
  !> Automatic time step: the Hertz contact time at v* over this many steps, by how
  !! closely v* bounds the impacts the bed meets and by integrator.  A loose bound (discs
  !! under a base drive: the bare primary's resonance, which the bed damps and detunes,
  !! over-states the impacts at contact onset 2.7-4.9 times) needs 11 RK4 steps and 24
  !! Verlet steps; a tight one (a prescribed drive, whose bound the bed meets with oblique,
  !! sliding impacts; spheres under a base drive, over-stated 1.7-1.9 times) 11 and 36:
  !! RK4's ledger closes to 1.2e-4 - 3e-4 at t_c/8 on those cases, Verlet's, of second
  !! order with a larger constant, to 1.1e-3 - 1.2e-3 at t_c/24.  Each is the coarsest
  !! whose ledger closes within 1e-3 on the cases it serves and whose xi, m_eq, E_d agree
  !! with a step four times finer (benchmarks/bench_autostep.py).
  real(wp), parameter :: loose_rk4_steps = 11.0_wp, loose_verlet_steps = 24.0_wp
  real(wp), parameter :: tight_rk4_steps = 11.0_wp, tight_verlet_steps = 36.0_wp
  !> RK4 under a tight bound with 'mindlin' friction, whose spring's energy, a function of
  !! the overlap, is booked as a rate its quadrature resolves only over finer steps (a
  !! shaken bed of spheres closes to 3e-3 at t_c/11, 4e-5 at t_c/22)
  real(wp), parameter :: rated_rk4_steps = 18.0_wp
  !> The base drive's bound: the bare primary's resonant amplification, at most this [-]
  real(wp), parameter :: max_amplification = 100.0_wp
  !> RK4 and 'regularized' friction: the step over the tanh law's relaxation time
  !! v_slip m_t/(mu F_peak) at the largest normal force F_peak [-]
  real(wp), parameter :: tanh_relaxations = 6.0_wp
  !> RK4 and 'sgn' friction: the slip jump of a chattering contact in one step,
  !! mu F_peak dt/m_t, over v* [-]
  real(wp), parameter :: sgn_chatter = 1.0e-3_wp
  !> The stable step: the Hertz contact time over this many steps, by integrator.  Beds
  !! run stable up to t_c/1.5 under RK4 and t_c/2.5 under Verlet and blow up at coarser
  !! steps (the 2, 4 and 6 kg default cases, benchmarks/bench_timestep.py); the limit keeps
  !! stable_margin below it.
  real(wp), parameter :: rk4_measured_steps_per_contact = 1.5_wp
  real(wp), parameter :: verlet_measured_steps_per_contact = 2.5_wp
  real(wp), parameter :: stable_margin = 2.0_wp
  !> The slip springs' stable step (slip_stable_step): the densest packing of equal
  !! granules, each touching this many (the kissing number of spheres, of discs), holds
  !! the stiffest network of slip springs the bed can form
  integer, parameter :: densest_neighbours_sphere = 12, densest_neighbours_disc = 6
  !> The slip springs' stable step keeps this margin below that network's: a judgement,
  !! not a measurement, for what the analysis leaves out (granules of a size spread,
  !! a contact switching between stick and slip)
  real(wp), parameter :: slip_margin = 1.25_wp
  !> Automatic time step: the dashpot's relaxation time m_eff/c_eff over this many steps.
  !! RK4 books the dashpot's power at its stages; once c dt/m_eff is near 1 (the stable
  !! limit is 2) that quadrature departs from the kinetic energy the step removes, and
  !! the ledger over-counts dissipation (by 8 % at c dt/m_eff = 1).  At 1/10 the
  !! ledger closes to a few 1e-4 for any c (tests/test_ledger_closure.py).
  real(wp), parameter :: steps_per_dashpot = 10.0_wp
  character(len=*), parameter :: step_info_names = 'contact_time dt dt_stable impact_velocity'
  character(len=*), parameter :: step_info_units = 's s s m/s'

  !> The step as given (&run), SI.
  type :: step_input_t
    real(wp) :: dt = 0.0_wp                    !! [s]; 0: automatic
    character(len=name_len) :: integrator = 'rk4'
    logical :: allow_unstable_dt = .false.     !! accept dt above the stable step
    real(wp) :: settle_time = 0.2_wp           !! longest settling [s]; 0: none
  end type step_input_t

  !> The stepper, its step and the settling.
  type :: step_t
    integer :: integrator = INTEGRATOR_RK4
    real(wp) :: dt = 0.0_wp             !! [s]
    real(wp) :: dt_stable = 0.0_wp      !! [s]
    real(wp) :: t_c = 0.0_wp            !! contact time at the impact speed [s]
    real(wp) :: v_impact = 0.0_wp       !! the largest impact speed expected [m/s]
    real(wp) :: settle_time = 0.0_wp    !! longest settling [s]
    real(wp) :: settle_window = 0.0_wp  !! how long a settled bed stays quiet [s]
  end type step_t

contains

  subroutine step_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'run', 'dt', 's', '>= 0', '0: automatic; at most the stable step', &
      'time step; 0: chosen from the case (docs/model.md, Sect. 5): the Hertz contact time'// &
      ' at the largest impact speed the drive can produce over 11 RK4 steps, or 24 Verlet'// &
      ' steps under a base drive of cylinders and 36 under a prescribed drive or for'// &
      ' spheres, capped by the dashpots, under RK4 by sgn and regularized friction, and by'// &
      ' the excitation period; at it the ledger closes to 1e-3'// &
      ' (benchmarks/bench_autostep.py); refused above the stable step (t_c/3 under RK4,'// &
      ' t_c/5 under Verlet, or the slip springs'' or a relaxation limit where lower)')
    call describe(fl, 'run', 'settle_time', 's', '>= 0', '', &
      'longest settling under gravity before excitation; 0: none')
    call describe(fl, 'run', 'allow_unstable_dt', '-', 'logical', '', &
      'accept run.dt above the stable step, to measure where a bed blows up'// &
      ' (benchmarks/bench_timestep.py); such a run may stop with a blow-up or a diverged'// &
      ' ledger')
    call describe(fl, 'run', 'integrator', '-', "'rk4', 'verlet'", '', &
      '''rk4'': classical Runge-Kutta (the paper); ''verlet'': velocity Verlet as LAMMPS'// &
      ' (fix nve/sphere disc, histories advanced and capped in the force evaluation)')
  end subroutine step_fields

  !> Read (nml) or write (echo) the step's fields of &run.
  subroutine step_namelist(inp, err, nml, echo)
    type(step_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: dt, settle_time
    logical :: allow_unstable_dt
    character(len=name_len) :: integrator
    namelist /run/ dt, settle_time, allow_unstable_dt, integrator
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    dt = inp%dt; settle_time = inp%settle_time; allow_unstable_dt = inp%allow_unstable_dt
    integrator = inp%integrator
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=run)
      call echo_group(echo, u)
      return
    end if
    call step_fields(fl); names = names_of(fl, 'run')
    call group_slice(nml, 'run', names, lines)
    iomsg = ''
    read (lines, nml=run, iostat=ios, iomsg=iomsg)
    call nml_status('run', names, ios, iomsg, err, lines)
    inp%dt = dt; inp%settle_time = settle_time; inp%allow_unstable_dt = allow_unstable_dt
    inp%integrator = lower(integrator)
  end subroutine step_namelist

  !> The stepper of `inp`: its kind, checked (`kind_only`: nothing more; the state's
  !! layout depends on it), else its step for the case: granule-wall and granule-granule
  !! laws `wall`, `gran` (of the smallest granule), n granules of total mass m_total [kg]
  !! (the largest m_max [kg]) in a bed of `rows` rows, spheres or not (`sphere`), the
  !! largest restitution of their impacts e_max [-], the primary and the drive, gravity
  !! g [m/s^2].
  subroutine make_step(inp, st, err, kind_only, wall, gran, n, m_total, m_max, rows, sphere, &
                       e_max, primary, drive, g)
    type(step_input_t), intent(in) :: inp
    type(step_t), intent(inout) :: st
    type(error_t), intent(inout) :: err
    logical, intent(in) :: kind_only
    type(contact_t), intent(in), optional :: wall, gran
    integer, intent(in), optional :: n, rows
    real(wp), intent(in), optional :: m_total, m_max, g, e_max
    logical, intent(in), optional :: sphere
    type(primary_t), intent(in), optional :: primary
    type(drive_t), intent(in), optional :: drive
    real(wp) :: period, dt_near, lam, stable_divisor, delta, k_lin, dt_auto
    logical :: tight
    logical :: rated     !! a slip spring whose energy the ledger books as a rate (mindlin)
    character(len=:), allocatable :: why   !! the limit that sets the stable step
    if (kind_only) then
      call check_nonneg(err, 'run.dt', inp%dt, 's (0: automatic)')
      call check_nonneg(err, 'run.settle_time', inp%settle_time, 's')
      select case (inp%integrator)
      case ('rk4'); st%integrator = INTEGRATOR_RK4
      case ('verlet'); st%integrator = INTEGRATOR_VERLET
      case default
        call bad(err, 'run.integrator = '''//trim(inp%integrator)//''' is not allowed: it'// &
          ' must be ''rk4'' (the paper) or ''verlet'' (velocity Verlet, LAMMPS)')
      end select
      st%settle_time = inp%settle_time
      return
    end if
    period = 2.0_wp*pi/drive%omega
    call impact_speed(wall, primary, drive, m_total, e_max, g, st%v_impact, tight)
    tight = tight .or. sphere
    rated = wall%tangential%model == FRICTION_MINDLIN .or. &
      gran%tangential%model == FRICTION_MINDLIN
    st%t_c = min(contact_time(wall, st%v_impact), contact_time(gran, st%v_impact))
    ! limits with their own margin: the contacts (measured), the slip springs (their
    ! stiffest network, slip_stable_step); `why` names the one that binds
    st%dt_stable = huge(1.0_wp); why = ''
    stable_divisor = merge(verlet_measured_steps_per_contact, rk4_measured_steps_per_contact, &
                     st%integrator == INTEGRATOR_VERLET)
    if (n > 0) call bound_by(st%t_c/(stable_divisor*stable_margin), 'the contacts'' limit: '// &
      'the Hertz contact time '//real_str(st%t_c)//' s at the impact speed '// &
      real_str(st%v_impact)//' m/s over '//real_str(stable_divisor*stable_margin)// &
      ' (beds run stable to t_c/'//real_str(stable_divisor)//' under '//trim(inp%integrator)// &
      ', kept with a margin of '//real_str(stable_margin)//')')
    if (has_history(wall%tangential) .and. n > 0) call bound_by( &
      slip_stable_step(st%integrator, sphere, wall, gran, st%v_impact), 'the slip springs'' '// &
      'limit: their stiffest network, granules in their densest packing, at '// &
      trim(inp%integrator)//'''s stability interval, kept with a margin of '//real_str(slip_margin))
    ! limits near RK4's own bound: the automatic step keeps to half of them
    dt_near = huge(1.0_wp)
    if (wall%damping%model == DAMPING_LINEAR .and. n > 0) then
      if (wall%damping%c > 0.0_wp) call near_by(2.0_wp*wall%m_eff/wall%damping%c, &
        'the wall contacts'' dashpot: 2 m_eff/c')
      if (gran%damping%c > 0.0_wp) call near_by(2.0_wp*gran%m_eff/gran%damping%c, &
        'the granule contacts'' dashpot: 2 m_eff/c')
    end if
    call near_by(period/20.0_wp, 'the excitation: its period / 20')
    if (drive%kind == DRIVE_BASE) call near_by(2.5_wp/sqrt(primary%K/primary%M), &
      'the primary: 2.5/sqrt(K/M)')
    if (wall%tangential%model == FRICTION_REGULARIZED .and. n > 0) then
      ! tanh friction is a viscous law of slope mu*F_n/v_slip near stick; a granule pair
      ! under the weight of the rows above relaxes its slip at rate
      ! lambda = mu*F_n/v_slip*(1/m + r^2/I)*2 = 2 d mu rows g/v_slip, d = m (1/m + r^2/I)
      ! the tangential mass divisor (3 for cylinders, 7/2 for spheres); RK4 needs
      ! lambda*dt < 2.78
      lam = 2.0_wp*wall%tangential%mass_divisor*max(wall%tangential%mu, gran%tangential%mu)* &
        rows*max(g, 1.0_wp)/wall%tangential%v_slip
      if (lam > 0.0_wp) call near_by(2.5_wp/lam, 'the regularized friction''s relaxation '// &
        'under the bed''s weight: 2.5/lambda')
    end if
    if (inp%dt > 0.0_wp) then
      st%dt = inp%dt
      if (st%dt > st%dt_stable .and. .not. inp%allow_unstable_dt) then
        call set_error(err, GD_UNSTABLE, 'run.dt = '//real_str(inp%dt)// &
          ' s is not allowed: it is above the stable step '//real_str(st%dt_stable)// &
          ' s, set by '//why//'; use run.dt <= '//real_str(st%dt_stable)// &
          ' or 0 for automatic (run.allow_unstable_dt = .true. steps past it, to measure'// &
          ' where a bed blows up)')
        return
      end if
    else if (n > 0) then
      dt_auto = st%t_c/contact_steps(st%integrator, tight, rated)
      dt_auto = min(dt_auto, dashpot_time(wall, st%v_impact)/steps_per_dashpot, &
                    dashpot_time(gran, st%v_impact)/steps_per_dashpot)
      if (st%integrator == INTEGRATOR_RK4) dt_auto = min(dt_auto, &
        friction_step(wall, st%v_impact), friction_step(gran, st%v_impact))
      dt_auto = min(dt_auto, torque_law_step(wall, .false.), torque_law_step(gran, .true.))
      st%dt = min(dt_auto, st%dt_stable, 0.5_wp*dt_near, period/2000.0_wp)
    else
      st%dt = min(period/2000.0_wp, 0.5_wp*dt_near)
    end if
    ! settling: done when the bed has stayed quiet for twice the period of its slowest
    ! vertical mode, a column of `rows` granules on the contact stiffness at the top
    ! (the softest, under one granule's weight), period (2 rows + 1) pi sqrt(m_p/k_lin)
    ! of a fixed-free chain; at least 2 ms, at most a quarter of settle_time
    if (n > 0) then
      delta = static_overlap(gran%normal, m_max*max(g, 1.0_wp))
      k_lin = stiffness_at(gran%normal, 1.0_wp, delta)
      st%settle_window = 2.0_wp*(2.0_wp*rows + 1.0_wp)*pi*sqrt(m_max/k_lin)
      st%settle_window = min(max(st%settle_window, 2.0e-3_wp), 0.25_wp*st%settle_time)
    end if
  contains
    !> A limit of the stable step [s] and what sets it (`why` names the lowest).
    subroutine bound_by(dt_limit, text)
      real(wp), intent(in) :: dt_limit
      character(len=*), intent(in) :: text
      if (dt_limit < st%dt_stable) then
        st%dt_stable = dt_limit; why = text
      end if
    end subroutine bound_by
    !> A limit near RK4's own bound [s]: one of the stable step's, and the automatic step
    !! keeps to half of the lowest (dt_near).
    subroutine near_by(dt_limit, text)
      real(wp), intent(in) :: dt_limit
      character(len=*), intent(in) :: text
      dt_near = min(dt_near, dt_limit)
      call bound_by(dt_limit, text)
    end subroutine near_by
  end subroutine make_step

  !> The largest impact speed v* [m/s] the drive and gravity can produce against the
  !! wall law `wall` (at least its reference speed), and whether it is `tight` (the bed
  !! meets it) or a loose bound (docs/model.md, Sect. 5).  Base drive: the container at
  !! the bare primary's resonance, (a/w) min(1/(2 xi_0), 100), xi_0 = C/(2 sqrt(K (M + m)))
  !! whatever the drive frequency (a stepped sine passes through it; the granules'
  !! effective mass moves it), loose.  Prescribed drive or measured signal (a its largest
  !! acceleration): a granule thrown off one wall at (1 + e) a/w meets the other wall, or
  !! one thrown the other way, at 2 (1 + e) a/w; a vertical drive above 1 g throws the
  !! bed off the floor for up to half a period, + g T/2; tight.
  pure subroutine impact_speed(wall, primary, drive, m_total, e_max, g, v, tight)
    type(contact_t), intent(in) :: wall
    type(primary_t), intent(in) :: primary
    type(drive_t), intent(in) :: drive
    real(wp), intent(in) :: m_total, e_max, g
    real(wp), intent(out) :: v
    logical, intent(out) :: tight
    real(wp) :: xi0, amplification
    if (drive%kind == DRIVE_BASE) then
      xi0 = primary%C/(2.0_wp*sqrt(primary%K*(primary%M + m_total)))
      amplification = max_amplification
      if (xi0 > 0.0_wp) amplification = min(1.0_wp/(2.0_wp*xi0), max_amplification)
      v = drive%a_drive/drive%omega*amplification
      tight = .false.
    else
      v = 2.0_wp*(1.0_wp + e_max)*drive%a_drive/drive%omega
      if (primary%vertical .and. drive%a_drive > g) v = v + g*pi/drive%omega
      tight = .true.
    end if
    v = max(wall%v_ref, v)
  end subroutine impact_speed

  !> Steps per Hertz contact at v*: by integrator, and whether v* bounds the impacts
  !! tightly (`impact_speed`), and whether a slip spring's energy is booked as a rate
  !! (`rated`: mindlin) [-].
  pure real(wp) function contact_steps(integrator, tight, rated) result(steps)
    integer, intent(in) :: integrator
    logical, intent(in) :: tight, rated
    if (integrator == INTEGRATOR_VERLET) then
      steps = merge(tight_verlet_steps, loose_verlet_steps, tight)
    else if (tight .and. rated) then
      steps = rated_rk4_steps
    else
      steps = merge(tight_rk4_steps, loose_rk4_steps, tight)
    end if
  end function contact_steps

  !> The step the friction law of `cp` allows under RK4 in impacts at v [m/s] [s] (huge
  !! where it sets none).  RK4 books the friction power at its four stages, which matches
  !! the work the force does only where the force is smooth over the step.  A slip of the
  !! contact point answers a tangential force through m_t = m_eff/mass_divisor; at the
  !! largest normal force F_peak (an undamped impact at v): 'regularized' is a viscous law
  !! of slope mu F_n/v_slip near stick, relaxing a slip in tau = v_slip m_t/(mu F_peak),
  !! and the step is at most 6 tau; under 'sgn' a sticking contact chatters, its slip
  !! jumping by mu F_peak dt/m_t each step, which the ledger books as a dissipation the
  !! motion never loses (first order in dt): that jump is at most 1e-3 v.  The history
  !! laws are smooth but for the cap, which the contact's own steps resolve.
  pure real(wp) function friction_step(cp, v) result(dt)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: m_t, f_peak
    dt = huge(1.0_wp)
    if (cp%tangential%mu <= 0.0_wp) return
    m_t = cp%m_eff/cp%tangential%mass_divisor
    f_peak = peak_force(cp, v)
    if (f_peak <= 0.0_wp) return
    select case (cp%tangential%model)
    case (FRICTION_REGULARIZED)
      dt = tanh_relaxations*cp%tangential%v_slip*m_t/(cp%tangential%mu*f_peak)
    case (FRICTION_SGN)
      dt = sgn_chatter*v*m_t/(cp%tangential%mu*f_peak)
    end select
  end function friction_step

  !> sum(1/I) [1/(kg m^2)] over the two bodies of a contact of law `cp`, each turning about
  !! its centre with I = m r^2/(d - 1) (d the tangential mass divisor, 1 + m r^2/I): at a
  !! wall (`pair` false: r = R_eff, m = m_eff, the wall does not turn) 1/I, between two
  !! equal granules (r = 2 R_eff, m = 2 m_eff) 2/I.
  pure real(wp) function turning_compliance(cp, pair) result(s)
    type(contact_t), intent(in) :: cp
    logical, intent(in) :: pair
    s = (cp%tangential%mass_divisor - 1.0_wp)/(cp%m_eff*cp%r_eff**2)
    if (pair) s = 0.25_wp*s
  end function turning_compliance

  !> The step the torque laws of `cp` (rolling and twisting resistance, 'sds') allow the
  !! automatic step [s] (huge without them).  Their springs turn the bodies at
  !! w^2 = k_roll R_eff^2 sum(1/I) (the rolling spring at the lever R_eff) and
  !! w^2 = k_twist sum(1/I), their dashpots relax that turning at lambda = gamma_roll
  !! R_eff^2 sum(1/I) and gamma_twist sum(1/I) (turning_compliance); the step is 0.5/w
  !! and 1/lambda, half the normal dashpot's bound near RK4's.  They set no stable step:
  !! each law's cap bounds what a coarse step does to its spring (spheres under a lid
  !! with k_roll = 1e9 N/m, w dt up to 3.9 under RK4 and Verlet: no blow-up, the ledger
  !! closing to 2e-2 where it closes to 4e-4 at 0.5/w).
  !! The 'marshall' twisting spring, k_t R_eff delta/2, is slower than the slip spring k_t
  !! by about delta/R_eff and is left to it.
  pure real(wp) function torque_law_step(cp, pair) result(dt)
    type(contact_t), intent(in) :: cp
    logical, intent(in) :: pair
    real(wp) :: w2, lam, s
    w2 = 0.0_wp; lam = 0.0_wp
    s = turning_compliance(cp, pair)
    if (cp%rolling%model == ROLLING_SDS) then
      w2 = cp%rolling%k*cp%r_eff**2*s
      lam = cp%rolling%gamma*cp%r_eff**2*s
    end if
    if (cp%twisting%model == TWISTING_SDS) then
      w2 = max(w2, cp%twisting%k*s)
      lam = max(lam, cp%twisting%gamma*s)
    end if
    dt = huge(1.0_wp)
    if (w2 > 0.0_wp) dt = 0.5_wp/sqrt(w2)
    if (lam > 0.0_wp) dt = min(dt, 1.0_wp/lam)
  end function torque_law_step

  !> The slip springs' stable step [s] under `integrator` for the wall law `wall` and the
  !! granules' `gran` in impacts at v [m/s] (docs/model.md, Sect. 5).  The stiffest
  !! network of slip springs is the densest packing of equal granules, z neighbours each
  !! (12 spheres, 6 discs); its fastest mode turns every granule the same way, each
  !! contact's slip 2 r (theta x n), at f = sqrt(z (d - 1) c/d) times one contact's
  !! omega_t = sqrt(k_t/m_t) (d = 1 + m r^2/I the tangential mass divisor, c the mean of
  !! |u x n|^2 over the contacts for a unit axis u: 2/3 in 3-D, 1 in 2-D): 2.39 for
  !! spheres, 2 for discs.  The dashpots are in proportion to the springs (c_t/k_t the
  !! same at every contact), so that mode is damped at f zeta_t.  The integrator is stable
  !! to omega dt below its interval at that damping (stability_interval); the step keeps
  !! slip_margin below it, for the wall's law and the granules' alike.  A 'mindlin'
  !! spring stiffens with the overlap: the network is taken at the peak of the law's
  !! reference impact (a bed's contacts hold the overlaps of its weight, far below an
  !! impact's), one contact alone (f = 1) at the peak of the fastest impact, v.
  pure real(wp) function slip_stable_step(integrator, sphere, wall, gran, v) result(dt)
    integer, intent(in) :: integrator
    logical, intent(in) :: sphere
    type(contact_t), intent(in) :: wall, gran
    real(wp), intent(in) :: v
    real(wp) :: f
    f = network_factor(sphere, gran%tangential%mass_divisor)
    dt = min(mode_step(wall, wall%v_ref, f), mode_step(gran, gran%v_ref, f), &
             mode_step(wall, v, 1.0_wp), mode_step(gran, v, 1.0_wp))/slip_margin
  contains
    !> The step at which `integrator` holds the mode `factor` times faster than one slip
    !! spring of law cp at the peak of an impact at speed u [m/s], and as many times more
    !! damped.
    pure real(wp) function mode_step(cp, u, factor) result(h)
      type(contact_t), intent(in) :: cp
      real(wp), intent(in) :: u, factor
      real(wp) :: w, zeta
      call slip_mode(cp, u, w, zeta)
      h = stability_interval(integrator, factor*zeta)/(factor*w)
    end function mode_step
  end function slip_stable_step

  !> The fastest mode of the densest network of slip springs over one contact's omega_t
  !! [-] (slip_stable_step), for spheres or discs of tangential mass divisor d.
  pure real(wp) function network_factor(sphere, d) result(f)
    logical, intent(in) :: sphere
    real(wp), intent(in) :: d
    if (sphere) then
      f = sqrt(densest_neighbours_sphere*(d - 1.0_wp)*(2.0_wp/3.0_wp)/d)
    else
      f = sqrt(densest_neighbours_disc*(d - 1.0_wp)/d)
    end if
  end function network_factor

  !> One contact's slip spring-mass under law `cp` at the peak of an impact at v [m/s]
  !! (gd_tangential's slip_spring_at): omega_t = sqrt(k_t/m_t) [rad/s], m_t = m_eff/d,
  !! and its damping ratio c_t/(2 sqrt(k_t m_t)) [-].
  pure subroutine slip_mode(cp, v, w, zeta)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp), intent(out) :: w, zeta
    real(wp) :: kt, ct, m_t
    m_t = cp%m_eff/cp%tangential%mass_divisor
    call slip_spring_at(cp%tangential, cp%normal, cp%m_eff, v, kt, cp%damping, ct)
    w = sqrt(kt/m_t)
    zeta = 0.0_wp
    if (kt > 0.0_wp) zeta = ct/(2.0_wp*sqrt(kt*m_t))
  end subroutine slip_mode

  !> The largest omega dt [-] at which `integrator` keeps a linear oscillator of damping
  !! ratio zeta from growing.  Velocity Verlet, its damping force at the half-step
  !! velocity (gd_verlet): the step's matrix has trace 2 - 2 zeta w - w^2 and determinant
  !! 1 - 2 zeta w (w = omega dt), stable to w = 2/(sqrt(1 + zeta^2) + zeta) (2 undamped).
  !! RK4: where its amplification 1 + z + z^2/2 + z^3/6 + z^4/24 at z = w lambda first
  !! reaches 1 in size, lambda = -zeta + i sqrt(1 - zeta^2), or beyond critical damping
  !! the faster root -zeta - sqrt(zeta^2 - 1) (2 sqrt(2) undamped, 2.96 at zeta = 0.15,
  !! 2.79 at zeta = 1).
  pure real(wp) function stability_interval(integrator, zeta) result(w)
    integer, intent(in) :: integrator
    real(wp), intent(in) :: zeta
    complex(wp) :: lam
    real(wp) :: lo, hi
    integer :: k
    if (integrator == INTEGRATOR_VERLET) then
      w = 2.0_wp/(sqrt(1.0_wp + zeta**2) + zeta)
      return
    end if
    if (zeta < 1.0_wp) then
      lam = cmplx(-zeta, sqrt(1.0_wp - zeta**2), wp)
    else
      lam = cmplx(-zeta - sqrt(zeta**2 - 1.0_wp), 0.0_wp, wp)
    end if
    lo = 0.0_wp; hi = 0.0_wp
    do k = 1, 4000                       ! the first w where it grows, to 1e-3 ...
      hi = 1.0e-3_wp*k
      if (abs(rk4_gain(hi*lam)) > 1.0_wp) exit
      lo = hi
    end do
    do k = 1, 40                         ! ... then to 1e-12 by bisection
      w = 0.5_wp*(lo + hi)
      if (abs(rk4_gain(w*lam)) > 1.0_wp) then
        hi = w
      else
        lo = w
      end if
    end do
    w = lo
  contains
    pure complex(wp) function rk4_gain(z)
      complex(wp), intent(in) :: z
      rk4_gain = 1.0_wp + z*(1.0_wp + z*(0.5_wp + z*(1.0_wp/6.0_wp + z/24.0_wp)))
    end function rk4_gain
  end function stability_interval

  !> The step's derived quantities, in the order of `step_info_names` (SI).
  pure function step_info(st) result(info)
    type(step_t), intent(in) :: st
    real(wp) :: info(4)
    info = [st%t_c, st%dt, st%dt_stable, st%v_impact]
  end function step_info
end module gd_step
