!> Coulomb friction with a memory, Cundall and Strack's tangential spring
!! (`friction_law = 'history'`) and LAMMPS's `tangential linear_history`
!! (`'linear_history'`, Luding's rescaling): a spring k_t and a dashpot c_t on the slip
!! displacement xi, the force capped at mu F_n (docs/model.md, Sect. 3).
!!
!! 'history' caps the spring alone, k_t |xi| <= mu F_n; 'linear_history' resets the
!! spring while sliding so that spring plus dashpot sit at the cap,
!! k_t xi = -(+-mu F_n) - c_t s.  xi is a scalar along the tangent of a disc's contact
!! (2-D), a vector in the tangent plane of a sphere's (3-D), kept there as the contact
!! rolls (`rotate_history`, as LAMMPS does).  k_t is `tangential_stiffness_ratio` times
!! the normal spring's stiffness at the peak of the reference impact; c_t gives the
!! tangential spring-mass the damping ratio of a linear spring of the contact's
!! restitution.  The arithmetic of the scalar and of the vector spring differ in the
!! order of their sums and caps (each the order its numbers have always been computed
!! in), so each has its own procedure.
module gd_cundall
  use gd_kinds, only: wp, pi
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_positive
  use gd_normal, only: normal_t, peak_overlap, stiffness_at
  implicit none
  private
  public :: cundall_input_t, cundall_fields, cundall_namelist, check_cundall
  public :: spring_force, spring_force_3d, cap_spring, cap_spring_3d, capped_spring_force_3d
  public :: rotate_history
  public :: spring_damping_ratio, spring_constants

  !> k_t over the normal spring's stiffness at the peak of the reference impact [-].
  type :: cundall_input_t
    real(wp) :: ratio = 0.2857142857142857_wp
  end type cundall_input_t

contains

  subroutine cundall_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'tangential_stiffness_ratio', '-', '> 0', '', &
      '''history'': k_t / (tangent normal stiffness at a reference_velocity impact)')
  end subroutine cundall_fields

  !> Read (nml) or write (echo) the laws' fields of &contact.
  subroutine cundall_namelist(inp, err, nml, echo)
    type(cundall_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: tangential_stiffness_ratio
    namelist /contact/ tangential_stiffness_ratio
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    tangential_stiffness_ratio = inp%ratio
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call cundall_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%ratio = tangential_stiffness_ratio
  end subroutine cundall_namelist

  subroutine check_cundall(inp, err)
    type(cundall_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_positive(err, 'contact.tangential_stiffness_ratio', inp%ratio, '-')
  end subroutine check_cundall

  !> The damping ratio of a linear spring-dashpot of restitution e [-].
  pure real(wp) function spring_damping_ratio(e) result(zeta)
    real(wp), intent(in) :: e
    zeta = -log(e)/sqrt(pi**2 + log(e)**2)
  end function spring_damping_ratio

  !> k_t [N/m] and c_t [N s/m] of a contact of reduced mass m_eff [kg] on the spring
  !! `normal`: k_t = ratio times the spring's stiffness at the peak overlap of an impact at
  !! v_ref [m/s]; c_t = 2 zeta sqrt(k_t m_t), m_t = m_eff/mass_divisor the tangential
  !! spring-mass (translation and rotation: m_eff/3 for cylinders, 2 m_eff/7 for spheres).
  pure subroutine spring_constants(ratio, zeta, mass_divisor, normal, m_eff, v_ref, kt, ct)
    real(wp), intent(in) :: ratio, zeta, mass_divisor, m_eff, v_ref
    type(normal_t), intent(in) :: normal
    real(wp), intent(out) :: kt, ct
    real(wp) :: d_peak
    d_peak = peak_overlap(normal, m_eff, v_ref)
    kt = stiffness_at(normal, ratio, d_peak)
    ct = 2.0_wp*zeta*sqrt(kt*m_eff/mass_divisor)
  end subroutine spring_constants

  !> The spring's force, its dissipated power and the slip displacement's rate, 2-D:
  !! F_t = -k_t xi - c_t s capped at mu F_n; power = -F_t s - k_t xi s (work taken from
  !! the bodies less the rate of the spring energy k_t xi^2/2); d(xi)/dt = s.
  pure subroutine spring_force(kt, ct, mu, fn, s, xi, ft, power, dxi)
    real(wp), intent(in) :: kt, ct, mu
    real(wp), intent(in) :: fn      !! normal force [N]
    real(wp), intent(in) :: s       !! slip velocity [m/s]
    real(wp), intent(in) :: xi      !! slip displacement [m]
    real(wp), intent(out) :: ft     !! tangential force on the granule [N]
    real(wp), intent(out) :: power  !! dissipated power [W]
    real(wp), intent(out) :: dxi    !! d(xi)/dt [m/s]
    real(wp) :: cap
    ft = -kt*xi - ct*s
    cap = mu*fn
    if (abs(ft) > cap) ft = sign(cap, ft)
    power = -ft*s - kt*xi*s
    dxi = s
  end subroutine spring_force

  !> 3-D: the spring xi [m] is used by its part in the tangent plane of unit normal n;
  !! F_t = -k_t xi_t - c_t vt, |F_t| <= mu |F_n| (a contact that may pull, no_tension
  !! off, is capped by the size of its normal force, as in 2-D and LAMMPS's Fncrit),
  !! power = -F_t . vt - k_t xi . vt, d xi/dt = vt [m/s].
  pure subroutine spring_force_3d(kt, ct, mu, fn, vt, n, xi, ft, power, dxi)
    real(wp), intent(in) :: kt, ct, mu, fn
    real(wp), intent(in) :: vt(3), n(3), xi(3)
    real(wp), intent(out) :: ft(3), power, dxi(3)
    real(wp) :: cap, mag2, xn
    xn = xi(1)*n(1) + xi(2)*n(2) + xi(3)*n(3)
    ft = -kt*(xi - xn*n) - ct*vt
    cap = mu*abs(fn)
    mag2 = ft(1)**2 + ft(2)**2 + ft(3)**2
    if (mag2 > cap*cap) ft = ft*(cap/sqrt(mag2))     ! sliding (compared by squares)
    power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3)) - &
      kt*(xi(1)*vt(1) + xi(2)*vt(2) + xi(3)*vt(3))
    dxi = vt
  end subroutine spring_force_3d

  !> Bring the spring xi [m] back within the Coulomb cap (contact open: to zero).
  !! 'history' (rescale false): k_t |xi| <= mu F_n.  'linear_history' (rescale): when
  !! spring plus dashpot exceed the cap, -k_t xi - c_t s = +-mu F_n (the sign of the
  !! trial force).  The spring energy released, k_t (xi^2 - xi_new^2)/2, into `shed` [J]
  !! (for 'linear_history' it can be negative: the dashpot then loads the spring).
  pure subroutine cap_spring(kt, ct, mu, rescale, fn, active, s, xi, shed)
    real(wp), intent(in) :: kt, ct, mu
    logical, intent(in) :: rescale
    real(wp), intent(in) :: fn        !! normal force [N]
    logical, intent(in) :: active     !! overlap > 0
    real(wp), intent(in) :: s         !! slip velocity [m/s] ('linear_history')
    real(wp), intent(inout) :: xi     !! [m]
    real(wp), intent(out) :: shed     !! spring energy released (dissipated) [J]
    real(wp) :: x_new, cap, trial
    shed = 0.0_wp
    cap = mu*fn
    if (.not. active .or. fn <= 0.0_wp) then
      if (xi == 0.0_wp) return
      x_new = 0.0_wp
    else if (rescale) then
      trial = -kt*xi - ct*s
      if (abs(trial) <= cap) return
      x_new = -(sign(cap, trial) + ct*s)/kt
    else if (kt*abs(xi) > cap) then
      x_new = sign(cap/kt, xi)
    else
      return
    end if
    shed = 0.5_wp*kt*(xi*xi - x_new*x_new)
    xi = x_new
  end subroutine cap_spring

  !> 3-D `cap_spring`: the spring xi [m] (in the tangent plane) brought within the cap
  !! ('history': k_t |xi| <= mu F_n; 'linear_history': when |-k_t xi - c_t vt| > mu F_n,
  !! xi set so that -k_t xi - c_t vt lies on the cap along the trial force), or to zero
  !! when the contact is open; the spring energy released [J] into `shed`.
  pure subroutine cap_spring_3d(kt, ct, mu, rescale, fn, active, vt, xi, shed)
    real(wp), intent(in) :: kt, ct, mu, fn, vt(3)
    logical, intent(in) :: rescale, active
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: shed
    real(wp) :: cap, trial(3), mag2, x_new(3), before
    shed = 0.0_wp
    before = xi(1)**2 + xi(2)**2 + xi(3)**2
    cap = mu*fn
    if (.not. active .or. fn <= 0.0_wp) then
      if (before == 0.0_wp) return
      x_new = 0.0_wp
    else if (rescale) then          ! (the caps compared by squares: a root only to slide)
      trial = -kt*xi - ct*vt
      mag2 = trial(1)**2 + trial(2)**2 + trial(3)**2
      if (mag2 <= cap*cap) return
      x_new = -(trial*(cap/sqrt(mag2)) + ct*vt)/kt
    else if ((kt*kt)*before > cap*cap) then
      x_new = xi*(cap/(kt*sqrt(before)))
    else
      return
    end if
    shed = 0.5_wp*kt*(before - (x_new(1)**2 + x_new(2)**2 + x_new(3)**2))
    xi = x_new
  end subroutine cap_spring_3d

  !> 3-D, a pressed contact (fn > 0 [N]) whose spring xi [m] lies in the tangent plane
  !! (`rotate_history`): the cap of `cap_spring_3d` and the force of `spring_force_3d` in
  !! one pass, the friction force being the trial force F_t = -k_t xi - c_t vt while the
  !! contact sticks, |F_t| <= mu F_n (compared by squares: a square root only to slide).
  !! 'history' (rescale false): the spring first brought to k_t |xi| <= mu F_n, then the
  !! force capped at mu F_n.  'linear_history' (rescale): a sliding contact's force is the
  !! trial force put on the cap, and its spring is set to give it, -k_t xi = F_t + c_t vt.
  !! The spring energy released, k_t (xi^2 - xi_new^2)/2, into `shed` [J].
  pure subroutine capped_spring_force_3d(kt, ct, mu, rescale, fn, vt, xi, ft, shed)
    real(wp), intent(in) :: kt, ct, mu, fn, vt(3)
    logical, intent(in) :: rescale
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: ft(3), shed
    real(wp) :: cap, before, mag2
    shed = 0.0_wp
    cap = mu*fn
    before = xi(1)**2 + xi(2)**2 + xi(3)**2
    if (.not. rescale .and. (kt*kt)*before > cap*cap) then    ! the spring alone on the cap
      xi = xi*(cap/(kt*sqrt(before)))
      shed = 0.5_wp*kt*(before - (xi(1)**2 + xi(2)**2 + xi(3)**2))
    end if
    ft = -kt*xi - ct*vt
    mag2 = ft(1)**2 + ft(2)**2 + ft(3)**2
    if (mag2 <= cap*cap) return                               ! sticks
    ft = ft*(cap/sqrt(mag2))                                  ! slides, on the cap
    if (rescale) then
      xi = -(ft + ct*vt)/kt
      shed = 0.5_wp*kt*(before - (xi(1)**2 + xi(2)**2 + xi(3)**2))
    end if
  end subroutine capped_spring_force_3d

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
end module gd_cundall
