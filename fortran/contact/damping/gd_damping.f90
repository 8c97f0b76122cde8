!> Normal damping sub-models: the dashpot beside the normal spring, chosen by name
!! (`&contact damping_law`), with the restitution coefficients it is found from.
!!
!! 'linear' (the paper, gd_viscous): F_d = c d(delta)/dt; 'hertz' (Tsuji, gd_tsuji):
!! F_d = c delta^0.25 d(delta)/dt with c = alpha sqrt(m_eff k), so that a Hertz
!! contact's restitution does not depend on the impact speed.  This module registers the
!! laws, reads the fields they share, and turns a restitution coefficient into a
!! damping by solving one impact on the contact's own spring in dimensionless form
!! (`collision`); it keeps no history.
module gd_damping
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, real_str, choice_text
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, bad, check_restitution
  use gd_normal, only: normal_t, unit_force, impact_length
  use gd_viscous, only: viscous_input_t, viscous_fields, viscous_namelist, check_viscous, &
    viscous_force, VISCOUS_POWER
  use gd_tsuji, only: tsuji_force, tsuji_constant, tsuji_rate, TSUJI_POWER
  implicit none
  private
  public :: damping_input_t, damping_t, damping_fields, damping_namelist, damping_model
  public :: prepare_damping, scale_damping, damping_force, dashpot_rate, collision
  public :: damping_for_restitution, damping_memo_t, damping_laws
  public :: DAMPING_LINEAR, DAMPING_TSUJI

  integer, parameter :: DAMPING_LINEAR = 1   !! F_d = c ddelta              (paper)
  integer, parameter :: DAMPING_TSUJI = 2    !! F_d = c delta^0.25 ddelta   (Tsuji)
  !> The registered laws, by name, in the order of their numbers
  character(len=*), parameter :: damping_laws = 'linear hertz'

  !> The damping as given: its law, the restitution coefficients [-] and each law's fields.
  type :: damping_input_t
    character(len=name_len) :: law = 'linear'
    real(wp) :: restitution_wall = 0.6_wp, restitution_granule = 0.6_wp
    type(viscous_input_t) :: viscous
  end type damping_input_t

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
    integer :: normal(8) = 0
  end type damping_memo_t

