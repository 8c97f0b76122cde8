!> The container (&container): its shape and inner dimensions, and the walls they make
!! (gd_walls; docs/model.md, Sects. 1 and 12).  A box of inner width `width` along x
!! with its floor at y = 0 and, for spheres, its front and back walls at z = 0 and
!! `depth`; or a bore, a vertical cylindrical hole of diameter `width` (spheres); a lid
!! at `lid_height` or an open top.
module gd_container
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, real_str
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_positive, check_nonneg, &
    check_finite
  use gd_particles, only: particles_t, SHAPE_CYLINDER, SHAPE_SPHERE
  use gd_walls, only: walls_t, box_walls, box_walls_3d, bore_walls, n_wall_slots, &
    n_wall_slots_3d, WALL_BORE
  implicit none
  private
  public :: container_input_t, container_t, container_fields, container_namelist
  public :: make_container, CONTAINER_BOX, CONTAINER_BORE

  !> The container of spheres: a box, or a bore (a vertical cylindrical hole)
  integer, parameter :: CONTAINER_BOX = 1, CONTAINER_BORE = 2

  !> The container as given (&container), SI.
  type :: container_input_t
    real(wp) :: width = 0.201_wp                 !! [m]
    real(wp) :: lid_height = 0.0_wp              !! [m]; <= 0: open top
    character(len=name_len) :: shape = 'box'
    real(wp) :: depth = 0.0_wp                   !! [m]; 0: = width
    character(len=name_len) :: bore_contact = 'flat'   !! the bore wall's contact
  end type container_input_t

  !> The container: its shape and inner dimensions, and its walls.
  type :: container_t
    integer :: shape = CONTAINER_BOX
    real(wp) :: width = 0.0_wp                   !! inner width (a bore: its diameter) [m]
    real(wp) :: depth = 0.0_wp                   !! box extent along z (spheres) [m]
    logical :: has_lid = .false.
    real(wp) :: lid = 0.0_wp                     !! lid height [m] (only when has_lid)
    type(walls_t) :: walls
    integer :: wall_slots = n_wall_slots         !! history slots a granule has for walls
  end type container_t

