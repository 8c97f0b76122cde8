!> The viscous dashpot (`damping_law = 'linear'`, the paper's): F_d = c d(delta)/dt with
!! a constant c [N s/m], given (`c_wall`, `c_granule` >= 0) or found from the restitution
!! coefficient at the reference impact speed (docs/model.md, Sect. 2).
module gd_viscous
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_finite
  implicit none
  private
  public :: viscous_input_t, viscous_fields, viscous_namelist, check_viscous, viscous_force
  public :: VISCOUS_POWER

  !> The dashpot's power of the overlap: F_d = c delta^0 d(delta)/dt
  real(wp), parameter :: VISCOUS_POWER = 0.0_wp

  !> The dashpots as given [N s/m]; < 0: from the restitution coefficients.
  type :: viscous_input_t
    real(wp) :: c_wall = -1.0_wp, c_granule = -1.0_wp
  end type viscous_input_t

contains

  subroutine viscous_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'c_wall', 'N s/m', 'finite', &
      '< 0: from restitution_wall; must be < 0 with ''hertz''', &
      'linear law: granule-wall c; < 0: from restitution_wall')
    call describe(fl, 'contact', 'c_granule', 'N s/m', 'finite', &
      '< 0: from restitution_granule; must be < 0 with ''hertz''', &
      'linear law: granule-granule c; < 0: from restitution_granule')
  end subroutine viscous_fields

  !> Read (nml) or write (echo) the law's fields of &contact.
  subroutine viscous_namelist(inp, err, nml, echo)
    type(viscous_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: c_wall, c_granule
    namelist /contact/ c_wall, c_granule
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    c_wall = inp%c_wall; c_granule = inp%c_granule
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call viscous_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%c_wall = c_wall; inp%c_granule = c_granule
  end subroutine viscous_namelist

  subroutine check_viscous(inp, err)
    type(viscous_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_finite(err, 'contact.c_wall', inp%c_wall, 'N s/m (< 0: from restitution_wall)')
    call check_finite(err, 'contact.c_granule', inp%c_granule, &
      'N s/m (< 0: from restitution_granule)')
  end subroutine check_viscous

  !> Dashpot force c d(delta)/dt [N], approach positive, at approach rate ddelta [m/s].
  pure real(wp) function viscous_force(c, ddelta) result(fd)
    real(wp), intent(in) :: c, ddelta
    fd = c*ddelta
  end function viscous_force
end module gd_viscous
