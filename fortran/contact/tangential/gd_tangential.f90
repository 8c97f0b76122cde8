!> Tangential (friction) sub-models: Coulomb friction at a contact, with or without a
!! memory, chosen by name (`&contact friction_law`).
!!
!! 'sgn' (the paper) and 'regularized' (tanh) are memoryless (gd_coulomb); 'history'
!! (Cundall-Strack) and 'linear_history' (LAMMPS) carry a slip displacement xi per
!! contact between steps (gd_cundall), and so does 'mindlin' (LAMMPS's Mindlin spring,
!! its stiffness following the overlap, gd_mindlin), which the stepper advances
!! (d xi/dt = slip) and brings back within the Coulomb cap (`project_history`).  This
!! module registers the laws, reads the friction coefficients they share and dispatches
!! to them; every law keeps a slip slot per contact (zero for the memoryless ones), so a
!! state can be continued under any of them.
module gd_tangential
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, choice_text
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, bad, check_nonneg
  use gd_materials, only: materials_t
  use gd_normal, only: normal_t, peak_overlap
  use gd_damping, only: damping_t, damping_force, dashpot_rate
  use gd_coulomb, only: coulomb_input_t, coulomb_fields, coulomb_namelist, check_coulomb, &
    coulomb_force, coulomb_force_3d
  use gd_cundall, only: cundall_input_t, cundall_fields, cundall_namelist, check_cundall, &
    spring_force, spring_force_3d, cap_spring, cap_spring_3d, capped_spring_force_3d, &
    rotate_history, spring_damping_ratio, spring_constants
  use gd_mindlin, only: mindlin_input_t, mindlin_fields, mindlin_namelist, check_mindlin, &
    mindlin_coefficient, mindlin_stiffness, mindlin_energy, mindlin_force, mindlin_force_3d, &
    mindlin_cap, mindlin_cap_3d
  implicit none
  private
  public :: tangential_input_t, tangential_t, tangential_fields, tangential_namelist
  public :: tangential_model, prepare_tangential, scale_tangential, has_history, slip_spring_at
  public :: spring_energy, spring_energy_at, spring_energy_3d, stored_energy, contact_spring_energy
  public :: stored_energy_of
  public :: tangential_force, tangential_force_3d
  public :: project_history, project_history_3d, capped_force_3d, rotate_history, friction_laws
  public :: TANGENTIAL_MASS_CYLINDER, TANGENTIAL_MASS_SPHERE
  public :: FRICTION_SGN, FRICTION_REGULARIZED, FRICTION_HISTORY, FRICTION_LINEAR_HISTORY
  public :: FRICTION_MINDLIN

  !> The tangential spring-mass of a contact is m_eff over this: 1/m_t = 1/m + r^2/I,
  !! 3 for cylinders (I = m r^2/2), 7/2 for spheres (I = 2/5 m r^2)
  real(wp), parameter :: TANGENTIAL_MASS_CYLINDER = 3.0_wp, TANGENTIAL_MASS_SPHERE = 3.5_wp

  integer, parameter :: FRICTION_SGN = 1          !! F_t = -mu F_n sgn(s), sgn(0) = 0 (paper)
  integer, parameter :: FRICTION_REGULARIZED = 2  !! F_t = -mu F_n tanh(s / v_slip)
  integer, parameter :: FRICTION_HISTORY = 3      !! Cundall-Strack: the spring capped
  integer, parameter :: FRICTION_LINEAR_HISTORY = 4   !! LAMMPS: spring and dashpot capped
  integer, parameter :: FRICTION_MINDLIN = 5      !! k_t = 8 G* sqrt(R* delta), capped alone
  !> The registered laws, by name, in the order of their numbers
  character(len=*), parameter :: friction_laws = 'sgn regularized history linear_history '// &
    'mindlin'

  !> The friction as given: its law, the coefficients [-] and each law's fields.
  type :: tangential_input_t
    character(len=name_len) :: law = 'history'
    real(wp) :: mu_wall = 0.3_wp, mu_granule = 0.3_wp
    type(coulomb_input_t) :: coulomb
    type(cundall_input_t) :: cundall
    type(mindlin_input_t) :: mindlin
  end type tangential_input_t

  !> Parameters of the friction of one contact.
  type :: tangential_t
    integer :: model = FRICTION_SGN
    real(wp) :: mu = 0.0_wp      !! Coulomb friction coefficient [-]
    real(wp) :: v_slip = 1.0_wp  !! regularisation velocity of tanh friction [m/s]
    !> tangential spring of the history laws [N/m] (mindlin: at the peak of the reference
    !! impact)
    real(wp) :: kt = 0.0_wp
    real(wp) :: ct = 0.0_wp      !! tangential dashpot of the history laws [N s/m] (mindlin: 0)
    real(wp) :: ratio = 0.0_wp   !! k_t over the tangent normal stiffness at the impact peak [-]
    real(wp) :: zeta = 0.0_wp    !! damping ratio of the tangential spring-mass [-]
    real(wp) :: mass_divisor = TANGENTIAL_MASS_CYLINDER   !! m_eff / m_t [-]
    real(wp) :: g_eff = 0.0_wp   !! mindlin: the effective shear modulus G* [Pa]
    real(wp) :: k_mindlin = 0.0_wp   !! mindlin: K = 8 G* sqrt(R*), k_t = K sqrt(delta) [N/m^1.5]
    real(wp) :: xt = 0.0_wp      !! mindlin: c_t over the normal dashpot's coefficient [-]
  end type tangential_t

