!> Rolling resistance (`&contact rolling_law`): a torque that opposes two bodies rolling
!! on each other, as LAMMPS's `pair granular ... rolling sds` (docs/model.md, Sect. 3).
!!
!! 'none' (the default) adds nothing and keeps no spring.  'sds' is a spring-dashpot-
!! slider on the relative rolling displacement xi_r [m]: its rate is the rolling velocity
!! v_r = R_eff (omega_i - omega_j) x n (Wang et al., Particuology 23 (2015) 49, Eq. 31,
!! LAMMPS's definition), its force F_r = -k_roll xi_r - gamma_roll v_r is capped at
!! mu_roll F_n (the spring then reset so that spring plus dashpot sit at the cap, as
!! LAMMPS does), and the torque R_eff n x F_r acts on body i, minus it on body j (a wall
!! does not turn).  n is the unit normal into body i, R_eff the contact's reduced radius
!! (a wall: the granule's radius).  A sphere's spring is a vector kept in the contact's
!! tangent plane as the contact turns (its length kept, as the slip spring's); a disc's
!! is a scalar along the tangent z x n, its torque about z is R_eff F_r.
!!
!! The spring's arithmetic is the slip spring's of 'linear_history' friction (gd_cundall:
!! the same spring, dashpot, cap and rescaling on another displacement), so the energy
!! it stores and the power its dashpot and slider dissipate are booked the same way.
module gd_rolling
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, choice_text
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_positive, check_nonneg
  use gd_cundall, only: spring_force, spring_force_3d, cap_spring, cap_spring_3d, rotate_history
  implicit none
  private
  public :: rolling_input_t, rolling_t, rolling_fields, rolling_namelist, rolling_model
  public :: prepare_rolling, rolling_entries, rolling_torque, rolling_torque_3d, rolling_energy
  public :: ROLLING_NONE, ROLLING_SDS, rolling_laws

  integer, parameter :: ROLLING_NONE = 1   !! no rolling resistance
  integer, parameter :: ROLLING_SDS = 2    !! spring-dashpot-slider (LAMMPS `rolling sds`)
  !> The registered laws, by name, in the order of their numbers
  character(len=*), parameter :: rolling_laws = 'none sds'

  !> Rolling resistance as given: its law and the constants of 'sds'.
  type :: rolling_input_t
    character(len=name_len) :: law = 'none'
    real(wp) :: k_roll = 1.0e4_wp      !! [N/m]
    real(wp) :: gamma_roll = 0.0_wp    !! [N s/m]
    real(wp) :: mu_roll = 0.05_wp      !! [-]
  end type rolling_input_t

  !> The rolling resistance of one contact.
  type :: rolling_t
    integer :: model = ROLLING_NONE
    real(wp) :: k = 0.0_wp       !! spring on the rolling displacement [N/m]
    real(wp) :: gamma = 0.0_wp   !! dashpot on the rolling velocity [N s/m]
    real(wp) :: mu = 0.0_wp      !! the force's cap over the normal force [-]
  end type rolling_t

contains

  subroutine rolling_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'rolling_law', '-', "'none', 'sds'", '', &
      '''none'' or ''sds'' (LAMMPS rolling sds: spring-dashpot-slider on the rolling'// &
      ' displacement, torque R_eff n x F_r capped by mu_roll F_n R_eff)')
    call describe(fl, 'contact', 'k_roll', 'N/m', '> 0', 'used with rolling_law = ''sds''', &
      'rolling spring: F_r = -k_roll xi_r - gamma_roll v_r, v_r = R_eff (w_i - w_j) x n')
    call describe(fl, 'contact', 'gamma_roll', 'N s/m', '>= 0', &
      'used with rolling_law = ''sds''', 'rolling dashpot on the rolling velocity v_r')
    call describe(fl, 'contact', 'mu_roll', '-', '>= 0', 'used with rolling_law = ''sds''', &
      'rolling friction coefficient: |F_r| <= mu_roll F_n')
  end subroutine rolling_fields

  !> Read (nml) or write (echo) the rolling resistance's fields of &contact.
  subroutine rolling_namelist(inp, err, nml, echo)
    type(rolling_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: rolling_law
    real(wp) :: k_roll, gamma_roll, mu_roll
    namelist /contact/ rolling_law, k_roll, gamma_roll, mu_roll
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    rolling_law = inp%law; k_roll = inp%k_roll; gamma_roll = inp%gamma_roll
    mu_roll = inp%mu_roll
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call rolling_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%law = lower(rolling_law); inp%k_roll = k_roll; inp%gamma_roll = gamma_roll
    inp%mu_roll = mu_roll
  end subroutine rolling_namelist

  !> The registered law of `inp`, its fields checked (0 and a refusal for an unknown name).
  integer function rolling_model(inp, err) result(model)
    type(rolling_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    model = 0
    select case (inp%law)
    case ('none'); model = ROLLING_NONE
    case ('sds'); model = ROLLING_SDS
    case default
      call bad(err, 'contact.rolling_law = '''//trim(inp%law)//''' is not allowed: it'// &
        ' must be '//choice_text(rolling_laws))
    end select
    call check_positive(err, 'contact.k_roll', inp%k_roll, 'N/m')
    call check_nonneg(err, 'contact.gamma_roll', inp%gamma_roll, 'N s/m')
    call check_nonneg(err, 'contact.mu_roll', inp%mu_roll, '-')
  end function rolling_model

  !> The rolling resistance of law `model` as given in `inp` (the same at every contact).
  pure function prepare_rolling(model, inp) result(rp)
    integer, intent(in) :: model
    type(rolling_input_t), intent(in) :: inp
    type(rolling_t) :: rp
    rp%model = model
    if (model /= ROLLING_SDS) return
    rp%k = inp%k_roll; rp%gamma = inp%gamma_roll; rp%mu = inp%mu_roll
  end function prepare_rolling

  !> The entries of the law's spring in a contact's record for granules moving in dim
  !! dimensions: 0 without rolling resistance, 1 a disc's (along the tangent), 3 a sphere's.
  pure integer function rolling_entries(model, dim) result(n)
    integer, intent(in) :: model, dim
    n = 0
    if (model == ROLLING_SDS) n = merge(3, 1, dim == 3)
  end function rolling_entries

  !> A disc's closed contact: the rolling torque tq about z on body i [N m] (body j takes
  !! -tq) at normal force fn [N], reduced radius r_eff [m] and relative spin w_rel =
  !! omega_i - omega_j [rad/s]; the spring xi [m] (along the tangent z x n), with h > 0
  !! [s] first advanced by its rate times h (velocity Verlet), with `project` brought
  !! within the cap, the energy both shed added to `shed` [J]; its rate dxi [m/s], the
  !! power dissipated pw [W].
  pure subroutine rolling_torque(rp, project, h, fn, r_eff, w_rel, xi, dxi, tq, pw, shed)
    type(rolling_t), intent(in) :: rp
    logical, intent(in) :: project
    real(wp), intent(in) :: h, fn, r_eff, w_rel
    real(wp), intent(inout) :: xi, shed
    real(wp), intent(out) :: dxi, tq, pw
    real(wp) :: vr, fr, released
    vr = r_eff*w_rel                          ! rolling velocity along z x n [m/s]
    if (h > 0.0_wp) then
      released = rolling_energy(rp, [xi])
      xi = xi + vr*h
      shed = shed + released - rolling_energy(rp, [xi])
    end if
    if (project) then
      call cap_spring(rp%k, rp%gamma, rp%mu, .true., fn, .true., vr, xi, released)
      shed = shed + released
    end if
    call spring_force(rp%k, rp%gamma, rp%mu, fn, vr, xi, fr, pw, dxi)
    if (h > 0.0_wp) pw = -fr*vr
    tq = r_eff*fr                             ! R_eff n x (F_r (z x n)) = R_eff F_r z
  end subroutine rolling_torque

  !> A sphere's closed contact as `rolling_torque`: relative spin w_rel (3) [rad/s], unit
  !! normal n into body i, the spring xi (3) [m] (with `project` first turned into the
  !! tangent plane of n), its rate dxi (3), the torque tq (3) on body i [N m].
  pure subroutine rolling_torque_3d(rp, project, h, fn, r_eff, w_rel, n, xi, dxi, tq, pw, shed)
    type(rolling_t), intent(in) :: rp
    logical, intent(in) :: project
    real(wp), intent(in) :: h, fn, r_eff, w_rel(3), n(3)
    real(wp), intent(inout) :: xi(3), shed
    real(wp), intent(out) :: dxi(3), tq(3), pw
    real(wp) :: vr(3), fr(3), released
    vr = r_eff*[w_rel(2)*n(3) - w_rel(3)*n(2), w_rel(3)*n(1) - w_rel(1)*n(3), &
                w_rel(1)*n(2) - w_rel(2)*n(1)]    ! R_eff (w_i - w_j) x n [m/s]
    if (project) call rotate_history(n, xi)
    if (h > 0.0_wp) then
      released = rolling_energy(rp, xi)
      xi = xi + vr*h
      shed = shed + released - rolling_energy(rp, xi)
    end if
    if (project) then
      call cap_spring_3d(rp%k, rp%gamma, rp%mu, .true., fn, .true., vr, xi, released)
      shed = shed + released
    end if
    call spring_force_3d(rp%k, rp%gamma, rp%mu, fn, vr, n, xi, fr, pw, dxi)
    if (h > 0.0_wp) pw = -(fr(1)*vr(1) + fr(2)*vr(2) + fr(3)*vr(3))
    tq = r_eff*[n(2)*fr(3) - n(3)*fr(2), n(3)*fr(1) - n(1)*fr(3), n(1)*fr(2) - n(2)*fr(1)]
  end subroutine rolling_torque_3d

  !> Energy held by the rolling spring xi [m] (1 or 3 entries): k_roll |xi|^2/2 [J].
  pure real(wp) function rolling_energy(rp, xi) result(u)
    type(rolling_t), intent(in) :: rp
    real(wp), intent(in) :: xi(:)
    u = 0.5_wp*rp%k*sum(xi**2)
  end function rolling_energy
end module gd_rolling
