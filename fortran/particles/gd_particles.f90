!> The particle set: each granule's radius, mass and moment of inertia.
!!
!! d = 2: cylinders of a common length moving in the plane (the paper's granules);
!! the set is `uniform` when every granule is the same, and its sums (kinetic energy,
!! momentum, weight) are then taken as one granule's mass times a sum over velocities,
!! the order of the arithmetic that results are compared with bit for bit.
module gd_particles
  use gd_kinds, only: wp, pi
  implicit none
  private
  public :: particles_t, cylinders, kinetic_translation, kinetic_rotation, momentum_sum
  public :: gravity_energy

  type :: particles_t
    integer :: n = 0                 !! granules
    integer :: dim = 2               !! dimensions of the motion: 2, cylinders
    logical :: uniform = .true.      !! all granules alike
    real(wp) :: r_max = 0.0_wp       !! largest radius [m]
    real(wp) :: m_max = 0.0_wp       !! largest mass [kg]
    real(wp) :: i_max = 0.0_wp       !! largest moment of inertia [kg m^2]
    real(wp), allocatable :: radius(:)   !! [m]
    real(wp), allocatable :: mass(:)     !! [kg]
    real(wp), allocatable :: inertia(:)  !! about the axis of rotation [kg m^2]
  end type particles_t

contains

  !> n equal cylinders of radius r [m], length [m] and density [kg/m^3]: mass
  !! rho pi r^2 L, inertia m r^2/2 about their axis.
  pure function cylinders(n, r, length, density) result(p)
    integer, intent(in) :: n
    real(wp), intent(in) :: r, length, density
    type(particles_t) :: p
    real(wp) :: m
    m = density*pi*r**2*length
    p%n = n; p%dim = 2; p%uniform = .true.
    p%r_max = r; p%m_max = m
    allocate (p%radius(n), p%mass(n), p%inertia(n))
    p%radius = r; p%mass = m
    p%i_max = 0.5_wp*m*r**2
    p%inertia = p%i_max
  end function cylinders

  !> Translational kinetic energy of velocities (vh, vv) [m/s]  [J]
  pure real(wp) function kinetic_translation(p, vh, vv) result(e)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: vh(:), vv(:)
    if (p%uniform .and. p%n > 0) then
      e = 0.5_wp*p%mass(1)*(sum(vh**2) + sum(vv**2))
    else
      e = 0.5_wp*sum(p%mass*(vh**2 + vv**2))
    end if
  end function kinetic_translation

  !> Rotational kinetic energy of angular velocities om [rad/s]  [J]
  pure real(wp) function kinetic_rotation(p, om) result(e)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: om(:)
    if (p%uniform .and. p%n > 0) then
      e = 0.5_wp*p%inertia(1)*sum(om**2)
    else
      e = 0.5_wp*sum(p%inertia*om**2)
    end if
  end function kinetic_rotation

  !> Momentum of the granules along one axis, their velocities v [m/s] along it  [kg m/s]
  pure real(wp) function momentum_sum(p, v) result(q)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: v(:)
    if (p%uniform .and. p%n > 0) then
      q = p%mass(1)*sum(v)
    else
      q = sum(p%mass*v)
    end if
  end function momentum_sum

  !> Potential energy of the granules at heights z [m] in gravity g  [J]
  pure real(wp) function gravity_energy(p, g, z) result(u)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: g      !! gravity [m/s^2]
    real(wp), intent(in) :: z(:)
    if (p%uniform .and. p%n > 0) then
      u = p%mass(1)*g*sum(z)
    else
      u = g*sum(p%mass*z)
    end if
  end function gravity_energy
end module gd_particles
