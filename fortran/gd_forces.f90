!> The forces: base motion, contacts (gd_contact) between granules and with the
!! container, the primary system (paper Eq. 1), and the energy ledger's rates.
module gd_forces
  use gd_kinds, only: wp
  use gd_state, only: wall_springs, WALL_BOTTOM, WALL_LID, WALL_LEFT, WALL_RIGHT, &
    LEDGER_INPUT, LEDGER_PRIMARY_DAMPER, LEDGER_NORMAL_WALL, LEDGER_NORMAL_GRANULE, &
    LEDGER_FRICTION_WALL, LEDGER_FRICTION_GRANULE
  use gd_contact, only: normal_force, tangential_force, project_history
  use gd_params, only: model_t
  implicit none
  private
  public :: base_motion, rhs

contains

  !> Base motion x_b = -(a_b/w^2) R(t) sin(w t) with a quintic ramp R (C2), and its
  !! exact first and second derivatives.  [m], [m/s], [m/s^2]
  pure subroutine base_motion(m, t, xb, vb, ab)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(out) :: xb, vb, ab
    real(wp) :: x0, s, c, rr, r1, r2, tau, w
    w = m%omega
    x0 = m%a_b/w**2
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
  end subroutine base_motion

  !> Time derivative of the state (MODEL.md Sect. 3), the ledger rates and slip rates.
  !!
  !! Lever arms: friction acts at the contact point, a distance d/2 = r - delta/2 from
  !! each centre of a granule pair and r - delta from the centre at a wall.  (MODEL.md
  !! writes r; with r the pair's angular momentum drifts at the rate -delta*F_t, with
  !! the true arm it is conserved exactly, and slip and torque use the same arm so the
  !! friction power stays -F_t s.)
  !! With `fixed` the container is held at rest and the base is still (settling).
  !! With `project` (first RK4 stage only) the slip springs in y are first brought
  !! back within their Coulomb caps, and the energy they shed is added to the ledger in y.
  !! diag = [F_gx [N], contact elastic energy [J], largest overlap [m], its granule, xdd_m [m/s^2]]
  !! (Not `pure` only because its internal wall_contact updates the host's tallies.)
  subroutine rhs(m, t, y, dy, pairs, np, fixed, project, diag)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    real(wp), intent(out) :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out) :: diag(5)
    real(wp) :: fx(m%n), fy(m%n), tq(m%n)   !! force [N] and torque [N m] on each granule
    real(wp) :: xm, vm, xb, vb, ab, x, xd, fc, p_nw, p_ng, p_fw, p_fg, u_el, dmax
    real(wp) :: dx, dz, d2, d, nx, ny, delta, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk
    real(wp) :: r, two_r, am, pw, dxi, shed_w, shed_g, shed, arm
    integer :: n, k, i, j, imax, h, w0

    n = m%n; r = m%r; two_r = 2.0_wp*r
    associate (o => m%s)
    xm = y(o%x_m); vm = y(o%v_m)
    if (fixed) then
      xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
    else
      call base_motion(m, t, xb, vb, ab)
    end if
    fx = 0.0_wp; fy = -m%m_p*m%g; tq = 0.0_wp
    fc = 0.0_wp; p_nw = 0.0_wp; p_ng = 0.0_wp; p_fw = 0.0_wp; p_fg = 0.0_wp
    u_el = 0.0_wp; dmax = 0.0_wp; imax = 0; shed_w = 0.0_wp; shed_g = 0.0_wp
    dy(o%history(1):o%history(2)) = 0.0_wp   ! slip rates of open contacts

    ! granule - granule
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k); h = o%xi_pair + k
      dx = y(o%z_h + i) - y(o%z_h + j); dz = y(o%z_v + i) - y(o%z_v + j)
      d2 = dx*dx + dz*dz
      if (d2 >= two_r*two_r) then
        if (project .and. y(h) /= 0.0_wp) then
          call project_history(m%gran, 0.0_wp, .false., y(h), shed); shed_g = shed_g + shed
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
        call project_history(m%gran, fn, .true., y(h), shed); shed_g = shed_g + shed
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

    ! granule - container: bottom, lid, left and right wall
    do i = 1, n
      w0 = o%xi_wall + wall_springs(i)    ! granule i's slip spring at wall w: y(w0 + w)
      ! bottom, normal +y, contact point (0, -r)
      delta = r - y(o%z_v + i)
      if (delta > 0.0_wp) then
        ddelta = -y(o%v_v + i)
        arm = r - delta             ! centre to the wall surface
        s = y(o%v_h + i) + arm*y(o%omega + i) - vm
        call wall_contact(w0 + WALL_BOTTOM)
        fy(i) = fy(i) + fn; fx(i) = fx(i) + ft; tq(i) = tq(i) + arm*ft
        fc = fc - ft
      else if (project .and. y(w0 + WALL_BOTTOM) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(w0 + WALL_BOTTOM), shed)
        shed_w = shed_w + shed
      end if
      ! lid, normal -y, contact point (0, +r)
      if (m%has_lid) then
        delta = r - (m%lid - y(o%z_v + i))
        if (delta > 0.0_wp) then
          ddelta = y(o%v_v + i)
          arm = r - delta
          s = y(o%v_h + i) - arm*y(o%omega + i) - vm
          call wall_contact(w0 + WALL_LID)
          fy(i) = fy(i) - fn; fx(i) = fx(i) + ft; tq(i) = tq(i) - arm*ft
          fc = fc - ft
        else if (project .and. y(w0 + WALL_LID) /= 0.0_wp) then
          call project_history(m%wall, 0.0_wp, .false., y(w0 + WALL_LID), shed)
          shed_w = shed_w + shed
        end if
      end if
      ! left wall, normal +x, contact point (-r, 0)
      delta = r - (y(o%z_h + i) - xm)
      if (delta > 0.0_wp) then
        ddelta = -(y(o%v_h + i) - vm)
        arm = r - delta
        s = y(o%v_v + i) - arm*y(o%omega + i)
        call wall_contact(w0 + WALL_LEFT)
        fx(i) = fx(i) + fn; fy(i) = fy(i) + ft; tq(i) = tq(i) - arm*ft
        fc = fc - fn
      else if (project .and. y(w0 + WALL_LEFT) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(w0 + WALL_LEFT), shed)
        shed_w = shed_w + shed
      end if
      ! right wall, normal -x, contact point (+r, 0)
      delta = r - (xm + m%width - y(o%z_h + i))
      if (delta > 0.0_wp) then
        ddelta = y(o%v_h + i) - vm
        arm = r - delta
        s = y(o%v_v + i) + arm*y(o%omega + i)
        call wall_contact(w0 + WALL_RIGHT)
        fx(i) = fx(i) - fn; fy(i) = fy(i) + ft; tq(i) = tq(i) + arm*ft
        fc = fc + fn
      else if (project .and. y(w0 + WALL_RIGHT) /= 0.0_wp) then
        call project_history(m%wall, 0.0_wp, .false., y(w0 + WALL_RIGHT), shed)
        shed_w = shed_w + shed
      end if
    end do

    ! primary system, paper Eq. 1
    x = xm - xb; xd = vm - vb
    am = (-m%K*x - m%C*xd + fc)/m%M
    if (fixed) then
      dy(o%x_m) = 0.0_wp; dy(o%v_m) = 0.0_wp
    else
      dy(o%x_m) = vm; dy(o%v_m) = am
    end if
    dy(o%z_h + 1:o%z_h + n) = y(o%v_h + 1:o%v_h + n)
    dy(o%z_v + 1:o%z_v + n) = y(o%v_v + 1:o%v_v + n)
    dy(o%theta + 1:o%theta + n) = y(o%omega + 1:o%omega + n)
    dy(o%v_h + 1:o%v_h + n) = fx/m%m_p
    dy(o%v_v + 1:o%v_v + n) = fy/m%m_p
    dy(o%omega + 1:o%omega + n) = tq/m%I_p
    ! ledger: W_in = -int (K x + C xd) xd_b dt, then the dissipations
    dy(o%ledger + LEDGER_INPUT) = -(m%K*x + m%C*xd)*vb
    dy(o%ledger + LEDGER_PRIMARY_DAMPER) = m%C*xd*xd
    dy(o%ledger + LEDGER_NORMAL_WALL) = p_nw
    dy(o%ledger + LEDGER_NORMAL_GRANULE) = p_ng
    dy(o%ledger + LEDGER_FRICTION_WALL) = p_fw
    dy(o%ledger + LEDGER_FRICTION_GRANULE) = p_fg
    if (project) then
      y(o%ledger + LEDGER_FRICTION_WALL) = y(o%ledger + LEDGER_FRICTION_WALL) + shed_w
      y(o%ledger + LEDGER_FRICTION_GRANULE) = y(o%ledger + LEDGER_FRICTION_GRANULE) + shed_g
    end if
    diag = [fc, u_el, dmax, real(imax, wp), am]
    end associate

  contains
    !> Normal and friction force of one wall contact (delta, ddelta, s set by the caller).
    subroutine wall_contact(slot)
      integer, intent(in) :: slot
      call normal_force(m%wall, delta, ddelta, fn, fel)
      if (project) then
        call project_history(m%wall, fn, .true., y(slot), shed); shed_w = shed_w + shed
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
  end subroutine rhs
end module gd_forces
