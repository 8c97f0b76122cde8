!> Normal damping sub-models: the dashpot beside the normal spring.
!!
!! 'linear' (the paper): F_d = c d(delta)/dt; 'hertz' (Tsuji): F_d = c delta^0.25 d(delta)/dt
!! with c = alpha sqrt(m_eff k), so that the restitution does not depend on the impact speed.
!! The sub-model owns its parameters and their derivation from a restitution coefficient
!! (`prepare_damping`, by `collision` in dimensionless form); it keeps no history.
module gd_damping
  use gd_kinds, only: wp
  implicit none
  private
  public :: damping_t, DAMPING_LINEAR, DAMPING_TSUJI, damping_force, prepare_damping
  public :: collision, damping_for_restitution, damping_memo_t, scale_damping

  integer, parameter :: DAMPING_LINEAR = 1   !! F_d = c ddelta              (paper)
  integer, parameter :: DAMPING_TSUJI = 2    !! F_d = c delta^0.25 ddelta   (Tsuji)

  !> Parameters of the normal dashpot of one contact.
  type :: damping_t
    integer :: model = DAMPING_LINEAR
    real(wp) :: c = 0.0_wp       !! linear [N s/m]; Tsuji: alpha*sqrt(m_eff*k) [N s/m^1.25]
    real(wp) :: alpha = 0.0_wp   !! dimensionless damping (see `collision`) [-]
  end type damping_t

  !> Dimensionless dampings found before, for a caller that builds many models (the
  !! bisection on `collision` takes milliseconds); owned by the caller, the kernel keeps none.
  type :: damping_memo_t
    integer :: next = 1
    real(wp) :: e(8) = -1.0_wp, p(8) = -1.0_wp, a(8) = 0.0_wp
    logical :: no_tension(8) = .false.
  end type damping_memo_t

contains

  !> Damping force [N], approach positive, given sd = sqrt(delta) [m^0.5] and the
  !! approach rate ddelta [m/s].
  pure real(wp) function damping_force(dp, sd, ddelta) result(fd)
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: sd, ddelta
    select case (dp%model)
    case (DAMPING_TSUJI)
      fd = dp%c*sqrt(sd)*ddelta
    case default
      fd = dp%c*ddelta
    end select
  end function damping_force

  !> The dashpot of a contact of reduced mass m_eff [kg] and Hertz stiffness k [N/m^1.5]:
  !! 'linear' with c_given >= 0 takes it, else (and always for Tsuji) the damping that gives
  !! restitution e; alpha and c are related through the impact at v_ref [m/s] (docs/model.md, Sect. 2).
  pure subroutine prepare_damping(model, c_given, e, no_tension, m_eff, k, v_ref, dp, memo)
    integer, intent(in) :: model
    real(wp), intent(in) :: c_given, e, m_eff, k, v_ref
    logical, intent(in) :: no_tension
    type(damping_t), intent(out) :: dp
    type(damping_memo_t), intent(inout), optional :: memo
    dp%model = model
    if (model == DAMPING_TSUJI) then
      if (present(memo)) then
        call memo_damping(memo, e, 0.25_wp, no_tension, dp%alpha)
      else
        dp%alpha = damping_for_restitution(e, 0.25_wp, no_tension)
      end if
    else if (c_given < 0.0_wp) then
      if (present(memo)) then
        call memo_damping(memo, e, 0.0_wp, no_tension, dp%alpha)
      else
        dp%alpha = damping_for_restitution(e, 0.0_wp, no_tension)
      end if
    end if
    call scale_damping(dp, c_given, m_eff, k, v_ref)
  end subroutine prepare_damping

  !> The dashpot dp (its model and, unless 'linear' with c_given >= 0, its dimensionless
  !! alpha set) of a contact of reduced mass m_eff [kg] and Hertz stiffness k [N/m^1.5]:
  !! Tsuji c = alpha sqrt(m_eff k); linear c = c_given, or alpha m_eff/T with T the time
  !! scale of an impact at v_ref [m/s] (`collision`).
  pure subroutine scale_damping(dp, c_given, m_eff, k, v_ref)
    type(damping_t), intent(inout) :: dp
    real(wp), intent(in) :: c_given, m_eff, k, v_ref
    real(wp) :: length_scale, time_scale
    if (dp%model == DAMPING_TSUJI) then
      dp%c = dp%alpha*sqrt(m_eff*k)
    else if (c_given >= 0.0_wp) then
      dp%c = c_given
      length_scale = (m_eff*v_ref**2/k)**0.4_wp
      time_scale = length_scale/v_ref
      dp%alpha = dp%c*time_scale/m_eff
    else
      length_scale = (m_eff*v_ref**2/k)**0.4_wp
      time_scale = length_scale/v_ref
      dp%c = dp%alpha*m_eff/time_scale
    end if
  end subroutine scale_damping

  !> damping_for_restitution(e, p, no_tension) from the memo, or found and kept there.
  pure subroutine memo_damping(memo, e, p, no_tension, a)
    type(damping_memo_t), intent(inout) :: memo
    real(wp), intent(in) :: e, p
    logical, intent(in) :: no_tension
    real(wp), intent(out) :: a
    integer :: i
    do i = 1, size(memo%e)
      if (memo%e(i) == e .and. memo%p(i) == p .and. (memo%no_tension(i) .eqv. no_tension)) then
        a = memo%a(i)
        return
      end if
    end do
    a = damping_for_restitution(e, p, no_tension)
    memo%e(memo%next) = e; memo%p(memo%next) = p; memo%a(memo%next) = a
    memo%no_tension(memo%next) = no_tension
    memo%next = mod(memo%next, size(memo%e)) + 1
  end subroutine memo_damping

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
end module gd_damping
