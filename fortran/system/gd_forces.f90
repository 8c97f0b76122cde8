!> The equations of motion: the state's rate from the drive (gd_drive), the contacts
!! between granules and with the container's walls (one contact law, gd_contact, on the
!! geometry of gd_geometry and gd_walls), the primary system (paper Eq. 1, horizontal or
!! vertical), and the rates of the ledger and the force fundamentals (gd_ledger).
module gd_forces
  use gd_kinds, only: wp
  use gd_state, only: view_t, view
  use gd_contact, only: contact_t, normal_force, contact_energy
  use gd_tangential, only: tangential_force, project_history, has_history, spring_energy
  use gd_geometry, only: geometry_t, pair_geometry
  use gd_walls, only: walls_t
  use gd_params, only: model_t, DRIVE_CONTAINER
  use gd_drive, only: drive_motion, container_motion, frame_acceleration
  use gd_ledger, only: tally_t, ledger_rates, impulse_rates, book_shed
  use gd_contacts3d, only: sphere_pair_contacts, sphere_wall_contacts, sphere_pair_powers_at_end, &
    sphere_wall_powers_at_end, n_keep
  use gd_particles, only: particles_t
  use gd_geometry, only: reduced, wall_reduced
  use gd_contact, only: law_for
  use gd_stage, only: stage_t, take
  implicit none
  private
  public :: rhs, n_diag

  integer, parameter :: n_diag = 6   !! entries of rhs's diagnostics

