!> The elastic constants of the bodies in contact: the granules' material (`&granules
!! youngs_modulus, poisson_ratio`) and the container walls' (`&container youngs_modulus,
!! poisson_ratio`), and the effective moduli the contact laws are made from: Young's for
!! the normal springs (docs/model.md, Sect. 2), the shear modulus for Mindlin's
!! tangential spring (Sect. 3).
module gd_materials
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_positive, check_poisson
  implicit none
  private
  public :: materials_input_t, materials_t, material_fields, granule_material_namelist
  public :: wall_material_namelist, make_materials, effective_modulus, effective_shear_modulus

  !> The materials as given [Pa], [-].
  type :: materials_input_t
    real(wp) :: e_granule = 206.0e9_wp, nu_granule = 0.3_wp
    real(wp) :: e_wall = 206.0e9_wp, nu_wall = 0.3_wp
  end type materials_input_t

  !> The materials and the effective moduli of a granule-granule and a granule-wall
  !! contact, 1/E* = (1 - nu_1^2)/E_1 + (1 - nu_2^2)/E_2 and
  !! 1/G* = (2 - nu_1)/G_1 + (2 - nu_2)/G_2, G = E/(2 (1 + nu)) [Pa].
  type :: materials_t
    real(wp) :: e_granule = 0.0_wp, nu_granule = 0.0_wp, e_wall = 0.0_wp, nu_wall = 0.0_wp
    real(wp) :: e_pair = 0.0_wp        !! granule-granule E* [Pa]
    real(wp) :: e_wall_pair = 0.0_wp   !! granule-wall E* [Pa]
    real(wp) :: g_pair = 0.0_wp        !! granule-granule G* [Pa]
    real(wp) :: g_wall_pair = 0.0_wp   !! granule-wall G* [Pa]
  end type materials_t

contains

  !> The fields of the materials.
  subroutine material_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'granules', 'youngs_modulus', 'Pa', '> 0', '', 'E of the granules')
    call describe(fl, 'granules', 'poisson_ratio', '-', '[0, 0.5)', '', 'nu of the granules')
    call describe(fl, 'container', 'youngs_modulus', 'Pa', '> 0', '', 'E of the walls')
    call describe(fl, 'container', 'poisson_ratio', '-', '[0, 0.5)', '', 'nu of the walls')
  end subroutine material_fields

  !> Read (nml) or write (echo) the granules' material in &granules.
  subroutine granule_material_namelist(inp, err, nml, echo)
    type(materials_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: youngs_modulus, poisson_ratio
    namelist /granules/ youngs_modulus, poisson_ratio
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    youngs_modulus = inp%e_granule; poisson_ratio = inp%nu_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=granules)
      call echo_group(echo, u)
      return
    end if
    call material_fields(fl); names = names_of(fl, 'granules')
    call group_slice(nml, 'granules', names, lines)
    iomsg = ''
    read (lines, nml=granules, iostat=ios, iomsg=iomsg)
    call nml_status('granules', names, ios, iomsg, err, lines)
    inp%e_granule = youngs_modulus; inp%nu_granule = poisson_ratio
  end subroutine granule_material_namelist

  !> Read (nml) or write (echo) the walls' material in &container.
  subroutine wall_material_namelist(inp, err, nml, echo)
    type(materials_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: youngs_modulus, poisson_ratio
    namelist /container/ youngs_modulus, poisson_ratio
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    youngs_modulus = inp%e_wall; poisson_ratio = inp%nu_wall
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=container)
      call echo_group(echo, u)
      return
    end if
    call material_fields(fl); names = names_of(fl, 'container')
    call group_slice(nml, 'container', names, lines)
    iomsg = ''
    read (lines, nml=container, iostat=ios, iomsg=iomsg)
    call nml_status('container', names, ios, iomsg, err, lines)
    inp%e_wall = youngs_modulus; inp%nu_wall = poisson_ratio
  end subroutine wall_material_namelist

  !> The materials of `inp`, checked, and their effective moduli.
  subroutine make_materials(inp, mat, err)
    type(materials_input_t), intent(in) :: inp
    type(materials_t), intent(out) :: mat
    type(error_t), intent(inout) :: err
    call check_positive(err, 'container.youngs_modulus', inp%e_wall, 'Pa')
    call check_poisson(err, 'container.poisson_ratio', inp%nu_wall)
    call check_positive(err, 'granules.youngs_modulus', inp%e_granule, 'Pa')
    call check_poisson(err, 'granules.poisson_ratio', inp%nu_granule)
    mat%e_granule = inp%e_granule; mat%nu_granule = inp%nu_granule
    mat%e_wall = inp%e_wall; mat%nu_wall = inp%nu_wall
    if (err%code /= 0) return
    mat%e_wall_pair = effective_modulus(inp%e_granule, inp%nu_granule, inp%e_wall, inp%nu_wall)
    mat%e_pair = effective_modulus(inp%e_granule, inp%nu_granule, inp%e_granule, inp%nu_granule)
    mat%g_wall_pair = effective_shear_modulus(inp%e_granule, inp%nu_granule, inp%e_wall, &
                                              inp%nu_wall)
    mat%g_pair = effective_shear_modulus(inp%e_granule, inp%nu_granule, inp%e_granule, &
                                         inp%nu_granule)
  end subroutine make_materials

  !> 1/E_eff = (1 - nu1^2)/E1 + (1 - nu2^2)/E2  [Pa]
  pure function effective_modulus(e1, nu1, e2, nu2) result(e_eff)
    real(wp), intent(in) :: e1, nu1, e2, nu2
    real(wp) :: e_eff
    e_eff = 1.0_wp/((1.0_wp - nu1**2)/e1 + (1.0_wp - nu2**2)/e2)
  end function effective_modulus

  !> 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2, G = E/(2 (1 + nu)): the shear modulus of
  !! Mindlin's tangential compliance of two bodies [Pa] (LAMMPS's mix_stiffnessG).
  pure function effective_shear_modulus(e1, nu1, e2, nu2) result(g_eff)
    real(wp), intent(in) :: e1, nu1, e2, nu2
    real(wp) :: g_eff
    g_eff = 1.0_wp/(2.0_wp*(2.0_wp - nu1)*(1.0_wp + nu1)/e1 + &
                    2.0_wp*(2.0_wp - nu2)*(1.0_wp + nu2)/e2)
  end function effective_shear_modulus
end module gd_materials
