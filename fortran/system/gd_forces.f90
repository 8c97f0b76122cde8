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

  !> Sums over the contacts besides their forces (pair_contacts, then wall_contacts).
  type :: tally_t
    real(wp) :: p_normal_granule = 0.0_wp, p_normal_wall = 0.0_wp     !! normal damping power [W]
    real(wp) :: p_friction_granule = 0.0_wp, p_friction_wall = 0.0_wp !! friction power [W]
    real(wp) :: shed_granule = 0.0_wp, shed_wall = 0.0_wp  !! energy shed by the caps' projection [J]
    real(wp) :: u_el = 0.0_wp    !! elastic energy of all contacts, (2/5) k delta^2.5 each [J]
    real(wp) :: dmax = 0.0_wp    !! largest overlap [m]
    integer :: imax = 0          !! its granule
  end type tally_t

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
  subroutine rhs(m, t, y, dy, pairs, np, fixed, project, diag)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout) :: y(:)
    real(wp), intent(out) :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out) :: diag(n_diag)
    real(wp) :: fx(m%n), fy(m%n), tq(m%n)   !! force [N] and torque [N m] on each granule
    real(wp) :: um, vm, am, xb, vb, ab, x, xd
    real(wp) :: c(2), cv(2)             !! container offset [m] and velocity [m/s] (x, y)
    real(wp) :: fgx, fgy, f_axis        !! force of the granules on the container [N]
    real(wp) :: a_frame                 !! acceleration of a measured driven part [m/s^2]
    type(tally_t) :: tally
    integer :: n, v_axis

    n = m%n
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
      c = [0.0_wp, um]; cv = [0.0_wp, vm]
    else
      c = [um, 0.0_wp]; cv = [vm, 0.0_wp]
    end if
    fx = 0.0_wp; fy = -m%m_p*m%g; tq = 0.0_wp
    if (m%measured) then         ! the pseudo-force of the driven part's frame
      if (m%vertical) then
        fy = fy - m%m_p*a_frame
      else
        fx = -m%m_p*a_frame
      end if
    end if
    dy(o%xi_wall + 1:o%xi_pair + np) = 0.0_wp   ! slip rates of open contacts (y and dy
    ! may end there: the free slots of the pair list, past np, are not integrated)
    call pair_contacts(m, y, dy, pairs, np, project, fx, fy, tq, tally)
    call wall_contacts(m, y, dy, c, cv, project, fx, fy, tq, fgx, fgy, tally)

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
    dy(o%ledger + LEDGER_NORMAL_WALL) = tally%p_normal_wall
    dy(o%ledger + LEDGER_NORMAL_GRANULE) = tally%p_normal_granule
    dy(o%ledger + LEDGER_FRICTION_WALL) = tally%p_friction_wall
    dy(o%ledger + LEDGER_FRICTION_GRANULE) = tally%p_friction_granule
    ! Fourier integrals of the force on the container (exact fundamentals, see gd_state)
    if (fixed) then
      dy(o%impulse + IMPULSE_COS) = 0.0_wp; dy(o%impulse + IMPULSE_SIN) = 0.0_wp
    else
      dy(o%impulse + IMPULSE_COS) = f_axis*cos(m%omega*t)
      dy(o%impulse + IMPULSE_SIN) = f_axis*sin(m%omega*t)
    end if
    if (project) then
      y(o%ledger + LEDGER_FRICTION_WALL) = y(o%ledger + LEDGER_FRICTION_WALL) + tally%shed_wall
      y(o%ledger + LEDGER_FRICTION_GRANULE) = y(o%ledger + LEDGER_FRICTION_GRANULE) + tally%shed_granule
    end if
    diag = [fgx, fgy, tally%u_el, tally%dmax, real(tally%imax, wp), am]
    end associate

  end subroutine rhs

  !> Granule-granule contacts: their forces and torques added to fx, fy, tq, their slip
  !! rates into dy (and, with `project`, their springs in y brought within the cap first),
  !! their ledger rates and stored energy into `tally`.
  subroutine pair_contacts(m, y, dy, pairs, np, project, fx, fy, tq, tally)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:), dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)   !! [N], [N], [N m]
    type(tally_t), intent(inout) :: tally
    real(wp) :: dx, dz, d2, d, nx, ny, delta, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk
    real(wp) :: two_r, pw, dxi, shed, arm, p_normal, p_friction, shed_sum, u_el, dmax
    integer :: k, i, j, h, imax
    integer :: zh, zv, vh, vv, om, xp   !! offsets of the state's blocks (gd_state)
    ! the sums and offsets live in locals, so that the loop keeps them in registers
    zh = m%s%z_h; zv = m%s%z_v; vh = m%s%v_h; vv = m%s%v_v; om = m%s%omega
    xp = m%s%xi_pair
    two_r = 2.0_wp*m%r
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k); h = xp + k
      dx = y(zh + i) - y(zh + j); dz = y(zv + i) - y(zv + j)
      d2 = dx*dx + dz*dz
      if (d2 >= two_r*two_r) then
        if (project .and. y(h) /= 0.0_wp) then
          call project_history(m%gran, 0.0_wp, .false., 0.0_wp, y(h), shed)
          shed_sum = shed_sum + shed
        end if
        cycle
      end if
      d = sqrt(d2)
      nx = dx/d; ny = dz/d
      delta = two_r - d
      dvx = y(vh + i) - y(vh + j); dvy = y(vv + i) - y(vv + j)
      ddelta = -(dvx*nx + dvy*ny)
      call normal_force(m%gran, delta, ddelta, fn, fel)
      arm = 0.5_wp*d              ! centre to contact point (mid-overlap): conserves L exactly
      s = -dvx*ny + dvy*nx - arm*(y(om + i) + y(om + j))   ! slip along t = (-n_y, n_x)
      if (project) then
        call project_history(m%gran, fn, .true., s, y(h), shed)
        shed_sum = shed_sum + shed
      end if
      call tangential_force(m%gran, fn, s, y(h), ft, pw, dxi)
      dy(h) = dxi
      fxk = fn*nx - ft*ny; fyk = fn*ny + ft*nx
      fx(i) = fx(i) + fxk; fy(i) = fy(i) + fyk
      fx(j) = fx(j) - fxk; fy(j) = fy(j) - fyk
      tq(i) = tq(i) - arm*ft; tq(j) = tq(j) - arm*ft
      p_normal = p_normal + (fn - fel)*ddelta
      p_friction = p_friction + pw
      u_el = u_el + 0.4_wp*fel*delta
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end do
    tally%p_normal_granule = p_normal; tally%p_friction_granule = p_friction
    tally%shed_granule = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax
  end subroutine pair_contacts

  !> Granule-container contacts at the bottom, lid, left and right wall: forces and
  !! torques added to fx, fy, tq, the container taking minus what each granule receives
  !! (fgx, fgy); slip rates, projection and tallies as pair_contacts.
  subroutine wall_contacts(m, y, dy, c, cv, project, fx, fy, tq, fgx, fgy, tally)
    type(model_t), intent(in) :: m
    real(wp), intent(inout) :: y(:), dy(:)
    real(wp), intent(in) :: c(2), cv(2)       !! container offset [m] and velocity [m/s] (x, y)
    logical, intent(in) :: project
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)   !! [N], [N], [N m]
    real(wp), intent(out) :: fgx, fgy         !! force of the granules on the container [N]
    type(tally_t), intent(inout) :: tally
    real(wp) :: r, delta, ddelta, s, arm, fn, ft, p_normal, p_friction, shed_sum, u_el, dmax
    integer :: i, w0, imax
    integer :: zh, zv, vh, vv, om, xw   !! offsets of the state's blocks (gd_state)
    zh = m%s%z_h; zv = m%s%z_v; vh = m%s%v_h; vv = m%s%v_v; om = m%s%omega
    xw = m%s%xi_wall
    r = m%r
    fgx = 0.0_wp; fgy = 0.0_wp
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    do i = 1, m%n
      w0 = xw + wall_springs(i)    ! granule i's slip spring at wall w: y(w0 + w)
      ! bottom, normal +y, contact point (0, -r)
      delta = r - (y(zv + i) - c(2))
      if (delta > 0.0_wp) then
        ddelta = -(y(vv + i) - cv(2))
        arm = r - delta             ! centre to the wall surface
        s = y(vh + i) + arm*y(om + i) - cv(1)
        call contact(w0 + WALL_BOTTOM)
        fy(i) = fy(i) + fn; fx(i) = fx(i) + ft; tq(i) = tq(i) + arm*ft
        fgx = fgx - ft; fgy = fgy - fn
      else if (project .and. y(w0 + WALL_BOTTOM) /= 0.0_wp) then
        call release(w0 + WALL_BOTTOM)
      end if
      ! lid, normal -y, contact point (0, +r)
      if (m%has_lid) then
        delta = r - (c(2) + m%lid - y(zv + i))
        if (delta > 0.0_wp) then
          ddelta = y(vv + i) - cv(2)
          arm = r - delta
          s = y(vh + i) - arm*y(om + i) - cv(1)
          call contact(w0 + WALL_LID)
          fy(i) = fy(i) - fn; fx(i) = fx(i) + ft; tq(i) = tq(i) - arm*ft
          fgx = fgx - ft; fgy = fgy + fn
        else if (project .and. y(w0 + WALL_LID) /= 0.0_wp) then
          call release(w0 + WALL_LID)
        end if
      end if
      ! left wall, normal +x, contact point (-r, 0)
      delta = r - (y(zh + i) - c(1))
      if (delta > 0.0_wp) then
        ddelta = -(y(vh + i) - cv(1))
        arm = r - delta
        s = y(vv + i) - cv(2) - arm*y(om + i)
        call contact(w0 + WALL_LEFT)
        fx(i) = fx(i) + fn; fy(i) = fy(i) + ft; tq(i) = tq(i) - arm*ft
        fgx = fgx - fn; fgy = fgy - ft
      else if (project .and. y(w0 + WALL_LEFT) /= 0.0_wp) then
        call release(w0 + WALL_LEFT)
      end if
      ! right wall, normal -x, contact point (+r, 0)
      delta = r - (c(1) + m%width - y(zh + i))
      if (delta > 0.0_wp) then
        ddelta = y(vh + i) - cv(1)
        arm = r - delta
        s = y(vv + i) - cv(2) + arm*y(om + i)
        call contact(w0 + WALL_RIGHT)
        fx(i) = fx(i) - fn; fy(i) = fy(i) + ft; tq(i) = tq(i) + arm*ft
        fgx = fgx + fn; fgy = fgy - ft
      else if (project .and. y(w0 + WALL_RIGHT) /= 0.0_wp) then
        call release(w0 + WALL_RIGHT)
      end if
    end do
    tally%p_normal_wall = p_normal; tally%p_friction_wall = p_friction
    tally%shed_wall = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax

  contains
    !> Normal and friction force of the wall contact at `slot` (delta, ddelta, s set).
    subroutine contact(slot)
      integer, intent(in) :: slot
      real(wp) :: fel, pw, dxi, shed
      call normal_force(m%wall, delta, ddelta, fn, fel)
      if (project) then
        call project_history(m%wall, fn, .true., s, y(slot), shed)
        shed_sum = shed_sum + shed
      end if
      call tangential_force(m%wall, fn, s, y(slot), ft, pw, dxi)
      dy(slot) = dxi
      p_normal = p_normal + (fn - fel)*ddelta     ! normal damping power >= 0
      p_friction = p_friction + pw
      u_el = u_el + 0.4_wp*fel*delta      ! (2/5) k delta^2.5
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end subroutine contact

    !> A wall contact that has opened: its slip spring relaxes to zero.
    subroutine release(slot)
      integer, intent(in) :: slot
      real(wp) :: shed
      call project_history(m%wall, 0.0_wp, .false., 0.0_wp, y(slot), shed)
      shed_sum = shed_sum + shed
    end subroutine release
  end subroutine wall_contacts
end module gd_forces
