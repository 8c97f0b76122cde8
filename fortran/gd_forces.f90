!> The forces: the drive (base or container), contacts (gd_contact) between granules
!! and with the container, the primary system (paper Eq. 1, horizontal or vertical),
!! and the energy ledger's rates.
module gd_forces
  use gd_kinds, only: wp
  use gd_state, only: wall_springs, WALL_BOTTOM, WALL_LID, WALL_LEFT, WALL_RIGHT, &
    LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, LEDGER_NORMAL_GRANULE, &
    LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE, IMPULSE_COS, IMPULSE_SIN
  use gd_contact, only: normal_force, tangential_force, project_history
  use gd_params, only: model_t, DRIVE_CONTAINER
  use gd_signal, only: signal_value
  implicit none
  private
  public :: drive_motion, rhs, container_motion, n_diag

  integer, parameter :: n_diag = 6   !! entries of rhs's diagnostics

contains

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
  pure subroutine container_motion(m, t, y, fixed, xm, vm, am)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t, y(:)
    logical, intent(in) :: fixed
    real(wp), intent(out) :: xm, vm, am   !! am: prescribed acceleration (0 for the base
                                          !! drive and for a measured frame: see rhs)
    am = 0.0_wp
    if (m%measured) then    ! the driven part's frame: the state's (a driven container rests)
      xm = y(m%s%x_m); vm = y(m%s%v_m)
    else if (m%drive == DRIVE_CONTAINER .and. .not. fixed) then
      call drive_motion(m, t, xm, vm, am)
      xm = xm + m%x_rest
    else
      xm = y(m%s%x_m); vm = y(m%s%v_m)
    end if
  end subroutine container_motion

  !> Time derivative of the state (MODEL.md Sects. 3 and 7), the ledger rates and slip rates.
  !!
  !! With a measured signal (m%measured) the equations are written in the frame of the
  !! driven part, whose acceleration a(t) is then a body force -m a(t) on every body
  !! along the axis: the base drive's container coordinate is x = x_m - x_b and its
  !! rate, the driven container rests; the work input is the pseudo-forces' work.
  !! The container moves along the primary's axis, x or (direction = 'vertical') y:
  !! its offset is (u_m, 0) or (0, u_m), u_m = y(x_m), all its walls with it.  With the
  !! base drive u_m obeys paper Eq. 1 (plus -M g when vertical); with drive = 'container'
  !! it follows the prescribed motion exactly and M, K, C play no part.
  !! Lever arms: friction acts at the contact point, a distance d/2 = r - delta/2 from
  !! each centre of a granule pair and r - delta from the centre at a wall.  (MODEL.md
  !! writes r; with r the pair's angular momentum drifts at the rate -delta*F_t, with
  !! the true arm it is conserved exactly, and slip and torque use the same arm so the
  !! friction power stays -F_t s.)
  !! With `fixed` the container is held where it is and the base is still (settling).
  !! With `project` (first RK4 stage only) the slip springs in y are first brought
  !! back within their Coulomb caps, and the energy they shed is added to the ledger in y.
  !! diag = [F_gx [N], F_gy [N] (force of the granules on the container), contact elastic
  !! energy [J], largest overlap [m], its granule, container acceleration along the axis [m/s^2]]
  !! (Not `pure` only because its internal wall_contact updates the host's tallies.)
  subroutine rhs(m, t, y, dy, pairs, np, fixed, project, diag)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    real(wp), intent(out) :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out) :: diag(n_diag)
    real(wp) :: fx(m%n), fy(m%n), tq(m%n)   !! force [N] and torque [N m] on each granule
    real(wp) :: um, vm, am, xb, vb, ab, x, xd, p_nw, p_ng, p_fw, p_fg, u_el, dmax
    real(wp) :: cx, cy, cvx, cvy        !! container offset [m] and velocity [m/s] in x and y
    real(wp) :: fgx, fgy, f_axis        !! force of the granules on the container [N]
    real(wp) :: dx, dz, d2, d, nx, ny, delta, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk
    real(wp) :: r, two_r, pw, dxi, shed_w, shed_g, shed, arm
    real(wp) :: a_frame                 !! acceleration of a measured driven part [m/s^2]
    integer :: n, k, i, j, imax, h, w0, v_axis

    n = m%n; r = m%r; two_r = 2.0_wp*r
    associate (o => m%s)
    xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp; a_frame = 0.0_wp
    if (m%measured) then
      if (.not. fixed) a_frame = signal_value(m%signal, t)
    else if (.not. fixed .and. m%drive /= DRIVE_CONTAINER) then
      call drive_motion(m, t, xb, vb, ab)
    end if
    call container_motion(m, t, y, fixed, um, vm, am)
    if (m%measured .and. m%drive == DRIVE_CONTAINER) then   ! it rests in its own frame
      vm = 0.0_wp; am = a_frame
    end if
    if (m%vertical) then
      cx = 0.0_wp; cvx = 0.0_wp; cy = um; cvy = vm
    else
      cx = um; cvx = vm; cy = 0.0_wp; cvy = 0.0_wp
    end if
    fx = 0.0_wp; fy = -m%m_p*m%g; tq = 0.0_wp
    if (m%measured) then         ! the pseudo-force of the driven part's frame
      if (m%vertical) then
        fy = fy - m%m_p*a_frame
      else
        fx = -m%m_p*a_frame
      end if
    end if
    fgx = 0.0_wp; fgy = 0.0_wp; p_nw = 0.0_wp; p_ng = 0.0_wp; p_fw = 0.0_wp; p_fg = 0.0_wp
    u_el = 0.0_wp; dmax = 0.0_wp; imax = 0; shed_w = 0.0_wp; shed_g = 0.0_wp
    dy(o%history(1):o%history(2)) = 0.0_wp   ! slip rates of open contacts

    ! granule - granule
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k); h = o%xi_pair + k
      dx = y(o%z_h + i) - y(o%z_h + j); dz = y(o%z_v + i) - y(o%z_v + j)
      d2 = dx*dx + dz*dz
      if (d2 >= two_r*two_r) then
        if (project .and. y(h) /= 0.0_wp) then
          call project_history(m%gran, 0.0_wp, .false., 0.0_wp, y(h), shed); shed_g = shed_g + shed
        end if
        cycle
      end if
      d = sqrt(d2)
      nx = dx/d; ny = dz/d
      delta = two_r - d
      dvx = y(o%v_h + i) - y(o%v_h + j); dvy = y(o%v_v + i) - y(o%v_v + j)
      ddelta = -(dvx*nx + dvy*ny)
      call normal_force(m%gran, delta, ddelta, fn, fel)
      arm = 0.5_wp*d              ! centre to contact point (mid-overlap): conserves L exactly
      s = -dvx*ny + dvy*nx - arm*(y(o%omega + i) + y(o%omega + j))   ! slip along t = (-n_y, n_x)
      if (project) then
        call project_history(m%gran, fn, .true., s, y(h), shed); shed_g = shed_g + shed
      end if
      call tangential_force(m%gran, fn, s, y(h), ft, pw, dxi)
      dy(h) = dxi
      fxk = fn*nx - ft*ny; fyk = fn*ny + ft*nx
      fx(i) = fx(i) + fxk; fy(i) = fy(i) + fyk
      fx(j) = fx(j) - fxk; fy(j) = fy(j) - fyk
      tq(i) = tq(i) - arm*ft; tq(j) = tq(j) - arm*ft
      p_ng = p_ng + (fn - fel)*ddelta
      p_fg = p_fg + pw
      u_el = u_el + 0.4_wp*fel*delta
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end do

    ! granule - container: bottom, lid, left and right wall; the container takes
    ! minus what each granule receives
    do i = 1, n
      w0 = o%xi_wall + wall_springs(i)    ! granule i's slip spring at wall w: y(w0 + w)
      ! bottom, normal +y, contact point (0, -r)
      delta = r - (y(o%z_v + i) - cy)
      if (delta > 0.0_wp) then
        ddelta = -(y(o%v_v + i) - cvy)
        arm = r - delta             ! centre to the wall surface
        s = y(o%v_h + i) + arm*y(o%omega + i) - cvx
        call wall_contact(w0 + WALL_BOTTOM)
        fy(i) = fy(i) + fn; fx(i) = fx(i) + ft; tq(i) = tq(i) + arm*ft
        fgx = fgx - ft; fgy = fgy - fn
      else if (project .and. y(w0 + WALL_BOTTOM) /= 0.0_wp) then
        call open_wall(w0 + WALL_BOTTOM)
      end if
      ! lid, normal -y, contact point (0, +r)
      if (m%has_lid) then
        delta = r - (cy + m%lid - y(o%z_v + i))
        if (delta > 0.0_wp) then
          ddelta = y(o%v_v + i) - cvy
          arm = r - delta
          s = y(o%v_h + i) - arm*y(o%omega + i) - cvx
          call wall_contact(w0 + WALL_LID)
          fy(i) = fy(i) - fn; fx(i) = fx(i) + ft; tq(i) = tq(i) - arm*ft
          fgx = fgx - ft; fgy = fgy + fn
        else if (project .and. y(w0 + WALL_LID) /= 0.0_wp) then
          call open_wall(w0 + WALL_LID)
        end if
      end if
      ! left wall, normal +x, contact point (-r, 0)
      delta = r - (y(o%z_h + i) - cx)
      if (delta > 0.0_wp) then
        ddelta = -(y(o%v_h + i) - cvx)
        arm = r - delta
        s = y(o%v_v + i) - cvy - arm*y(o%omega + i)
        call wall_contact(w0 + WALL_LEFT)
        fx(i) = fx(i) + fn; fy(i) = fy(i) + ft; tq(i) = tq(i) - arm*ft
        fgx = fgx - fn; fgy = fgy - ft
      else if (project .and. y(w0 + WALL_LEFT) /= 0.0_wp) then
        call open_wall(w0 + WALL_LEFT)
      end if
      ! right wall, normal -x, contact point (+r, 0)
      delta = r - (cx + m%width - y(o%z_h + i))
      if (delta > 0.0_wp) then
        ddelta = y(o%v_h + i) - cvx
        arm = r - delta
        s = y(o%v_v + i) - cvy + arm*y(o%omega + i)
        call wall_contact(w0 + WALL_RIGHT)
        fx(i) = fx(i) - fn; fy(i) = fy(i) + ft; tq(i) = tq(i) + arm*ft
        fgx = fgx + fn; fgy = fgy - ft
      else if (project .and. y(w0 + WALL_RIGHT) /= 0.0_wp) then
        call open_wall(w0 + WALL_RIGHT)
      end if
    end do

    ! the container along its axis: paper Eq. 1 (base drive) or the prescribed motion
    f_axis = merge(fgy, fgx, m%vertical)
    x = um - xb; xd = vm - vb
    if (fixed) then
      dy(o%x_m) = 0.0_wp; dy(o%v_m) = 0.0_wp; am = 0.0_wp
    else if (m%drive == DRIVE_CONTAINER .and. m%measured) then   ! the frame's walls rest
      dy(o%x_m) = 0.0_wp; dy(o%v_m) = 0.0_wp
    else if (m%drive == DRIVE_CONTAINER) then
      dy(o%x_m) = vm; dy(o%v_m) = am
    else      ! paper Eq. 1; in a measured frame x = u_m, with the pseudo-force -M a
      am = (-m%K*x - m%C*xd + f_axis - merge(m%M*m%g, 0.0_wp, m%vertical) - m%M*a_frame)/m%M
      dy(o%x_m) = vm; dy(o%v_m) = am
      am = am + a_frame            ! reported: the container's absolute acceleration
    end if
    dy(o%z_h + 1:o%z_h + n) = y(o%v_h + 1:o%v_h + n)
    dy(o%z_v + 1:o%z_v + n) = y(o%v_v + 1:o%v_v + n)
    dy(o%theta + 1:o%theta + n) = y(o%omega + 1:o%omega + n)
    dy(o%v_h + 1:o%v_h + n) = fx/m%m_p
    dy(o%v_v + 1:o%v_v + n) = fy/m%m_p
    dy(o%omega + 1:o%omega + n) = tq/m%I_p
    ! ledger: the work input, then the dissipations.  Base drive: the base pushes the
    ! spring-damper with -(K x + C xd) and moves at xd_b; container drive: the container
    ! pushes the granules with -f_axis and moves at v_c (MODEL.md Sect. 7).
    if (m%measured) then        ! the pseudo-forces' work in the driven frame
      v_axis = merge(o%v_v, o%v_h, m%vertical)    ! the granules' velocities along the axis
      dy(o%ledger + LEDGER_INPUT) = -a_frame*(m%m_p*sum(y(v_axis + 1:v_axis + n)) + &
        merge(0.0_wp, m%M*vm, m%drive == DRIVE_CONTAINER))
      dy(o%ledger + LEDGER_PRIMARY_DAMPER) = merge(0.0_wp, m%C*xd*xd, m%drive == DRIVE_CONTAINER)
    else if (m%drive == DRIVE_CONTAINER) then
      dy(o%ledger + LEDGER_INPUT) = merge(0.0_wp, -f_axis*vm, fixed)
      dy(o%ledger + LEDGER_PRIMARY_DAMPER) = 0.0_wp
    else
      dy(o%ledger + LEDGER_INPUT) = -(m%K*x + m%C*xd)*vb
      dy(o%ledger + LEDGER_PRIMARY_DAMPER) = m%C*xd*xd
    end if
    dy(o%ledger + LEDGER_NORMAL_WALL) = p_nw
    dy(o%ledger + LEDGER_NORMAL_GRANULE) = p_ng
    dy(o%ledger + LEDGER_FRICTION_WALL) = p_fw
    dy(o%ledger + LEDGER_FRICTION_GRANULE) = p_fg
    ! Fourier integrals of the force on the container (exact fundamentals, see gd_state)
    if (fixed) then
      dy(o%impulse + IMPULSE_COS) = 0.0_wp; dy(o%impulse + IMPULSE_SIN) = 0.0_wp
    else
      dy(o%impulse + IMPULSE_COS) = f_axis*cos(m%omega*t)
      dy(o%impulse + IMPULSE_SIN) = f_axis*sin(m%omega*t)
    end if
    if (project) then
      y(o%ledger + LEDGER_FRICTION_WALL) = y(o%ledger + LEDGER_FRICTION_WALL) + shed_w
      y(o%ledger + LEDGER_FRICTION_GRANULE) = y(o%ledger + LEDGER_FRICTION_GRANULE) + shed_g
    end if
    diag = [fgx, fgy, u_el, dmax, real(imax, wp), am]
    end associate

  contains
    !> Normal and friction force of one wall contact (delta, ddelta, s set by the caller).
    subroutine wall_contact(slot)
      integer, intent(in) :: slot
      call normal_force(m%wall, delta, ddelta, fn, fel)
      if (project) then
        call project_history(m%wall, fn, .true., s, y(slot), shed); shed_w = shed_w + shed
      end if
      call tangential_force(m%wall, fn, s, y(slot), ft, pw, dxi)
      dy(slot) = dxi
      p_nw = p_nw + (fn - fel)*ddelta     ! normal damping power (F_n - k delta^1.5) ddelta >= 0
      p_fw = p_fw + pw
      u_el = u_el + 0.4_wp*fel*delta      ! (2/5) k delta^2.5
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end subroutine wall_contact

    !> A wall contact that has opened: its slip spring relaxes to zero.
    subroutine open_wall(slot)
      integer, intent(in) :: slot
      call project_history(m%wall, 0.0_wp, .false., 0.0_wp, y(slot), shed)
      shed_w = shed_w + shed
    end subroutine open_wall
  end subroutine rhs
end module gd_forces
