!> The torques of the contact laws that turn the bodies beyond their friction (rolling
!! and twisting resistance, gd_contact's `turns`), between granules on the pair list and
!! with the container's walls, discs (2-D) and spheres (3-D).
!!
!! A pass of its own after the force loops of gd_pair_contacts and gd_wall_contacts, over
!! the same contacts with the same geometry and normal force, and only for a law that
!! turns: a case without those laws does not pass here, so its force loops are those of
!! a law without them.  Each closed contact is one call of the law (`contact_torque`):
!! its torque goes to body i and minus it to body j (a wall does not turn), its
!! dissipated power to the friction of the ledger, its springs' energy to the contacts'
!! stored energy; each contact that has opened releases its springs (`release_torques`).
!! The springs xt are the torque records of the state (gd_state: `torque_pair`,
!! `torque_wall`).  Velocity Verlet (h > 0) keeps each contact's torque on i for the
!! power at the step's end (`*_torque_powers_at_end`), as the force loops keep theirs.
module gd_torque_contacts
  use gd_kinds, only: wp
  use gd_contact, only: contact_t, normal_force, law_for, wall_law, contact_torque, &
    release_torques, tally_t
  use gd_geometry, only: geometry_t, pair_geometry, reduced, wall_reduced
  use gd_walls, only: walls_t, wall_gap, disc_wall_gap, contact_radius
  use gd_particles, only: particles_t
  implicit none
  private
  public :: pair_torques, sphere_pair_torques, wall_torques, sphere_wall_torques
  public :: pair_torque_powers_at_end, sphere_pair_torque_powers_at_end
  public :: wall_torque_powers_at_end, sphere_wall_torque_powers_at_end

contains

  !> Disc-disc contacts of law `law` (made again per pair when unequal) on the pair list:
  !! the torque laws' torques about z added to tq [N m] (plus on i, minus on j), their
  !! springs' rates into dxt (n_torque, np) (with `project`, the springs xt brought
  !! within their caps first, those of open contacts released), their power, shed energy
  !! and stored energy added to `tally`; with h > 0 [s] (Verlet) the springs advance by
  !! their rates times h first and each contact's torque on i goes into t_keep (1, np)
  !! when allocated (zero for an open contact).
  subroutine pair_torques(law, p, zh, zv, vh, vv, om, xt, dxt, pairs, np, project, h, tq, &
                          tally, t_keep)
    type(contact_t), intent(in) :: law
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)   !! [m], [m/s], [rad/s]
    real(wp), intent(inout), contiguous :: xt(:, :), dxt(:, :)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: tq(:)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: t_keep(:, :)
    type(geometry_t) :: g
    type(contact_t) :: lw
    real(wp) :: dx, dz, d2, d, ri, rj, ddelta, fn, fel, tr, pr, ur, power, shed, stored
    integer :: k, i, j
    power = 0.0_wp; shed = 0.0_wp; stored = 0.0_wp
    lw = law
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k)
      dx = zh(i) - zh(j); dz = zv(i) - zv(j)
      d2 = dx*dx + dz*dz
      ri = p%radius(i); rj = p%radius(j)
      if (.not. p%uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
      if (d2 >= (ri + rj)**2) then
        if (project) call release_torques(lw, xt(:, k), shed)
        if (allocated(t_keep)) t_keep(1, k) = 0.0_wp
        cycle
      end if
      d = sqrt(d2)
      g = pair_geometry(ri, rj, dx, dz, d, 1.0_wp/d)
      ddelta = -((vh(i) - vh(j))*g%nx + (vv(i) - vv(j))*g%ny)
      call normal_force(lw, g%delta, ddelta, fn, fel)
      call contact_torque(lw, project, h, fn, om(i) - om(j), xt(:, k), dxt(:, k), tr, pr, ur, shed)
      tq(i) = tq(i) + tr; tq(j) = tq(j) - tr
      power = power + pr; stored = stored + ur
      if (allocated(t_keep)) t_keep(1, k) = tr
    end do
    tally%p_friction_granule = tally%p_friction_granule + power
    tally%shed_granule = tally%shed_granule + shed
    if (tally%measure) tally%u_el = tally%u_el + stored
  end subroutine pair_torques

  !> Sphere-sphere contacts as `pair_torques`: positions x, velocities v and spins w (n, 3)
  !! [m], [m/s], [rad/s], the torques added to tq (n, 3) [N m], t_keep (3, np).
  subroutine sphere_pair_torques(law, p, x, v, w, xt, dxt, pairs, np, project, h, tq, tally, &
                                 t_keep)
    type(contact_t), intent(in) :: law
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)
    real(wp), intent(inout), contiguous :: xt(:, :), dxt(:, :)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: tq(:, :)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: t_keep(:, :)
    type(contact_t) :: lw
    real(wp) :: d(3), n(3), dv(3), tk(3)
    real(wp) :: d2, dist, ri, rj, delta, ddelta, fn, fel, pr, ur, power, shed, stored
    integer :: k, i, j
    power = 0.0_wp; shed = 0.0_wp; stored = 0.0_wp
    lw = law
    do k = 1, np
      i = pairs(1, k); j = pairs(2, k)
      d = x(i, 1:3) - x(j, 1:3)
      d2 = d(1)**2 + d(2)**2 + d(3)**2
      ri = p%radius(i); rj = p%radius(j)
      if (.not. p%uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
      if (d2 >= (ri + rj)**2) then
        if (project) call release_torques(lw, xt(:, k), shed)
        if (allocated(t_keep)) t_keep(:, k) = 0.0_wp
        cycle
      end if
      dist = sqrt(d2)
      n = d/dist
      delta = (ri + rj) - dist
      dv = v(i, 1:3) - v(j, 1:3)
      ddelta = -(dv(1)*n(1) + dv(2)*n(2) + dv(3)*n(3))
      call normal_force(lw, delta, ddelta, fn, fel)
      call contact_torque(lw, project, h, fn, delta, ddelta, w(i, 1:3) - w(j, 1:3), n, xt(:, k), &
                          dxt(:, k), tk, pr, ur, shed)
      tq(i, 1:3) = tq(i, 1:3) + tk; tq(j, 1:3) = tq(j, 1:3) - tk
      power = power + pr; stored = stored + ur
      if (allocated(t_keep)) t_keep(:, k) = tk
    end do
    tally%p_friction_granule = tally%p_friction_granule + power
    tally%shed_granule = tally%shed_granule + shed
    if (tally%measure) tally%u_el = tally%u_el + stored
  end subroutine sphere_pair_torques

  !> Contacts of law `law` of the discs `near` with every wall of `walls`, the container
  !! at offset c [m] moving at cv [m/s] (x, y): the torque laws' torques about z added to
  !! tq [N m] (the walls do not turn), their springs xt and rates dxt (n_torque, wall slot,
  !! disc; the rates of these discs only), tallies and t_keep (1, wall slot, disc) as
  !! `pair_torques`.
  subroutine wall_torques(law, walls, p, near, zh, zv, vh, vv, om, xt, dxt, c, cv, project, h, &
                          tq, tally, t_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xt(:, :, :), dxt(:, :, :)
    real(wp), intent(in) :: c(2), cv(2)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: tq(:)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: t_keep(:, :, :)
    type(contact_t) :: lw
    real(wp) :: r, delta, ddelta, fn, fel, tr, pr, ur, vel(2), power, shed, stored
    integer :: i, k, q
    power = 0.0_wp; shed = 0.0_wp; stored = 0.0_wp
    lw = law
    do q = 1, size(near)
      i = near(q)
      dxt(:, :, i) = 0.0_wp
      if (allocated(t_keep)) t_keep(:, :, i) = 0.0_wp
      r = p%radius(i)
      vel = [vh(i), vv(i)]
      if (.not. p%uniform) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
      do k = 1, walls%count
        associate (w => walls%w(k))
          delta = r - disc_wall_gap(w, [zh(i), zv(i)], c)
          if (.not. delta > 0.0_wp) then
            if (project) call release_torques(lw, xt(:, w%slot, i), shed)
            cycle
          end if
          ddelta = -w%sense*(vel(w%axis) - cv(w%axis))
          call normal_force(lw, delta, ddelta, fn, fel)
          call contact_torque(lw, project, h, fn, om(i), xt(:, w%slot, i), dxt(:, w%slot, i), &
                              tr, pr, ur, shed)
          tq(i) = tq(i) + tr
          power = power + pr; stored = stored + ur
          if (allocated(t_keep)) t_keep(1, w%slot, i) = tr
        end associate
      end do
    end do
    tally%p_friction_wall = tally%p_friction_wall + power
    tally%shed_wall = tally%shed_wall + shed
    if (tally%measure) tally%u_el = tally%u_el + stored
  end subroutine wall_torques

  !> Contacts of law `law` of the spheres `near` with every wall of `walls` as
  !! `wall_torques`, the container at offset c [m] moving at cv [m/s] (x, y, z): the
  !! torques added to tq (n, 3) [N m], t_keep (3, wall slot, n).  At a wall whose
  !! curvature the contact takes (the bore's concave wall), the law made again for the
  !! contact's radius r_c (gd_walls' `contact_radius`), as the force loop makes it: its
  !! normal force, and R_eff = r_c (LAMMPS's curved walls' R_eff).
  subroutine sphere_wall_torques(law, walls, p, near, x, v, w, xt, dxt, c, cv, project, h, tq, &
                                 tally, t_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)
    real(wp), intent(inout), contiguous :: xt(:, :, :), dxt(:, :, :)
    real(wp), intent(in) :: c(3), cv(3)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: tq(:, :)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: t_keep(:, :, :)
    type(contact_t) :: lw, lk
    real(wp) :: nrm(3), dv(3), tk(3)
    real(wp) :: r, r_c, gap, delta, ddelta, fn, fel, pr, ur, power, shed, stored
    integer :: i, k, q, slot
    power = 0.0_wp; shed = 0.0_wp; stored = 0.0_wp
    lw = law
    do q = 1, size(near)
      i = near(q)
      dxt(:, :, i) = 0.0_wp
      if (allocated(t_keep)) t_keep(:, :, i) = 0.0_wp
      r = p%radius(i)
      if (.not. p%uniform) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
      do k = 1, walls%count
        slot = walls%w(k)%slot
        call wall_gap(walls%w(k), x(i, 1:3), c, gap, nrm)
        delta = r - gap
        r_c = contact_radius(walls%w(k), r)
        lk = lw
        if (r_c /= wall_reduced(r)) lk = wall_law(lw, r_c)
        if (.not. delta > 0.0_wp) then
          if (project) call release_torques(lk, xt(:, slot, i), shed)
          cycle
        end if
        dv = v(i, 1:3) - cv
        ddelta = -(dv(1)*nrm(1) + dv(2)*nrm(2) + dv(3)*nrm(3))
        call normal_force(lk, delta, ddelta, fn, fel)
        call contact_torque(lk, project, h, fn, delta, ddelta, w(i, 1:3), nrm, xt(:, slot, i), &
                            dxt(:, slot, i), tk, pr, ur, shed)
        tq(i, 1:3) = tq(i, 1:3) + tk
        power = power + pr; stored = stored + ur
        if (allocated(t_keep)) t_keep(:, slot, i) = tk
      end do
    end do
    tally%p_friction_wall = tally%p_friction_wall + power
    tally%shed_wall = tally%shed_wall + shed
    if (tally%measure) tally%u_el = tally%u_el + stored
  end subroutine sphere_wall_torques

  !> Verlet: the torque laws' power of the disc contacts moved from the evaluation's spins
  !! to the step's end, omega + hh d(omega)/dt (hh = dt/2), as gd_pair_contacts's
  !! pair_powers_at_end: each contact adds -T (al_i - al_j) hh, T its torque on i [N m]
  !! (t_keep, zero for an open contact), al [rad/s^2] the spins' rates.
  subroutine pair_torque_powers_at_end(al, pairs, np, t_keep, hh, tally)
    real(wp), intent(in), contiguous :: al(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in), contiguous :: t_keep(:, :)
    real(wp), intent(in) :: hh               !! [s]
    type(tally_t), intent(inout) :: tally
    real(wp) :: power
    integer :: k
    power = 0.0_wp
    do k = 1, np
      power = power - t_keep(1, k)*(al(pairs(1, k)) - al(pairs(2, k)))*hh
    end do
    tally%p_friction_granule = tally%p_friction_granule + power
  end subroutine pair_torque_powers_at_end

  !> Verlet: the same for sphere contacts, -T . (al_i - al_j) hh, al (n, 3) [rad/s^2].
  subroutine sphere_pair_torque_powers_at_end(al, pairs, np, t_keep, hh, tally)
    real(wp), intent(in), contiguous :: al(:, :)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in), contiguous :: t_keep(:, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: power, da(3)
    integer :: k
    power = 0.0_wp
    do k = 1, np
      da = al(pairs(1, k), 1:3) - al(pairs(2, k), 1:3)
      power = power - (t_keep(1, k)*da(1) + t_keep(2, k)*da(2) + t_keep(3, k)*da(3))*hh
    end do
    tally%p_friction_granule = tally%p_friction_granule + power
  end subroutine sphere_pair_torque_powers_at_end

  !> Verlet: the torque laws' power of the disc-wall contacts of the discs `near` moved to
  !! the step's end: each contact adds -T al_i hh.
  subroutine wall_torque_powers_at_end(walls, near, al, t_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: al(:)
    real(wp), intent(in), contiguous :: t_keep(:, :, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: power
    integer :: i, k, q
    power = 0.0_wp
    do q = 1, size(near)
      i = near(q)
      do k = 1, walls%count
        power = power - t_keep(1, walls%w(k)%slot, i)*al(i)*hh
      end do
    end do
    tally%p_friction_wall = tally%p_friction_wall + power
  end subroutine wall_torque_powers_at_end

  !> Verlet: the same for sphere-wall contacts, -T . al_i hh.
  subroutine sphere_wall_torque_powers_at_end(walls, near, al, t_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: al(:, :)
    real(wp), intent(in), contiguous :: t_keep(:, :, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: power
    integer :: i, k, q, slot
    power = 0.0_wp
    do q = 1, size(near)
      i = near(q)
      do k = 1, walls%count
        slot = walls%w(k)%slot
        power = power - (t_keep(1, slot, i)*al(i, 1) + t_keep(2, slot, i)*al(i, 2) + &
                         t_keep(3, slot, i)*al(i, 3))*hh
      end do
    end do
    tally%p_friction_wall = tally%p_friction_wall + power
  end subroutine sphere_wall_torque_powers_at_end
end module gd_torque_contacts