contains

  subroutine container_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'container', 'width', 'm', '> 0', '>= 2 radius columns (a row must fit)', &
      'l, inner width along x; must be >= 2*radius*columns; a bore''s diameter')
    call describe(fl, 'container', 'lid_height', 'm', 'finite', &
      '<= 0: open top; else above the starting bed', &
      'h, height of the lid above the bottom; <= 0: open top')
    call describe(fl, 'container', 'shape', '-', "'box', 'bore'", &
      '''bore'' needs granules.shape = ''sphere''', '''box'' (walls at x = 0, width;'// &
      ' spheres also z = 0, depth) or ''bore'' (a vertical cylindrical hole of diameter'// &
      ' width; spheres only)')
    call describe(fl, 'container', 'depth', 'm', '>= 0', &
      '0: equal to width; cylinders need 0, a bore 0 or width', &
      'extent of a box of spheres along z; 0: equal to width (cylinders: 0, their length is'// &
      ' granules.length; a bore: its diameter is width)')
    call describe(fl, 'container', 'bore_contact', '-', "'flat', 'concave'", &
      '''concave'' needs shape = ''bore''', 'the bore wall''s contact with a sphere of'// &
      ' radius r: ''flat'' (as on a plane, R_eff = r) or ''concave'' (Hertz on the concave'// &
      ' surface of radius R_b = width/2, R_eff = r sqrt(R_b/(R_b - r)))')
  end subroutine container_fields

  !> Read (nml) or write (echo) the container's fields of &container.
  subroutine container_namelist(inp, err, nml, echo)
    type(container_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: width, lid_height, depth
    character(len=name_len) :: shape, bore_contact
    namelist /container/ width, lid_height, shape, depth, bore_contact
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    width = inp%width; lid_height = inp%lid_height; shape = inp%shape; depth = inp%depth
    bore_contact = inp%bore_contact
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=container)
      call echo_group(echo, u)
      return
    end if
    call container_fields(fl); names = names_of(fl, 'container')
    call group_slice(nml, 'container', names, lines)
    iomsg = ''
    read (lines, nml=container, iostat=ios, iomsg=iomsg)
    call nml_status('container', names, ios, iomsg, err, lines)
    inp%width = width; inp%lid_height = lid_height; inp%shape = lower(shape); inp%depth = depth
    inp%bore_contact = lower(bore_contact)
  end subroutine container_namelist

  !> The container of `inp` for the granules p, checked, with its walls.
  subroutine make_container(inp, p, box, err)
    type(container_input_t), intent(in) :: inp
    type(particles_t), intent(in) :: p
    type(container_t), intent(out) :: box
    type(error_t), intent(inout) :: err
    real(wp) :: r
    logical :: concave
    call check_positive(err, 'container.width', inp%width, 'm')
    call check_finite(err, 'container.lid_height', inp%lid_height, 'm (<= 0: open top)')
    select case (inp%shape)
    case ('box'); box%shape = CONTAINER_BOX
    case ('bore'); box%shape = CONTAINER_BORE
    case default
      call bad(err, 'container.shape = '''//trim(inp%shape)//''' is not allowed: it'// &
        ' must be ''box'' or ''bore'' (a vertical cylindrical hole, spheres only)')
    end select
    concave = .false.
    select case (inp%bore_contact)
    case ('flat')
    case ('concave'); concave = .true.
    case default
      call bad(err, 'container.bore_contact = '''//trim(inp%bore_contact)//''' is not'// &
        ' allowed: it must be ''flat'' or ''concave''')
    end select
    if (err%code /= 0) return
    if (concave .and. box%shape /= CONTAINER_BORE) call bad(err, 'container.bore_contact ='// &
      ' ''concave'' is not allowed with container.shape = '''//trim(inp%shape)//''': only a'// &
      ' bore has a concave wall (use shape = ''bore'', or bore_contact = ''flat'')')
    call check_nonneg(err, 'container.depth', inp%depth, 'm (0: equal to width)')
    if (p%shape == SHAPE_CYLINDER .and. box%shape == CONTAINER_BORE) call bad(err, &
      'container.shape = ''bore'' is not allowed with granules.shape = ''cylinder'': a bore'// &
      ' holds spheres (use granules.shape = ''sphere'', or container.shape = ''box'')')
    if (p%shape == SHAPE_CYLINDER .and. inp%depth /= 0.0_wp) call bad(err, 'container.depth = '// &
      real_str(inp%depth)//' m is not allowed with granules.shape = ''cylinder'': cylinders'// &
      ' move in the plane (their length is granules.length); use 0')
    if (box%shape == CONTAINER_BORE .and. inp%depth /= 0.0_wp .and. inp%depth /= inp%width) &
      call bad(err, 'container.depth = '//real_str(inp%depth)//' m is not allowed with'// &
      ' container.shape = ''bore'': a bore''s cross-section is a circle of diameter'// &
      ' container.width = '//real_str(inp%width)//' m; use depth = 0 (or equal to width)')
    if (err%code /= 0) return
    box%width = inp%width
    box%depth = merge(inp%depth, inp%width, inp%depth > 0.0_wp)
    if (box%shape == CONTAINER_BORE) box%depth = inp%width
    r = merge(p%r_max, p%radius_given, p%n > 0)
    if (p%n > 0 .and. p%shape == SHAPE_SPHERE .and. min(box%width, box%depth) < 2.0_wp*r) then
      if (box%shape == CONTAINER_BORE) then
        call bad(err, 'container.width = '//real_str(box%width)//' m is not allowed: a bore'// &
          ' of that diameter cannot hold a sphere of radius '//real_str(r)//' m; it needs'// &
          ' width >= '//real_str(2.0_wp*r)//' m')
      else
        call bad(err, 'container.width = '//real_str(box%width)//' m and depth = '// &
          real_str(box%depth)//' m are not allowed: a sphere of radius '//real_str(r)// &
          ' m needs both >= '//real_str(2.0_wp*r)//' m')
      end if
    end if
    if (p%n > 0 .and. concave .and. 2.0_wp*r >= box%width) call bad(err, &
      'container.bore_contact = ''concave'' is not allowed with a sphere of radius '// &
      real_str(r)//' m in a bore of diameter '//real_str(box%width)//' m: the sphere fills'// &
      ' the bore and its equivalent radius r sqrt(R_b/(R_b - r)) is unbounded (use a'// &
      ' wider bore, or bore_contact = ''flat'')')
    if (err%code /= 0) return
    box%has_lid = inp%lid_height > 0.0_wp
    if (box%has_lid) box%lid = inp%lid_height
    if (p%shape == SHAPE_CYLINDER) then
      box%walls = box_walls(box%width, box%has_lid, box%lid)
      box%wall_slots = n_wall_slots
    else if (box%shape == CONTAINER_BORE) then
      box%walls = bore_walls(box%width, box%has_lid, box%lid, concave)
      box%wall_slots = WALL_BORE      ! floor, lid and the curved wall
    else
      box%walls = box_walls_3d(box%width, box%depth, box%has_lid, box%lid)
      box%wall_slots = n_wall_slots_3d
    end if
  end subroutine make_container
end module gd_container