contains

  !> Time derivative of the state (docs/model.md, Sects. 4 and 9), the ledger rates and slip rates.
  !!
  !! With a measured signal (m%measured) the equations are written in the frame of the
  !! driven part, whose acceleration a(t) is then a body force -m a(t) on every body
  !! along the axis: the base drive's container coordinate is x = x_m - x_b and its
  !! rate, the driven container rests; the work input is the pseudo-forces' work.
  !! The container moves along the primary's axis, x or (direction = 'vertical') y:
  !! its offset is (u_m, 0) or (0, u_m), u_m = x_m, all its walls with it.  With the
  !! base drive u_m obeys paper Eq. 1 (plus -M g when vertical); with drive = 'container'
  !! it follows the prescribed motion exactly and M, K, C play no part.
  !! With `fixed` the container is held where it is and the base is still (settling).
  !! With `project` (a stepper's first evaluation of a step) the slip springs in y are
  !! first brought back within their Coulomb caps, and the energy they shed is added to
  !! the ledger in y.  y and dy hold the integrated part of a state with np pairs in use.
  !! With `advance` = h > 0 (the velocity Verlet stepper, gd_verlet) each closed contact's
  !! slip spring is first advanced by its slip times h, then capped (with `project`), then
  !! its force computed from it, as LAMMPS does; RK4 integrates the springs instead (0).
  !! Verlet drifts by the velocities themselves: with h > 0 the positions' rates in dy are
  !! not written.
  !! diag = [F_gx [N], F_gy [N] (force of the granules on the container), contact elastic
  !! energy [J], largest overlap [m], its granule, container acceleration along the axis [m/s^2]]
  !! With `near` (gd_wall_list) only those granules are looked at for wall contacts, and
  !! only their wall springs' rates are written; without it, every granule.  With
  !! `stage` (RK4, gd_stage) the granules' rates go to the stage's arithmetic instead of
  !! dy (whose granule block is then left as it was).
  subroutine rhs(m, t, y, dy, pairs, np, fixed, project, diag, advance, near, stage)
    type(model_t), intent(in) :: m
    real(wp), intent(in) :: t
    real(wp), intent(inout), target, contiguous :: y(:)
    real(wp), intent(out), target, contiguous :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out) :: diag(n_diag)
    real(wp), intent(in), optional :: advance   !! h [s]: advance the springs by slip*h first
    integer, intent(in), optional, target, contiguous :: near(:)   !! may meet a wall, increasing
    type(stage_t), intent(in), optional :: stage   !! RK4's stage, for the granules' rates
    real(wp) :: fx(m%n), fy(m%n), tq(m%n)   !! force [N] and torque [N m] on each granule
    real(wp) :: um, vm, am, xb, vb, ab, x, xd
    real(wp) :: c(3), cv(3)             !! container offset [m] and velocity [m/s] (x, y, z)
    real(wp) :: fg(3)                   !! force of the granules on the container [N]
    real(wp) :: f_axis                  !! its component along the primary's axis [N]
    real(wp) :: a_frame                 !! acceleration of a measured driven part [m/s^2]
    real(wp) :: ac, ca(3)               !! Verlet: the walls' acceleration [m/s^2] (x, y, z)
    type(tally_t) :: tally
    type(view_t) :: s, r                !! the state and its rate, by name
    real(wp) :: h
    integer :: axis                     !! the primary's axis: 1 (x) or 2 (y)
    !> Verlet: each closed contact's friction and normal damping force (ft, fn - fel) [N]
    real(wp), allocatable :: f_pair(:, :), f_wall(:, :, :)
    !> spheres: force (n, 3) [N] and torque (n, 3) [N m] on each
    real(wp), allocatable :: f3(:, :), tq3(:, :)
    real(wp), pointer, contiguous :: x3(:, :), v3(:, :), w3(:, :), a3(:, :), al3(:, :)
    integer, pointer, contiguous :: listed(:)   !! the granules looked at for wall contacts
    integer, allocatable, target :: every(:)    !! (without `near`: all of them)
    integer :: i
    h = 0.0_wp
    if (present(advance)) h = advance
    if (present(near)) then
      listed => near
    else
      every = [(i, i = 1, m%n)]
      listed => every
    end if

    call view(m%s, y, np, s); call view(m%s, dy, np, r)
    if (h > 0.0_wp .and. m%p%dim == 3) then     ! (every entry written by the contacts)
      allocate (f_pair(n_keep, np), f_wall(n_keep, size(s%xi_wall3, 2), m%n))
    else if (h > 0.0_wp) then           ! (zero for open contacts, by the contacts too)
      allocate (f_pair(2, np), f_wall(2, size(s%xi_wall, 1), m%n))
    end if
    xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
    a_frame = frame_acceleration(m, t, fixed)
    if (.not. m%measured .and. .not. fixed .and. m%drive /= DRIVE_CONTAINER) &
      call drive_motion(m, t, xb, vb, ab)
    call container_motion(m, t, s%x_m, s%v_m, fixed, um, vm, am)
    if (m%measured .and. m%drive == DRIVE_CONTAINER) then   ! it rests in its own frame
      vm = 0.0_wp; am = a_frame
    end if
    axis = merge(2, 1, m%vertical)
    c = 0.0_wp; cv = 0.0_wp
    c(axis) = um; cv(axis) = vm
    fx = 0.0_wp; fy = -m%p%mass*m%g; tq = 0.0_wp
    if (m%measured) then         ! the pseudo-force of the driven part's frame
      if (m%vertical) then
        fy = fy - m%p%mass*a_frame
      else
        fx = -m%p%mass*a_frame
      end if
    end if
    r%xi_pair = 0.0_wp; r%xi_pair3 = 0.0_wp   ! slip rates of open contacts (walls': below)
    if (m%p%dim == 3) then
      allocate (f3(m%n, 3), tq3(m%n, 3))
      f3(:, 1) = fx; f3(:, 2) = fy; f3(:, 3) = 0.0_wp; tq3 = 0.0_wp
      call columns(s, x3, v3, w3)
      call sphere_pair_contacts(m%gran, m%p, x3, v3, w3, s%xi_pair3, r%xi_pair3, pairs, np, &
                                project, h, f3, tq3, tally, f_pair)
      call sphere_wall_contacts(m%wall, m%walls, m%p, listed, x3, v3, w3, s%xi_wall3, r%xi_wall3, &
                                c, cv, project, h, f3, tq3, fg, tally, f_wall)
    else
      call pair_contacts(m%gran, m%p, s%z_h, s%z_v, s%v_h, s%v_v, s%omega, s%xi_pair, &
                         r%xi_pair, pairs, np, project, h, fx, fy, tq, tally, f_pair)
      call wall_contacts(m%wall, m%walls, m%p, m%p%radius, listed, s%z_h, s%z_v, s%v_h, s%v_v, &
                         s%omega, s%xi_wall, r%xi_wall, c(1:2), cv(1:2), project, h, fx, fy, tq, &
                         fg(1), fg(2), tally, f_wall)
      fg(3) = 0.0_wp
    end if

    ! the container along its axis: paper Eq. 1 (base drive) or the prescribed motion
    f_axis = fg(axis)
    x = um - xb; xd = vm - vb
    if (fixed) then
      r%x_m = 0.0_wp; r%v_m = 0.0_wp; am = 0.0_wp
    else if (m%drive == DRIVE_CONTAINER .and. m%measured) then   ! the frame's walls rest
      r%x_m = 0.0_wp; r%v_m = 0.0_wp
    else if (m%drive == DRIVE_CONTAINER) then
      r%x_m = vm; r%v_m = am
    else      ! paper Eq. 1; in a measured frame x = u_m, with the pseudo-force -M a
      am = (-m%K*x - m%C*xd + f_axis - merge(m%M*m%g, 0.0_wp, m%vertical) - m%M*a_frame)/m%M
      r%x_m = vm; r%v_m = am
      am = am + a_frame            ! reported: the container's absolute acceleration
    end if
    if (present(stage)) then        ! RK4: the granules' rates, column by column, into its stage
      if (m%p%dim == 3) then
        do i = 1, 3
          call take(stage, i, v3(:, i))
        end do
        do i = 1, 3
          f3(:, i) = f3(:, i)/m%p%mass
          call take(stage, 3 + i, f3(:, i))
        end do
        do i = 1, 3
          tq3(:, i) = tq3(:, i)/m%p%inertia
          call take(stage, 6 + i, tq3(:, i))
        end do
      else
        fx = fx/m%p%mass; fy = fy/m%p%mass; tq = tq/m%p%inertia
        call take(stage, 1, s%v_h); call take(stage, 2, s%v_v); call take(stage, 3, s%omega)
        call take(stage, 4, fx); call take(stage, 5, fy); call take(stage, 6, tq)
      end if
    else if (m%p%dim == 3) then       ! (Verlet, h > 0, drifts by the velocities themselves)
      if (h == 0.0_wp) then
        r%z_h = s%v_h; r%z_v = s%v_v; r%z_d = s%v_d
      end if
      r%v_h = f3(:, 1)/m%p%mass; r%v_v = f3(:, 2)/m%p%mass; r%v_d = f3(:, 3)/m%p%mass
      r%omega_h = tq3(:, 1)/m%p%inertia; r%omega_v = tq3(:, 2)/m%p%inertia
      r%omega = tq3(:, 3)/m%p%inertia
    else
      if (h == 0.0_wp) then
        r%z_h = s%v_h; r%z_v = s%v_v; r%theta = s%omega
      end if
      r%v_h = fx/m%p%mass; r%v_v = fy/m%p%mass; r%omega = tq/m%p%inertia
    end if
    if (h > 0.0_wp) then
      ! Verlet applies these forces over two half kicks, in which the velocities end at
      ! the step's end: their work on the bodies is h F . v(t + h) exactly, v(t + h) =
      ! v + (h/2) dv/dt, so the contacts' powers are booked at those velocities.  The
      ! walls' acceleration is the container's as kicked (the base drive; a prescribed
      ! or held container's walls move at the velocity the contacts saw).
      ac = 0.0_wp
      if (.not. fixed .and. m%drive /= DRIVE_CONTAINER) ac = r%v_m
      ca = 0.0_wp; ca(axis) = ac
      if (m%p%dim == 3) then
        call columns(r, a3, al3)
        call sphere_pair_powers_at_end(m%p, x3, a3, al3, pairs, np, f_pair, 0.5_wp*h, tally)
        call sphere_wall_powers_at_end(m%walls, listed, x3, a3, al3, c, ca, f_wall, 0.5_wp*h, &
                                       tally)
      else
        call pair_powers_at_end(m%p%uniform, m%p%radius, s%z_h, s%z_v, r%v_h, r%v_v, r%omega, &
                                pairs, np, f_pair, 0.5_wp*h, tally)
        call wall_powers_at_end(m%walls, m%p%radius, listed, s%z_h, s%z_v, r%v_h, r%v_v, r%omega, &
                                c(1:2), ca(1:2), f_wall, 0.5_wp*h, tally)
      end if
    end if
    if (m%vertical) then
      call ledger_rates(m, fixed, x, xd, vb, vm, f_axis, a_frame, s%v_v, tally, r%ledger)
    else
      call ledger_rates(m, fixed, x, xd, vb, vm, f_axis, a_frame, s%v_h, tally, r%ledger)
    end if
    call impulse_rates(m, t, fixed, f_axis, r%impulse)
    if (project) call book_shed(tally, s%ledger)
    diag = [fg(1), fg(2), tally%u_el, tally%dmax, real(tally%imax, wp), am]
  end subroutine rhs

  !> Spheres: the positions (n, 3) of a state (or the velocities of its rate), the
  !! velocities (n, 3) and the angular velocities (n, 3) (or the accelerations), as
  !! columns x, y, z of the state's blocks.
  subroutine columns(v, pos, vel, ang)
    type(view_t), intent(in) :: v
    real(wp), pointer, contiguous, intent(out) :: pos(:, :), vel(:, :)
    real(wp), pointer, contiguous, intent(out), optional :: ang(:, :)
    if (present(ang)) then
      pos => v%granules(:, 1:3)
      vel => v%granules(:, 4:6)
      ang => v%granules(:, 7:9)
    else       ! a rate: its velocity columns are the positions' rates
      pos => v%granules(:, 4:6)
      vel => v%granules(:, 7:9)
    end if
  end subroutine columns

  !> Granule-granule contacts of law `law` on the pair list: their forces and torques
  !! added to fx, fy, tq, their slip rates into dxi (and, with `project`, their springs
  !! xi brought within the cap first), their ledger rates and stored energy into `tally`.
  subroutine pair_contacts(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, np, project, &
                           h, fx, fy, tq, tally, f_keep)
    type(contact_t), intent(in) :: law               !! (made again per pair when unequal)
    type(particles_t), intent(in) :: p               !! radii, masses
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:)      !! slip springs of the slots [m]
    real(wp), intent(inout), contiguous :: dxi(:)     !! their rates [m/s]
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(in) :: h                         !! advance the springs by slip*h [s]
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)   !! [N], [N], [N m]
    type(tally_t), intent(inout) :: tally
    !> (ft, fn - fel) of each closed contact [N], kept when allocated (Verlet)
    real(wp), intent(inout), allocatable :: f_keep(:, :)
    type(geometry_t) :: g
    type(contact_t) :: lw                             !! the law of the pair in hand
    real(wp) :: dx, dz, d2, reach, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk, ri, rj
    real(wp) :: pw, p_normal, p_friction, shed_sum, u_el, dmax
    integer :: k, i, j, imax
    logical :: uniform
    ! the sums live in locals, so that the loop keeps them in registers
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    uniform = p%uniform
    lw = law
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k)
      dx = zh(i) - zh(j); dz = zv(i) - zv(j)
      d2 = dx*dx + dz*dz
      if (uniform) then
        ri = p%radius(1); rj = ri
      else
        ri = p%radius(i); rj = p%radius(j)
      end if
      reach = ri + rj
      if (d2 >= reach*reach) then
        if (project .and. xi(k) /= 0.0_wp) then
          if (.not. uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
          call release(lw, xi(k), shed_sum)
        end if
        if (allocated(f_keep)) f_keep(:, k) = 0.0_wp   ! open
        cycle
      end if
      if (.not. uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
      g = pair_geometry(ri, rj, dx, dz, sqrt(d2))
      dvx = vh(i) - vh(j); dvy = vv(i) - vv(j)
      ddelta = -(dvx*g%nx + dvy*g%ny)
      ! slip along t = (-n_y, n_x): arm_i om_i + arm_j om_j, written as
      ! (d (om_i + om_j) + (r_i - r_j)(om_i - om_j))/2
      s = -dvx*g%ny + dvy*g%nx - 0.5_wp*(g%d*(om(i) + om(j)) + (ri - rj)*(om(i) - om(j)))
      call contact_force(lw, project, h, g%delta, ddelta, s, xi(k), dxi(k), fn, fel, ft, pw, &
                         shed_sum)
      if (allocated(f_keep)) f_keep(:, k) = [ft, fn - fel]
      fxk = fn*g%nx - ft*g%ny; fyk = fn*g%ny + ft*g%nx
      fx(i) = fx(i) + fxk; fy(i) = fy(i) + fyk
      fx(j) = fx(j) - fxk; fy(j) = fy(j) - fyk
      tq(i) = tq(i) - g%arm_i*ft; tq(j) = tq(j) - g%arm_j*ft
      p_normal = p_normal + (fn - fel)*ddelta
      p_friction = p_friction + pw
      u_el = u_el + contact_energy(lw, g%delta, fel)
      if (g%delta > dmax) then
        dmax = g%delta; imax = i
      end if
    end do
    tally%p_normal_granule = p_normal; tally%p_friction_granule = p_friction
    tally%shed_granule = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax
  end subroutine pair_contacts

  !> Contacts of law `law` of the granules `near` with every wall of `walls`: forces and
  !! torques added to fx, fy, tq, the container taking minus what each granule receives
  !! (fgx, fgy); slip rates (of these granules only), projection and tallies as pair_contacts.
  subroutine wall_contacts(law, walls, p, rad, near, zh, zv, vh, vv, om, xi, dxi, c, cv, &
                           project, h, fx, fy, tq, fgx, fgy, tally, f_keep)
    type(contact_t), intent(in) :: law               !! (made again per granule when unequal)
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p               !! masses (of unequal granules)
    real(wp), intent(in), contiguous :: rad(:)       !! radii [m]
    integer, intent(in), contiguous :: near(:)       !! the granules looked at, increasing
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:, :)   !! (wall slot, granule) slip springs [m]
    real(wp), intent(inout), contiguous :: dxi(:, :)  !! their rates [m/s]
    real(wp), intent(in) :: c(2), cv(2)       !! container offset [m] and velocity [m/s] (x, y)
    logical, intent(in) :: project
    real(wp), intent(in) :: h                 !! advance the springs by slip*h [s]
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)   !! [N], [N], [N m]
    real(wp), intent(out) :: fgx, fgy         !! force of the granules on the container [N]
    type(tally_t), intent(inout) :: tally
    !> (ft, fn - fel) [N] of each closed contact (wall slot, granule), kept when allocated
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    real(wp) :: r, delta, ddelta, s, arm, fn, fel, ft, pw, along
    real(wp) :: p_normal, p_friction, shed_sum, u_el, dmax
    integer :: i, k, q, imax
    integer :: touch              !! bit k - 1: the granule meets wall k (or must release it)
    type(contact_t) :: lw                            !! the law of the granule in hand
    lw = law
    fgx = 0.0_wp; fgy = 0.0_wp
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    do q = 1, size(near)             ! the contacts in granule order
      i = near(q)
      dxi(:, i) = 0.0_wp
      if (allocated(f_keep)) f_keep(:, :, i) = 0.0_wp
      ! the walls the granule touches, or holds a history at to release
      touch = 0
      do k = 1, walls%count
        associate (w => walls%w(k))
          along = merge(zv(i), zh(i), w%axis == 2)
          if (rad(i) - w%sense*(along - (c(w%axis) + w%offset)) > 0.0_wp) touch = ibset(touch, k - 1)
          if (project) then
            if (xi(w%slot, i) /= 0.0_wp) touch = ibset(touch, k - 1)
          end if
        end associate
      end do
      if (touch == 0) cycle
      r = rad(i)
      if (.not. p%uniform) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
      do k = 1, walls%floors           ! floors and lids: normal along y, tangent along x
        if (.not. btest(touch, k - 1)) cycle
        associate (w => walls%w(k))
          delta = r - w%sense*(zv(i) - (c(2) + w%offset))
          if (.not. delta > 0.0_wp) then
            if (project .and. xi(w%slot, i) /= 0.0_wp) &   ! opened: the spring relaxes
              call release(lw, xi(w%slot, i), shed_sum)
            cycle
          end if
          arm = r - delta             ! centre to the wall surface
          ddelta = -w%sense*(vv(i) - cv(2))
          s = vh(i) + w%rot*arm*om(i) - cv(1)     ! slip of the contact point
          call contact_force(lw, project, h, delta, ddelta, s, xi(w%slot, i), dxi(w%slot, i), &
                             fn, fel, ft, pw, shed_sum)
          if (allocated(f_keep)) f_keep(:, w%slot, i) = [ft, fn - fel]
          fy(i) = fy(i) + w%sense*fn; fx(i) = fx(i) + ft; tq(i) = tq(i) + w%rot*arm*ft
          fgx = fgx - ft; fgy = fgy - w%sense*fn
          p_normal = p_normal + (fn - fel)*ddelta     ! normal damping power >= 0
          p_friction = p_friction + pw
          u_el = u_el + contact_energy(lw, delta, fel)
          if (delta > dmax) then
            dmax = delta; imax = i
          end if
        end associate
      end do
      do k = walls%floors + 1, walls%count   ! side walls: normal along x, tangent along y
        if (.not. btest(touch, k - 1)) cycle
        associate (w => walls%w(k))
          delta = r - w%sense*(zh(i) - (c(1) + w%offset))
          if (.not. delta > 0.0_wp) then
            if (project .and. xi(w%slot, i) /= 0.0_wp) call release(lw, xi(w%slot, i), shed_sum)
            cycle
          end if
          arm = r - delta
          ddelta = -w%sense*(vh(i) - cv(1))
          ! (the sums of the slip in this order for either orientation: results are
          ! reproducible bit for bit)
          s = vv(i) - cv(2) + w%rot*arm*om(i)
          call contact_force(lw, project, h, delta, ddelta, s, xi(w%slot, i), dxi(w%slot, i), &
                             fn, fel, ft, pw, shed_sum)
          if (allocated(f_keep)) f_keep(:, w%slot, i) = [ft, fn - fel]
          fx(i) = fx(i) + w%sense*fn; fy(i) = fy(i) + ft; tq(i) = tq(i) + w%rot*arm*ft
          fgx = fgx - w%sense*fn; fgy = fgy - ft
          p_normal = p_normal + (fn - fel)*ddelta
          p_friction = p_friction + pw
          u_el = u_el + contact_energy(lw, delta, fel)
          if (delta > dmax) then
            dmax = delta; imax = i
          end if
        end associate
      end do
    end do
    tally%p_normal_wall = p_normal; tally%p_friction_wall = p_friction
    tally%shed_wall = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax
  end subroutine wall_contacts

  !> Verlet: the pair contacts' friction and damping powers moved from the evaluation's
  !! velocities to the step's end, v + hh dv/dt (hh = dt/2): each closed contact adds
  !! -ft (slip rate of the accelerations) hh and (fn - fel) (approach rate of them) hh,
  !! in the slip and approach of pair_contacts (f_keep from it, ah, av, al the rates).
  subroutine pair_powers_at_end(uniform, rad, zh, zv, ah, av, al, pairs, np, f_keep, hh, tally)
    logical, intent(in) :: uniform
    real(wp), intent(in), contiguous :: rad(:), zh(:), zv(:)   !! [m]
    real(wp), intent(in), contiguous :: ah(:), av(:), al(:)    !! [m/s^2], [rad/s^2]
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in) :: f_keep(:, :)     !! (ft, fn - fel) [N]
    real(wp), intent(in) :: hh               !! [s]
    type(tally_t), intent(inout) :: tally
    type(geometry_t) :: g
    real(wp) :: dx, dz, ri, rj, dax, day, sa, da, p_normal, p_friction
    integer :: k, i, j
    p_normal = 0.0_wp; p_friction = 0.0_wp
    do k = 1, np
      if (f_keep(1, k) == 0.0_wp .and. f_keep(2, k) == 0.0_wp) cycle
      i = pairs(1, k); j = pairs(2, k)
      if (uniform) then
        ri = rad(1); rj = ri
      else
        ri = rad(i); rj = rad(j)
      end if
      dx = zh(i) - zh(j); dz = zv(i) - zv(j)
      g = pair_geometry(ri, rj, dx, dz, sqrt(dx*dx + dz*dz))
      dax = ah(i) - ah(j); day = av(i) - av(j)
      da = -(dax*g%nx + day*g%ny)
      sa = -dax*g%ny + day*g%nx - 0.5_wp*(g%d*(al(i) + al(j)) + (ri - rj)*(al(i) - al(j)))
      p_friction = p_friction - f_keep(1, k)*sa*hh
      p_normal = p_normal + f_keep(2, k)*da*hh
    end do
    tally%p_normal_granule = tally%p_normal_granule + p_normal
    tally%p_friction_granule = tally%p_friction_granule + p_friction
  end subroutine pair_powers_at_end

  !> Verlet: the wall contacts' powers moved to the step's end as pair_powers_at_end, the
  !! walls at offset c [m] accelerating at ca [m/s^2] (x, y).
  subroutine wall_powers_at_end(walls, rad, near, zh, zv, ah, av, al, c, ca, f_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    real(wp), intent(in), contiguous :: rad(:), zh(:), zv(:)   !! [m]
    integer, intent(in), contiguous :: near(:)       !! the granules wall_contacts looked at
    real(wp), intent(in), contiguous :: ah(:), av(:), al(:)    !! [m/s^2], [rad/s^2]
    real(wp), intent(in) :: c(2), ca(2)
    real(wp), intent(in) :: f_keep(:, :, :)  !! (ft, fn - fel) [N] by (wall slot, granule)
    real(wp), intent(in) :: hh               !! [s]
    type(tally_t), intent(inout) :: tally
    real(wp) :: arm, sa, da, p_normal, p_friction
    integer :: i, k, q
    p_normal = 0.0_wp; p_friction = 0.0_wp
    do q = 1, size(near)
      i = near(q)
      do k = 1, walls%count
        associate (w => walls%w(k))
          if (f_keep(1, w%slot, i) == 0.0_wp .and. f_keep(2, w%slot, i) == 0.0_wp) cycle
          if (k <= walls%floors) then
            arm = rad(i) - (rad(i) - w%sense*(zv(i) - (c(2) + w%offset)))
            da = -w%sense*(av(i) - ca(2))
            sa = ah(i) + w%rot*arm*al(i) - ca(1)
          else
            arm = rad(i) - (rad(i) - w%sense*(zh(i) - (c(1) + w%offset)))
            da = -w%sense*(ah(i) - ca(1))
            sa = av(i) - ca(2) + w%rot*arm*al(i)
          end if
          p_friction = p_friction - f_keep(1, w%slot, i)*sa*hh
          p_normal = p_normal + f_keep(2, w%slot, i)*da*hh
        end associate
      end do
    end do
    tally%p_normal_wall = tally%p_normal_wall + p_normal
    tally%p_friction_wall = tally%p_friction_wall + p_friction
  end subroutine wall_powers_at_end

  !> One closed contact of law `law`: its normal force fn [N] (elastic part fel), with
  !! `project` its history xi first brought within the cap (the energy it sheds added to
  !! `shed` [J]), its friction force ft [N] and power pw [W], and the history's rate dxi,
  !! at overlap delta [m], approach rate ddelta [m/s] and slip s [m/s].  With h > 0 [s]
  !! the history first advances by s h (a velocity Verlet step, as LAMMPS).
  pure subroutine contact_force(law, project, h, delta, ddelta, s, xi, dxi, fn, fel, ft, pw, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, delta, ddelta, s
    real(wp), intent(inout) :: xi, shed
    real(wp), intent(out) :: dxi, fn, fel, ft, pw
    real(wp) :: released
    call normal_force(law, delta, ddelta, fn, fel)
    if (h > 0.0_wp .and. has_history(law%tangential)) then
      ! the spring's energy changes here, not at the rate k_t xi s: book the change
      ! (as energy shed, negative when loaded) and leave -F_t s as the power
      released = spring_energy(law%tangential, xi)
      xi = xi + s*h
      shed = shed + released - spring_energy(law%tangential, xi)
    end if
    if (project) then
      call project_history(law%tangential, fn, .true., s, xi, released)
      shed = shed + released
    end if
    call tangential_force(law%tangential, fn, s, xi, ft, pw, dxi)
    if (h > 0.0_wp .and. has_history(law%tangential)) pw = -ft*s
  end subroutine contact_force

  !> A contact that has opened: its history xi relaxes to zero, the energy it held added
  !! to `shed` [J].
  pure subroutine release(law, xi, shed)
    type(contact_t), intent(in) :: law
    real(wp), intent(inout) :: xi, shed
    real(wp) :: released
    call project_history(law%tangential, 0.0_wp, .false., 0.0_wp, xi, released)
    shed = shed + released
  end subroutine release
end module gd_forces
