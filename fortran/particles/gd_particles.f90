!> The particle set: each granule's radius, mass and moment of inertia.
!!
!! d = 2: cylinders of a common length moving in the plane (the paper's granules);
!! d = 3: spheres moving in space (docs/model.md, Sect. 11).  The radii are one
!! (`mono`) or drawn from a distribution with a seed (`draw_radii`; docs/model.md,
!! Sect. 13).  The set is `uniform` when every granule is the same, and its sums
!! (kinetic energy, momentum, weight) are then taken as one granule's mass times a sum
!! over velocities, the order of the arithmetic that results are compared with bit for bit.
module gd_particles
  use gd_kinds, only: wp, pi, i8
  use gd_random, only: rng_t, seeded, uniform
  implicit none
  private
  public :: particles_t, cylinders, particle_set, kinetic_translation, kinetic_rotation
  public :: momentum_sum, gravity_energy, draw_radii, granule_mass, total_mass
  public :: SHAPE_CYLINDER, SHAPE_SPHERE, RADII_MONO, RADII_UNIFORM, RADII_LOGNORMAL

  !> The granules' shape: cylinders of a common length (2-D) or spheres (3-D)
  integer, parameter :: SHAPE_CYLINDER = 1, SHAPE_SPHERE = 2
  !> The distribution of the radii: all equal, uniform in r (1 -+ spread), lognormal
  !! (ln r of standard deviation `spread`, mean r, cut at 3 sigma)
  integer, parameter :: RADII_MONO = 1, RADII_UNIFORM = 2, RADII_LOGNORMAL = 3

  type :: particles_t
    integer :: n = 0                 !! granules
    integer :: dim = 2               !! dimensions of the motion: 2, cylinders; 3, spheres
    integer :: shape = SHAPE_CYLINDER
    real(wp) :: r_min = 0.0_wp       !! smallest radius [m]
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
    p%r_max = r; p%m_max = m; p%r_min = r
    allocate (p%radius(n), p%mass(n), p%inertia(n))
    p%radius = r; p%mass = m
    p%i_max = 0.5_wp*m*r**2
    p%inertia = p%i_max
  end function cylinders

  !> Mass of a granule of radius r [m] of the shape (cylinders of `length` [m]) and
  !! density [kg/m^3]: rho pi r^2 L or rho 4/3 pi r^3  [kg]
  pure elemental real(wp) function granule_mass(shape, r, length, density) result(m)
    integer, intent(in) :: shape
    real(wp), intent(in) :: r, length, density
    if (shape == SHAPE_SPHERE) then
      m = density*4.0_wp/3.0_wp*pi*r**3
    else
      m = density*pi*r**2*length
    end if
  end function granule_mass

  !> The set of granules of the given radii [m]: cylinders (inertia m r^2/2 about their
  !! axis) of `length` [m] or spheres (inertia 2/5 m r^2), of density [kg/m^3].  Equal
  !! radii give the same set as `cylinders` (uniform).
  pure function particle_set(shape, radius, length, density) result(p)
    integer, intent(in) :: shape
    real(wp), intent(in) :: radius(:), length, density
    type(particles_t) :: p
    integer :: n
    n = size(radius)
    if (shape == SHAPE_CYLINDER .and. n > 0) then
      if (all(radius == radius(1))) then
        p = cylinders(n, radius(1), length, density)
        return
      end if
    end if
    p%n = n; p%shape = shape
    p%dim = merge(3, 2, shape == SHAPE_SPHERE)
    allocate (p%radius(n), p%mass(n), p%inertia(n))
    p%radius = radius
    p%mass = granule_mass(shape, radius, length, density)
    if (shape == SHAPE_SPHERE) then
      p%inertia = 0.4_wp*p%mass*radius**2
    else
      p%inertia = 0.5_wp*p%mass*radius**2
    end if
    p%uniform = .true.
    if (n > 0) p%uniform = all(radius == radius(1))
    p%r_max = 0.0_wp; p%r_min = 0.0_wp; p%m_max = 0.0_wp; p%i_max = 0.0_wp
    if (n > 0) then
      p%r_max = maxval(radius); p%r_min = minval(radius)
      p%m_max = maxval(p%mass); p%i_max = maxval(p%inertia)
    end if
  end function particle_set

  !> Total mass of the granules [kg] (n m for a uniform set, as results are compared).
  pure real(wp) function total_mass(p) result(mt)
    type(particles_t), intent(in) :: p
    if (p%uniform .and. p%n > 0) then
      mt = p%n*p%mass(1)
    else
      mt = sum(p%mass)
    end if
  end function total_mass

  !> Radii [m] of a bed: `number` >= 0 granules, or (number < 0) as many as bring their
  !! total mass nearest to `mass_target` [kg]; `mono`: all r; `uniform`: r (1 + s u), u
  !! uniform in [-1, 1); `lognormal`: r exp(s g - s^2/2), g a standard normal cut at
  !! |g| <= 3 (mean r); drawn from `seed` (xorshift64, the same on every compiler).
  subroutine draw_radii(distribution, r, spread, seed, number, mass_target, shape, length, &
                             density, limit, radius)
    integer, intent(in) :: distribution, seed, number, shape
    real(wp), intent(in) :: r, spread, mass_target, length, density
    integer, intent(in) :: limit            !! most granules to draw
    real(wp), allocatable, intent(out) :: radius(:)
    real(wp), allocatable :: grown(:)
    type(rng_t) :: rng
    integer :: n
    real(wp) :: total, ri, mi
    if (distribution == RADII_MONO) then
      if (number >= 0) then
        n = number
      else
        n = nint(mass_target/granule_mass(shape, r, length, density))
      end if
      allocate (radius(min(n, limit)))
      radius = r
      return
    end if
    rng = seeded(seed, 2685821657736338717_i8)
    allocate (radius(16))
    n = 0; total = 0.0_wp
    do
      if (number >= 0 .and. n >= number) exit
      if (n >= limit) exit
      ri = one_radius()
      mi = granule_mass(shape, ri, length, density)
      ! with a mass target: take it while that brings the total nearer
      if (number < 0 .and. abs(total + mi - mass_target) >= abs(total - mass_target)) exit
      n = n + 1
      if (n > size(radius)) then
        allocate (grown(2*size(radius)))
        grown(1:n - 1) = radius(1:n - 1)
        call move_alloc(grown, radius)
      end if
      radius(n) = ri; total = total + mi
    end do
    radius = radius(1:n)
  contains
    real(wp) function one_radius() result(x)
      real(wp) :: g, u1, u2
      if (distribution == RADII_UNIFORM) then
        x = r*(1.0_wp + spread*(2.0_wp*uniform(rng) - 1.0_wp))
      else
        do          ! Box-Muller, cut at 3 sigma
          u1 = uniform(rng); u2 = uniform(rng)
          if (u1 <= 0.0_wp) cycle
          g = sqrt(-2.0_wp*log(u1))*cos(2.0_wp*pi*u2)
          if (abs(g) <= 3.0_wp) exit
        end do
        x = r*exp(spread*g - 0.5_wp*spread**2)
      end if
    end function one_radius
  end subroutine draw_radii

  !> Translational kinetic energy of velocities (vh, vv[, vd]) [m/s]  [J]
  pure real(wp) function kinetic_translation(p, vh, vv, vd) result(e)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: vh(:), vv(:)
    real(wp), intent(in), optional :: vd(:)
    if (p%uniform .and. p%n > 0) then
      e = 0.5_wp*p%mass(1)*(sum(vh**2) + sum(vv**2))
      if (present(vd)) e = e + 0.5_wp*p%mass(1)*sum(vd**2)
    else
      e = 0.5_wp*sum(p%mass*(vh**2 + vv**2))
      if (present(vd)) e = e + 0.5_wp*sum(p%mass*vd**2)
    end if
  end function kinetic_translation

  !> Rotational kinetic energy of angular velocities om (about z) [rad/s], and for
  !! spheres om_h, om_v (about x and y)  [J]
  pure real(wp) function kinetic_rotation(p, om, om_h, om_v) result(e)
    type(particles_t), intent(in) :: p
    real(wp), intent(in) :: om(:)
    real(wp), intent(in), optional :: om_h(:), om_v(:)
    if (p%uniform .and. p%n > 0) then
      e = 0.5_wp*p%inertia(1)*sum(om**2)
      if (present(om_h)) e = e + 0.5_wp*p%inertia(1)*(sum(om_h**2) + sum(om_v**2))
    else
      e = 0.5_wp*sum(p%inertia*om**2)
      if (present(om_h)) e = e + 0.5_wp*sum(p%inertia*(om_h**2 + om_v**2))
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
