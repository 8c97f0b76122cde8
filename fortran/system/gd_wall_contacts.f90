!> The contacts of granules with the container's walls: the walls are geometry (gd_walls:
!! each gives a granule's gap to it and its normal), the contact is the same law as
!! between granules (gd_contact) with the wall as a body of infinite radius and mass
!! that translates with the container and does not turn (docs/model.md, Sects. 2, 3, 12).
!! Discs meet the planes of the 2-D box; spheres the planes of the 3-D box or a bore.
module gd_wall_contacts
  use gd_kinds, only: wp
  use gd_contact, only: contact_t, contact_energy, law_for, wall_law, contact_force, release, &
    tally_t, contact_sums_t, start_sums, block_sums, book, book_measures, wall_sums, add_sums
  use gd_geometry, only: wall_reduced
  use gd_walls, only: wall_t, walls_t, wall_gap, disc_wall_gap, disc_slip, contact_radius, &
    n_wall_slots_3d
  use gd_particles, only: particles_t
  use gd_pair_contacts, only: n_keep, cross
  use gd_blocks, only: block_count, listed_range, threads_on, GRANULES_PER_BLOCK, MAX_BLOCKS
  implicit none
  private
  public :: wall_contacts, sphere_wall_contacts, wall_powers_at_end, sphere_wall_powers_at_end

