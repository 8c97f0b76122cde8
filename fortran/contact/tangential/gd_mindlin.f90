!> Mindlin's tangential spring with history (`friction_law = 'mindlin'`, LAMMPS's
!! `tangential mindlin`): a slip spring xi whose stiffness follows the size of the
!! contact, k_t = 8 G* a with a = sqrt(R* delta) the contact's radius, so k_t = K sqrt(delta),
!! K = 8 G* sqrt(R*), and 1/G* = (2 - nu_1)/G_1 + (2 - nu_2)/G_2, G = E/(2 (1 + nu))
!! (gd_materials); a dashpot c_t = x_t c_n, x_t = `tangential_damping_factor` times the
!! normal dashpot's coefficient c_n at the contact's overlap (linear law: c; Tsuji:
!! c delta^(1/4)), as LAMMPS damps it; F_t = -k_t xi - c_t s capped at mu |F_n|, and the
!! spring alone brought back within the cap, k_t |xi| <= mu F_n, after each step (the
!! rule of 'history', gd_cundall's `cap_spring`; docs/model.md, Sect. 3).  LAMMPS instead
!! resets a sliding spring so that spring plus dashpot sit at the cap,
!! k_t xi = -(+-mu F_n) - c_t s: with k_t falling to 0 as a contact unloads, that spring
!! would hold (c_t s)^2/(2 k_t), without bound for a constant dashpot, and lose it when the
!! contact opens; capped alone it holds at most (mu F_n)^2/(2 k_t) ~ delta^2.5.
!!
!! The spring's energy k_t xi^2/2 changes with the overlap at a fixed xi, at the rate
!! (dk_t/dt) xi^2/2 = K d(delta)/dt xi^2/(4 sqrt(delta)): work that no force does (the
!! spring is not a potential of the overlap; no normal force answers it, in LAMMPS
!! either).  That rate is booked with the friction's power (RK4), or the spring's whole
!! change over a velocity Verlet step as energy shed where the step advances the spring
!! (gd_contact), so that the ledger's friction entry is what the tangential mechanism
!! takes from the bodies less the change of its spring's energy, and the ledger closes.
!! The energy is the contact's, booked with its elastic energy where the overlap is known
!! (`mindlin_energy`); the spring of a contact that opens holds none (k_t = 0 at
!! delta = 0).
module gd_mindlin
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_nonneg
  use gd_cundall, only: spring_force, spring_force_3d, cap_spring, cap_spring_3d
  implicit none
  private
  public :: mindlin_input_t, mindlin_fields, mindlin_namelist, check_mindlin
  public :: mindlin_coefficient, mindlin_stiffness, mindlin_energy, mindlin_force
  public :: mindlin_force_3d, mindlin_cap, mindlin_cap_3d

  !> The tangential dashpot over the normal one, x_t [-] (LAMMPS's x_gamma,t).
  type :: mindlin_input_t
    real(wp) :: damping_factor = 1.0_wp
  end type mindlin_input_t

contains

  subroutine mindlin_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'tangential_damping_factor', '-', '>= 0', '', &
      '''mindlin'': x_t, the tangential dashpot c_t = x_t c_n, c_n the normal dashpot''s'// &
      ' coefficient at the contact (LAMMPS''s x_gamma,t)')
  end subroutine mindlin_fields

  !> Read (nml) or write (echo) the law's fields of &contact.
  subroutine mindlin_namelist(inp, err, nml, echo)
    type(mindlin_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: tangential_damping_factor
    namelist /contact/ tangential_damping_factor
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    tangential_damping_factor = inp%damping_factor
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call mindlin_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%damping_factor = tangential_damping_factor
  end subroutine mindlin_namelist

  subroutine check_mindlin(inp, err)
    type(mindlin_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_nonneg(err, 'contact.tangential_damping_factor', inp%damping_factor, '-')
  end subroutine check_mindlin

  !> K = 8 G* sqrt(R*) [N/m^1.5] of a contact of effective shear modulus g_eff [Pa] and
  !! reduced radius r_eff [m]: k_t = K sqrt(delta) = 8 G* sqrt(R* delta).
  pure real(wp) function mindlin_coefficient(g_eff, r_eff) result(k)
    real(wp), intent(in) :: g_eff, r_eff
    k = 8.0_wp*g_eff*sqrt(r_eff)
  end function mindlin_coefficient

  !> The spring's stiffness k_t = K sqrt(delta) [N/m] at overlap delta [m] (0 when open).
  pure real(wp) function mindlin_stiffness(k, delta) result(kt)
    real(wp), intent(in) :: k, delta
    kt = k*sqrt(max(delta, 0.0_wp))
  end function mindlin_stiffness

  !> Energy k_t |xi|^2/2 [J] of the spring whose length squared is xi2 [m^2] at overlap
  !! delta [m] (0 when open).
  pure real(wp) function mindlin_energy(k, delta, xi2) result(u)
    real(wp), intent(in) :: k, delta, xi2
    u = 0.5_wp*mindlin_stiffness(k, delta)*xi2
  end function mindlin_energy

  !> The rate (dk_t/dt)/2 [N/(m s)] of a closed contact's stiffness at overlap delta [m]
  !! and approach rate ddelta [m/s]: the spring's energy changes at it times |xi|^2 (0 at
  !! an overlap that rounds to 0).
  pure real(wp) function stiffening(k, delta, ddelta) result(rate)
    real(wp), intent(in) :: k, delta, ddelta
    rate = 0.0_wp
    if (delta > 0.0_wp) rate = 0.25_wp*k*ddelta/sqrt(delta)
  end function stiffening

  !> 2-D: the force ft [N], its dissipated power [W] and d(xi)/dt [m/s] of the spring xi
  !! [m] of a closed contact: overlap delta > 0 [m], approach rate ddelta [m/s], normal
  !! dashpot coefficient cn [N s/m], normal force fn [N], slip s [m/s]; K [N/m^1.5], x_t,
  !! mu.  With `advanced` the spring's change over the step, its stiffening with it, is
  !! booked by the caller (velocity Verlet), and the power is -F_t s.
  pure subroutine mindlin_force(k, xt, mu, cn, delta, ddelta, advanced, fn, s, xi, ft, power, &
                                dxi)
    real(wp), intent(in) :: k, xt, mu, cn, delta, ddelta, fn, s, xi
    logical, intent(in) :: advanced
    real(wp), intent(out) :: ft, power, dxi
    call spring_force(mindlin_stiffness(k, delta), xt*cn, mu, fn, s, xi, ft, power, dxi)
    if (advanced) then
      power = -ft*s
    else
      power = power - stiffening(k, delta, ddelta)*xi*xi
    end if
  end subroutine mindlin_force

  !> 3-D `mindlin_force`: the slip vt [m/s] in the tangent plane of unit normal n, the
  !! spring xi [m] and the force ft [N] vectors.
  pure subroutine mindlin_force_3d(k, xt, mu, cn, delta, ddelta, advanced, fn, vt, n, xi, ft, &
                                   power, dxi)
    real(wp), intent(in) :: k, xt, mu, cn, delta, ddelta, fn, vt(3), n(3), xi(3)
    logical, intent(in) :: advanced
    real(wp), intent(out) :: ft(3), power, dxi(3)
    call spring_force_3d(mindlin_stiffness(k, delta), xt*cn, mu, fn, vt, n, xi, ft, power, dxi)
    if (advanced) then
      power = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
    else
      power = power - stiffening(k, delta, ddelta)*(xi(1)**2 + xi(2)**2 + xi(3)**2)
    end if
  end subroutine mindlin_force_3d

  !> 2-D: the spring xi [m] of a contact of overlap delta [m] brought within the cap,
  !! k_t |xi| <= mu F_n, or to zero when open (`active` false: it then holds no energy);
  !! the spring energy released [J] into `shed`.
  pure subroutine mindlin_cap(k, mu, delta, fn, active, xi, shed)
    real(wp), intent(in) :: k, mu, delta, fn
    logical, intent(in) :: active
    real(wp), intent(inout) :: xi
    real(wp), intent(out) :: shed
    call cap_spring(mindlin_stiffness(k, delta), 0.0_wp, mu, .false., fn, active, 0.0_wp, xi, &
                    shed)
  end subroutine mindlin_cap

  !> 3-D `mindlin_cap`, the spring xi [m] a vector.
  pure subroutine mindlin_cap_3d(k, mu, delta, fn, active, xi, shed)
    real(wp), intent(in) :: k, mu, delta, fn
    logical, intent(in) :: active
    real(wp), intent(inout) :: xi(3)
    real(wp), intent(out) :: shed
    call cap_spring_3d(mindlin_stiffness(k, delta), 0.0_wp, mu, .false., fn, active, &
                       [0.0_wp, 0.0_wp, 0.0_wp], xi, shed)
  end subroutine mindlin_cap_3d
end module gd_mindlin
