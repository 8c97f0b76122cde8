!> The linear spring (`normal_law = 'hooke'`, LAMMPS's `hooke`): F = k delta with k
!! given (`hooke_k_wall`, `hooke_k_granule` [N/m]) or, when 0, the secant stiffness
!! F/delta of the materials' Hertz spring at the peak of the reference impact,
!! k = k_H sqrt(delta_peak), k_H = (4/3) E* sqrt(R*), delta_peak = (5 m v_ref^2/(4 k_H))^(2/5);
!! stored energy k delta^2/2 (docs/model.md, Sect. 2).  Its impact scales: L = v sqrt(m/k),
!! T = sqrt(m/k), the dimensionless spring u (m delta'' = -k delta becomes u'' = -u).
module gd_hooke
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_nonneg
  use gd_hertz, only: hertz_stiffness, hertz_peak_overlap
  implicit none
  private
  public :: hooke_input_t, hooke_fields, hooke_namelist, check_hooke, hooke_stiffness
  public :: hooke_force, hooke_energy, hooke_unit_force, hooke_impact_length, hooke_impact_time
  public :: hooke_peak_overlap, hooke_stiffness_at, hooke_static_overlap

  !> The springs as given: 0, the secant of the materials' Hertz spring [N/m].
  type :: hooke_input_t
    real(wp) :: k_wall = 0.0_wp, k_granule = 0.0_wp
  end type hooke_input_t

contains

  subroutine hooke_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'hooke_k_wall', 'N/m', '>= 0', '0: Hertz secant', &
      'granule-wall spring of normal_law = ''hooke'', F = k delta; 0: the secant k_H'// &
      ' sqrt(delta_peak) of the materials'' Hertz spring at a reference_velocity impact')
    call describe(fl, 'contact', 'hooke_k_granule', 'N/m', '>= 0', '0: Hertz secant', &
      'granule-granule spring of normal_law = ''hooke''; 0: the secant of the materials'''// &
      ' Hertz spring at a reference_velocity impact')
  end subroutine hooke_fields

  !> Read (nml) or write (echo) the law's fields of &contact.
  subroutine hooke_namelist(inp, err, nml, echo)
    type(hooke_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: hooke_k_wall, hooke_k_granule
    namelist /contact/ hooke_k_wall, hooke_k_granule
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    hooke_k_wall = inp%k_wall; hooke_k_granule = inp%k_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call hooke_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%k_wall = hooke_k_wall; inp%k_granule = hooke_k_granule
  end subroutine hooke_namelist

  subroutine check_hooke(inp, err)
    type(hooke_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_nonneg(err, 'contact.hooke_k_wall', inp%k_wall, &
      'N/m (0: the secant of the materials'' Hertz spring)')
    call check_nonneg(err, 'contact.hooke_k_granule', inp%k_granule, &
      'N/m (0: the secant of the materials'' Hertz spring)')
  end subroutine check_hooke

  !> The spring of a contact [N/m]: k_given when > 0, else the secant F/delta of the Hertz
  !! spring (4/3) E_eff sqrt(R_eff) (effective modulus e_eff [Pa], reduced radius r_eff
  !! [m]) at the peak overlap of an undamped impact at v_ref [m/s] of reduced mass m_eff [kg].
  pure real(wp) function hooke_stiffness(k_given, e_eff, r_eff, m_eff, v_ref) result(k)
    real(wp), intent(in) :: k_given, e_eff, r_eff, m_eff, v_ref
    real(wp) :: k_hertz
    if (k_given > 0.0_wp) then
      k = k_given
    else
      k_hertz = hertz_stiffness(0.0_wp, e_eff, r_eff)
      k = k_hertz*sqrt(hertz_peak_overlap(k_hertz, m_eff, v_ref))
    end if
  end function hooke_stiffness

  !> Elastic force k delta [N] at overlap delta [m].
  pure real(wp) function hooke_force(k, delta) result(fel)
    real(wp), intent(in) :: k, delta
    fel = k*delta
  end function hooke_force

  !> Energy stored k delta^2/2 = fel delta/2 [J], fel the force at delta [m].
  pure real(wp) function hooke_energy(delta, fel) result(u)
    real(wp), intent(in) :: delta, fel
    u = 0.5_wp*fel*delta
  end function hooke_energy

  !> The spring's force in an impact's units, u at overlap u = delta/L.
  pure real(wp) function hooke_unit_force(u) result(f)
    real(wp), intent(in) :: u
    f = u
  end function hooke_unit_force

  !> The length scale of an impact at v [m/s] of reduced mass m [kg]: L = v sqrt(m/k) [m].
  pure real(wp) function hooke_impact_length(k, m, v) result(length)
    real(wp), intent(in) :: k, m, v
    length = v*sqrt(m/k)
  end function hooke_impact_length

  !> A duration s in an impact's time units, T = L/v = sqrt(m/k) [s].
  pure real(wp) function hooke_impact_time(k, s, m) result(t)
    real(wp), intent(in) :: k, s, m
    t = s*sqrt(m/k)
  end function hooke_impact_time

  !> The largest overlap of an undamped impact at v [m/s], v sqrt(m/k) [m].
  pure real(wp) function hooke_peak_overlap(k, m, v) result(delta)
    real(wp), intent(in) :: k, m, v
    delta = v*sqrt(m/k)
  end function hooke_peak_overlap

  !> factor times the spring's stiffness dF/d(delta) = k [N/m].
  pure real(wp) function hooke_stiffness_at(k, factor) result(s)
    real(wp), intent(in) :: k, factor
    s = factor*k
  end function hooke_stiffness_at

  !> The overlap that carries a force f [N]: f/k [m].
  pure real(wp) function hooke_static_overlap(k, f) result(delta)
    real(wp), intent(in) :: k, f
    delta = f/k
  end function hooke_static_overlap
end module gd_hooke
