!> Tangential (friction) sub-models: Coulomb friction at a contact, with or without history.
!!
!! 'sgn' (the paper) and 'regularized' (tanh) are memoryless; 'history' (Cundall-Strack)
!! and 'linear_history' (LAMMPS) carry one slip displacement xi per contact (2-D) between
!! steps, which the stepper advances (d xi/dt = slip) and brings back within the Coulomb
!! cap (`project_history`).  A sub-model owns its parameters and their derivation
!! (`prepare_tangential`), its history size and the energy its spring stores.
module gd_tangential
  use gd_kinds, only: wp, pi
  implicit none
  private
  public :: tangential_t, friction_force, tangential_force, project_history, has_history
  public :: history_size, spring_energy, stored_energy, prepare_tangential
  public :: FRICTION_SGN, FRICTION_REGULARIZED, FRICTION_HISTORY, FRICTION_LINEAR_HISTORY

  integer, parameter :: FRICTION_SGN = 1          !! F_t = -mu F_n sgn(s), sgn(0) = 0 (paper)
  integer, parameter :: FRICTION_REGULARIZED = 2  !! F_t = -mu F_n tanh(s / v_slip)
  !> Cundall-Strack: tangential spring k_t and dashpot c_t on the slip displacement xi,
  !! the force capped at mu F_n.  Sticks truly (sgn and tanh chatter or creep there).
  integer, parameter :: FRICTION_HISTORY = 3
  !> LAMMPS `tangential linear_history` (Luding's rescaling): the same spring and dashpot,
  !! but while sliding the spring is reset so that spring plus dashpot sit at the cap,
  !! k_t xi = -(+-mu F_n) - c_t s, instead of the spring alone (FRICTION_HISTORY).
  integer, parameter :: FRICTION_LINEAR_HISTORY = 4

  !> Parameters of the friction of one contact.
  type :: tangential_t
    integer :: model = FRICTION_SGN
    real(wp) :: mu = 0.0_wp      !! Coulomb friction coefficient [-]
    real(wp) :: v_slip = 1.0_wp  !! regularisation velocity of tanh friction [m/s]
    real(wp) :: kt = 0.0_wp      !! tangential spring of the history laws [N/m]
    real(wp) :: ct = 0.0_wp      !! tangential dashpot of the history laws [N s/m]
  end type tangential_t

contains

  !> Does the law carry a slip spring (a contact history) between steps?
  pure logical function has_history(tp)
    type(tangential_t), intent(in) :: tp
    has_history = tp%model == FRICTION_HISTORY .or. tp%model == FRICTION_LINEAR_HISTORY
  end function has_history

  !> History entries a contact of this law keeps in the state (2-D: one slip displacement).
  pure integer function history_size(tp)
    type(tangential_t), intent(in) :: tp
    history_size = merge(1, 0, has_history(tp))
  end function history_size

  !> Energy stored in the slip spring(s) xi [m]: k_t xi^2/2 each [J].
  pure elemental real(wp) function spring_energy(tp, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: xi
    u = 0.5_wp*tp%kt*xi**2
  end function spring_energy

  !> Energy stored in the slip springs xi(:) [m] of many contacts of this law  [J]
  pure real(wp) function stored_energy(tp, xi) result(u)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: xi(:)
    u = 0.5_wp*tp%kt*sum(xi**2)
  end function stored_energy

  !> Tangential (friction) force along the contact tangent, opposing the slip `s`.
  pure elemental function friction_force(tp, fn, s) result(ft)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: fn   !! normal force [N]
    real(wp), intent(in) :: s    !! slip velocity of the granule's contact point [m/s]
    real(wp) :: ft               !! [N]
    select case (tp%model)
    case (FRICTION_REGULARIZED)
      ft = -tp%mu*fn*tanh(s/tp%v_slip)
    case default
      if (s > 0.0_wp) then
        ft = -tp%mu*fn
      else if (s < 0.0_wp) then
        ft = tp%mu*fn
      else
        ft = 0.0_wp
      end if
    end select
  end function friction_force

  !> Friction force, its dissipated power and the rate of the slip displacement.
  !!
  !! 'history', 'linear_history': F_t = -k_t xi - c_t s, |F_t| <= mu F_n; power = -F_t s - k_t xi s
  !! (work taken from the bodies minus the rate of the spring energy k_t xi^2/2),
  !! d(xi)/dt = s.  The spring is brought back to the cap by `project_history`
  !! once per step, and the energy it sheds there is booked as friction too.
  !! 'sgn', 'regularized': power = -F_t s, xi unused.
  pure subroutine tangential_force(tp, fn, s, xi, ft, power, dxi)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: fn      !! normal force [N]
    real(wp), intent(in) :: s       !! slip velocity [m/s]
    real(wp), intent(in) :: xi      !! slip displacement (history) [m]
    real(wp), intent(out) :: ft     !! tangential force on the granule [N]
    real(wp), intent(out) :: power  !! dissipated power [W]
    real(wp), intent(out) :: dxi    !! d(xi)/dt [m/s]
    real(wp) :: cap
    if (has_history(tp)) then
      ft = -tp%kt*xi - tp%ct*s
      cap = tp%mu*fn
      if (abs(ft) > cap) ft = sign(cap, ft)
      power = -ft*s - tp%kt*xi*s
      dxi = s
    else
      ft = friction_force(tp, fn, s)
      power = -ft*s
      dxi = 0.0_wp
    end if
  end subroutine tangential_force

  !> Bring the slip spring back within the Coulomb cap (contact open: to zero).
  !!
  !! 'history': the spring alone is capped, k_t |xi| <= mu F_n.  'linear_history'
  !! (LAMMPS): when spring plus dashpot exceed the cap, the spring is set so that
  !! -k_t xi - c_t s = +-mu F_n (the sign of the trial force).  The spring energy
  !! released, k_t (xi^2 - xi_new^2)/2, is returned to be booked as friction (for
  !! 'linear_history' it can be negative: the dashpot then loads the spring).
  pure subroutine project_history(tp, fn, active, s, xi, shed)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: fn        !! normal force [N]
    logical, intent(in) :: active     !! overlap > 0
    real(wp), intent(in) :: s         !! slip velocity [m/s] ('linear_history')
    real(wp), intent(inout) :: xi     !! [m]
    real(wp), intent(out) :: shed     !! spring energy released (dissipated) [J]
    real(wp) :: x_new, cap, trial
    shed = 0.0_wp
    cap = tp%mu*fn
    if (.not. active .or. fn <= 0.0_wp) then
      if (xi == 0.0_wp) return
      x_new = 0.0_wp
    else if (tp%model == FRICTION_LINEAR_HISTORY) then
      trial = -tp%kt*xi - tp%ct*s
      if (abs(trial) <= cap) return
      x_new = -(sign(cap, trial) + tp%ct*s)/tp%kt
    else if (tp%kt*abs(xi) > cap) then
      x_new = sign(cap/tp%kt, xi)
    else
      return
    end if
    shed = 0.5_wp*tp%kt*(xi*xi - x_new*x_new)
    xi = x_new
  end subroutine project_history

  !> The friction of a contact of reduced mass m_eff [kg] and Hertz stiffness k [N/m^1.5].
  !! History laws: k_t = ratio * (tangent normal stiffness at the peak of an impact at
  !! v_ref [m/s]); c_t gives the tangential spring-mass (m_eff/3: translation and rotation
  !! of cylinders) the damping ratio of a linear spring with restitution e.
  pure function prepare_tangential(model, mu, v_slip, ratio, e, m_eff, k, v_ref) result(tp)
    integer, intent(in) :: model
    real(wp), intent(in) :: mu, v_slip, ratio, e, m_eff, k, v_ref
    type(tangential_t) :: tp
    real(wp) :: d_peak, zeta
    tp%model = model
    tp%mu = mu
    tp%v_slip = v_slip
    d_peak = (1.25_wp*m_eff*v_ref**2/k)**0.4_wp
    tp%kt = ratio*1.5_wp*k*sqrt(d_peak)
    zeta = -log(e)/sqrt(pi**2 + log(e)**2)
    tp%ct = 2.0_wp*zeta*sqrt(tp%kt*m_eff/3.0_wp)
  end function prepare_tangential
end module gd_tangential
