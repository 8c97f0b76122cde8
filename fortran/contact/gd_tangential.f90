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
  public :: history_size, spring_energy, stored_energy, prepare_tangential, scale_tangential
  public :: tangential_force_3d, project_history_3d, rotate_history, TANGENTIAL_MASS_CYLINDER
  public :: TANGENTIAL_MASS_SPHERE

  !> The tangential spring-mass of a contact is m_eff over this: 1/m_t = 1/m + r^2/I,
  !! 3 for cylinders (I = m r^2/2), 7/2 for spheres (I = 2/5 m r^2)
  real(wp), parameter :: TANGENTIAL_MASS_CYLINDER = 3.0_wp, TANGENTIAL_MASS_SPHERE = 3.5_wp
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
    real(wp) :: ratio = 0.0_wp   !! k_t over the tangent normal stiffness at the impact peak [-]
    real(wp) :: zeta = 0.0_wp    !! damping ratio of the tangential spring-mass [-]
    real(wp) :: mass_divisor = TANGENTIAL_MASS_CYLINDER   !! m_eff / m_t [-]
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
  !! v_ref [m/s]); c_t gives the tangential spring-mass (m_eff/3 for cylinders, 2 m_eff/7
  !! for spheres: translation and rotation; `mass_divisor`, default 3) the damping ratio of
  !! a linear spring with restitution e.
  pure function prepare_tangential(model, mu, v_slip, ratio, e, m_eff, k, v_ref, mass_divisor) &
    result(tp)
    integer, intent(in) :: model
    real(wp), intent(in) :: mu, v_slip, ratio, e, m_eff, k, v_ref
    real(wp), intent(in), optional :: mass_divisor
    type(tangential_t) :: tp
    tp%model = model
    tp%mu = mu
    tp%v_slip = v_slip
    tp%ratio = ratio
    if (present(mass_divisor)) tp%mass_divisor = mass_divisor
    tp%zeta = -log(e)/sqrt(pi**2 + log(e)**2)
    call scale_tangential(tp, m_eff, k, v_ref)
  end function prepare_tangential

  !> k_t and c_t of law tp (its ratio, zeta and mass divisor set) for a contact of reduced
  !! mass m_eff [kg] and Hertz stiffness k [N/m^1.5] at impact speed v_ref [m/s].
  pure subroutine scale_tangential(tp, m_eff, k, v_ref)
    type(tangential_t), intent(inout) :: tp
    real(wp), intent(in) :: m_eff, k, v_ref
    real(wp) :: d_peak
    d_peak = (1.25_wp*m_eff*v_ref**2/k)**0.4_wp
    tp%kt = tp%ratio*1.5_wp*k*sqrt(d_peak)
    tp%ct = 2.0_wp*tp%zeta*sqrt(tp%kt*m_eff/tp%mass_divisor)
  end subroutine scale_tangential

  ! ------------------------------------------------------------ 3-D (docs/model.md, Sect. 11)

  !> Friction force vector, its dissipated power and the slip springs' rate, 3-D: the slip
  !! `vt` [m/s] lies in the tangent plane of normal n; the spring xi [m] (history laws) is
  !! used by its part in that plane.  History laws: F_t = -k_t xi_t - c_t vt, |F_t| <= mu
  !! F_n, power = -F_t . vt - k_t xi . vt, d xi/dt = vt; 'sgn', 'regularized': F_t = -mu
  !! F_n (1 or tanh(|vt|/v_slip)) vt/|vt|, power = -F_t . vt.
  pure subroutine tangential_force_3d(tp, fn, vt, n, xi, ft, power, dxi)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: fn          !! normal force [N]
    real(wp), intent(in) :: vt(3)       !! slip velocity [m/s]
    real(wp), intent(in) :: n(3)        !! unit normal [-]
    real(wp), intent(in) :: xi(3)       !! slip spring [m]
    real(wp), intent(out) :: ft(3)      !! [N]
    real(wp), intent(out) :: power      !! [W]
    real(wp), intent(out) :: dxi(3)     !! [m/s]
    real(wp) :: cap, mag, speed, xn
    if (has_history(tp)) then
      xn = xi(1)*n(1) + xi(2)*n(2) + xi(3)*n(3)
      ft = -tp%kt*(xi - xn*n) - tp%ct*vt
      cap = tp%mu*fn
      mag = sqrt(ft(1)**2 + ft(2)**2 + ft(3)**2)
      if (mag > cap) ft = ft*(cap/mag)
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3)) - &
        tp%kt*(xi(1)*vt(1) + xi(2)*vt(2) + xi(3)*vt(3))
      dxi = vt
    else
      speed = sqrt(vt(1)**2 + vt(2)**2 + vt(3)**2)
      ft = 0.0_wp
      if (speed > 0.0_wp) then
        if (tp%model == FRICTION_REGULARIZED) then
          ft = -tp%mu*fn*tanh(speed/tp%v_slip)/speed*vt
        else
          ft = -tp%mu*fn/speed*vt
        end if
      end if
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
      dxi = 0.0_wp
    end if
  end subroutine tangential_force_3d

  !> Turn the slip spring xi [m] into the tangent plane of unit normal n, keeping its
  !! length (so its energy): the contact has rolled (LAMMPS's granular models do the same).
  pure subroutine rotate_history(n, xi)
    real(wp), intent(in) :: n(3)
    real(wp), intent(inout) :: xi(3)
    real(wp) :: xn, before, after
    before = xi(1)**2 + xi(2)**2 + xi(3)**2
    if (before == 0.0_wp) return
    xn = xi(1)*n(1) + xi(2)*n(2) + xi(3)*n(3)
    xi = xi - xn*n
    after = xi(1)**2 + xi(2)**2 + xi(3)**2
    if (after > 0.0_wp) xi = xi*sqrt(before/after)
  end subroutine rotate_history

  !> 3-D `project_history`: the spring xi [m] (in the tangent plane) brought within the
  !! Coulomb cap ('history': k_t |xi| <= mu F_n; 'linear_history': when |-k_t xi - c_t vt|
  !! > mu F_n, xi set so that -k_t xi - c_t vt lies on the cap along the trial force), or
  !! to zero when the contact is open; the spring energy released [J] into `shed`.
  pure subroutine project_history_3d(tp, fn, active, vt, xi, shed)
    type(tangential_t), intent(in) :: tp
    real(wp), intent(in) :: fn, vt(3)
    logical, intent(in) :: active
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: shed
    real(wp) :: cap, trial(3), mag, x_new(3), before
    shed = 0.0_wp
    before = xi(1)**2 + xi(2)**2 + xi(3)**2
    cap = tp%mu*fn
    if (.not. active .or. fn <= 0.0_wp) then
      if (before == 0.0_wp) return
      x_new = 0.0_wp
    else if (tp%model == FRICTION_LINEAR_HISTORY) then
      trial = -tp%kt*xi - tp%ct*vt
      mag = sqrt(trial(1)**2 + trial(2)**2 + trial(3)**2)
      if (mag <= cap) return
      x_new = -(trial*(cap/mag) + tp%ct*vt)/tp%kt
    else if (tp%kt*sqrt(before) > cap) then
      x_new = xi*(cap/(tp%kt*sqrt(before)))
    else
      return
    end if
    shed = 0.5_wp*tp%kt*(before - (x_new(1)**2 + x_new(2)**2 + x_new(3)**2))
    xi = x_new
  end subroutine project_history_3d
end module gd_tangential
