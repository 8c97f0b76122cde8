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
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, real_str, int_str, bytes_text, choice_text
  use gd_machine, only: available_memory
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_positive, check_nonneg
  implicit none
  private
  public :: particles_t, cylinders, particle_set, kinetic_translation, kinetic_rotation
  public :: momentum_sum, gravity_energy, draw_radii, granule_mass, total_mass
  public :: SHAPE_CYLINDER, SHAPE_SPHERE, RADII_MONO, RADII_UNIFORM, RADII_LOGNORMAL
  public :: particles_input_t, particle_fields, particles_namelist, make_particles
  public :: particle_info_names, particle_info_units, particle_info, max_granules
  public :: distributions

  !> The granules' shape: cylinders of a common length (2-D) or spheres (3-D)
  integer, parameter :: SHAPE_CYLINDER = 1, SHAPE_SPHERE = 2
  !> The distribution of the radii: all equal, uniform in r (1 -+ spread), lognormal
  !! (ln r of standard deviation `spread`, mean r, cut at 3 sigma)
  integer, parameter :: RADII_MONO = 1, RADII_UNIFORM = 2, RADII_LOGNORMAL = 3
  character(len=*), parameter :: distributions = 'mono uniform lognormal'   !! their names
  real(wp), parameter :: max_granules = 1.0e8_wp   !! the state vector's index must fit an integer
  character(len=*), parameter :: particle_info_names = 'number particle_mass '// &
    'particle_inertia total_mass dimension radius_min radius_max'
  character(len=*), parameter :: particle_info_units = '- kg kg*m^2 kg - m m'

  !> The granules as given (&granules), SI.
  type :: particles_input_t
    integer :: number = -1                     !! n; < 0: from total_mass
    real(wp) :: total_mass = 5.0_wp            !! [kg]
    real(wp) :: radius = 0.005_wp              !! [m]
    real(wp) :: length = 0.05_wp               !! cylinders' length [m]
    real(wp) :: density = 7850.0_wp            !! [kg/m^3]
    integer :: seed = 1                        !! of the radii and of a random bed
    character(len=name_len) :: shape = 'cylinder'
    character(len=name_len) :: radius_distribution = 'mono'
    real(wp) :: radius_spread = 0.0_wp         !! [-]
  end type particles_input_t

  type :: particles_t
    integer :: n = 0                 !! granules
    integer :: dim = 2               !! dimensions of the motion: 2, cylinders; 3, spheres
    integer :: shape = SHAPE_CYLINDER
    real(wp) :: r_min = 0.0_wp       !! smallest radius [m]
    logical :: uniform = .true.      !! all granules alike
    integer :: seed = 1              !! the case's seed (of its radii and of a random bed)
    integer :: distribution = RADII_MONO   !! how the radii were drawn
    real(wp) :: radius_given = 0.0_wp   !! granules.radius [m]
    real(wp) :: r_max = 0.0_wp       !! largest radius [m]
    real(wp) :: m_max = 0.0_wp       !! largest mass [kg]
    real(wp) :: i_max = 0.0_wp       !! largest moment of inertia [kg m^2]
    real(wp), allocatable :: radius(:)   !! [m]
    real(wp), allocatable :: mass(:)     !! [kg]
    real(wp), allocatable :: inertia(:)  !! about the axis of rotation [kg m^2]
    !> 1/mass [1/kg] and 1/inertia [1/(kg m^2)]: the discs' accelerations multiply by these
    real(wp), allocatable :: inv_mass(:), inv_inertia(:)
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
    p%inv_mass = 1.0_wp/p%mass; p%inv_inertia = 1.0_wp/p%inertia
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
    p%inv_mass = 1.0_wp/p%mass; p%inv_inertia = 1.0_wp/p%inertia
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

  subroutine particle_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'granules', 'number', '-', 'integer', '< 0: from total_mass', &
      'n; < 0: round(total_mass/m_p)')
    call describe(fl, 'granules', 'total_mass', 'kg', '>= 0', 'used when number < 0', &
      'm, total granular mass (used when number < 0)')
    call describe(fl, 'granules', 'radius', 'm', '> 0', '', 'r')
    call describe(fl, 'granules', 'length', 'm', '> 0', '', 'L, the cylinders'' axial'// &
      ' length, the depth of a 2-D container (spheres: not used)')
    call describe(fl, 'granules', 'density', 'kg/m^3', '> 0', '', 'rho; m_p = rho pi r^2 L'// &
      ' (cylinders), rho 4/3 pi r^3 (spheres)')
    call describe(fl, 'granules', 'seed', '-', 'integer', '', &
      'seed of layout = ''random'' and of the radii (the same seed, the same bed)')
    call describe(fl, 'granules', 'shape', '-', "'cylinder', 'sphere'", &
      'spheres need run.topology = ''general''', '''cylinder'' (2-D: discs of length L in'// &
      ' the x-y plane, the paper''s) or ''sphere'' (3-D: m_p = rho*4/3*pi*r^3, I = 2/5 m_p r^2)')
    call describe(fl, 'granules', 'radius_distribution', '-', "'mono', 'uniform', 'lognormal'", &
      'not ''mono'': run.topology = ''general''', '''mono'' (every radius r), ''uniform'''// &
      ' (r*(1 +- radius_spread)) or ''lognormal'' (mean r, sigma of ln r = radius_spread,'// &
      ' cut at 3 sigma); radii drawn from seed')
    call describe(fl, 'granules', 'radius_spread', '-', '[0, 1)', &
      '''mono'': 0; ''lognormal'': [0, 1]', 'width of the radius distribution: ''uniform'''// &
      ' in [0, 1), ''lognormal'' in [0, 1]; ''mono'': 0')
  end subroutine particle_fields

  !> Read (nml) or write (echo) the granules' fields of &granules.
  subroutine particles_namelist(inp, err, nml, echo)
    type(particles_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    integer :: number, seed
    real(wp) :: total_mass, radius, length, density, radius_spread
    character(len=name_len) :: shape, radius_distribution
    namelist /granules/ number, total_mass, radius, length, density, seed, shape, &
      radius_distribution, radius_spread
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    number = inp%number; total_mass = inp%total_mass; radius = inp%radius
    length = inp%length; density = inp%density; seed = inp%seed; shape = inp%shape
    radius_distribution = inp%radius_distribution; radius_spread = inp%radius_spread
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=granules)
      call echo_group(echo, u)
      return
    end if
    call particle_fields(fl); names = names_of(fl, 'granules')
    call group_slice(nml, 'granules', names, lines)
    iomsg = ''
    read (lines, nml=granules, iostat=ios, iomsg=iomsg)
    call nml_status('granules', names, ios, iomsg, err, lines, 'number seed')
    inp%number = number; inp%total_mass = total_mass; inp%radius = radius
    inp%length = length; inp%density = density; inp%seed = seed; inp%shape = lower(shape)
    inp%radius_distribution = lower(radius_distribution); inp%radius_spread = radius_spread
  end subroutine particles_namelist

  !> The granules of `inp`, checked: their shape, number (or the number that brings their
  !! total mass nearest to total_mass), radii drawn from the distribution, masses and
  !! moments of inertia.
  subroutine make_particles(inp, p, err)
    type(particles_input_t), intent(in) :: inp
    type(particles_t), intent(out) :: p
    type(error_t), intent(inout) :: err
    integer :: shape, distribution
    real(wp) :: m_p, i_p, n_real
    real(wp), allocatable :: radii(:)
    call check_positive(err, 'granules.radius', inp%radius, 'm')
    call check_positive(err, 'granules.length', inp%length, 'm')
    call check_positive(err, 'granules.density', inp%density, 'kg/m^3')
    if (inp%number < 0) call check_nonneg(err, 'granules.total_mass', inp%total_mass, 'kg')
    shape = 0; distribution = 0
    select case (inp%shape)
    case ('cylinder'); shape = SHAPE_CYLINDER
    case ('sphere'); shape = SHAPE_SPHERE
    case default
      call bad(err, 'granules.shape = '''//trim(inp%shape)//''' is not allowed: it must be'// &
        ' ''cylinder'' (2-D, the paper''s) or ''sphere'' (3-D)')
    end select
    select case (inp%radius_distribution)
    case ('mono'); distribution = RADII_MONO
    case ('uniform'); distribution = RADII_UNIFORM
    case ('lognormal'); distribution = RADII_LOGNORMAL
    case default
      call bad(err, 'granules.radius_distribution = '''//trim(inp%radius_distribution)// &
        ''' is not allowed: it must be '//choice_text(distributions))
    end select
    if (err%code /= 0) return
    if (distribution == RADII_UNIFORM .and. .not. (inp%radius_spread >= 0.0_wp .and. &
        inp%radius_spread < 1.0_wp)) call bad(err, 'granules.radius_spread = '// &
      real_str(inp%radius_spread)//' is not allowed with radius_distribution = ''uniform'':'// &
      ' it must be in [0, 1) [-]')
    if (distribution == RADII_LOGNORMAL .and. .not. (inp%radius_spread >= 0.0_wp .and. &
        inp%radius_spread <= 1.0_wp)) call bad(err, 'granules.radius_spread = '// &
      real_str(inp%radius_spread)//' is not allowed with radius_distribution = ''lognormal'':'// &
      ' it must be in [0, 1] [-]')
    if (distribution == RADII_MONO .and. inp%radius_spread /= 0.0_wp) call bad(err, &
      'granules.radius_spread = '//real_str(inp%radius_spread)//' is not allowed with'// &
      ' radius_distribution = ''mono'': it must be 0 (or choose ''uniform'' or ''lognormal'')')
    if (err%code /= 0) return
    m_p = granule_mass(shape, inp%radius, inp%length, inp%density)
    i_p = merge(0.4_wp, 0.5_wp, shape == SHAPE_SPHERE)*m_p*inp%radius**2
    if (inp%number >= 0) then
      n_real = real(inp%number, wp)
    else
      n_real = inp%total_mass/m_p
    end if
    if (.not. (m_p > 0.0_wp .and. i_p > 0.0_wp .and. n_real < max_granules)) then
      call bad(err, 'granules: '//trim(count_text())//', more than the '// &
        real_str(max_granules)//' granules a case can hold (their state alone needs '// &
        trim(bytes_text(8.0_wp*8.0_wp*10.0_wp*n_real))//' of memory; this machine has '// &
        trim(bytes_text(available_memory()))//' available); lower granules.total_mass'// &
        ' or granules.number, or raise granules.radius')
      return
    end if
    call draw_radii(distribution, inp%radius, inp%radius_spread, inp%seed, inp%number, &
                    inp%total_mass, shape, inp%length, inp%density, int(max_granules), radii)
    p = particle_set(shape, radii, inp%length, inp%density)
    p%seed = inp%seed
    p%radius_given = inp%radius
    p%distribution = distribution
  contains
    function count_text() result(t)
      character(len=200) :: t
      if (inp%number >= 0) then
        t = 'number = '//int_str(inp%number)
      else
        t = 'total_mass = '//real_str(inp%total_mass)//' kg is '//real_str(n_real)// &
          ' granules of '//real_str(m_p)//' kg'
      end if
    end function count_text
  end subroutine make_particles

  !> The granules' derived quantities, in the order of `particle_info_names` (SI).
  pure function particle_info(p) result(info)
    type(particles_t), intent(in) :: p
    real(wp) :: info(7)
    info = [real(p%n, wp), p%m_max, p%i_max, total_mass(p), real(p%dim, wp), p%r_min, p%r_max]
  end function particle_info
end module gd_particles
