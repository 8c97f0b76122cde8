!> The contacts of spheres in 3-D (docs/model.md, Sects. 11-13): between spheres on the
!! pair list and with the container's walls (planes and a bore, gd_walls), through the
!! same contact law as the cylinders (gd_contact), with the slip spring a vector kept in
!! the tangent plane as the contact rolls.
!!
!! A contact of normal n (into body i) and lever arms a_i, a_j from the centres to the
!! contact point: approach rate -(v_i - v_j) . n; slip of the contact points
!! vt = (v_i - v_j) - (a_i w_i + a_j w_j) x n less its normal part; force fn n + F_t on
!! i, minus that on j; torque -a (n x F_t) on each.  A wall is a body that translates
!! with the container and does not turn.
module gd_contacts3d
  use gd_kinds, only: wp
  use gd_contact, only: contact_t, normal_force, contact_energy, law_for
  use gd_tangential, only: tangential_force_3d, project_history_3d, rotate_history, has_history
  use gd_geometry, only: reduced, wall_reduced
  use gd_walls, only: walls_t, wall_gap, WALL_PLANE
  use gd_particles, only: particles_t
  use gd_ledger, only: tally_t
  implicit none
  private
  public :: sphere_pair_contacts, sphere_wall_contacts, sphere_pair_powers_at_end
  public :: sphere_wall_powers_at_end, n_keep

  !> per contact kept for Verlet: F_t (3), fn - fel [N], the normal n (3) [-] and the
  !! lever arms (pairs: a_i, a_j; walls: the arm and 0) [m]; an open contact has a
  !! first arm of 0 (and nothing else set)
  integer, parameter :: n_keep = 9

