!> Contact laws composed of a normal spring (gd_normal), a normal dashpot (gd_damping)
!! and a tangential friction (gd_tangential), in the spirit of LAMMPS's granular
!! sub-models.  Granule-granule and granule-wall contacts use the same code with their
!! own constants, prepared once for the contact's reduced radius and mass (gd_geometry;
!! docs/model.md, Sects. 2 and 3).
module gd_contact
  use gd_kinds, only: wp
  use gd_normal, only: normal_t, elastic_force, elastic_energy, hertz_normal
  use gd_damping, only: damping_t, damping_force, prepare_damping, collision, damping_memo_t, &
    DAMPING_TSUJI, scale_damping
  use gd_tangential, only: tangential_t, prepare_tangential, history_size, scale_tangential
  implicit none
  private
  public :: contact_t, make_contact, normal_force, contact_energy, contact_history, contact_time, &
    dashpot_time, law_for

  !> A contact law: its three parts, and the reduced radius and mass it was prepared for.
  type :: contact_t
    type(normal_t) :: normal
    type(damping_t) :: damping
    type(tangential_t) :: tangential
    logical :: no_tension = .true.  !! clip F_n at zero: a contact pushes, never pulls
    real(wp) :: r_eff = 0.0_wp      !! reduced radius [m]
    real(wp) :: m_eff = 0.0_wp      !! reduced mass [kg]
    !> what the law was made from, to make it again for another pair (`law_for`): the
    !! given spring [N/m^1.5] (0: Hertz), the effective modulus [Pa], the given dashpot
    !! [N s/m] (< 0: from the restitution), the impact speed of reference [m/s]
    real(wp) :: k_given = 0.0_wp, e_eff = 0.0_wp, c_given = -1.0_wp, v_ref = 1.0_wp
  end type contact_t

contains

  !> The law of a contact of reduced radius r_eff [m] and mass m_eff [kg]: Hertz spring
  !! (k_given [N/m^1.5] when > 0, else from the effective modulus e_eff [Pa]), the damping
  !! `damping_model` (c_given [N s/m] when >= 0 and linear, else from the restitution e),
  !! the friction `friction_model` (mu, v_slip [m/s], tangential stiffness ratio), the
  !! impact speed v_ref [m/s] that relates the dimensionless constants to the physical ones;
  !! `memo`: dampings found before (gd_damping).
  !! `mass_divisor`: m_eff over the tangential spring-mass (gd_tangential; default cylinders').
  pure subroutine make_contact(damping_model, friction_model, no_tension, k_given, e_eff, &
                               r_eff, m_eff, c_given, e, mu, v_slip, ratio, v_ref, cp, memo, &
                               mass_divisor)
    integer, intent(in) :: damping_model, friction_model
    logical, intent(in) :: no_tension
    real(wp), intent(in) :: k_given, e_eff, r_eff, m_eff, c_given, e, mu, v_slip, ratio, v_ref
    type(contact_t), intent(out) :: cp
    type(damping_memo_t), intent(inout), optional :: memo
    real(wp), intent(in), optional :: mass_divisor
    cp%no_tension = no_tension
    cp%r_eff = r_eff; cp%m_eff = m_eff
    cp%k_given = k_given; cp%e_eff = e_eff; cp%c_given = c_given; cp%v_ref = v_ref
    cp%normal = hertz_normal(k_given, e_eff, r_eff)
    call prepare_damping(damping_model, c_given, e, no_tension, m_eff, cp%normal%k, v_ref, &
                         cp%damping, memo)
    cp%tangential = prepare_tangential(friction_model, mu, v_slip, ratio, e, m_eff, &
      cp%normal%k, v_ref, mass_divisor)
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
    c%normal = hertz_normal(cp%k_given, cp%e_eff, r_eff)
    call scale_damping(c%damping, cp%c_given, m_eff, c%normal%k, cp%v_ref)
    call scale_tangential(c%tangential, m_eff, c%normal%k, cp%v_ref)
  end function law_for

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

  !> Energy stored by the normal spring at overlap delta [m] and elastic force fel [N] [J].
  pure real(wp) function contact_energy(cp, delta, fel) result(u)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: delta, fel
    u = elastic_energy(cp%normal, delta, fel)
  end function contact_energy

  !> History entries a contact of this law keeps in the state.
  pure integer function contact_history(cp)
    type(contact_t), intent(in) :: cp
    contact_history = history_size(cp%tangential)
  end function contact_history

  !> Hertz contact time at impact speed v [m/s]: t_c = s_c*(m_eff/k)^0.4*v^-0.2, undamped
  !! (s_c = 3.2181 from `collision`; = 2.87*(m^2/(R E^2 v))^(1/5) for k = 4/3 E sqrt(R)).  [s]
  pure function contact_time(cp, v) result(t_c)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: t_c
    real(wp) :: e, s_c
    call collision(0.0_wp, 0.0_wp, .false., e, s_c)
    t_c = s_c*(cp%m_eff/cp%normal%k)**0.4_wp*v**(-0.2_wp)
  end function contact_time

  !> Relaxation time m_eff/c_eff of the contact's dashpot [s] (huge without damping):
  !! c_eff = c for the linear law, c delta_max^(1/4) for Tsuji's, with delta_max the
  !! undamped Hertz overlap at impact speed v [m/s], (5 m_eff v^2/(4 k))^(2/5) (an upper bound).
  pure function dashpot_time(cp, v) result(t_d)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: v
    real(wp) :: t_d, c_eff
    c_eff = cp%damping%c
    if (cp%damping%model == DAMPING_TSUJI .and. cp%normal%k > 0.0_wp) &
      c_eff = cp%damping%c*(1.25_wp*cp%m_eff*v*v/cp%normal%k)**0.1_wp
    t_d = huge(1.0_wp)
    if (c_eff > 0.0_wp) t_d = cp%m_eff/c_eff
  end function dashpot_time
end module gd_contact
