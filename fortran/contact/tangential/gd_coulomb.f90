!> Coulomb friction without memory (`friction_law = 'sgn'`, the paper's, and
!! 'regularized'): F_t = -mu F_n sgn(s) with sgn(0) = 0, or -mu F_n tanh(s/v_slip)
!! (`slip_velocity` [m/s]); in 3-D along the slip's direction (docs/model.md, Sect. 3).
module gd_coulomb
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, names_of, check_positive
  implicit none
  private
  public :: coulomb_input_t, coulomb_fields, coulomb_namelist, check_coulomb
  public :: coulomb_force, coulomb_force_3d

  !> The slip scale of 'regularized' friction [m/s].
  type :: coulomb_input_t
    real(wp) :: slip_velocity = 2.0e-4_wp
  end type coulomb_input_t

contains

  subroutine coulomb_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'slip_velocity', 'm/s', '> 0', '', &
      'slip scale of friction_law = ''regularized''')
  end subroutine coulomb_fields

  !> Read (nml) or write (echo) the laws' fields of &contact.
  subroutine coulomb_namelist(inp, err, nml, echo)
    type(coulomb_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: slip_velocity
    namelist /contact/ slip_velocity
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios, u
    slip_velocity = inp%slip_velocity
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      return
    end if
    call coulomb_fields(fl); names = names_of(fl, 'contact')
    call group_slice(nml, 'contact', names, lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', names, ios, iomsg, err, lines)
    inp%slip_velocity = slip_velocity
  end subroutine coulomb_namelist

  subroutine check_coulomb(inp, err)
    type(coulomb_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    call check_positive(err, 'contact.slip_velocity', inp%slip_velocity, 'm/s')
  end subroutine check_coulomb

  !> Friction force [N] along the contact tangent opposing the slip s [m/s], under a
  !! normal force fn [N]: -mu fn tanh(s/v_slip) (`regularized`) or -mu fn sgn(s).
  pure elemental real(wp) function coulomb_force(regularized, mu, v_slip, fn, s) result(ft)
    logical, intent(in) :: regularized
    real(wp), intent(in) :: mu, v_slip, fn, s
    if (regularized) then
      ft = -mu*fn*tanh(s/v_slip)
    else if (s > 0.0_wp) then
      ft = -mu*fn
    else if (s < 0.0_wp) then
      ft = mu*fn
    else
      ft = 0.0_wp
    end if
  end function coulomb_force

  !> 3-D: the friction force ft [N] against the slip vt [m/s]: -mu fn (1 or
  !! tanh(|vt|/v_slip)) vt/|vt|, zero without slip.
  pure subroutine coulomb_force_3d(regularized, mu, v_slip, fn, vt, ft)
    logical, intent(in) :: regularized
    real(wp), intent(in) :: mu, v_slip, fn, vt(3)
    real(wp), intent(out) :: ft(3)
    real(wp) :: speed
    speed = sqrt(vt(1)**2 + vt(2)**2 + vt(3)**2)
    ft = 0.0_wp
    if (speed > 0.0_wp) then
      if (regularized) then
        ft = -mu*fn*tanh(speed/v_slip)/speed*vt
      else
        ft = -mu*fn/speed*vt
      end if
    end if
  end subroutine coulomb_force_3d
end module gd_coulomb
