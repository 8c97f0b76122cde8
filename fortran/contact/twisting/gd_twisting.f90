!> Twisting resistance (`&contact twisting_law`): a torque about the contact's normal that
!! opposes two spheres turning relative to each other about it, as LAMMPS's
!! `pair granular ... twisting sds` and `twisting marshall` (docs/model.md, Sect. 3).
!!
!! Both are a spring-dashpot-slider on the twisting angle xi_tw [rad], whose rate is the
!! relative spin about the normal, Omega_tw = (omega_i - omega_j) . n (Marshall, J. Comput.
!! Phys. 228 (2009) 1541, Eq. 29): the torque M = -k xi_tw - gamma Omega_tw is capped at
!! |M| <= mu F_n (the spring then reset so that spring plus dashpot sit at the cap, along
!! the trial torque), and M n acts on body i, minus it on body j (a wall does not turn).
!! 'sds' takes k = k_twist [N m/rad], gamma = gamma_twist [N m s/rad] and the cap's
!! length mu = mu_twist [m] as given; 'marshall' takes them from the friction's spring
!! and the contact radius a = sqrt(R_eff delta) (Marshall's Eq. 32, as LAMMPS):
!! k = k_t a^2/2, gamma = c_t a^2/2, mu = 2/3 mu_t a, so it needs a friction law with a
!! spring ('history' or 'linear_history').  A disc's spin is about z, at right angles to
!! every contact normal in the plane: discs never twist, and keep no spring.
!!
!! The spring's arithmetic is the scalar slip spring's of 'linear_history' friction
!! (gd_cundall).  Under 'marshall' the spring stiffens and softens with the overlap; the
!! energy that change puts into the spring, (dk/dt) xi_tw^2/2 with dk/dt = k_t R_eff
!! (d delta/dt)/2, is booked with the dissipated power so that the ledger closes.
module gd_twisting
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, choice_text
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_positive, check_nonneg
  use gd_cundall, only: spring_force, cap_spring
  implicit none
  private
  public :: twisting_input_t, twisting_t, twisting_fields, twisting_namelist, twisting_model
  public :: prepare_twisting, scale_twisting, twisting_entries, twisting_torque, twisting_energy
  public :: TWISTING_NONE, TWISTING_SDS, TWISTING_MARSHALL, twisting_laws

  integer, parameter :: TWISTING_NONE = 1       !! no twisting resistance
  integer, parameter :: TWISTING_SDS = 2        !! spring-dashpot-slider, constants given
  integer, parameter :: TWISTING_MARSHALL = 3   !! constants from the friction's spring
  !> The registered laws, by name, in the order of their numbers
  character(len=*), parameter :: twisting_laws = 'none sds marshall'

  !> Twisting resistance as given: its law and the constants of 'sds'.
  type :: twisting_input_t
    character(len=name_len) :: law = 'none'
    real(wp) :: k_twist = 1.0e-4_wp     !! [N m/rad]
    real(wp) :: gamma_twist = 0.0_wp    !! [N m s/rad]
    real(wp) :: mu_twist = 1.0e-4_wp    !! [m]
  end type twisting_input_t

  !> The twisting resistance of one contact: 'sds' its constants; 'marshall' the
  !! friction's spring k_t [N/m], dashpot c_t [N s/m] and coefficient mu_t [-].
  type :: twisting_t
    integer :: model = TWISTING_NONE
    real(wp) :: k = 0.0_wp       !! [N m/rad] ('marshall': k_t [N/m])
    real(wp) :: gamma = 0.0_wp   !! [N m s/rad] ('marshall': c_t [N s/m])
    real(wp) :: mu = 0.0_wp      !! the cap's length [m] ('marshall': mu_t [-])
  end type twisting_t

contains

  subroutine twisting_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'twisting_law', '-', "'none', 'sds', 'marshall'", &
      'spheres only (discs never twist); ''marshall'' needs friction_law ''history'''// &
      ' or ''linear_history''', &
      '''none'', ''sds'' (LAMMPS twisting sds: spring-dashpot-slider on the twist about'// &
      ' the normal, |M| <= mu_twist F_n) or ''marshall'' (its constants from the friction''s'// &
      ' spring and the contact radius)')
    call describe(fl, 'contact', 'k_twist', 'N m/rad', '> 0', &
      'used with twisting_law = ''sds''', &
      'twisting spring: M = -k_twist xi_tw - gamma_twist (w_i - w_j) . n')
    call describe(fl, 'contact', 'gamma_twist', 'N m s/rad', '>= 0', &
      'used with twisting_law = ''sds''', 'twisting dashpot on the relative spin about the normal')
    call describe(fl, 'contact', 'mu_twist', 'm', '>= 0', 'used with twisting_law = ''sds''', &
      'twisting friction length (LAMMPS''s mu_twist): |M| <= mu_twist F_n')
  end subroutine twisting_fields

  !> Read (nml) or write (echo) the twisting resistance's fields of &contact.
  subroutine twisting_namelist(inp, err, nml, echo)
    type(twisting_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: twisting_law
    real(wp) :: k_twist, gamma_twist, mu_twist
    namelist /contact/ twisting_law, k_twist, gamma_twist, mu_twist
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    twisting_law = inp%law; k_twist = inp%k_twist; gamma_twist = inp%gamma_twist
    mu_twist = inp%mu_twist
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call twisting_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%law = lower(twisting_law); inp%k_twist = k_twist; inp%gamma_twist = gamma_twist
    inp%mu_twist = mu_twist
  end subroutine twisting_namelist

  !> The registered law of `inp`, its fields checked (0 and a refusal for an unknown name);
  !! `spring`: the friction law has a spring ('marshall' needs one; `friction_law` names it).
  integer function twisting_model(inp, spring, friction_law, err) result(model)
    type(twisting_input_t), intent(in) :: inp
    logical, intent(in) :: spring
    character(len=*), intent(in) :: friction_law
    type(error_t), intent(inout) :: err
    model = 0
    select case (inp%law)
    case ('none'); model = TWISTING_NONE
    case ('sds'); model = TWISTING_SDS
    case ('marshall'); model = TWISTING_MARSHALL
      if (.not. spring) call bad(err, 'contact.twisting_law = ''marshall'' is not allowed'// &
        ' with contact.friction_law = '''//trim(friction_law)//''': it takes its spring'// &
        ' from the friction''s, so friction_law must be ''history'' or ''linear_history''')
    case default
      call bad(err, 'contact.twisting_law = '''//trim(inp%law)//''' is not allowed: it'// &
        ' must be '//choice_text(twisting_laws))
    end select
    call check_positive(err, 'contact.k_twist', inp%k_twist, 'N m/rad')
    call check_nonneg(err, 'contact.gamma_twist', inp%gamma_twist, 'N m s/rad')
    call check_nonneg(err, 'contact.mu_twist', inp%mu_twist, 'm')
  end function twisting_model

  !> The twisting resistance of law `model` as given in `inp`; 'marshall' from the
  !! friction's spring kt [N/m], dashpot ct [N s/m] and coefficient mu [-].
  pure function prepare_twisting(model, inp, kt, ct, mu) result(tp)
    integer, intent(in) :: model
    type(twisting_input_t), intent(in) :: inp
    real(wp), intent(in) :: kt, ct, mu
    type(twisting_t) :: tp
    tp%model = model
    if (model == TWISTING_SDS) then
      tp%k = inp%k_twist; tp%gamma = inp%gamma_twist; tp%mu = inp%mu_twist
    end if
    call scale_twisting(tp, kt, ct, mu)
  end function prepare_twisting

  !> 'marshall': the law tp made again from the friction's spring kt [N/m], dashpot ct
  !! [N s/m] and coefficient mu [-] of another contact (a pair of unequal granules);
  !! 'sds' keeps its given constants.
  pure subroutine scale_twisting(tp, kt, ct, mu)
    type(twisting_t), intent(inout) :: tp
    real(wp), intent(in) :: kt, ct, mu
    if (tp%model /= TWISTING_MARSHALL) return
    tp%k = kt; tp%gamma = ct; tp%mu = mu
  end subroutine scale_twisting

  !> The entries of the law's spring in a contact's record for granules moving in dim
  !! dimensions: 1 a sphere's with twisting resistance, else 0 (discs never twist).
  pure integer function twisting_entries(model, dim) result(n)
    integer, intent(in) :: model, dim
    n = 0
    if (dim == 3 .and. (model == TWISTING_SDS .or. model == TWISTING_MARSHALL)) n = 1
  end function twisting_entries

  !> A sphere's closed contact: the twisting torque tq (3) on body i [N m] (body j takes
  !! -tq) at normal force fn [N], overlap delta [m] and its rate ddelta [m/s], reduced
  !! radius r_eff [m], relative spin w_rel = omega_i - omega_j [rad/s] and unit normal n
  !! into body i; the spring xi [rad], with h > 0 [s] first advanced by its rate times h
  !! (velocity Verlet), with `project` brought within the cap, the energy both shed added
  !! to `shed` [J]; its rate dxi [rad/s], the power dissipated pw [W].
  pure subroutine twisting_torque(tp, project, h, fn, delta, ddelta, r_eff, w_rel, n, xi, dxi, &
                                  tq, pw, shed)
    type(twisting_t), intent(in) :: tp
    logical, intent(in) :: project
    real(wp), intent(in) :: h, fn, delta, ddelta, r_eff, w_rel(3), n(3)
    real(wp), intent(inout) :: xi, shed
    real(wp), intent(out) :: dxi, tq(3), pw
    real(wp) :: k, gamma, mu, spin, m, released
    call constants(tp, delta, r_eff, k, gamma, mu)
    spin = w_rel(1)*n(1) + w_rel(2)*n(2) + w_rel(3)*n(3)     ! Omega_tw [rad/s]
    if (h > 0.0_wp) then
      released = 0.5_wp*k*xi**2
      xi = xi + spin*h
      shed = shed + released - 0.5_wp*k*xi**2
    end if
    if (project) then
      call cap_spring(k, gamma, mu, .true., fn, .true., spin, xi, released)
      shed = shed + released
    end if
    call spring_force(k, gamma, mu, fn, spin, xi, m, pw, dxi)
    if (h > 0.0_wp) pw = -m*spin
    ! 'marshall': the spring's energy k xi^2/2 also changes with k (the overlap)
    if (tp%model == TWISTING_MARSHALL) pw = pw - 0.25_wp*tp%k*r_eff*ddelta*xi**2
    tq = m*n
  end subroutine twisting_torque

  !> Energy held by the twisting spring xi [rad] of a contact at overlap delta [m] of
  !! reduced radius r_eff [m]: k xi^2/2 [J] (an open contact's, delta <= 0, under
  !! 'marshall': 0, its spring has no stiffness left).
  pure real(wp) function twisting_energy(tp, delta, r_eff, xi) result(u)
    type(twisting_t), intent(in) :: tp
    real(wp), intent(in) :: delta, r_eff, xi
    real(wp) :: k, gamma, mu
    call constants(tp, delta, r_eff, k, gamma, mu)
    u = 0.5_wp*k*xi**2
  end function twisting_energy

  !> The spring k [N m/rad], dashpot gamma [N m s/rad] and cap length mu [m] of law tp at
  !! overlap delta [m] and reduced radius r_eff [m] ('marshall': a^2 = r_eff delta).
  pure subroutine constants(tp, delta, r_eff, k, gamma, mu)
    type(twisting_t), intent(in) :: tp
    real(wp), intent(in) :: delta, r_eff
    real(wp), intent(out) :: k, gamma, mu
    real(wp) :: a2
    if (tp%model == TWISTING_MARSHALL) then
      a2 = r_eff*max(delta, 0.0_wp)
      k = 0.5_wp*tp%k*a2; gamma = 0.5_wp*tp%gamma*a2
      mu = 2.0_wp/3.0_wp*tp%mu*sqrt(a2)
    else
      k = tp%k; gamma = tp%gamma; mu = tp%mu
    end if
  end subroutine constants
end module gd_twisting