contains

  !> Sphere-sphere contacts of law `law` (made again per pair for unequal spheres) on the
  !! pair list: forces f (n, 3) [N] and torques tq (n, 3) [N m] added, the slip springs'
  !! rates into dxi (3, np) (with `project`, the springs xi turned into the tangent plane
  !! and brought within the cap first), ledger rates and stored energy into `tally`;
  !! with h > 0 [s] (Verlet) the springs advance by vt h first and (F_t, fn - fel) of
  !! each closed contact go into f_keep (n_keep, np) when allocated.
  subroutine sphere_pair_contacts(law, p, x, v, w, xi, dxi, pairs, np, project, h, f, tq, &
                                  tally, f_keep)
    type(contact_t), intent(in) :: law
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)   !! (n, 3) [m], [m/s], [rad/s]
    real(wp), intent(inout), contiguous :: xi(:, :), dxi(:, :)      !! (3, np) [m], [m/s]
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: f(:, :), tq(:, :)        !! (n, 3)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: f_keep(:, :)
    type(contact_t) :: lw
    real(wp) :: d(3), n(3), dv(3), rot(3), vt(3), ft(3), fk(3), nxf(3)
    real(wp) :: d2, dist, ri, rj, delta, arm_i, arm_j, ddelta, fn, fel, pw
    real(wp) :: p_normal, p_friction, shed_sum, u_el, dmax
    integer :: k, i, j, imax
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    lw = law
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k)
      d = x(i, 1:3) - x(j, 1:3)
      d2 = d(1)**2 + d(2)**2 + d(3)**2
      ri = p%radius(i); rj = p%radius(j)
      if (.not. p%uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
      if (d2 >= (ri + rj)**2) then
        if (project) call release(lw, xi(1:3, k), shed_sum)
        if (allocated(f_keep)) f_keep(8, k) = 0.0_wp     ! open: its arm says so
        cycle
      end if
      dist = sqrt(d2)
      n = d/dist
      delta = (ri + rj) - dist
      arm_i = 0.5_wp*(dist + (ri - rj)); arm_j = 0.5_wp*(dist + (rj - ri))
      dv = v(i, 1:3) - v(j, 1:3)
      ddelta = -(dv(1)*n(1) + dv(2)*n(2) + dv(3)*n(3))
      rot = arm_i*w(i, 1:3) + arm_j*w(j, 1:3)
      vt = dv - cross(rot, n) + ddelta*n
      call contact_force_3d(lw, project, h, delta, ddelta, vt, n, xi(1:3, k), dxi(1:3, k), fn, fel, &
                            ft, pw, shed_sum)
      if (allocated(f_keep)) f_keep(1:n_keep, k) = [ft, fn - fel, n, arm_i, arm_j]
      fk = fn*n + ft
      f(i, 1:3) = f(i, 1:3) + fk; f(j, 1:3) = f(j, 1:3) - fk
      nxf = cross(n, ft)
      tq(i, 1:3) = tq(i, 1:3) - arm_i*nxf; tq(j, 1:3) = tq(j, 1:3) - arm_j*nxf
      p_normal = p_normal + (fn - fel)*ddelta
      p_friction = p_friction + pw
      u_el = u_el + contact_energy(lw, delta, fel)
      if (delta > dmax) then
        dmax = delta; imax = i
      end if
    end do
    tally%p_normal_granule = p_normal; tally%p_friction_granule = p_friction
    tally%shed_granule = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax
  end subroutine sphere_pair_contacts

  !> Contacts of law `law` of the spheres `near` with every wall of `walls`, the container
  !! at offset c [m] moving at cv [m/s]: forces and torques added to f, tq, the container
  !! taking minus what each sphere receives (fg [N]); springs xi, dxi (3, wall slot, n),
  !! the rates of these spheres only; the rest as sphere_pair_contacts (f_keep (n_keep,
  !! wall slot, n), of these spheres).
  subroutine sphere_wall_contacts(law, walls, p, near, x, v, w, xi, dxi, c, cv, project, h, f, &
                                  tq, fg, tally, f_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    integer, intent(in), contiguous :: near(:)      !! the spheres looked at, increasing
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)
    real(wp), intent(inout), contiguous :: xi(:, :, :), dxi(:, :, :)
    real(wp), intent(in) :: c(3), cv(3)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: f(:, :), tq(:, :)
    real(wp), intent(out) :: fg(3)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    type(contact_t) :: lw
    real(wp) :: nrm(3), dv(3), vt(3), ft(3), fk(3), pos(3)
    real(wp) :: r, gap, delta, arm, ddelta, fn, fel, pw
    real(wp) :: p_normal, p_friction, shed_sum, u_el, dmax
    integer :: i, k, q, imax, slot, axis
    fg = 0.0_wp
    p_normal = 0.0_wp; p_friction = 0.0_wp; shed_sum = 0.0_wp
    u_el = tally%u_el; dmax = tally%dmax; imax = tally%imax
    lw = law
    do q = 1, size(near)
      i = near(q)
      dxi(:, :, i) = 0.0_wp
      r = p%radius(i)
      pos = x(i, 1:3)
      do k = 1, walls%count
        slot = walls%w(k)%slot
        if (walls%w(k)%kind == WALL_PLANE) then    ! (wall_gap's plane, without the call)
          axis = walls%w(k)%axis
          gap = walls%w(k)%sense*(pos(axis) - (c(axis) + walls%w(k)%offset))
          if (gap < r) then
            nrm = 0.0_wp; nrm(axis) = walls%w(k)%sense
          end if
        else
          call wall_gap(walls%w(k), pos, c, gap, nrm)
        end if
        delta = r - gap
        if (.not. delta > 0.0_wp) then
          if (allocated(f_keep)) f_keep(8, slot, i) = 0.0_wp   ! open: its arm says so
          if (project .and. (xi(1, slot, i) /= 0.0_wp .or. xi(2, slot, i) /= 0.0_wp .or. &
                              xi(3, slot, i) /= 0.0_wp)) then
            if (.not. p%uniform) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
            call release(lw, xi(1:3, slot, i), shed_sum)
          end if
          cycle
        end if
        if (.not. p%uniform) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
        arm = gap                          ! centre to the wall surface
        dv = v(i, 1:3) - cv
        ddelta = -(dv(1)*nrm(1) + dv(2)*nrm(2) + dv(3)*nrm(3))
        vt = dv - arm*cross(w(i, 1:3), nrm) + ddelta*nrm
        call contact_force_3d(lw, project, h, delta, ddelta, vt, nrm, xi(1:3, slot, i), &
                              dxi(1:3, slot, i), fn, fel, ft, pw, shed_sum)
        if (allocated(f_keep)) f_keep(1:n_keep, slot, i) = [ft, fn - fel, nrm, arm, 0.0_wp]
        fk = fn*nrm + ft
        f(i, 1:3) = f(i, 1:3) + fk
        tq(i, 1:3) = tq(i, 1:3) - arm*cross(nrm, ft)
        fg = fg - fk
        p_normal = p_normal + (fn - fel)*ddelta
        p_friction = p_friction + pw
        u_el = u_el + contact_energy(lw, delta, fel)
        if (delta > dmax) then
          dmax = delta; imax = i
        end if
      end do
    end do
    tally%p_normal_wall = p_normal; tally%p_friction_wall = p_friction
    tally%shed_wall = shed_sum
    tally%u_el = u_el; tally%dmax = dmax; tally%imax = imax
  end subroutine sphere_wall_contacts

  !> Verlet: the pair contacts' friction and damping powers moved from the evaluation's
  !! velocities to the step's end, v + hh dv/dt (hh = dt/2): each closed contact adds
  !! -F_t . (slip rate of the accelerations) hh and (fn - fel) (their approach rate) hh;
  !! a (n, 3) [m/s^2], al (n, 3) [rad/s^2] the rates, f_keep from sphere_pair_contacts.
  subroutine sphere_pair_powers_at_end(p, x, a, al, pairs, np, f_keep, hh, tally)
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: x(:, :), a(:, :), al(:, :)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in), contiguous :: f_keep(:, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: n(3), da(3), sa(3), dn, p_normal, p_friction
    integer :: k, i, j
    p_normal = 0.0_wp; p_friction = 0.0_wp
    do k = 1, np
      if (f_keep(8, k) == 0.0_wp) cycle           ! open (a closed contact has a_i > 0)
      i = pairs(1, k); j = pairs(2, k)
      n = f_keep(5:7, k)
      da = a(i, 1:3) - a(j, 1:3)
      dn = -(da(1)*n(1) + da(2)*n(2) + da(3)*n(3))
      sa = da - cross(f_keep(8, k)*al(i, 1:3) + f_keep(9, k)*al(j, 1:3), n) + dn*n
      p_friction = p_friction - (f_keep(1, k)*sa(1) + f_keep(2, k)*sa(2) + f_keep(3, k)*sa(3))*hh
      p_normal = p_normal + f_keep(4, k)*dn*hh
    end do
    tally%p_normal_granule = tally%p_normal_granule + p_normal
    tally%p_friction_granule = tally%p_friction_granule + p_friction
  end subroutine sphere_pair_powers_at_end

  !> Verlet: the wall contacts' powers moved to the step's end as
  !! sphere_pair_powers_at_end, the walls at offset c [m] accelerating at ca [m/s^2].
  subroutine sphere_wall_powers_at_end(walls, near, x, a, al, c, ca, f_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    integer, intent(in), contiguous :: near(:)      !! the spheres sphere_wall_contacts looked at
    real(wp), intent(in), contiguous :: x(:, :), a(:, :), al(:, :)
    real(wp), intent(in) :: c(3), ca(3)
    real(wp), intent(in), contiguous :: f_keep(:, :, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: nrm(3), da(3), sa(3), dn, p_normal, p_friction
    integer :: i, k, q, slot
    p_normal = 0.0_wp; p_friction = 0.0_wp
    do q = 1, size(near)
      i = near(q)
      do k = 1, walls%count
        slot = walls%w(k)%slot
        if (f_keep(8, slot, i) == 0.0_wp) cycle   ! open (a closed contact has an arm > 0)
        nrm = f_keep(5:7, slot, i)
        da = a(i, 1:3) - ca
        dn = -(da(1)*nrm(1) + da(2)*nrm(2) + da(3)*nrm(3))
        sa = da - f_keep(8, slot, i)*cross(al(i, 1:3), nrm) + dn*nrm
        p_friction = p_friction - (f_keep(1, slot, i)*sa(1) + f_keep(2, slot, i)*sa(2) + &
                                   f_keep(3, slot, i)*sa(3))*hh
        p_normal = p_normal + f_keep(4, slot, i)*dn*hh
      end do
    end do
    tally%p_normal_wall = tally%p_normal_wall + p_normal
    tally%p_friction_wall = tally%p_friction_wall + p_friction
  end subroutine sphere_wall_powers_at_end

  !> One closed contact of law `law` in 3-D: the normal force fn [N] (elastic part fel),
  !! with `project` the spring xi first turned into the tangent plane of n and brought
  !! within the cap (the energy shed added to `shed` [J]), the friction force ft [N],
  !! power pw [W] and the spring's rate dxi, at overlap delta [m], approach rate ddelta
  !! [m/s] and slip vt [m/s].  With h > 0 [s] the spring first advances by vt h (Verlet).
  pure subroutine contact_force_3d(law, project, h, delta, ddelta, vt, n, xi, dxi, fn, fel, ft, &
                                   pw, shed)
    type(contact_t), intent(in) :: law
    logical, intent(in) :: project
    real(wp), intent(in) :: h, delta, ddelta, vt(3), n(3)
    real(wp), intent(inout) :: xi(3), shed
    real(wp), intent(out) :: dxi(3), fn, fel, ft(3), pw
    real(wp) :: released
    call normal_force(law, delta, ddelta, fn, fel)
    if (has_history(law%tangential)) then
      if (project) call rotate_history(n, xi)   ! its length, so its energy, kept
      if (h > 0.0_wp) then
        released = spring(law, xi)
        xi = xi + vt*h
        shed = shed + released - spring(law, xi)
      end if
      if (project) then
        call project_history_3d(law%tangential, fn, .true., vt, xi, released)
        shed = shed + released
      end if
    end if
    call tangential_force_3d(law%tangential, fn, vt, n, xi, ft, pw, dxi)
    if (h > 0.0_wp .and. has_history(law%tangential)) pw = -(ft(1)*vt(1) + ft(2)*vt(2) + ft(3)*vt(3))
  end subroutine contact_force_3d

  !> A contact that has opened: its spring relaxes to zero, the energy it held to `shed` [J].
  pure subroutine release(law, xi, shed)
    type(contact_t), intent(in) :: law
    real(wp), intent(inout) :: xi(3), shed
    if (xi(1) == 0.0_wp .and. xi(2) == 0.0_wp .and. xi(3) == 0.0_wp) return
    shed = shed + spring(law, xi)
    xi = 0.0_wp
  end subroutine release

  !> Energy of a slip spring xi [m]: k_t |xi|^2/2  [J]
  pure real(wp) function spring(law, xi)
    type(contact_t), intent(in) :: law
    real(wp), intent(in) :: xi(3)
    spring = 0.5_wp*law%tangential%kt*(xi(1)**2 + xi(2)**2 + xi(3)**2)
  end function spring

  pure function cross(a, b) result(c)
    real(wp), intent(in) :: a(3), b(3)
    real(wp) :: c(3)
    c = [a(2)*b(3) - a(3)*b(2), a(3)*b(1) - a(1)*b(3), a(1)*b(2) - a(2)*b(1)]
  end function cross
end module gd_contacts3d
