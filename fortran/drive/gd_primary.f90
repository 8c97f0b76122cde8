!> The primary system (&primary; the paper's Eq. 1): the container's mass M on a spring K
!! and a viscous damper C to the base, moving along x (the paper) or, with
!! `direction = 'vertical'`, along y (docs/model.md, Sect. 9).
module gd_primary
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_positive, check_nonneg
  implicit none
  private
  public :: primary_input_t, primary_t, primary_fields, primary_namelist, make_primary

  !> The primary as given (&primary), SI.
  type :: primary_input_t
    real(wp) :: mass = 20.0_wp                 !! M [kg]
    real(wp) :: stiffness = 7.1e5_wp           !! K [N/m] (30 Hz with M = 20 kg)
    real(wp) :: damping = 37.7_wp              !! C [N s/m] (0.5 % bare damping ratio)
    character(len=name_len) :: direction = 'horizontal'
  end type primary_input_t

  !> The primary system.
  type :: primary_t
    real(wp) :: M = 0.0_wp, K = 0.0_wp, C = 0.0_wp   !! [kg], [N/m], [N s/m]
    logical :: vertical = .false.       !! the container moves along y, not x
    real(wp) :: x_rest = 0.0_wp         !! the container's rest position along its axis [m]
  end type primary_t

contains

  subroutine primary_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'primary', 'mass', 'kg', '> 0', '', &
      'M, mass of the primary system (the container)')
    call describe(fl, 'primary', 'stiffness', 'N/m', '> 0', '', &
      'K, spring between base and container (29.99 Hz empty)')
    call describe(fl, 'primary', 'damping', 'N s/m', '>= 0', '', &
      'C, viscous damper between base and container (0.50 % empty)')
    call describe(fl, 'primary', 'direction', '-', "'horizontal', 'vertical'", '', &
      '''horizontal'': the container moves along x (paper); ''vertical'': along y, gravity'// &
      ' on M too (it rests at its static deflection)')
  end subroutine primary_fields

  !> Read (nml) or write (echo) &primary.
  subroutine primary_namelist(inp, err, nml, echo)
    type(primary_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: mass, stiffness, damping
    character(len=name_len) :: direction
    namelist /primary/ mass, stiffness, damping, direction
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    mass = inp%mass; stiffness = inp%stiffness; damping = inp%damping; direction = inp%direction
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=primary)
      call echo_group(echo, u)
      return
    end if
    call primary_fields(fl); names = names_of(fl, 'primary')
    call group_slice(nml, 'primary', names, lines)
    iomsg = ''
    read (lines, nml=primary, iostat=ios, iomsg=iomsg)
    call nml_status('primary', names, ios, iomsg, err, lines)
    inp%mass = mass; inp%stiffness = stiffness; inp%damping = damping
    inp%direction = lower(direction)
  end subroutine primary_namelist

  !> The primary of `inp`, checked (its rest position is the drive's: gd_drive).
  subroutine make_primary(inp, primary, err)
    type(primary_input_t), intent(in) :: inp
    type(primary_t), intent(out) :: primary
    type(error_t), intent(inout) :: err
    call check_positive(err, 'primary.mass', inp%mass, 'kg')
    call check_positive(err, 'primary.stiffness', inp%stiffness, 'N/m')
    call check_nonneg(err, 'primary.damping', inp%damping, 'N s/m')
    select case (inp%direction)
    case ('horizontal'); primary%vertical = .false.
    case ('vertical'); primary%vertical = .true.
    case default
      call bad(err, 'primary.direction = '''//trim(inp%direction)//''' is not allowed: it'// &
        ' must be ''horizontal'' (the container moves along x) or ''vertical'' (along y)')
    end select
    primary%M = inp%mass; primary%K = inp%stiffness; primary%C = inp%damping
  end subroutine make_primary
end module gd_primary