contains

  !> Contacts of law `law` of the discs `near` with every wall of `walls`, the container
  !! at offset c [m] moving at cv [m/s] (x, y): forces and torques added to fx, fy, tq,
  !! the container taking minus what each disc receives (fgx, fgy); slip rates (of these
  !! discs only), projection and tallies as gd_pair_contacts's pair_contacts.  The discs
  !! are cut into fixed blocks that threads share (gd_blocks: each writes only its own
  !! discs' loads; the container's force and the sums are added in block order).
  subroutine wall_contacts(law, walls, p, rad, near, zh, zv, vh, vv, om, xi, dxi, c, cv, &
                           project, h, fx, fy, tq, fgx, fgy, tally, f_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: rad(:)
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:, :), dxi(:, :)
    real(wp), intent(in) :: c(2), cv(2)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)
    real(wp), intent(out) :: fgx, fgy
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    type(contact_sums_t), allocatable :: sums(:)
    type(contact_sums_t) :: sums1                   !! (one block's)
    real(wp), allocatable :: fg(:, :)          !! (2, block) the container's force [N]
    integer :: nb, b
    nb = block_count(p%n, GRANULES_PER_BLOCK)
    if (nb == 1) then                  ! one block: the plain loop, nothing shared
      sums1 = start_sums(tally)
      fgx = 0.0_wp; fgy = 0.0_wp
      call disc_walls(law, walls, p, rad, near, 1, size(near), zh, zv, vh, vv, om, xi, dxi, c, &
                      cv, project, h, fx, fy, tq, fgx, fgy, sums1, f_keep)
      call wall_sums(sums1, tally)
      return
    end if
    allocate (fg(2, nb))
    sums = block_sums(tally, nb)
    fg = 0.0_wp
    if (threads_on()) then
      !$omp parallel do schedule(dynamic)
      do b = 1, nb
        call run_block(b)
      end do
      !$omp end parallel do
    else                               ! one thread: the blocks in turn, outside OpenMP
      do b = 1, nb
        call run_block(b)
      end do
    end if
    do b = 2, nb
      fg(:, 1) = fg(:, 1) + fg(:, b)
      call add_sums(sums(1), sums(b))
    end do
    fgx = fg(1, 1); fgy = fg(2, 1)
    call wall_sums(sums(1), tally)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call listed_range(near, p%n, nb, b, first, last)
      call disc_walls(law, walls, p, rad, near, first, last, zh, zv, vh, vv, om, xi, dxi, c, cv, &
                      project, h, fx, fy, tq, fg(1, b), fg(2, b), sums(b), f_keep)
    end subroutine run_block
  end subroutine wall_contacts

  !> The wall contacts of discs near(first:last) (wall_contacts): what the container
  !! takes added to fg_x, fg_y, the sums added to `sums` (both kept in locals meanwhile:
  !! in registers, and no thread writes into another block's cache line).
  subroutine disc_walls(law, walls, p, rad, near, first, last, zh, zv, vh, vv, om, xi, dxi, &
                        c, cv, project, h, fx, fy, tq, fg_x, fg_y, sums, f_keep)
    type(contact_t), intent(in) :: law               !! (made again per disc when unequal)
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p               !! masses (of unequal discs)
    real(wp), intent(in), contiguous :: rad(:)       !! radii [m]
    integer, intent(in), contiguous :: near(:)       !! the discs looked at, increasing
    integer, intent(in) :: first, last
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:, :)   !! (wall slot, disc) slip springs [m]
    real(wp), intent(inout), contiguous :: dxi(:, :)  !! their rates [m/s]
    real(wp), intent(in) :: c(2), cv(2)
    logical, intent(in) :: project
    real(wp), intent(in) :: h                 !! advance the springs by slip*h [s]
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)   !! [N], [N], [N m]
    real(wp), intent(inout) :: fg_x, fg_y     !! force of the discs on the container [N]
    type(contact_sums_t), intent(inout) :: sums    !! (a block's: kept in acc meanwhile)
    type(contact_sums_t) :: acc                     !! (a local, in registers, not shared)
    !> (ft, fn - fel) [N] of each contact (wall slot, disc) at a wall, 0 when open (a slot
    !! without a wall is not written), kept when allocated
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    real(wp) :: r, delta, ddelta, s, arm, fn, fel, ft, pw, pos(2), vel(2), f2(2)
    integer :: i, k, q
    logical :: made                  !! lw is the law of the disc in hand (made once, when needed)
    type(contact_t) :: lw
    real(wp) :: fgx, fgy
    acc = sums; fgx = fg_x; fgy = fg_y
    lw = law
    do q = first, last               ! the contacts in disc order
      i = near(q)
      dxi(:, i) = 0.0_wp
      r = rad(i)
      pos = [zh(i), zv(i)]; vel = [vh(i), vv(i)]
      made = p%uniform
      do k = 1, walls%count
        associate (w => walls%w(k))
          delta = r - disc_wall_gap(w, pos, c)
          if (.not. delta > 0.0_wp) then
            if (allocated(f_keep)) f_keep(1:2, w%slot, i) = 0.0_wp   ! open: ft = fn - fel = 0
            if (project .and. xi(w%slot, i) /= 0.0_wp) then   ! opened: the spring relaxes
              if (.not. made) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
              made = .true.
              call release(lw, xi(w%slot, i), acc%shed)
            end if
            cycle
          end if
          if (.not. made) lw = law_for(law, wall_reduced(r), wall_reduced(p%mass(i)))
          made = .true.
          arm = r - delta             ! centre to the wall surface
          ddelta = -w%sense*(vel(w%axis) - cv(w%axis))
          s = disc_slip(w, vel(w%tangent), cv(w%tangent), w%rot*arm*om(i))
          call contact_force(lw, project, h, delta, ddelta, s, xi(w%slot, i), dxi(w%slot, i), &
                             fn, fel, ft, pw, acc%shed)
          if (allocated(f_keep)) f_keep(:, w%slot, i) = [ft, fn - fel]
          f2(w%axis) = w%sense*fn; f2(w%tangent) = ft
          fx(i) = fx(i) + f2(1); fy(i) = fy(i) + f2(2); tq(i) = tq(i) + w%rot*arm*ft
          fgx = fgx - f2(1); fgy = fgy - f2(2)
          call book(acc, fn, fel, ddelta, pw)
          if (acc%measure) call book_measures(acc, contact_energy(lw, delta, fel, xi(w%slot, i)), &
                                              delta, i)
        end associate
      end do
    end do
    sums = acc; fg_x = fgx; fg_y = fgy
  end subroutine disc_walls

  !> Contacts of law `law` of the spheres `near` with every wall of `walls`, the container
  !! at offset c [m] moving at cv [m/s]: forces and torques added to f, tq, the container
  !! taking minus what each sphere receives (fg [N]); springs xi, dxi (3, wall slot, n),
  !! the rates of these spheres only; the rest as sphere_pair_contacts (f_keep (n_keep,
  !! wall slot, n), of these spheres).  Each wall's contact takes its law for the radius
  !! that wall gives it (`law_at`), made once a block for equal spheres.  The spheres are
  !! cut into fixed blocks that threads share, as wall_contacts's discs.
  subroutine sphere_wall_contacts(law, walls, p, near, x, v, w, xi, dxi, c, cv, project, h, f, &
                                  tq, fg, tally, f_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    integer, intent(in), contiguous :: near(:)
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)
    real(wp), intent(inout), contiguous :: xi(:, :, :), dxi(:, :, :)
    real(wp), intent(in) :: c(3), cv(3)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: f(:, :), tq(:, :)
    real(wp), intent(out) :: fg(3)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    type(contact_sums_t), allocatable :: sums(:)
    type(contact_sums_t) :: sums1                   !! (one block's)
    real(wp), allocatable :: fgb(:, :)          !! (3, block) the container's force [N]
    integer :: nb, b
    nb = block_count(p%n, GRANULES_PER_BLOCK)
    if (nb == 1) then                  ! one block: the plain loop, nothing shared
      sums1 = start_sums(tally)
      fg = 0.0_wp
      call sphere_walls(law, walls, p, near, 1, size(near), x, v, w, xi, dxi, c, cv, project, &
                        h, f, tq, fg, sums1, f_keep)
      call wall_sums(sums1, tally)
      return
    end if
    allocate (fgb(3, nb))
    sums = block_sums(tally, nb)
    fgb = 0.0_wp
    if (threads_on()) then
      !$omp parallel do schedule(dynamic)
      do b = 1, nb
        call run_block(b)
      end do
      !$omp end parallel do
    else                               ! one thread: the blocks in turn, outside OpenMP
      do b = 1, nb
        call run_block(b)
      end do
    end if
    do b = 2, nb
      fgb(:, 1) = fgb(:, 1) + fgb(:, b)
      call add_sums(sums(1), sums(b))
    end do
    fg = fgb(:, 1)
    call wall_sums(sums(1), tally)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call listed_range(near, p%n, nb, b, first, last)
      call sphere_walls(law, walls, p, near, first, last, x, v, w, xi, dxi, c, cv, project, h, &
                        f, tq, fgb(:, b), sums(b), f_keep)
    end subroutine run_block
  end subroutine sphere_wall_contacts

  !> The wall contacts of spheres near(first:last) (sphere_wall_contacts): what the
  !! container takes added to fg_block, the sums added to `sums` (both kept in locals
  !! meanwhile, as disc_walls's).
  subroutine sphere_walls(law, walls, p, near, first, last, x, v, w, xi, dxi, c, cv, project, &
                          h, f, tq, fg_block, sums, f_keep)
    type(contact_t), intent(in) :: law
    type(walls_t), intent(in) :: walls
    type(particles_t), intent(in) :: p
    integer, intent(in), contiguous :: near(:)      !! the spheres looked at, increasing
    integer, intent(in) :: first, last
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)
    real(wp), intent(inout), contiguous :: xi(:, :, :), dxi(:, :, :)
    real(wp), intent(in) :: c(3), cv(3)
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: f(:, :), tq(:, :)
    real(wp), intent(inout) :: fg_block(3)   !! the container's force [N]
    type(contact_sums_t), intent(inout) :: sums    !! (a block's: kept in acc meanwhile)
    type(contact_sums_t) :: acc                     !! (a local, in registers, not shared)
    real(wp), intent(inout), allocatable :: f_keep(:, :, :)
    type(contact_t) :: lw(n_wall_slots_3d)      !! the law at each wall
    real(wp) :: nrm(3), dv(3), vt(3), ft(3), fk(3), pos(3)
    real(wp) :: r, gap, delta, arm, ddelta, fn, fel, pw
    integer :: i, k, q, slot
    real(wp) :: fg(3)
    acc = sums; fg = fg_block
    if (p%uniform .and. p%n > 0) then
      do k = 1, walls%count
        lw(k) = law_at(walls%w(k), law, p%radius(1))
      end do
    end if
    do q = first, last
      i = near(q)
      dxi(:, :, i) = 0.0_wp
      r = p%radius(i)
      pos = x(i, 1:3)
      do k = 1, walls%count
        slot = walls%w(k)%slot
        call wall_gap(walls%w(k), pos, c, gap, nrm)
        delta = r - gap
        if (.not. delta > 0.0_wp) then
          if (allocated(f_keep)) f_keep(8, slot, i) = 0.0_wp   ! open: its arm says so
          if (project .and. (xi(1, slot, i) /= 0.0_wp .or. xi(2, slot, i) /= 0.0_wp .or. &
                              xi(3, slot, i) /= 0.0_wp)) then
            if (.not. p%uniform) lw(k) = law_at(walls%w(k), law_for(law, wall_reduced(r), &
                                                wall_reduced(p%mass(i))), r)
            call release(lw(k), xi(1:3, slot, i), acc%shed)
          end if
          cycle
        end if
        if (.not. p%uniform) lw(k) = law_at(walls%w(k), law_for(law, wall_reduced(r), &
                                            wall_reduced(p%mass(i))), r)
        arm = gap                          ! centre to the wall surface
        dv = v(i, 1:3) - cv
        ddelta = -(dv(1)*nrm(1) + dv(2)*nrm(2) + dv(3)*nrm(3))
        vt = dv - arm*cross(w(i, 1:3), nrm) + ddelta*nrm
        call contact_force(lw(k), project, h, delta, ddelta, vt, nrm, xi(1:3, slot, i), &
                           dxi(1:3, slot, i), fn, fel, ft, pw, acc%shed)
        if (allocated(f_keep)) f_keep(1:n_keep, slot, i) = [ft, fn - fel, nrm, arm, 0.0_wp]
        fk = fn*nrm + ft
        f(i, 1:3) = f(i, 1:3) + fk
        tq(i, 1:3) = tq(i, 1:3) - arm*cross(nrm, ft)
        fg = fg - fk
        call book(acc, fn, fel, ddelta, pw)
        if (acc%measure) call book_measures(acc, contact_energy(lw(k), delta, fel, &
                                            xi(1:3, slot, i)), delta, i)
      end do
    end do
    sums = acc; fg_block = fg
  end subroutine sphere_walls

  !> The law of a sphere of radius r [m] at wall w, `law` (made for it at a plane wall) made
  !! again for the radius the wall gives the contact (gd_walls' `contact_radius`); at a
  !! plane wall, `law` itself.
  pure function law_at(w, law, r) result(lw)
    type(wall_t), intent(in) :: w
    type(contact_t), intent(in) :: law
    real(wp), intent(in) :: r
    type(contact_t) :: lw
    real(wp) :: r_c
    r_c = contact_radius(w, r)
    if (r_c == wall_reduced(r)) then
      lw = law
    else
      lw = wall_law(law, r_c)
    end if
  end function law_at

  !> Verlet: the disc-wall contacts' powers moved to the step's end as gd_pair_contacts's
  !! pair_powers_at_end, the walls at offset c [m] accelerating at ca [m/s^2] (x, y).
  subroutine wall_powers_at_end(walls, rad, near, zh, zv, ah, av, al, c, ca, f_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    real(wp), intent(in), contiguous :: rad(:), zh(:), zv(:)   !! [m]
    integer, intent(in), contiguous :: near(:)       !! the discs wall_contacts looked at
    real(wp), intent(in), contiguous :: ah(:), av(:), al(:)    !! [m/s^2], [rad/s^2]
    real(wp), intent(in) :: c(2), ca(2)
    real(wp), intent(in), contiguous :: f_keep(:, :, :)  !! (ft, fn - fel) [N] by (wall slot, disc)
    real(wp), intent(in) :: hh               !! [s]
    type(tally_t), intent(inout) :: tally
    real(wp) :: p_normal(MAX_BLOCKS), p_friction(MAX_BLOCKS)   !! of each block [W]
    integer :: nb, b
    nb = block_count(size(zh), GRANULES_PER_BLOCK)
    p_normal(1:nb) = 0.0_wp; p_friction(1:nb) = 0.0_wp
    if (threads_on()) then
      !$omp parallel do schedule(dynamic)
      do b = 1, nb
        call run_block(b)
      end do
      !$omp end parallel do
    else                               ! one thread: the blocks in turn, outside OpenMP
      do b = 1, nb
        call run_block(b)
      end do
    end if
    do b = 2, nb
      p_normal(1) = p_normal(1) + p_normal(b); p_friction(1) = p_friction(1) + p_friction(b)
    end do
    tally%p_normal_wall = tally%p_normal_wall + p_normal(1)
    tally%p_friction_wall = tally%p_friction_wall + p_friction(1)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      real(wp) :: arm, sa, da, acc(2)
      real(wp) :: pn, pf                 !! the block's powers [W], in registers
      integer :: i, k, q, first, last
      call listed_range(near, size(zh), nb, b, first, last)
      pn = 0.0_wp; pf = 0.0_wp
      do q = first, last
        i = near(q)
        acc = [ah(i), av(i)]
        do k = 1, walls%count
          associate (w => walls%w(k))
            if (f_keep(1, w%slot, i) == 0.0_wp .and. f_keep(2, w%slot, i) == 0.0_wp) cycle
            arm = rad(i) - (rad(i) - disc_wall_gap(w, [zh(i), zv(i)], c))
            da = -w%sense*(acc(w%axis) - ca(w%axis))
            sa = disc_slip(w, acc(w%tangent), ca(w%tangent), w%rot*arm*al(i))
            pf = pf - f_keep(1, w%slot, i)*sa*hh
            pn = pn + f_keep(2, w%slot, i)*da*hh
          end associate
        end do
      end do
      p_normal(b) = pn; p_friction(b) = pf
    end subroutine run_block
  end subroutine wall_powers_at_end

  !> Verlet: the sphere-wall contacts' powers moved to the step's end as
  !! sphere_pair_powers_at_end, the walls at offset c [m] accelerating at ca [m/s^2].
  subroutine sphere_wall_powers_at_end(walls, near, x, a, al, c, ca, f_keep, hh, tally)
    type(walls_t), intent(in) :: walls
    integer, intent(in), contiguous :: near(:)      !! the spheres sphere_wall_contacts looked at
    real(wp), intent(in), contiguous :: x(:, :), a(:, :), al(:, :)
    real(wp), intent(in) :: c(3), ca(3)
    real(wp), intent(in), contiguous :: f_keep(:, :, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: p_normal(MAX_BLOCKS), p_friction(MAX_BLOCKS)   !! of each block [W]
    integer :: nb, b
    nb = block_count(size(x, 1), GRANULES_PER_BLOCK)
    p_normal(1:nb) = 0.0_wp; p_friction(1:nb) = 0.0_wp
    if (threads_on()) then
      !$omp parallel do schedule(dynamic)
      do b = 1, nb
        call run_block(b)
      end do
      !$omp end parallel do
    else                               ! one thread: the blocks in turn, outside OpenMP
      do b = 1, nb
        call run_block(b)
      end do
    end if
    do b = 2, nb
      p_normal(1) = p_normal(1) + p_normal(b); p_friction(1) = p_friction(1) + p_friction(b)
    end do
    tally%p_normal_wall = tally%p_normal_wall + p_normal(1)
    tally%p_friction_wall = tally%p_friction_wall + p_friction(1)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      real(wp) :: nrm(3), da(3), sa(3), dn
      real(wp) :: pn, pf                 !! the block's powers [W], in registers
      integer :: i, k, q, slot, first, last
      call listed_range(near, size(x, 1), nb, b, first, last)
      pn = 0.0_wp; pf = 0.0_wp
      do q = first, last
        i = near(q)
        do k = 1, walls%count
          slot = walls%w(k)%slot
          if (f_keep(8, slot, i) == 0.0_wp) cycle   ! open (a closed contact has an arm > 0)
          nrm = f_keep(5:7, slot, i)
          da = a(i, 1:3) - ca
          dn = -(da(1)*nrm(1) + da(2)*nrm(2) + da(3)*nrm(3))
          sa = da - f_keep(8, slot, i)*cross(al(i, 1:3), nrm) + dn*nrm
          pf = pf - (f_keep(1, slot, i)*sa(1) + f_keep(2, slot, i)*sa(2) + &
                     f_keep(3, slot, i)*sa(3))*hh
          pn = pn + f_keep(4, slot, i)*dn*hh
        end do
      end do
      p_normal(b) = pn; p_friction(b) = pf
    end subroutine run_block
  end subroutine sphere_wall_powers_at_end
end module gd_wall_contacts
