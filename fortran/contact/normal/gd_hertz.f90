!> The Hertz spring (`normal_law = 'hertz'`, the paper's): F = k delta^1.5 with
!! k = (4/3) E* sqrt(R*) from the materials and the contact's reduced radius, or given
!! (`k_wall`, `k_granule` [N/m^1.5]); stored energy (2/5) k delta^2.5 (docs/model.md,
!! Sect. 2).  Besides its force, the law gives the scales of an impact on it, in the
!! forms the damping and friction laws and the time step are made from.
module gd_hertz
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_nonneg
  implicit none
  private
  public :: hertz_input_t, hertz_fields, hertz_namelist, check_hertz, hertz_stiffness
  public :: hertz_force, hertz_energy, hertz_unit_force, hertz_impact_length, hertz_impact_time
  public :: hertz_peak_overlap, hertz_stiffness_at, hertz_static_overlap

  !> The springs as given: 0, from the materials [N/m^1.5].
  type :: hertz_input_t
    real(wp) :: k_wall = 0.0_wp, k_granule = 0.0_wp
  end type hertz_input_t

contains

  subroutine hertz_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'k_wall', 'N/m^1.5', '>= 0', '0: Hertz', &
      'k_a, the granule-wall spring of normal_law = ''hertz''; 0: (4/3) E_eff sqrt(r)')
    call describe(fl, 'contact', 'k_granule', 'N/m^1.5', '>= 0', '0: Hertz', &
      'k_b, the granule-granule spring of normal_law = ''hertz''; 0: (4/3) E_eff sqrt(r/2)')
  end subroutine hertz_fields

  !> Read (nml) or write (echo) the law's fields of &contact.
  subroutine hertz_namelist(inp, err, nml, echo)
    type(hertz_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: k_wall, k_granule
    namelist /contact/ k_wall, k_granule
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    k_wall = inp%k_wall; k_granule = inp%k_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call hertz_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%k_wall = k_wall; inp%k_granule = k_granule
  end subroutine hertz_namelist

  subroutine check_hertz(inp, err)
    type(hertz_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_nonneg(err, 'contact.k_wall', inp%k_wall, 'N/m^1.5 (0: Hertz from the materials)')
    call check_nonneg(err, 'contact.k_granule', inp%k_granule, &
      'N/m^1.5 (0: Hertz from the materials)')
  end subroutine check_hertz

  !> The spring of a contact: k_given [N/m^1.5] when > 0, else (4/3) E_eff sqrt(R_eff)
  !! from the effective modulus e_eff [Pa] and the reduced radius r_eff [m].
  pure real(wp) function hertz_stiffness(k_given, e_eff, r_eff) result(k)
    real(wp), intent(in) :: k_given, e_eff, r_eff
    k = merge(k_given, 4.0_wp/3.0_wp*e_eff*sqrt(r_eff), k_given > 0.0_wp)
  end function hertz_stiffness

  !> Elastic force k delta^1.5 [N] at overlap delta [m], given sd = sqrt(delta) [m^0.5].
  pure real(wp) function hertz_force(k, delta, sd) result(fel)
    real(wp), intent(in) :: k, delta, sd
    fel = k*delta*sd
  end function hertz_force

  !> Energy stored (2/5) k delta^2.5 = 0.4 fel delta [J], fel the force at delta [m].
  pure real(wp) function hertz_energy(delta, fel) result(u)
    real(wp), intent(in) :: delta, fel
    u = 0.4_wp*fel*delta
  end function hertz_energy

  !> The spring's force in an impact's units, u^1.5 at overlap u = delta/L.
  pure real(wp) function hertz_unit_force(u) result(f)
    real(wp), intent(in) :: u
    f = u*sqrt(u)
  end function hertz_unit_force

  !> The length scale of an impact at v [m/s] of reduced mass m [kg]: L^2.5 = m v^2/k [m].
  pure real(wp) function hertz_impact_length(k, m, v) result(length)
    real(wp), intent(in) :: k, m, v
    length = (m*v**2/k)**0.4_wp
  end function hertz_impact_length

  !> A duration s in an impact's time units, T = L/v = (m/k)^0.4 v^-0.2 [s].
  pure real(wp) function hertz_impact_time(k, s, m, v) result(t)
    real(wp), intent(in) :: k, s, m, v
    t = s*(m/k)**0.4_wp*v**(-0.2_wp)
  end function hertz_impact_time

  !> The largest overlap of an undamped impact at v [m/s], (5 m v^2/(4 k))^(2/5) [m].
  pure real(wp) function hertz_peak_overlap(k, m, v) result(delta)
    real(wp), intent(in) :: k, m, v
    delta = (1.25_wp*m*v**2/k)**0.4_wp
  end function hertz_peak_overlap

  !> factor times the spring's stiffness dF/d(delta) = 1.5 k sqrt(delta) at delta [m].
  pure real(wp) function hertz_stiffness_at(k, factor, delta) result(s)
    real(wp), intent(in) :: k, factor, delta
    s = factor*1.5_wp*k*sqrt(delta)
  end function hertz_stiffness_at

  !> The overlap that carries a force f [N]: (f/k)^(2/3) [m].
  pure real(wp) function hertz_static_overlap(k, f) result(delta)
    real(wp), intent(in) :: k, f
    delta = (f/k)**(2.0_wp/3.0_wp)
  end function hertz_static_overlap
end module gd_hertz
