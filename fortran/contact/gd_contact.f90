!> A contact law composed of sub-models chosen by name, in the spirit of LAMMPS's
!! `pair granular`: a normal spring (gd_normal), a normal dashpot (gd_damping) and a
!! tangential friction (gd_tangential).  Granule-granule and granule-wall contacts use
!! the same code with their own constants, prepared once for the contact's reduced
!! radius and mass (gd_geometry; docs/model.md, Sects. 2 and 3) and made again for a
!! pair of unequal granules (`law_for`).
!!
!! Besides the composition this module holds what every contact does the same way: the
!! normal force with its clip at zero (`no_tension`), one closed contact's forces and the
!! update of its history (`contact_force`), a contact that opens (`release`), and the
!! sums over contacts that the energy ledger takes (`tally_t`, `book`).  The reference
!! impact (`reference_velocity`) relates the dimensionless constants of the sub-models
!! to physical ones.
!!
!! A contact's history is a record (gd_state): the friction's slip spring, then the
!! springs of the laws that put a torque on the bodies beyond the friction's (rolling
!! and twisting resistance), only when the case has them (`torque_entries`).  The
!! contact loops call `contact_torque` for a closed contact of a law that has them
!! (`turns`) and `release_torques` for one that opened: a plain call a contact, beside
!! `contact_force` and `release`.
module gd_contact
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, check_positive, bad
  use gd_materials, only: materials_t
  use gd_normal, only: normal_input_t, normal_t, normal_fields, normal_namelist, normal_model, &
    prepare_normal, given_constant, elastic_force, elastic_energy, impact_time, NORMAL_HOOKE, &
    peak_overlap
  use gd_damping, only: damping_input_t, damping_t, damping_fields, damping_namelist, &
    damping_model, prepare_damping, scale_damping, damping_force, dashpot_rate, collision, &
    damping_memo_t, DAMPING_TSUJI
  use gd_tangential, only: tangential_input_t, tangential_t, tangential_fields, &
    tangential_namelist, tangential_model, prepare_tangential, scale_tangential, has_history, &
    spring_energy_at, spring_energy_3d, tangential_force, tangential_force_3d, project_history, &
    capped_force_3d, rotate_history, contact_spring_energy, FRICTION_HISTORY, &
    FRICTION_LINEAR_HISTORY
  use gd_rolling, only: rolling_input_t, rolling_t, rolling_fields, rolling_namelist, &
    rolling_model, prepare_rolling, rolling_entries, rolling_torque, rolling_torque_3d, &
    rolling_energy
  use gd_twisting, only: twisting_input_t, twisting_t, twisting_fields, twisting_namelist, &
    twisting_model, prepare_twisting, scale_twisting, twisting_entries, twisting_torque, &
    twisting_energy
  implicit none
  private
  public :: contact_input_t, contact_t, contact_fields, contact_namelist, contact_models
  public :: make_contact, law_for, wall_law, normal_force, contact_energy, contact_time, dashpot_time
  public :: contact_force, release, tally_t, contact_sums_t, start_sums, block_sums, book, &
    book_measures, pair_sums, add_sums
  public :: contact_models_of, torque_entries, contact_torque, release_torques, torque_energy
  public :: peak_force, restitution_bound
  public :: wall_sums, contact_info_names, contact_info_units, contact_info

  !> The contact laws as given: each sub-model's fields, the clip and the reference impact.
  type :: contact_input_t
    type(normal_input_t) :: normal
    type(damping_input_t) :: damping
    type(tangential_input_t) :: tangential
    type(rolling_input_t) :: rolling
    type(twisting_input_t) :: twisting
    logical :: no_tension = .true.
    real(wp) :: reference_velocity = 0.1_wp    !! [m/s]
  end type contact_input_t

  !> The sub-models a case chose, by their numbers (gd_normal, gd_damping, gd_tangential,
  !! gd_rolling, gd_twisting).
  type :: contact_models
    integer :: normal = 0, damping = 0, tangential = 0, rolling = 0, twisting = 0
  end type contact_models

  !> A contact law: its parts, and the reduced radius and mass it was prepared for.
  type :: contact_t
    type(normal_t) :: normal
    type(damping_t) :: damping
    type(tangential_t) :: tangential
    type(rolling_t) :: rolling
    type(twisting_t) :: twisting
    logical :: no_tension = .true.  !! clip F_n at zero: a contact pushes, never pulls
    real(wp) :: r_eff = 0.0_wp      !! reduced radius [m]
    real(wp) :: m_eff = 0.0_wp      !! reduced mass [kg]
    !> what the law was made from, to make it again for another pair (`law_for`): the
    !! normal law's given constant (0: from the materials), the effective modulus [Pa],
    !! the given dashpot [N s/m] (< 0: from the restitution), the impact speed of
    !! reference [m/s]
    real(wp) :: k_given = 0.0_wp, e_eff = 0.0_wp, c_given = -1.0_wp, v_ref = 1.0_wp
    !> the torque laws beyond the friction's: whether the law has any, and their springs'
    !! entries in a contact's record after the slip spring's (`torque_entries`)
    logical :: turns = .false.
    integer :: n_roll = 0, n_twist = 0
  end type contact_t

  !> Sums over the contacts besides their forces (pair contacts, then wall contacts).
  type :: tally_t
    real(wp) :: p_normal_granule = 0.0_wp, p_normal_wall = 0.0_wp     !! normal damping power [W]
    real(wp) :: p_friction_granule = 0.0_wp, p_friction_wall = 0.0_wp !! friction power [W]
    real(wp) :: shed_granule = 0.0_wp, shed_wall = 0.0_wp  !! energy shed by the caps' projection [J]
    real(wp) :: u_el = 0.0_wp    !! elastic energy of all contacts [J]
    real(wp) :: dmax = 0.0_wp    !! largest overlap [m]
    integer :: imax = 0          !! its granule
    !> Sum u_el and find dmax: a sample reads them; a step's evaluations, which do not,
    !! leave them at zero (the powers and the shed energy are summed always)
    logical :: measure = .true.
  end type tally_t

  !> What one loop over contacts adds up, kept in locals while it runs.
  type :: contact_sums_t
    real(wp) :: p_normal = 0.0_wp, p_friction = 0.0_wp, shed = 0.0_wp   !! [W], [W], [J]
    real(wp) :: u_el = 0.0_wp, dmax = 0.0_wp                            !! [J], [m]
    integer :: imax = 0
    logical :: measure = .true.       !! (the tally's: sum u_el, dmax)
  end type contact_sums_t

  !> The torques of one closed contact beyond its friction's (a disc's, a sphere's)
  interface contact_torque
    module procedure contact_torque_1d, contact_torque_3d
  end interface contact_torque

  !> One closed contact: a disc's (slip along its tangent) or a sphere's (slip vector)
  interface contact_force
    module procedure contact_force_1d, contact_force_3d
  end interface contact_force
  !> A contact that has opened
  interface release
    module procedure release_1d, release_3d
  end interface release
  !> The energy a closed contact stores: a disc's (slip along its tangent) or a sphere's
  interface contact_energy
    module procedure contact_energy_1d, contact_energy_3d
  end interface contact_energy

  character(len=*), parameter :: contact_info_names = 'k_wall k_granule c_wall c_granule '// &
    'alpha_wall alpha_granule kt_wall kt_granule ct_wall ct_granule'
  !> k_* is [N/m^1.5] for normal_law 'hertz' and [N/m] for 'hooke'; c_* is [N s/m] for
  !! damping_law 'linear' and [N s/m^1.25] for 'hertz'.
  character(len=*), parameter :: contact_info_units = 'N/m^n N/m^n N*s/m^p N*s/m^p - - '// &
    'N/m N/m N*s/m N*s/m'

contains

  subroutine contact_fields(fl)
    type(fields_t), intent(inout) :: fl
    call normal_fields(fl)
    call damping_fields(fl)
    call tangential_fields(fl)
    call rolling_fields(fl)
    call twisting_fields(fl)
    call describe(fl, 'contact', 'no_tension', '-', 'logical', '', &
      'F_n = max(F_n, 0): a contact pushes, never pulls')
    call describe(fl, 'contact', 'reference_velocity', 'm/s', '> 0', '', &
      'impact speed at which e fixes a linear c; floor of the dt impact speed')
  end subroutine contact_fields

  !> Read (nml) or write (echo) the contact laws' fields of &contact.
  subroutine contact_namelist(inp, err, nml, echo)
    type(contact_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    logical :: no_tension
    real(wp) :: reference_velocity
    namelist /contact/ no_tension, reference_velocity
    character(len=:), allocatable :: lines(:)
    character(len=*), parameter :: names = 'no_tension reference_velocity'
    character(len=msg_len) :: iomsg
    integer :: ios, u
    if (present(echo)) then
      call normal_namelist(inp%normal, err, echo=echo)
      call damping_namelist(inp%damping, err, echo=echo)
      call tangential_namelist(inp%tangential, err, echo=echo)
      call rolling_namelist(inp%rolling, err, echo=echo)
      call twisting_namelist(inp%twisting, err, echo=echo)
    else
      call normal_namelist(inp%normal, err, nml=nml)
      call damping_namelist(inp%damping, err, nml=nml)
      call tangential_namelist(inp%tangential, err, nml=nml)
      call rolling_namelist(inp%rolling, err, nml=nml)
      call twisting_namelist(inp%twisting, err, nml=nml)
    end if
    no_tension = inp%no_tension; reference_velocity = inp%reference_velocity
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%no_tension = no_tension; inp%reference_velocity = reference_velocity
  end subroutine contact_namelist

  !> The sub-models of `inp`, each checked (a refusal names the first field that fails).
  function contact_models_of(inp, err) result(models)
    type(contact_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    type(contact_models) :: models
    models%normal = normal_model(inp%normal, err)
    models%damping = damping_model(inp%damping, err)
    models%tangential = tangential_model(inp%tangential, err)
    models%rolling = rolling_model(inp%rolling, err)
    models%twisting = twisting_model(inp%twisting, models%tangential == FRICTION_HISTORY .or. &
                                     models%tangential == FRICTION_LINEAR_HISTORY, &
                                     inp%tangential%law, err)
    call check_positive(err, 'contact.reference_velocity', inp%reference_velocity, 'm/s')
    if (models%normal == NORMAL_HOOKE .and. models%damping == DAMPING_TSUJI) call bad(err, &
      'contact.damping_law = ''hertz'' is not allowed with normal_law = ''hooke'': Tsuji''s'// &
      ' dashpot is made for the Hertz spring, and on a linear spring the linear dashpot'// &
      ' (damping_law = ''linear'') already gives a restitution independent of the impact speed')
  end function contact_models_of

  !> The law of a contact (`wall`: granule-wall, else granule-granule) of reduced radius
  !! r_eff [m] and mass m_eff [kg] between bodies of the materials `mat` (gd_materials:
  !! the granules' and the walls'): the sub-models of `inp` with their constants for it;
  !! `mass_divisor`: m_eff over the tangential spring-mass (gd_tangential); `memo`:
  !! dampings found before (gd_damping).  `models` (absent: found and checked here,
  !! refusals into err); `dim`: the dimensions the granules move in (default 2), which
  !! size the torque laws' springs.
  subroutine make_contact(inp, wall, mat, r_eff, m_eff, mass_divisor, cp, err, memo, models, &
                          dim)
    type(contact_input_t), intent(in) :: inp
    logical, intent(in) :: wall
    type(materials_t), intent(in) :: mat
    real(wp), intent(in) :: r_eff, m_eff, mass_divisor
    type(contact_t), intent(out) :: cp
    type(error_t), intent(inout) :: err
    type(damping_memo_t), intent(inout), optional :: memo
    type(contact_models), intent(in), optional :: models
    integer, intent(in), optional :: dim
    type(contact_models) :: chosen
    real(wp) :: e
    integer :: d
    if (present(models)) then
      chosen = models
    else
      chosen = contact_models_of(inp, err)
    end if
    if (err%code /= 0) return
    e = merge(inp%damping%restitution_wall, inp%damping%restitution_granule, wall)
    cp%no_tension = inp%no_tension
    cp%r_eff = r_eff; cp%m_eff = m_eff
    cp%k_given = given_constant(inp%normal, wall)
    cp%e_eff = merge(mat%e_wall_pair, mat%e_pair, wall)
    cp%c_given = merge(inp%damping%viscous%c_wall, inp%damping%viscous%c_granule, wall)
    cp%v_ref = inp%reference_velocity
    cp%normal = prepare_normal(chosen%normal, cp%k_given, cp%e_eff, r_eff, m_eff, cp%v_ref)
    call prepare_damping(chosen%damping, cp%c_given, e, cp%no_tension, cp%normal, m_eff, &
                         cp%v_ref, cp%damping, memo)
    cp%tangential = prepare_tangential(chosen%tangential, inp%tangential, wall, e, mat, &
                                       cp%normal, r_eff, m_eff, cp%v_ref, mass_divisor)
    cp%rolling = prepare_rolling(chosen%rolling, inp%rolling)
    cp%twisting = prepare_twisting(chosen%twisting, inp%twisting, cp%tangential%kt, &
                                   cp%tangential%ct, cp%tangential%mu)
    d = 2
    if (present(dim)) d = dim
    call torque_entries(chosen, d, cp%n_roll, cp%n_twist)
    cp%turns = cp%n_roll + cp%n_twist > 0
  end subroutine make_contact

  !> The law `cp` made again for a contact of reduced radius r_eff [m] and mass m_eff
  !! [kg] (a pair of unequal granules, docs/model.md, Sect. 13): the same materials,
  !! restitution and friction, its spring, dashpot and tangential constants for that pair.
  pure function law_for(cp, r_eff, m_eff) result(c)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: r_eff, m_eff
    type(contact_t) :: c
    c = cp
    c%r_eff = r_eff; c%m_eff = m_eff
    c%normal = prepare_normal(cp%normal%model, cp%k_given, cp%e_eff, r_eff, m_eff, cp%v_ref)
    call scale_damping(c%damping, cp%c_given, c%normal, m_eff, cp%v_ref)
    call scale_tangential(c%tangential, c%normal, r_eff, m_eff, cp%v_ref)
    call scale_twisting(c%twisting, c%tangential%kt, c%tangential%ct, c%tangential%mu)
  end function law_for

  !> The law `cp` of a sphere at a plane wall made again for a wall whose curvature gives
  !! the contact the equivalent radius r_c [m] (gd_walls' `contact_radius`): its normal
  !! spring for r_c, with the dashpot that keeps its restitution; the plane wall's
  !! tangential spring and dashpot k_t, c_t kept (they are set from the reference impact
  !! on the plane wall), a tangential spring that follows the contact's radius made for r_c.
  pure function wall_law(cp, r_c) result(c)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: r_c
    type(contact_t) :: c
    c = law_for(cp, r_c, cp%m_eff)
    c%tangential%kt = cp%tangential%kt; c%tangential%ct = cp%tangential%ct
  end function wall_law

  !> Normal force magnitude for overlap `delta` > 0 and approach rate `ddelta`.
  pure subroutine normal_force(cp, delta, ddelta, fn, fel)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: delta    !! overlap [m], > 0
    real(wp), intent(in) :: ddelta   !! d(delta)/dt, approach positive [m/s]
    real(wp), intent(out) :: fn      !! total normal force, repulsive positive [N]
    real(wp), intent(out) :: fel     !! elastic part [N]
    real(wp) :: sd
    sd = sqrt(delta)
    fel = elastic_force(cp%normal, delta, sd)
    fn = fel + damping_force(cp%damping, sd, ddelta)
    if (cp%no_tension) fn = max(fn, 0.0_wp)
  end subroutine normal_force

  !> Energy stored by a disc's closed contact [J]: its normal spring at overlap delta [m]
  !! and elastic force fel [N], and a slip spring xi [m] whose stiffness follows the
  !! overlap (the slip springs of constant stiffness are summed with the state,
  !! gd_tangential's `stored_energy`).
  pure real(wp) function contact_energy_1d(cp, delta, fel, xi) result(u)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: delta, fel
    real(wp), intent(in) :: xi      !! its slip spring [m]
    u = elastic_energy(cp%normal, delta, fel) + contact_spring_energy(cp%tangential, delta, [xi])
  end function contact_energy_1d

  !> Energy stored by a sphere's closed contact [J], as `contact_energy_1d` with its slip
  !! spring xi [m] a vector.
  pure real(wp) function contact_energy_3d(cp, delta, fel, xi) result(u)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: delta, fel
    real(wp), intent(in) :: xi(3)
    u = elastic_energy(cp%normal, delta, fel) + contact_spring_energy(cp%tangential, delta, xi)
  end function contact_energy_3d

  !> The contact time of an undamped impact at speed v [m/s] on the law's spring [s]
  !! (Hertz: t_c = 3.2181 (m_eff/k)^0.4 v^-0.2 = 2.87 (m^2/(R E^2 v))^(1/5) for
  !! k = 4/3 E sqrt(R); `collision`).
  pure function contact_time(cp, v) result(t_c)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: t_c
    real(wp) :: e, s_c
    call collision(0.0_wp, 0.0_wp, .false., cp%normal%model, e, s_c)
    t_c = impact_time(cp%normal, s_c, cp%m_eff, v)
  end function contact_time

  !> Relaxation time m_eff/c_eff of the contact's dashpot [s] (huge without damping),
  !! c_eff its largest rate in an impact at v [m/s] (gd_damping's `dashpot_rate`).
  pure function dashpot_time(cp, v) result(t_d)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: t_d, c_eff
    c_eff = dashpot_rate(cp%damping, cp%normal, cp%m_eff, v)
    t_d = huge(1.0_wp)
    if (c_eff > 0.0_wp) t_d = cp%m_eff/c_eff
  end function dashpot_time

  !> The largest normal force of an undamped impact at v [m/s] on the law's spring [N]
  !! (Hertz: k delta_max^1.5, delta_max = (5 m_eff v^2/(4 k))^(2/5)).
  pure function peak_force(cp, v) result(f)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: f, delta
    delta = peak_overlap(cp%normal, cp%m_eff, v)
    f = elastic_force(cp%normal, delta, sqrt(delta))
  end function peak_force

  !> The largest restitution of the law's impacts [-]: e_given where the dashpot was made
  !! from it (Tsuji's always), else 1 (a given linear c: its restitution falls with the
  !! impact speed, 1 bounds it).
  pure function restitution_bound(cp, e_given) result(e)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: e_given
    real(wp) :: e
    e = 1.0_wp
    if (cp%damping%model == DAMPING_TSUJI .or. cp%c_given < 0.0_wp) e = e_given
  end function restitution_bound

  !> One closed contact of a disc (2-D): its normal force fn [N] (elastic part fel),
  !! with `project` its history xi first brought within the cap (the energy it sheds
  !! added to `shed` [J]), its friction force ft [N] and power pw [W], and the history's
  !! rate dxi, at overlap delta [m], approach rate ddelta [m/s] and slip s [m/s].  With
  !! h > 0 [s] the history first advances by s h (a velocity Verlet step, as LAMMPS), and
  !! the change of its energy since the last evaluation, at the overlap delta - h ddelta
  !! the step drifted from, is booked as energy shed.
  pure subroutine contact_force_1d(law, project, h, delta, ddelta, s, xi, dxi, fn, fel, ft, &
                                   pw, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, delta, ddelta, s
    real(wp), intent(inout) :: xi, shed
    real(wp), intent(out) :: dxi, fn, fel, ft, pw
    real(wp) :: released
    call normal_force(law, delta, ddelta, fn, fel)
    if (h > 0.0_wp .and. has_history(law%tangential)) then
      ! the spring's energy changes here, not at the rate k_t xi s: book the change
      ! (as energy shed, negative when loaded) and leave -F_t s as the power
      released = spring_energy_at(law%tangential, delta - h*ddelta, xi)
      xi = xi + s*h
      shed = shed + released - spring_energy_at(law%tangential, delta, xi)
    end if
    if (project) then
      call project_history(law%tangential, law%damping, delta, fn, .true., s, xi, released)
      shed = shed + released
    end if
    call tangential_force(law%tangential, law%damping, delta, ddelta, h > 0.0_wp, fn, s, xi, &
                          ft, pw, dxi)
  end subroutine contact_force_1d

  !> One closed contact of a sphere (3-D), as `contact_force_1d` with the slip vt [m/s]
  !! and the spring xi [m] vectors: with `project` the spring is first turned into the
  !! tangent plane of the unit normal n, then brought within the cap and the friction
  !! force taken from it in one pass (gd_tangential's `capped_force_3d`).
  pure subroutine contact_force_3d(law, project, h, delta, ddelta, vt, n, xi, dxi, fn, fel, &
                                   ft, pw, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, delta, ddelta, vt(3), n(3)
    real(wp), intent(inout) :: xi(3), shed
    real(wp), intent(out) :: dxi(3), fn, fel, ft(3), pw
    real(wp) :: released
    call normal_force(law, delta, ddelta, fn, fel)
    if (has_history(law%tangential)) then
      if (project) call rotate_history(n, xi)   ! its length, so its energy, kept
      if (h > 0.0_wp) then
        released = spring_3d(law, delta - h*ddelta, xi)
        xi = xi + vt*h
        shed = shed + released - spring_3d(law, delta, xi)
      end if
      if (project) then         ! capped, and its force from it, in one pass
        call capped_force_3d(law%tangential, law%damping, delta, ddelta, h > 0.0_wp, fn, vt, n, &
                             xi, ft, pw, dxi, released)
        shed = shed + released
        return
      end if
    end if
    call tangential_force_3d(law%tangential, law%damping, delta, ddelta, h > 0.0_wp, fn, vt, n, &
                             xi, ft, pw, dxi)
  end subroutine contact_force_3d

  !> A disc's contact that has opened: its history xi relaxes to zero, the energy it held
  !! added to `shed` [J].
  pure subroutine release_1d(law, xi, shed)
    type(contact_t), intent(in) :: law
    real(wp), intent(inout) :: xi, shed
    real(wp) :: released
    call project_history(law%tangential, law%damping, 0.0_wp, 0.0_wp, .false., 0.0_wp, xi, &
                         released)
    shed = shed + released
  end subroutine release_1d

  !> A sphere's contact that has opened: its spring relaxes to zero, the energy it held
  !! added to `shed` [J].
  pure subroutine release_3d(law, xi, shed)
    type(contact_t), intent(in) :: law
    real(wp), intent(inout) :: xi(3), shed
    if (xi(1) == 0.0_wp .and. xi(2) == 0.0_wp .and. xi(3) == 0.0_wp) return
    shed = shed + spring_energy_3d(law%tangential, 0.0_wp, xi)
    xi = 0.0_wp
  end subroutine release_3d

  !> Energy of a sphere's slip spring xi [m] at overlap delta [m]: k_t |xi|^2/2 with the
  !! contact's k_t  [J]
  pure real(wp) function spring_3d(law, delta, xi)
    type(contact_t), intent(in) :: law
    real(wp), intent(in) :: delta, xi(3)
    spring_3d = spring_energy_3d(law%tangential, delta, xi)
  end function spring_3d

  !> The sums of a loop over contacts, started from the tally of the loops before it (the
  !! elastic energy and the largest overlap run on across loops; the powers are the loop's).
  pure function start_sums(tally) result(acc)
    type(tally_t), intent(in) :: tally
    type(contact_sums_t) :: acc
    acc%u_el = tally%u_el; acc%dmax = tally%dmax; acc%imax = tally%imax
    acc%measure = tally%measure
  end function start_sums

  !> The sums of a loop cut into nb blocks (gd_blocks): the first block's started from the
  !! tally (start_sums), the later ones' from zero, every one measuring as the tally asks.
  pure function block_sums(tally, nb) result(sums)
    type(tally_t), intent(in) :: tally
    integer, intent(in) :: nb
    type(contact_sums_t) :: sums(nb)
    sums%measure = tally%measure
    sums(1) = start_sums(tally)
  end function block_sums

  !> Add one closed contact's powers to the sums: its normal force fn and elastic part
  !! fel [N] at approach rate ddelta [m/s] (normal damping power (fn - fel) ddelta), its
  !! friction power pw [W].
  pure subroutine book(acc, fn, fel, ddelta, pw)
    type(contact_sums_t), intent(inout) :: acc
    real(wp), intent(in) :: fn, fel, ddelta, pw
    acc%p_normal = acc%p_normal + (fn - fel)*ddelta   ! normal damping power >= 0
    acc%p_friction = acc%p_friction + pw
  end subroutine book

  !> Add one closed contact of granule i to the measures (when acc%measure): the energy
  !! u [J] its springs hold, its overlap delta [m].
  pure subroutine book_measures(acc, u, delta, i)
    type(contact_sums_t), intent(inout) :: acc
    real(wp), intent(in) :: u, delta
    integer, intent(in) :: i
    acc%u_el = acc%u_el + u
    if (delta > acc%dmax) then
      acc%dmax = delta; acc%imax = i
    end if
  end subroutine book_measures

  !> The sums `more` of a later block of a loop's contacts added to those before it, acc
  !! (gd_blocks): powers, energy shed and elastic energy summed, the largest overlap the
  !! first of the loop's largest, as one pass over the contacts in order keeps it.
  pure subroutine add_sums(acc, more)
    type(contact_sums_t), intent(inout) :: acc
    type(contact_sums_t), intent(in) :: more
    acc%p_normal = acc%p_normal + more%p_normal
    acc%p_friction = acc%p_friction + more%p_friction
    acc%shed = acc%shed + more%shed
    acc%u_el = acc%u_el + more%u_el
    if (more%dmax > acc%dmax) then
      acc%dmax = more%dmax; acc%imax = more%imax
    end if
  end subroutine add_sums

  !> The sums of the pair contacts into the tally.
  pure subroutine pair_sums(acc, tally)
    type(contact_sums_t), intent(in) :: acc
    type(tally_t), intent(inout) :: tally
    tally%p_normal_granule = acc%p_normal; tally%p_friction_granule = acc%p_friction
    tally%shed_granule = acc%shed
    tally%u_el = acc%u_el; tally%dmax = acc%dmax; tally%imax = acc%imax
  end subroutine pair_sums

  !> The sums of the wall contacts into the tally.
  pure subroutine wall_sums(acc, tally)
    type(contact_sums_t), intent(in) :: acc
    type(tally_t), intent(inout) :: tally
    tally%p_normal_wall = acc%p_normal; tally%p_friction_wall = acc%p_friction
    tally%shed_wall = acc%shed
    tally%u_el = acc%u_el; tally%dmax = acc%dmax; tally%imax = acc%imax
  end subroutine wall_sums

  !> The entries of the torque laws' springs in a contact's record, after the slip
  !! spring's, for the sub-models `models` of granules moving in dim dimensions:
  !! rolling's (n_roll) and twisting's (n_twist).
  pure subroutine torque_entries(models, dim, n_roll, n_twist)
    type(contact_models), intent(in) :: models
    integer, intent(in) :: dim
    integer, intent(out) :: n_roll, n_twist
    n_roll = rolling_entries(models%rolling, dim)
    n_twist = twisting_entries(models%twisting, dim)
  end subroutine torque_entries

  !> A disc's closed contact of law `law` (`turns`): the torque tq [N m] about z on body
  !! i (body j takes -tq) of the torque laws at normal force fn [N] and relative spin
  !! w_rel = omega_i - omega_j [rad/s], their springs `hist` (the record's entries after
  !! the slip spring) and their rates dhist, with `project` first brought within their
  !! caps, with h > 0 [s] first advanced by their rates times h (velocity Verlet); the
  !! power they dissipate pw [W], their springs' energy u [J]; the energy the caps and
  !! the advance shed added to `shed` [J].
  pure subroutine contact_torque_1d(law, project, h, fn, w_rel, hist, dhist, tq, pw, u, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, fn, w_rel
    real(wp), intent(inout) :: hist(:), shed
    real(wp), intent(out) :: dhist(:), tq, pw, u
    tq = 0.0_wp; pw = 0.0_wp; u = 0.0_wp
    dhist = 0.0_wp
    if (law%n_roll > 0) then
      call rolling_torque(law%rolling, project, h, fn, law%r_eff, w_rel, hist(1), dhist(1), tq, &
                          pw, shed)
      u = rolling_energy(law%rolling, hist(1:1))
    end if
  end subroutine contact_torque_1d

  !> A sphere's closed contact of law `law` (`turns`) as `contact_torque_1d`: overlap
  !! delta [m] and its rate ddelta [m/s], relative spin w_rel = omega_i - omega_j [rad/s]
  !! (a wall: omega_i), unit normal n into body i; the torque tq (3) [N m] on body i.
  pure subroutine contact_torque_3d(law, project, h, fn, delta, ddelta, w_rel, n, hist, dhist, &
                                    tq, pw, u, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, fn, delta, ddelta, w_rel(3), n(3)
    real(wp), intent(inout) :: hist(:), shed
    real(wp), intent(out) :: dhist(:), tq(3), pw, u
    real(wp) :: tt(3), pt
    integer :: k
    tq = 0.0_wp; pw = 0.0_wp; u = 0.0_wp
    dhist = 0.0_wp
    if (law%n_roll > 0) then
      call rolling_torque_3d(law%rolling, project, h, fn, law%r_eff, w_rel, n, hist(1:3), &
                             dhist(1:3), tq, pw, shed)
      u = rolling_energy(law%rolling, hist(1:3))
    end if
    if (law%n_twist > 0) then
      k = law%n_roll + 1
      call twisting_torque(law%twisting, project, h, fn, delta, ddelta, law%r_eff, w_rel, n, &
                           hist(k), dhist(k), tt, pt, shed)
      tq = tq + tt; pw = pw + pt
      u = u + twisting_energy(law%twisting, delta, law%r_eff, hist(k))
    end if
  end subroutine contact_torque_3d

  !> A contact of law `law` that has opened: its torque laws' springs `hist` (the
  !! record's entries after the slip spring) relax to zero, the energy they held added
  !! to `shed` [J].
  pure subroutine release_torques(law, hist, shed)
    type(contact_t), intent(in) :: law
    real(wp), intent(inout) :: hist(:), shed
    shed = shed + torque_energy(law, hist)
    hist = 0.0_wp
  end subroutine release_torques

  !> The energy held by the torque laws' springs `hist` of an open contact of law `law` [J].
  pure real(wp) function torque_energy(law, hist) result(u)
    type(contact_t), intent(in) :: law
    real(wp), intent(in) :: hist(:)
    u = 0.0_wp
    if (law%n_roll > 0) u = rolling_energy(law%rolling, hist(1:law%n_roll))
    if (law%n_twist > 0) u = u + twisting_energy(law%twisting, 0.0_wp, law%r_eff, &
                                                 hist(law%n_roll + 1))
  end function torque_energy

  !> The laws' derived constants, in the order of `contact_info_names` (SI).
  pure function contact_info(wall, gran) result(info)
    type(contact_t), intent(in) :: wall, gran
    real(wp) :: info(10)
    info = [wall%normal%k, gran%normal%k, wall%damping%c, gran%damping%c, &
      wall%damping%alpha, gran%damping%alpha, wall%tangential%kt, gran%tangential%kt, &
      wall%tangential%ct, gran%tangential%ct]
  end function contact_info
end module gd_contact