contains

  subroutine damping_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'damping_law', '-', "'linear', 'hertz'", '', &
      '''linear'' (paper: F = k d^1.5 + c dd) or ''hertz'' (Tsuji: c ~ d^0.25)')
    call describe(fl, 'contact', 'restitution_wall', '-', '(0, 1]', '', &
      'e granule-wall (linear law: at reference_velocity)')
    call describe(fl, 'contact', 'restitution_granule', '-', '(0, 1]', '', &
      'e granule-granule (linear law: at reference_velocity)')
    call viscous_fields(fl)
  end subroutine damping_fields

  !> Read (nml) or write (echo) the damping's fields of &contact.
  subroutine damping_namelist(inp, err, nml, echo)
    type(damping_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: damping_law
    real(wp) :: restitution_wall, restitution_granule
    namelist /contact/ damping_law, restitution_wall, restitution_granule
    character(len=:), allocatable :: lines(:)
    character(len=*), parameter :: names = 'damping_law restitution_wall restitution_granule'
    character(len=msg_len) :: iomsg
    integer :: ios, u
    damping_law = inp%law
    restitution_wall = inp%restitution_wall; restitution_granule = inp%restitution_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      call viscous_namelist(inp%viscous, err, echo=echo)
      return
    end if
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%law = lower(damping_law)
    inp%restitution_wall = restitution_wall; inp%restitution_granule = restitution_granule
    call viscous_namelist(inp%viscous, err, nml=nml)
  end subroutine damping_namelist

  !> The registered law of `inp`, its fields checked (0 and a refusal for an unknown name).
  integer function damping_model(inp, err) result(model)
    type(damping_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    model = 0
    call check_restitution(err, 'contact.restitution_wall', inp%restitution_wall)
    call check_restitution(err, 'contact.restitution_granule', inp%restitution_granule)
    select case (inp%law)
    case ('linear'); model = DAMPING_LINEAR
    case ('hertz'); model = DAMPING_TSUJI
    case default
      call bad(err, 'contact.damping_law = '''//trim(inp%law)// &
        ''' is not allowed: it must be '//choice_text(damping_laws))
    end select
    call check_viscous(inp%viscous, err)
    if (model == DAMPING_TSUJI) then
      if (inp%viscous%c_wall >= 0.0_wp) call bad(err, 'contact.c_wall = '// &
        real_str(inp%viscous%c_wall)//' is not allowed with damping_law = ''hertz'': give'// &
        ' restitution_wall instead (c_wall < 0)')
      if (inp%viscous%c_granule >= 0.0_wp) call bad(err, 'contact.c_granule = '// &
        real_str(inp%viscous%c_granule)//' is not allowed with damping_law = ''hertz'':'// &
        ' give restitution_granule instead (c_granule < 0)')
    end if
  end function damping_model

  !> The dashpot's power of the overlap under law `model` (F_d = c delta^p ddelta).
  pure real(wp) function law_power(model) result(p)
    integer, intent(in) :: model
    p = merge(TSUJI_POWER, VISCOUS_POWER, model == DAMPING_TSUJI)
  end function law_power

  !> Damping force [N], approach positive, given sd = sqrt(delta) [m^0.5] and the
  !! approach rate ddelta [m/s].
  pure real(wp) function damping_force(dp, sd, ddelta) result(fd)
    type(damping_t), intent(in) :: dp
    real(wp), intent(in) :: sd, ddelta
    select case (dp%model)
    case (DAMPING_TSUJI)
      fd = tsuji_force(dp%c, sd, ddelta)
    case default
      fd = viscous_force(dp%c, ddelta)
    end select
  end function damping_force

  !> The dashpot of a contact of reduced mass m_eff [kg] on the spring `normal` under
  !! law `model`: 'linear' with c_given >= 0 [N s/m] takes it, else (and always for
  !! Tsuji) the damping that gives restitution e; alpha and c are related through the
  !! impact at v_ref [m/s] (docs/model.md, Sect. 2); `memo`: dampings found before.
  pure subroutine prepare_damping(model, c_given, e, no_tension, normal, m_eff, v_ref, dp, memo)
    integer, intent(in) :: model
    real(wp), intent(in) :: c_given, e, m_eff, v_ref
    logical, intent(in) :: no_tension
    type(normal_t), intent(in) :: normal
    type(damping_t), intent(out) :: dp
    type(damping_memo_t), intent(inout), optional :: memo
    dp%model = model
    if (model == DAMPING_TSUJI .or. c_given < 0.0_wp) then
      if (present(memo)) then
        call memo_damping(memo, e, law_power(model), no_tension, normal%model, dp%alpha)
      else
        dp%alpha = damping_for_restitution(e, law_power(model), no_tension, normal%model)
      end if
    end if
    call scale_damping(dp, c_given, normal, m_eff, v_ref)
  end subroutine prepare_damping

  !> The dashpot dp (its model and, unless 'linear' with c_given >= 0, its dimensionless
  !! alpha set) of a contact of reduced mass m_eff [kg] on the spring `normal`: Tsuji
  !! c = alpha sqrt(m_eff k); linear c = c_given, or alpha m_eff/T with T the time scale
  !! of an impact at v_ref [m/s] on that spring (`collision`).
  pure subroutine scale_damping(dp, c_given, normal, m_eff, v_ref)
    type(damping_t), intent(inout) :: dp
    type(normal_t), intent(in) :: normal
    real(wp), intent(in) :: c_given, m_eff, v_ref
    real(wp) :: length_scale, time_scale
    if (dp%model == DAMPING_TSUJI) then
      dp%c = tsuji_constant(dp%alpha, m_eff, normal%k)
    else if (c_given >= 0.0_wp) then
      dp%c = c_given
      length_scale = impact_length(normal, m_eff, v_ref)
      time_scale = length_scale/v_ref
      dp%alpha = dp%c*time_scale/m_eff
    else
      length_scale = impact_length(normal, m_eff, v_ref)
      time_scale = length_scale/v_ref
      dp%c = dp%alpha*m_eff/time_scale
    end if
  end subroutine scale_damping

  !> The dashpot's largest rate c_eff [N s/m] in an impact at v [m/s] on the spring
  !! `normal`: c for the viscous law, c delta_max^(1/4) for Tsuji's.
  pure real(wp) function dashpot_rate(dp, normal, m_eff, v) result(c_eff)
    type(damping_t), intent(in) :: dp
    type(normal_t), intent(in) :: normal
    real(wp), intent(in) :: m_eff, v
    c_eff = dp%c
    if (dp%model == DAMPING_TSUJI .and. normal%k > 0.0_wp) &
      c_eff = tsuji_rate(dp%c, m_eff, normal%k, v)
  end function dashpot_rate

  !> damping_for_restitution(e, p, no_tension, normal) from the memo, or found and kept there.
  pure subroutine memo_damping(memo, e, p, no_tension, normal, a)
    type(damping_memo_t), intent(inout) :: memo
    real(wp), intent(in) :: e, p
    logical, intent(in) :: no_tension
    integer, intent(in) :: normal
    real(wp), intent(out) :: a
    integer :: i
    do i = 1, size(memo%e)
      if (memo%e(i) == e .and. memo%p(i) == p .and. (memo%no_tension(i) .eqv. no_tension) .and. &
          memo%normal(i) == normal) then
        a = memo%a(i)
        return
      end if
    end do
    a = damping_for_restitution(e, p, no_tension, normal)
    memo%e(memo%next) = e; memo%p(memo%next) = p; memo%a(memo%next) = a
    memo%no_tension(memo%next) = no_tension; memo%normal(memo%next) = normal
    memo%next = mod(memo%next, size(memo%e)) + 1
  end subroutine memo_damping

  !> One head-on collision in dimensionless form, on the spring of normal law `normal`.
  !!
  !! With delta = L u, t = T s and L, T the impact's scales of the spring (gd_normal's
  !! `impact_length`, `impact_time`: for Hertz L^2.5 = m v0^2/k, T = L/v0), the contact
  !! m delta'' + c delta^p delta' + F(delta) = 0 becomes
  !! u'' + a u^p u' + f(u) = 0, u(0) = 0, u'(0) = 1, f the spring's `unit_force`
  !! (Hertz: u^1.5), where a = c T/m (p = 0, the viscous law) or a = alpha,
  !! c = alpha sqrt(m k) (p = 1/4, Tsuji: a Hertz restitution independent of v0).
  !! Returns the restitution e = -u' at separation and the dimensionless contact time
  !! s_c (t_c = s_c T).  Separation is u = 0, or, with no tension, the moment the force
  !! reaches zero.
  pure subroutine collision(a, p, no_tension, normal, e, s_c)
    real(wp), intent(in) :: a, p
    logical, intent(in) :: no_tension
    integer, intent(in) :: normal      !! the spring's law (gd_normal)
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
      f = unit_force(normal, up) + a*up**p*vv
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

  !> Dimensionless damping `a` that gives restitution `e_target` on the spring of normal
  !! law `normal` (bisection on `collision`).
  pure function damping_for_restitution(e_target, p, no_tension, normal) result(a)
    real(wp), intent(in) :: e_target   !! in (0, 1]
    real(wp), intent(in) :: p          !! the dashpot's power of the overlap
    logical, intent(in) :: no_tension
    integer, intent(in) :: normal
    real(wp) :: a
    real(wp) :: lo, hi, e, s_c
    integer :: it
    a = 0.0_wp
    if (e_target >= 1.0_wp) return
    lo = 0.0_wp; hi = 1.0_wp
    do it = 1, 60
      call collision(hi, p, no_tension, normal, e, s_c)
      if (e < e_target) exit
      lo = hi; hi = 2.0_wp*hi
    end do
    do it = 1, 60
      a = 0.5_wp*(lo + hi)
      call collision(a, p, no_tension, normal, e, s_c)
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