contains

  subroutine tangential_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'friction_law', '-', &
      "'history', 'linear_history', 'mindlin', 'sgn', 'regularized'", '', &
      '''history'' (Cundall-Strack spring capped at mu F_n), ''linear_history'' (LAMMPS:'// &
      ' spring + dashpot capped), ''mindlin'' (k_t = 8 G* sqrt(R* delta), capped as'// &
      ' ''history''), ''sgn'' (paper) or ''regularized'' (tanh)')
    call describe(fl, 'contact', 'mu_wall', '-', '>= 0', '', &
      'mu_a, granule-wall friction coefficient')
    call describe(fl, 'contact', 'mu_granule', '-', '>= 0', '', &
      'mu_b, granule-granule friction coefficient')
    call coulomb_fields(fl)
    call cundall_fields(fl)
    call mindlin_fields(fl)
  end subroutine tangential_fields

  !> Read (nml) or write (echo) the friction's fields of &contact.
  subroutine tangential_namelist(inp, err, nml, echo)
    type(tangential_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: friction_law
    real(wp) :: mu_wall, mu_granule
    namelist /contact/ friction_law, mu_wall, mu_granule
    character(len=:), allocatable :: lines(:)
    character(len=*), parameter :: names = 'friction_law mu_wall mu_granule'
    character(len=msg_len) :: iomsg
    integer :: ios, u
    friction_law = inp%law; mu_wall = inp%mu_wall; mu_granule = inp%mu_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      call coulomb_namelist(inp%coulomb, err, echo=echo)
      call cundall_namelist(inp%cundall, err, echo=echo)
      call mindlin_namelist(inp%mindlin, err, echo=echo)
      return
    end if
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%law = lower(friction_law); inp%mu_wall = mu_wall; inp%mu_granule = mu_granule
    call coulomb_namelist(inp%coulomb, err, nml=nml)
    call cundall_namelist(inp%cundall, err, nml=nml)
    call mindlin_namelist(inp%mindlin, err, nml=nml)
  end subroutine tangential_namelist

  !> The registered law of `inp`, its fields checked (0 and a refusal for an unknown name).
  integer function tangential_model(inp, err) result(model)
    type(tangential_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    model = 0
    call check_nonneg(err, 'contact.mu_wall', inp%mu_wall, '-')
    call check_nonneg(err, 'contact.mu_granule', inp%mu_granule, '-')
    call check_coulomb(inp%coulomb, err)
    select case (inp%law)
    case ('sgn'); model = FRICTION_SGN
    case ('regularized'); model = FRICTION_REGULARIZED
    case ('history'); model = FRICTION_HISTORY
    case ('linear_history'); model = FRICTION_LINEAR_HISTORY
    case ('mindlin'); model = FRICTION_MINDLIN
    case default
      call bad(err, 'contact.friction_law = '''//trim(inp%law)//''' is not allowed: it'// &
        ' must be '//choice_text(friction_laws))
    end select
    call check_cundall(inp%cundall, err)
    call check_mindlin(inp%mindlin, err)
  end function tangential_model

  !> The friction of law `model` of a contact (`wall`: granule-wall, else granule-granule)
  !! of reduced radius r_eff [m] and mass m_eff [kg] between bodies of the materials `mat`,
  !! on the spring `normal`, restitution e [-]; the history laws' k_t and c_t follow the
  !! impact at v_ref [m/s] (gd_cundall); `mass_divisor`: m_eff over the tangential
  !! spring-mass (default cylinders').
  pure function prepare_tangential(model, inp, wall, e, mat, normal, r_eff, m_eff, v_ref, &
                                   mass_divisor) result(tp)
    integer, intent(in) :: model
    type(tangential_input_t), intent(in) :: inp
    logical, intent(in) :: wall
    real(wp), intent(in) :: e, r_eff, m_eff, v_ref
    type(materials_t), intent(in) :: mat
    type(normal_t), intent(in) :: normal
    real(wp), intent(in), optional :: mass_divisor
    type(tangential_t) :: tp
    tp%model = model
    tp%mu = merge(inp%mu_wall, inp%mu_granule, wall)
    tp%v_slip = inp%coulomb%slip_velocity
    tp%ratio = inp%cundall%ratio
    if (present(mass_divisor)) tp%mass_divisor = mass_divisor
    tp%zeta = spring_damping_ratio(e)
    if (model == FRICTION_MINDLIN) then
      tp%g_eff = merge(mat%g_wall_pair, mat%g_pair, wall)
      tp%xt = inp%mindlin%damping_factor
    end if
    call scale_tangential(tp, normal, r_eff, m_eff, v_ref)
  end function prepare_tangential

  !> k_t and c_t of law tp (its ratio, zeta and mass divisor set) for a contact of reduced
  !! radius r_eff [m] and mass m_eff [kg] on the spring `normal`, at the reference impact
  !! speed v_ref [m/s].
  pure subroutine scale_tangential(tp, normal, r_eff, m_eff, v_ref)
    type(tangential_t), intent(inout) :: tp
    type(normal_t), intent(in) :: normal
    real(wp), intent(in) :: r_eff, m_eff, v_ref
    if (tp%model == FRICTION_MINDLIN) then      ! its spring at the reference impact's peak
      tp%k_mindlin = mindlin_coefficient(tp%g_eff, r_eff)
      call slip_spring_at(tp, normal, m_eff, v_ref, tp%kt)
      tp%ct = 0.0_wp
    else
      call spring_constants(tp%ratio, tp%zeta, tp%mass_divisor, normal, m_eff, v_ref, tp%kt, &
                            tp%ct)
    end if
  end subroutine scale_tangential

  !> The slip spring of law tp at the peak of an impact at v [m/s] on the spring `normal`
  !! of a contact of reduced mass m_eff [kg]: its stiffness kt [N/m] and, given the
  !! contact's dashpot dp, its dashpot ct [N s/m].  'mindlin' stiffens as the square root
  !! of the overlap and damps at x_t times the normal dashpot's rate there; the other
  !! laws' are constants.
  pure subroutine slip_spring_at(tp, normal, m_eff, v, kt, dp, ct)
    type(tangential_t), intent(in) :: tp
    type(normal_t), intent(in) :: normal
    real(wp), intent(in) :: m_eff, v
    real(wp), intent(out) :: kt
    type(damping_t), intent(in), optional :: dp
    real(wp), intent(out), optional :: ct
    if (tp%model == FRICTION_MINDLIN) then
      kt = mindlin_stiffness(tp%k_mindlin, peak_overlap(normal, m_eff, v))
      if (present(ct)) ct = tp%xt*dashpot_rate(dp, normal, m_eff, v)
    else
      kt = tp%kt
      if (present(ct)) ct = tp%ct
    end if
  end subroutine slip_spring_at

  !> Does the law carry a slip spring (a contact history) between steps?
  pure logical function has_history(tp)
    type(tangential_t), intent(in) :: tp
    has_history = tp%model == FRICTION_HISTORY .or. tp%model == FRICTION_LINEAR_HISTORY .or. &
      tp%model == FRICTION_MINDLIN
  end function has_history

  !> Energy stored in the slip spring(s) xi [m] of a contact whatever its overlap, k_t
  !! xi^2/2 each [J]: the springs of constant stiffness, and the spring of an opened or
  !! dropped contact.
  pure elemental real(wp) function spring_energy(tp, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: xi
    if (tp%model == FRICTION_MINDLIN) then    ! (k_t = 0 when open; closed: the contact's)
      u = 0.0_wp
    else
      u = 0.5_wp*tp%kt*xi**2
    end if
  end function spring_energy

  !> Energy stored in the slip spring(s) xi [m] of a disc's contact at overlap delta [m]
  !! (0: a contact that has opened) [J], k_t xi^2/2 each with the contact's k_t.
  pure elemental real(wp) function spring_energy_at(tp, delta, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: delta, xi
    if (tp%model == FRICTION_MINDLIN) then
      u = mindlin_energy(tp%k_mindlin, delta, xi*xi)
    else
      u = 0.5_wp*tp%kt*xi**2
    end if
  end function spring_energy_at

  !> Energy stored in a sphere's slip spring xi(3) [m] at overlap delta [m] (0: a contact
  !! that has opened), k_t |xi|^2/2 with the contact's k_t [J].
  pure real(wp) function spring_energy_3d(tp, delta, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: delta, xi(3)
    if (tp%model == FRICTION_MINDLIN) then
      u = mindlin_energy(tp%k_mindlin, delta, xi(1)**2 + xi(2)**2 + xi(3)**2)
    else
      u = 0.5_wp*tp%kt*(xi(1)**2 + xi(2)**2 + xi(3)**2)
    end if
  end function spring_energy_3d

  !> The energy [J] of a closed contact's slip spring xi(:) [m] (a disc's 1, a sphere's 3)
  !! at overlap delta [m] that is the contact's rather than the state's: a spring whose
  !! stiffness follows the overlap (mindlin); 0 for the springs of constant stiffness,
  !! whose energy `stored_energy` sums.
  pure real(wp) function contact_spring_energy(tp, delta, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: delta, xi(:)
    u = 0.0_wp
    if (tp%model == FRICTION_MINDLIN) u = mindlin_energy(tp%k_mindlin, delta, sum(xi**2))
  end function contact_spring_energy

  !> Energy stored in the slip springs xi(:) [m] of many contacts of this law, springs of
  !! constant stiffness (the energy of a spring that follows the overlap is its
  !! contact's, `spring_energy_at`)  [J]
  pure real(wp) function stored_energy(tp, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: xi(:)
    if (tp%model == FRICTION_MINDLIN) then
      u = 0.0_wp
    else
      u = 0.5_wp*tp%kt*sum(xi**2)
    end if
  end function stored_energy

  !> stored_energy of springs whose squares sum to sum_sq [m^2] (the caller's sum) [J].
  pure real(wp) function stored_energy_of(tp, sum_sq) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: sum_sq
    if (tp%model == FRICTION_MINDLIN) then
      u = 0.0_wp
    else
      u = 0.5_wp*tp%kt*sum_sq
    end if
  end function stored_energy_of

  !> Friction force, its power and the rate of the slip displacement, 2-D: at normal
  !! force fn [N], slip s [m/s] and slip displacement xi [m] (history laws) of a contact
  !! of overlap delta [m], approach rate ddelta [m/s] and normal dashpot dp (a law may
  !! follow them).  The power is the work the force takes from the bodies, -F_t s, for
  !! every law whose spring has a constant stiffness: the change of such a spring's
  !! energy is booked from the spring itself (RK4: the steppers' `slip_spring_energies`
  !! at each step's ends; velocity Verlet, `advanced`: where the caller advances it by
  !! the step's slip), never as the rate k_t xi s, whose quadrature loses the spring's
  !! energy when the slip starts and stops within a step.  mindlin's spring, whose
  !! stiffness follows the overlap, books the rate of its energy here.
  pure subroutine tangential_force(tp, dp, delta, ddelta, advanced, fn, s, xi, ft, power, dxi)
    type(tangential_t), intent(in) :: tp
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: delta, ddelta, fn, s, xi
    logical, intent(in) :: advanced
    real(wp), intent(out) :: ft, power, dxi   !! [N], [W], [m/s]
    if (tp%model == FRICTION_MINDLIN) then
      call mindlin_force(tp%k_mindlin, tp%xt, tp%mu, damping_force(dp, sqrt(delta), 1.0_wp), &
                         delta, ddelta, advanced, abs(fn), s, xi, ft, power, dxi)
    else if (has_history(tp)) then
      call spring_force(tp%kt, tp%ct, tp%mu, fn, s, xi, ft, power, dxi)
      power = -ft*s
    else
      ft = coulomb_force(tp%model == FRICTION_REGULARIZED, tp%mu, tp%v_slip, fn, s)
      power = -ft*s
      dxi = 0.0_wp
    end if
  end subroutine tangential_force

  !> 3-D: the friction force vector ft [N], its power [W] and the slip springs' rate
  !! dxi [m/s], the slip vt [m/s] in the tangent plane of normal n, the spring xi [m]; the
  !! rest as `tangential_force`.
  pure subroutine tangential_force_3d(tp, dp, delta, ddelta, advanced, fn, vt, n, xi, ft, &
                                      power, dxi)
    type(tangential_t), intent(in) :: tp
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: delta, ddelta, fn, vt(3), n(3), xi(3)
    logical, intent(in) :: advanced
    real(wp), intent(out) :: ft(3), power, dxi(3)
    if (tp%model == FRICTION_MINDLIN) then
      call mindlin_force_3d(tp%k_mindlin, tp%xt, tp%mu, damping_force(dp, sqrt(delta), 1.0_wp), &
                            delta, ddelta, advanced, fn, vt, n, xi, ft, power, dxi)
    else if (has_history(tp)) then
      call spring_force_3d(tp%kt, tp%ct, tp%mu, fn, vt, n, xi, ft, power, dxi)
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
    else
      call coulomb_force_3d(tp%model == FRICTION_REGULARIZED, tp%mu, tp%v_slip, fn, vt, ft)
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
      dxi = 0.0_wp
    end if
  end subroutine tangential_force_3d

  !> 3-D, a closed contact's spring xi [m] (turned into the tangent plane of n) brought
  !! within the Coulomb cap, the energy released into `shed` [J], and the friction force
  !! ft [N], its power [W] and the spring's rate dxi [m/s] from it: `project_history_3d`
  !! then `tangential_force_3d`, the Cundall-Strack laws of a pressed contact (fn > 0) in
  !! one pass (gd_cundall's `capped_spring_force_3d`).
  pure subroutine capped_force_3d(tp, dp, delta, ddelta, advanced, fn, vt, n, xi, ft, power, &
                                  dxi, shed)
    type(tangential_t), intent(in) :: tp
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: delta, ddelta, fn, vt(3), n(3)
    logical, intent(in) :: advanced
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: ft(3), power, dxi(3), shed
    if ((tp%model == FRICTION_HISTORY .or. tp%model == FRICTION_LINEAR_HISTORY) .and. &
        fn > 0.0_wp) then
      call capped_spring_force_3d(tp%kt, tp%ct, tp%mu, tp%model == FRICTION_LINEAR_HISTORY, &
                                  fn, vt, xi, ft, shed)
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
      dxi = vt
    else
      call project_history_3d(tp, dp, delta, fn, .true., vt, xi, shed)
      call tangential_force_3d(tp, dp, delta, ddelta, advanced, fn, vt, n, xi, ft, power, dxi)
    end if
  end subroutine capped_force_3d

  !> Bring the slip spring xi [m] of a contact of overlap delta [m] and normal dashpot dp
  !! back within the Coulomb cap (contact open: to zero), the energy released into `shed`
  !! [J] (gd_cundall's `cap_spring`).
  pure subroutine project_history(tp, dp, delta, fn, active, s, xi, shed)
    type(tangential_t), intent(in) :: tp
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: delta, fn, s
    logical, intent(in) :: active
    real(wp), intent(inout) :: xi
    real(wp), intent(out) :: shed
    if (tp%model == FRICTION_MINDLIN) then
      call mindlin_cap(tp%k_mindlin, tp%mu, delta, fn, active, xi, shed)
    else
      call cap_spring(tp%kt, tp%ct, tp%mu, tp%model == FRICTION_LINEAR_HISTORY, fn, active, s, &
                      xi, shed)
    end if
  end subroutine project_history

  !> 3-D `project_history`.
  pure subroutine project_history_3d(tp, dp, delta, fn, active, vt, xi, shed)
    type(tangential_t), intent(in) :: tp
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: delta, fn, vt(3)
    logical, intent(in) :: active
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: shed
    if (tp%model == FRICTION_MINDLIN) then
      call mindlin_cap_3d(tp%k_mindlin, tp%mu, delta, fn, active, xi, shed)
    else
      call cap_spring_3d(tp%kt, tp%ct, tp%mu, tp%model == FRICTION_LINEAR_HISTORY, fn, active, &
                         vt, xi, shed)
    end if
  end subroutine project_history_3d
end module gd_tangential
