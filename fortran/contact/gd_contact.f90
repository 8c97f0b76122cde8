!> Contact laws: Hertz normal spring with linear or Tsuji damping, Coulomb friction.
!!
!! Each law is a small pure function over a `contact_t` parameter record, in
!! the spirit of LAMMPS GRANULAR sub-models.  Granule-granule and
!! granule-wall contacts use the same code with their own constants
!! (MODEL.md Sect. 2).
module gd_contact
  use gd_kinds, only: wp
  implicit none
  private
  public :: contact_t, normal_force, friction_force, tangential_force, project_history
  public :: effective_modulus, hertz_stiffness, collision, damping_for_restitution
  public :: LAW_LINEAR, LAW_HERTZ, FRICTION_SGN, FRICTION_REGULARIZED, FRICTION_HISTORY
  public :: FRICTION_LINEAR_HISTORY, has_history

  integer, parameter :: LAW_LINEAR = 1   !! F_n = k delta^1.5 + c ddelta        (paper)
  integer, parameter :: LAW_HERTZ = 2    !! F_n = k delta^1.5 + c delta^0.25 ddelta (Tsuji)
  integer, parameter :: FRICTION_SGN = 1          !! F_t = -mu F_n sgn(s), sgn(0) = 0 (paper)
  integer, parameter :: FRICTION_REGULARIZED = 2  !! F_t = -mu F_n tanh(s / v_slip)
  !> Cundall-Strack: tangential spring k_t and dashpot c_t on the slip displacement xi,
  !! the force capped at mu F_n.  Sticks truly (sgn and tanh chatter or creep there).
  integer, parameter :: FRICTION_HISTORY = 3
  !> LAMMPS `tangential linear_history` (Luding's rescaling): the same spring and dashpot,
  !! but while sliding the spring is reset so that spring plus dashpot sit at the cap,
  !! k_t xi = -(+-mu F_n) - c_t s, instead of the spring alone (FRICTION_HISTORY).
  integer, parameter :: FRICTION_LINEAR_HISTORY = 4

  !> Constants of one kind of contact (granule-granule or granule-wall).
  type :: contact_t
    real(wp) :: k = 0.0_wp       !! Hertz stiffness [N/m^1.5]
    real(wp) :: c = 0.0_wp       !! damping: linear [N s/m]; hertz: alpha*sqrt(m_eff*k) [N s/m^1.25]
    real(wp) :: alpha = 0.0_wp   !! dimensionless damping (see `collision`) [-]
    real(wp) :: m_eff = 0.0_wp   !! effective mass [kg]
    real(wp) :: mu = 0.0_wp      !! Coulomb friction coefficient [-]
    real(wp) :: v_slip = 1.0_wp  !! regularisation velocity of tanh friction [m/s]
    real(wp) :: kt = 0.0_wp      !! tangential spring of 'history' friction [N/m]
    real(wp) :: ct = 0.0_wp      !! tangential dashpot of 'history' friction [N s/m]
    integer :: damping_law = LAW_LINEAR
    integer :: friction_law = FRICTION_SGN
    logical :: no_tension = .true.  !! clip F_n at zero: a contact pushes, never pulls
  end type contact_t

contains

  !> Normal force magnitude for overlap `delta` > 0 and approach rate `ddelta`.
  pure subroutine normal_force(cp, delta, ddelta, fn, fel)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: delta    !! overlap [m], > 0
    real(wp), intent(in) :: ddelta   !! d(delta)/dt, approach positive [m/s]
    real(wp), intent(out) :: fn      !! total normal force, repulsive positive [N]
    real(wp), intent(out) :: fel     !! elastic part k*delta^1.5 [N]
    real(wp) :: sd
    sd = sqrt(delta)
    fel = cp%k*delta*sd
    select case (cp%damping_law)
    case (LAW_HERTZ)
      fn = fel + cp%c*sqrt(sd)*ddelta
    case default
      fn = fel + cp%c*ddelta
    end select
    if (cp%no_tension) fn = max(fn, 0.0_wp)
  end subroutine normal_force

  !> Does the law carry a slip spring (a contact history) between steps?
  pure logical function has_history(cp)
    type(contact_t), intent(in) :: cp
    has_history = cp%friction_law == FRICTION_HISTORY .or. &
      cp%friction_law == FRICTION_LINEAR_HISTORY
  end function has_history

  !> Tangential (friction) force along the contact tangent, opposing the slip `s`.
  pure elemental function friction_force(cp, fn, s) result(ft)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: fn   !! normal force [N]
    real(wp), intent(in) :: s    !! slip velocity of the granule's contact point [m/s]
    real(wp) :: ft               !! [N]
    select case (cp%friction_law)
    case (FRICTION_REGULARIZED)
      ft = -cp%mu*fn*tanh(s/cp%v_slip)
    case default
      if (s > 0.0_wp) then
        ft = -cp%mu*fn
      else if (s < 0.0_wp) then
        ft = cp%mu*fn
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
  pure subroutine tangential_force(cp, fn, s, xi, ft, power, dxi)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: fn      !! normal force [N]
    real(wp), intent(in) :: s       !! slip velocity [m/s]
    real(wp), intent(in) :: xi      !! slip displacement (history) [m]
    real(wp), intent(out) :: ft     !! tangential force on the granule [N]
    real(wp), intent(out) :: power  !! dissipated power [W]
    real(wp), intent(out) :: dxi    !! d(xi)/dt [m/s]
    real(wp) :: cap
    if (has_history(cp)) then
      ft = -cp%kt*xi - cp%ct*s
      cap = cp%mu*fn
      if (abs(ft) > cap) ft = sign(cap, ft)
      power = -ft*s - cp%kt*xi*s
      dxi = s
    else
      ft = friction_force(cp, fn, s)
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
  pure subroutine project_history(cp, fn, active, s, xi, shed)
    type(contact_t), intent(in) :: cp
    real(wp), intent(in) :: fn        !! normal force [N]
    logical, intent(in) :: active     !! overlap > 0
    real(wp), intent(in) :: s         !! slip velocity [m/s] ('linear_history')
    real(wp), intent(inout) :: xi     !! [m]
    real(wp), intent(out) :: shed     !! spring energy released (dissipated) [J]
    real(wp) :: x_new, cap, trial
    shed = 0.0_wp
    cap = cp%mu*fn
    if (.not. active .or. fn <= 0.0_wp) then
      if (xi == 0.0_wp) return
      x_new = 0.0_wp
    else if (cp%friction_law == FRICTION_LINEAR_HISTORY) then
      trial = -cp%kt*xi - cp%ct*s
      if (abs(trial) <= cap) return
      x_new = -(sign(cap, trial) + cp%ct*s)/cp%kt
    else if (cp%kt*abs(xi) > cap) then
      x_new = sign(cap/cp%kt, xi)
    else
      return
    end if
    shed = 0.5_wp*cp%kt*(xi*xi - x_new*x_new)
    xi = x_new
  end subroutine project_history

  !> 1/E_eff = (1 - nu1^2)/E1 + (1 - nu2^2)/E2  [Pa]
  pure function effective_modulus(e1, nu1, e2, nu2) result(e_eff)
    real(wp), intent(in) :: e1, nu1, e2, nu2
    real(wp) :: e_eff
    e_eff = 1.0_wp/((1.0_wp - nu1**2)/e1 + (1.0_wp - nu2**2)/e2)
  end function effective_modulus

  !> Hertz constant k = (4/3) E_eff sqrt(R_eff)  [N/m^1.5]
  pure function hertz_stiffness(e_eff, r_eff) result(k)
    real(wp), intent(in) :: e_eff, r_eff
    real(wp) :: k
    k = 4.0_wp/3.0_wp*e_eff*sqrt(r_eff)
  end function hertz_stiffness

  !> One head-on collision in dimensionless form.
  !!
  !! With delta = L u, t = T s, L^2.5 = m v0^2/k and T = L/v0, the contact
  !! m delta'' + c delta^p delta' + k delta^1.5 = 0 becomes
  !! u'' + a u^p u' + u^1.5 = 0, u(0) = 0, u'(0) = 1, where
  !! a = c T/m (p = 0, linear law) or a = alpha, c = alpha sqrt(m k) (p = 1/4,
  !! Tsuji: restitution independent of v0).  Returns the restitution e = -u'
  !! at separation and the dimensionless contact time s_c (t_c = s_c T).
  !! Separation is u = 0, or, with no tension, the moment the force reaches zero.
  pure subroutine collision(a, p, no_tension, e, s_c)
    real(wp), intent(in) :: a, p
    logical, intent(in) :: no_tension
    real(wp), intent(out) :: e, s_c
    real(wp), parameter :: h = 1.0e-3_wp
    real(wp) :: u, v, s, k1u, k1v, k2u, k2v, k3u, k3v, k4u, k4v, u0, v0, f0, f1, frac
    integer :: it
    u = 0.0_wp; v = 1.0_wp; s = 0.0_wp
    e = 0.0_wp; s_c = 0.0_wp
    do it = 1, 10000000
      u0 = u; v0 = v; f0 = force(u0, v0)
      call deriv(u, v, k1u, k1v)
      call deriv(u + 0.5_wp*h*k1u, v + 0.5_wp*h*k1v, k2u, k2v)
      call deriv(u + 0.5_wp*h*k2u, v + 0.5_wp*h*k2v, k3u, k3v)
      call deriv(u + h*k3u, v + h*k3v, k4u, k4v)
      u = u + h/6.0_wp*(k1u + 2.0_wp*k2u + 2.0_wp*k3u + k4u)
      v = v + h/6.0_wp*(k1v + 2.0_wp*k2v + 2.0_wp*k3v + k4v)
      s = s + h
      if (u <= 0.0_wp) then               ! back at the surface: interpolate to u = 0
        frac = u0/(u0 - u)
        e = -(v0 + frac*(v - v0)); s_c = s - h + frac*h
        return
      end if
      if (no_tension .and. v < 0.0_wp) then
        f1 = force(u, v)
        if (f1 <= 0.0_wp) then            ! the contact would pull: it separates here
          frac = merge(f0/(f0 - f1), 1.0_wp, f0 > 0.0_wp)
          e = -(v0 + frac*(v - v0)); s_c = s - h + frac*h
          return
        end if
      end if
      if (v > 0.0_wp .and. u < 1.0e-12_wp .and. s > 1.0_wp) return  ! overdamped: stuck, e = 0
    end do
  contains
    pure function force(uu, vv) result(f)
      real(wp), intent(in) :: uu, vv
      real(wp) :: f
      real(wp) :: up
      up = max(uu, 0.0_wp)
      f = up*sqrt(up) + a*up**p*vv
    end function force
    pure subroutine deriv(uu, vv, du, dv)
      real(wp), intent(in) :: uu, vv
      real(wp), intent(out) :: du, dv
      real(wp) :: f
      f = force(uu, vv)
      if (no_tension) f = max(f, 0.0_wp)
      du = vv
      dv = -f
    end subroutine deriv
  end subroutine collision

  !> Dimensionless damping `a` that gives restitution `e_target` (bisection on `collision`).
  pure function damping_for_restitution(e_target, p, no_tension) result(a)
    real(wp), intent(in) :: e_target   !! in (0, 1]
    real(wp), intent(in) :: p          !! 0 (linear) or 0.25 (hertz)
    logical, intent(in) :: no_tension
    real(wp) :: a
    real(wp) :: lo, hi, e, s_c
    integer :: it
    a = 0.0_wp
    if (e_target >= 1.0_wp) return
    lo = 0.0_wp; hi = 1.0_wp
    do it = 1, 60
      call collision(hi, p, no_tension, e, s_c)
      if (e < e_target) exit
      lo = hi; hi = 2.0_wp*hi
    end do
    do it = 1, 60
      a = 0.5_wp*(lo + hi)
      call collision(a, p, no_tension, e, s_c)
      if (e > e_target) then
        lo = a
      else
        hi = a
      end if
      if (hi - lo <= 1.0e-12_wp*hi) exit
    end do
    a = 0.5_wp*(lo + hi)
  end function damping_for_restitution
end module gd_contact
