!> Normal elastic sub-models: the spring that pushes two overlapping bodies apart.
!!
!! A sub-model owns its parameters, their derivation from the materials and the contact's
!! reduced radius, its force and its stored energy; it keeps no history.  Composed with a
!! damping and a tangential sub-model into a contact law by gd_contact.
module gd_normal
  use gd_kinds, only: wp
  implicit none
  private
  public :: normal_t, NORMAL_HERTZ, elastic_force, elastic_energy, hertz_normal
  public :: effective_modulus, hertz_stiffness

  !> Hertz: F = k delta^1.5 with k = (4/3) E_eff sqrt(R_eff)  (docs/model.md, Sect. 2; the paper
  !! uses it for its cylinders)
  integer, parameter :: NORMAL_HERTZ = 1

  !> Parameters of the normal spring of one contact.
  type :: normal_t
    integer :: model = NORMAL_HERTZ
    real(wp) :: k = 0.0_wp      !! Hertz stiffness [N/m^1.5]
  end type normal_t

contains

  !> Elastic force [N] at overlap `delta` > 0 [m], given sd = sqrt(delta) [m^0.5].
  pure real(wp) function elastic_force(np, delta, sd) result(fel)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: delta, sd
    fel = np%k*delta*sd
  end function elastic_force

  !> Energy stored in the spring of `np` [J]: Hertz, (2/5) k delta^2.5 = 0.4 fel delta.
  pure real(wp) function elastic_energy(np, delta, fel) result(u)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: delta   !! overlap [m]
    real(wp), intent(in) :: fel     !! elastic force at that overlap [N]
    u = 0.4_wp*fel*delta       ! Hertz, the only normal law here
  end function elastic_energy

  !> The Hertz spring of a contact: k_given when > 0, else from the materials' effective
  !! modulus e_eff [Pa] and the contact's reduced radius r_eff [m].
  pure function hertz_normal(k_given, e_eff, r_eff) result(np)
    real(wp), intent(in) :: k_given, e_eff, r_eff
    type(normal_t) :: np
    np%model = NORMAL_HERTZ
    np%k = merge(k_given, hertz_stiffness(e_eff, r_eff), k_given > 0.0_wp)
  end function hertz_normal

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
end module gd_normal
