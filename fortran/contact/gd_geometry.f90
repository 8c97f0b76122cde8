!> Contact geometry: what two bodies in contact present to a contact law.
!!
!! Per contact: the overlap delta, the unit normal n (pointing into body i), and each
!! body's lever arm from its centre to the contact point; per pair of bodies: the reduced
!! radius R_eff and mass m_eff the law's constants follow from.  A wall is a body of
!! infinite radius and mass (R_eff = r_i, m_eff = m_i).
module gd_geometry
  use gd_kinds, only: wp
  implicit none
  private
  public :: geometry_t, pair_geometry, reduced, wall_reduced

  !> One contact between granules i and j (2-D).
  type :: geometry_t
    real(wp) :: delta = 0.0_wp           !! overlap r_i + r_j - d [m]
    real(wp) :: d = 0.0_wp               !! distance of the centres [m]
    real(wp) :: nx = 0.0_wp, ny = 0.0_wp !! unit normal from j to i [-]
    real(wp) :: arm_i = 0.0_wp           !! centre of i to the contact point [m]
    real(wp) :: arm_j = 0.0_wp           !! centre of j to the contact point [m]
  end type geometry_t

contains

  !> Geometry of granules of radii ri, rj [m] whose centres are (dx, dz) apart (i - j),
  !! at distance d = |(dx, dz)| < ri + rj [m], inv_d = 1/d [1/m] (the normal takes one
  !! division for both components, which the caller may make ahead for a run of pairs).
  !! The contact point is the middle of the overlap: arm_i = r_i - delta/2 = (d + r_i -
  !! r_j)/2 (with it the pair's angular momentum is conserved exactly, and slip and
  !! torque use the same arms; docs/model.md, Sect. 3).
  pure function pair_geometry(ri, rj, dx, dz, d, inv_d) result(g)
    real(wp), intent(in) :: ri, rj, dx, dz, d, inv_d
    type(geometry_t) :: g
    g%d = d
    g%nx = dx*inv_d; g%ny = dz*inv_d
    g%delta = (ri + rj) - d
    g%arm_i = 0.5_wp*(d + (ri - rj))
    g%arm_j = 0.5_wp*(d + (rj - ri))
  end function pair_geometry

  !> Reduced value a b/(a + b) of two bodies' radii [m] or masses [kg]; exactly a/2 for
  !! equal bodies.
  pure elemental real(wp) function reduced(a, b) result(r)
    real(wp), intent(in) :: a, b
    if (a == b) then
      r = 0.5_wp*a
    else
      r = a*b/(a + b)
    end if
  end function reduced

  !> Reduced radius or mass of a body against a wall (infinitely large and heavy): its own.
  pure elemental real(wp) function wall_reduced(a) result(r)
    real(wp), intent(in) :: a
    r = a
  end function wall_reduced
end module gd_geometry
