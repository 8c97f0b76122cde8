!> The drive: the prescribed motion of the driven part (the base under the primary, or
!! the container itself), and where the container is at a time.
module gd_drive
  use gd_kinds, only: wp
  use gd_params, only: model_t, DRIVE_CONTAINER
  use gd_signal, only: signal_value
  implicit none
  private
  public :: drive_motion, container_motion, frame_acceleration

contains

  !> Acceleration of the driven part's frame [m/s^2] at time t: the measured signal's
  !! (zero without one, or while the bed settles with `fixed`).
  pure real(wp) function frame_acceleration(m, t, fixed) result(a)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    logical, intent(in) :: fixed
    a = 0.0_wp
    if (m%measured .and. .not. fixed) a = signal_value(m%signal, t)
  end function frame_acceleration

  !> Motion of the driven part (the base, or the container for drive = 'container'):
  !! u = -(a/w^2) R(t) sin(w t) with a quintic ramp R (C2), and its exact first and
  !! second derivatives.  [m], [m/s], [m/s^2]
  pure subroutine drive_motion(m, t, xb, vb, ab)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(out) :: xb, vb, ab
    real(wp) :: x0, s, c, rr, r1, r2, tau, w
    w = m%omega
    x0 = m%a_drive/w**2
    s = sin(w*t); c = cos(w*t)
    if (m%t_ramp > 0.0_wp .and. t < m%t_ramp) then
      tau = max(t, 0.0_wp)/m%t_ramp
      rr = tau**3*(10.0_wp - 15.0_wp*tau + 6.0_wp*tau**2)
      r1 = 30.0_wp*tau**2*(1.0_wp - tau)**2/m%t_ramp
      r2 = 60.0_wp*tau*(1.0_wp - tau)*(1.0_wp - 2.0_wp*tau)/m%t_ramp**2
    else
      rr = 1.0_wp; r1 = 0.0_wp; r2 = 0.0_wp
    end if
    xb = -x0*rr*s
    vb = -x0*(r1*s + rr*w*c)
    ab = -x0*(r2*s + 2.0_wp*r1*w*c - rr*w*w*s)
  end subroutine drive_motion

  !> The container along the primary's axis at time t: position [m], velocity [m/s]
  !! (the state's for the base drive, the prescribed motion for drive = 'container').
  pure subroutine container_motion(m, t, x_m, v_m, fixed, xm, vm, am)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(in) :: x_m, v_m    !! the state's container position [m] and velocity [m/s]
    logical, intent(in) :: fixed
    real(wp), intent(out) :: xm, vm, am   !! am: prescribed acceleration (0 for the base
                                          !! drive and for a measured frame: see rhs)
    am = 0.0_wp
    if (m%measured) then    ! the driven part's frame: the state's (a driven container rests)
      xm = x_m; vm = v_m
    else if (m%drive == DRIVE_CONTAINER .and. .not. fixed) then
      call drive_motion(m, t, xm, vm, am)
      xm = xm + m%x_rest
    else
      xm = x_m; vm = v_m
    end if
  end subroutine container_motion

end module gd_drive
