!> The contacts between granules on the pair list: discs in the plane (2-D) and spheres
!! in space (3-D, docs/model.md, Sects. 11-13), through one contact law (gd_contact)
!! on each pair's geometry (gd_geometry).
!!
!! A contact of normal n (into body i) and lever arms a_i, a_j from the centres to the
!! contact point: approach rate -(v_i - v_j) . n; slip of the contact points
!! (v_i - v_j) - (a_i w_i + a_j w_j) x n less its normal part (2-D: along the tangent
!! t = (-n_y, n_x), spins about z); force fn n + F_t on i, minus that on j; torque
!! -a (n x F_t) on each.  Velocity Verlet (h > 0) also keeps what each closed contact
!! needs to book its powers at the step's end (`*_powers_at_end`).
module gd_pair_contacts
  use gd_kinds, only: wp
  use gd_contact, only: contact_t, normal_force, contact_energy, law_for, contact_force, &
    release, tally_t, contact_sums_t, start_sums, block_sums, book, book_measures, pair_sums, &
    add_sums
  use gd_geometry, only: geometry_t, pair_geometry, reduced
  use gd_particles, only: particles_t
  use gd_blocks, only: block_count, block_range, threads_on, block_load_t, keep_loads, open_load, &
    add_loads, PAIRS_PER_BLOCK, MAX_BLOCKS
  implicit none
  private
  public :: pair_contacts, sphere_pair_contacts, pair_powers_at_end, sphere_pair_powers_at_end
  public :: n_keep, n_keep_2d, cross

  !> per sphere contact kept for Verlet: F_t (3), fn - fel [N], the normal n (3) [-] and
  !! the lever arms (pairs: a_i, a_j; walls: the arm and 0) [m]; an open contact has a
  !! first arm of 0 (and nothing else set)
  integer, parameter :: n_keep = 9

  !> per disc pair contact kept for Verlet: ft, fn - fel [N], the normal nx, ny [-] and
  !! the centres' distance d [m]; an open contact has ft = fn - fel = 0
  integer, parameter :: n_keep_2d = 5

  !> disc pairs whose distances are made ahead of their contacts, in one run (disc_pairs)
  integer, parameter :: PAIRS_AHEAD = 32

contains

  !> Disc-disc contacts of law `law` on the pair list: their forces and torques added to
  !! fx, fy, tq, their slip rates into dxi (and, with `project`, their springs xi brought
  !! within the cap first), their ledger rates and stored energy into `tally`.  The list
  !! is cut into fixed blocks that threads share (gd_blocks).
  subroutine pair_contacts(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, np, project, &
                           h, fx, fy, tq, tally, f_keep, loads)
    type(contact_t), intent(in) :: law
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:), dxi(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    real(wp), intent(inout), contiguous :: fx(:), fy(:), tq(:)
    type(tally_t), intent(inout) :: tally
    real(wp), intent(inout), allocatable :: f_keep(:, :)
    type(block_load_t), intent(inout), allocatable :: loads(:)   !! the blocks', kept by the caller
    type(contact_sums_t), allocatable :: sums(:)
    type(contact_sums_t) :: sums1                   !! (one block's)
    integer :: nb, b
    nb = block_count(np, PAIRS_PER_BLOCK)
    if (nb == 1) then                  ! one block: the plain loop, nothing shared
      sums1 = start_sums(tally)
      call disc_pairs(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, 1, np, project, h, 1, fx, fy, &
                      tq, sums1, f_keep)
      call pair_sums(sums1, tally)
      return
    end if
    call keep_loads(loads, nb)
    sums = block_sums(tally, nb)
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
    call add_loads(loads, fx, fy, tq, 1)
    do b = 2, nb
      call add_sums(sums(1), sums(b))
    end do
    call pair_sums(sums(1), tally)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call block_range(np, nb, b, first, last)
      if (b == 1) then
        call disc_pairs(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, first, last, project, h, 1, &
                        fx, fy, tq, sums(b), f_keep)
      else
        call open_load(loads(b), pairs, first, last, 3)
        call disc_pairs(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, first, last, project, h, &
                        loads(b)%lo, loads(b)%f(:, 1), loads(b)%f(:, 2), loads(b)%f(:, 3), &
                        sums(b), f_keep)
      end if
    end subroutine run_block
  end subroutine pair_contacts

  !> The disc pairs first:last of the list (pair_contacts): their forces and torques
  !! added to fx, fy, tq (granules lo, lo + 1, ...), their sums added to `sums`.
  subroutine disc_pairs(law, p, zh, zv, vh, vv, om, xi, dxi, pairs, first, last, project, &
                        h, lo, fx, fy, tq, sums, f_keep)
    type(contact_t), intent(in) :: law               !! (made again per pair when unequal)
    type(particles_t), intent(in) :: p               !! radii, masses
    real(wp), intent(in), contiguous :: zh(:), zv(:), vh(:), vv(:), om(:)
    real(wp), intent(inout), contiguous :: xi(:)      !! slip springs of the slots [m]
    real(wp), intent(inout), contiguous :: dxi(:)     !! their rates [m/s]
    integer, intent(in) :: pairs(:, :), first, last
    logical, intent(in) :: project
    real(wp), intent(in) :: h                         !! advance the springs by slip*h [s]
    integer, intent(in) :: lo                         !! the first granule of the loads
    real(wp), intent(inout), contiguous :: fx(lo:), fy(lo:), tq(lo:)   !! [N], [N], [N m]
    type(contact_sums_t), intent(inout) :: sums    !! (a block's: kept in acc meanwhile)
    type(contact_sums_t) :: acc                     !! (a local, in registers, not shared)
    !> (ft, fn - fel) [N] of each closed contact and its normal (nx, ny) [-] and distance
    !! d [m], kept when allocated (Verlet, n_keep_2d entries)
    real(wp), intent(inout), allocatable :: f_keep(:, :)
    type(geometry_t) :: g
    type(contact_t) :: lw                             !! the law of the pair in hand
    !> a run of pairs' centre offsets (i - j) [m], squared distances [m^2], distances [m]
    !! and their reciprocals [1/m], made ahead of the run's contacts
    real(wp) :: cdx(PAIRS_AHEAD), cdz(PAIRS_AHEAD), cd2(PAIRS_AHEAD), cd(PAIRS_AHEAD), &
      cinv(PAIRS_AHEAD)
    real(wp) :: reach, ddelta, dvx, dvy, fn, fel, s, ft, fxk, fyk, ri, rj, pw
    integer :: k, i, j, k0, c
    logical :: uniform
    acc = sums
    uniform = p%uniform
    lw = law
    do k0 = first, last, PAIRS_AHEAD
      ! the distances of the run first: their square roots and divisions, independent of
      ! one another, overlap, where one pair's would hold up its contact's arithmetic
      do k = k0, min(last, k0 + PAIRS_AHEAD - 1)
        c = k - k0 + 1
        i = pairs(1, k); j = pairs(2, k)
        cdx(c) = zh(i) - zh(j); cdz(c) = zv(i) - zv(j)
        cd2(c) = cdx(c)*cdx(c) + cdz(c)*cdz(c)
        cd(c) = sqrt(cd2(c)); cinv(c) = 1.0_wp/cd(c)
      end do
      do k = k0, min(last, k0 + PAIRS_AHEAD - 1)
        c = k - k0 + 1
        i = pairs(1, k); j = pairs(2, k)
        if (uniform) then
          ri = p%radius(1); rj = ri
        else
          ri = p%radius(i); rj = p%radius(j)
        end if
        reach = ri + rj
        if (cd2(c) >= reach*reach) then
          if (project .and. xi(k) /= 0.0_wp) then
            if (.not. uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
            call release(lw, xi(k), acc%shed)
          end if
          if (allocated(f_keep)) f_keep(1:2, k) = 0.0_wp   ! open: ft = fn - fel = 0
          cycle
        end if
        if (.not. uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
        g = pair_geometry(ri, rj, cdx(c), cdz(c), cd(c), cinv(c))
        dvx = vh(i) - vh(j); dvy = vv(i) - vv(j)
        ddelta = -(dvx*g%nx + dvy*g%ny)
        ! slip along t = (-n_y, n_x): arm_i om_i + arm_j om_j, written as
        ! (d (om_i + om_j) + (r_i - r_j)(om_i - om_j))/2
        s = -dvx*g%ny + dvy*g%nx - 0.5_wp*(g%d*(om(i) + om(j)) + (ri - rj)*(om(i) - om(j)))
        call contact_force(lw, project, h, g%delta, ddelta, s, xi(k), dxi(k), fn, fel, ft, pw, &
                           acc%shed)
        if (allocated(f_keep)) f_keep(:, k) = [ft, fn - fel, g%nx, g%ny, g%d]
        fxk = fn*g%nx - ft*g%ny; fyk = fn*g%ny + ft*g%nx
        fx(i) = fx(i) + fxk; fy(i) = fy(i) + fyk
        fx(j) = fx(j) - fxk; fy(j) = fy(j) - fyk
        tq(i) = tq(i) - g%arm_i*ft; tq(j) = tq(j) - g%arm_j*ft
        call book(acc, fn, fel, ddelta, pw)
        if (acc%measure) &
          call book_measures(acc, contact_energy(lw, g%delta, fel, xi(k)), g%delta, i)
      end do
    end do
    sums = acc
  end subroutine disc_pairs

  !> Sphere-sphere contacts of law `law` (made again per pair for unequal spheres) on the
  !! pair list: forces f (n, 3) [N] and torques tq (n, 3) [N m] added, the slip springs'
  !! rates into dxi (3, np) (with `project`, the springs xi turned into the tangent plane
  !! and brought within the cap first), ledger rates and stored energy into `tally`;
  !! with h > 0 [s] (Verlet) the springs advance by vt h first and what the power pass
  !! needs of each closed contact goes into f_keep (n_keep, np) when allocated.  The list
  !! is cut into fixed blocks that threads share (gd_blocks).
  subroutine sphere_pair_contacts(law, p, x, v, w, xi, dxi, pairs, np, project, h, f, tq, &
                                  tally, f_keep, loads)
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
    type(block_load_t), intent(inout), allocatable :: loads(:)   !! the blocks', kept by the caller
    type(contact_sums_t), allocatable :: sums(:)
    type(contact_sums_t) :: sums1                   !! (one block's)
    integer :: nb, b
    nb = block_count(np, PAIRS_PER_BLOCK)
    if (nb == 1) then                  ! one block: the plain loop, nothing shared
      sums1 = start_sums(tally)
      call sphere_pairs(law, p, x, v, w, xi, dxi, pairs, 1, np, project, h, 1, f, tq, sums1, &
                        f_keep)
      call pair_sums(sums1, tally)
      return
    end if
    call keep_loads(loads, nb)
    sums = block_sums(tally, nb)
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
    call add_loads(loads, f(:, 1), f(:, 2), f(:, 3), 1)
    call add_loads(loads, tq(:, 1), tq(:, 2), tq(:, 3), 4)
    do b = 2, nb
      call add_sums(sums(1), sums(b))
    end do
    call pair_sums(sums(1), tally)
  contains
    !> Block b of the loop (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call block_range(np, nb, b, first, last)
      if (b == 1) then
        call sphere_pairs(law, p, x, v, w, xi, dxi, pairs, first, last, project, h, 1, f, tq, &
                          sums(b), f_keep)
      else
        call open_load(loads(b), pairs, first, last, 6)
        call sphere_pairs(law, p, x, v, w, xi, dxi, pairs, first, last, project, h, loads(b)%lo, &
                          loads(b)%f(:, 1:3), loads(b)%f(:, 4:6), sums(b), f_keep)
      end if
    end subroutine run_block
  end subroutine sphere_pair_contacts

  !> The sphere pairs first:last of the list (sphere_pair_contacts): forces and torques
  !! added to f, tq (granules lo, lo + 1, ...), their sums added to `sums`.
  subroutine sphere_pairs(law, p, x, v, w, xi, dxi, pairs, first, last, project, h, lo, f, tq, &
                          sums, f_keep)
    type(contact_t), intent(in) :: law
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: x(:, :), v(:, :), w(:, :)   !! (n, 3) [m], [m/s], [rad/s]
    real(wp), intent(inout), contiguous :: xi(:, :), dxi(:, :)      !! (3, np) [m], [m/s]
    integer, intent(in) :: pairs(:, :), first, last
    logical, intent(in) :: project
    real(wp), intent(in) :: h
    integer, intent(in) :: lo                                       !! the loads' first granule
    real(wp), intent(inout), contiguous :: f(lo:, :), tq(lo:, :)    !! (granules, 3)
    type(contact_sums_t), intent(inout) :: sums    !! (a block's: kept in acc meanwhile)
    type(contact_sums_t) :: acc                     !! (a local, in registers, not shared)
    real(wp), intent(inout), allocatable :: f_keep(:, :)
    type(contact_t) :: lw
    real(wp) :: d(3), n(3), dv(3), rot(3), vt(3), ft(3), fk(3), nxf(3)
    real(wp) :: d2, dist, ri, rj, delta, arm_i, arm_j, ddelta, fn, fel, pw
    integer :: k, i, j
    acc = sums
    lw = law
    do k = first, last
      i = pairs(1, k); j = pairs(2, k)
      d = x(i, 1:3) - x(j, 1:3)
      d2 = d(1)**2 + d(2)**2 + d(3)**2
      ri = p%radius(i); rj = p%radius(j)
      if (d2 >= (ri + rj)**2) then         ! open: its spring, if any, relaxes
        if (project .and. any(xi(1:3, k) /= 0.0_wp)) then
          if (.not. p%uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
          call release(lw, xi(1:3, k), acc%shed)
        end if
        if (allocated(f_keep)) f_keep(8, k) = 0.0_wp     ! open: its arm says so
        cycle
      end if
      if (.not. p%uniform) lw = law_for(law, reduced(ri, rj), reduced(p%mass(i), p%mass(j)))
      dist = sqrt(d2)
      n = d*(1.0_wp/dist)                  ! (one reciprocal for the three components)
      delta = (ri + rj) - dist
      arm_i = 0.5_wp*(dist + (ri - rj)); arm_j = 0.5_wp*(dist + (rj - ri))
      dv = v(i, 1:3) - v(j, 1:3)
      ddelta = -(dv(1)*n(1) + dv(2)*n(2) + dv(3)*n(3))
      rot = arm_i*w(i, 1:3) + arm_j*w(j, 1:3)
      vt = dv - cross(rot, n) + ddelta*n
      call contact_force(lw, project, h, delta, ddelta, vt, n, xi(1:3, k), dxi(1:3, k), fn, fel, &
                         ft, pw, acc%shed)
      if (allocated(f_keep)) f_keep(1:n_keep, k) = [ft, fn - fel, n, arm_i, arm_j]
      fk = fn*n + ft
      f(i, 1:3) = f(i, 1:3) + fk; f(j, 1:3) = f(j, 1:3) - fk
      nxf = cross(n, ft)
      tq(i, 1:3) = tq(i, 1:3) - arm_i*nxf; tq(j, 1:3) = tq(j, 1:3) - arm_j*nxf
      call book(acc, fn, fel, ddelta, pw)
      if (acc%measure) call book_measures(acc, contact_energy(lw, delta, fel, xi(1:3, k)), delta, i)
    end do
    sums = acc
  end subroutine sphere_pairs

  !> Verlet: the disc contacts' friction and damping powers moved from the evaluation's
  !! velocities to the step's end, v + hh dv/dt (hh = dt/2): each closed contact adds
  !! -ft (slip rate of the accelerations) hh and (fn - fel) (approach rate of them) hh,
  !! in the slip and approach of pair_contacts (f_keep from it: the normal and distance
  !! of each contact as it saw them; ah, av, al the rates).
  subroutine pair_powers_at_end(uniform, rad, ah, av, al, pairs, np, f_keep, hh, tally)
    logical, intent(in) :: uniform
    real(wp), intent(in), contiguous :: rad(:)                 !! [m]
    real(wp), intent(in), contiguous :: ah(:), av(:), al(:)    !! [m/s^2], [rad/s^2]
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in), contiguous :: f_keep(:, :)   !! (ft, fn - fel, nx, ny, d)
    real(wp), intent(in) :: hh               !! [s]
    type(tally_t), intent(inout) :: tally
    real(wp) :: p_normal(MAX_BLOCKS), p_friction(MAX_BLOCKS)   !! of each block [W]
    integer :: nb, b
    nb = block_count(np, PAIRS_PER_BLOCK)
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
    tally%p_normal_granule = tally%p_normal_granule + p_normal(1)
    tally%p_friction_granule = tally%p_friction_granule + p_friction(1)
  contains
    !> Block b of the pass (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call block_range(np, nb, b, first, last)
      call disc_pair_powers(uniform, rad, ah, av, al, pairs, first, last, f_keep, hh, &
                            p_normal(b), p_friction(b))
    end subroutine run_block
  end subroutine pair_powers_at_end

  !> The powers at the step's end of the disc pairs first:last (pair_powers_at_end):
  !! p_n, p_f [W] summed from zero in their order.
  subroutine disc_pair_powers(uniform, rad, ah, av, al, pairs, first, last, f_keep, hh, p_n, p_f)
    logical, intent(in) :: uniform
    real(wp), intent(in), contiguous :: rad(:), ah(:), av(:), al(:)
    integer, intent(in) :: pairs(:, :), first, last
    real(wp), intent(in), contiguous :: f_keep(:, :)
    real(wp), intent(in) :: hh
    real(wp), intent(out) :: p_n, p_f                !! [W]
    real(wp) :: pn, pf                               !! (in registers, not shared)
    real(wp) :: ri, rj, nx, ny, dax, day, sa, da
    integer :: k, i, j
    pn = 0.0_wp; pf = 0.0_wp
    do k = first, last
      if (f_keep(1, k) == 0.0_wp .and. f_keep(2, k) == 0.0_wp) cycle
      i = pairs(1, k); j = pairs(2, k)
      if (uniform) then
        ri = rad(1); rj = ri
      else
        ri = rad(i); rj = rad(j)
      end if
      nx = f_keep(3, k); ny = f_keep(4, k)
      dax = ah(i) - ah(j); day = av(i) - av(j)
      da = -(dax*nx + day*ny)
      sa = -dax*ny + day*nx - 0.5_wp*(f_keep(5, k)*(al(i) + al(j)) + (ri - rj)*(al(i) - al(j)))
      pf = pf - f_keep(1, k)*sa*hh
      pn = pn + f_keep(2, k)*da*hh
    end do
    p_n = pn; p_f = pf
    end subroutine disc_pair_powers

  !> Verlet: the sphere contacts' powers moved to the step's end as pair_powers_at_end:
  !! each closed contact adds -F_t . (slip rate of the accelerations) hh and (fn - fel)
  !! (their approach rate) hh; a (n, 3) [m/s^2], al (n, 3) [rad/s^2] the rates, f_keep
  !! from sphere_pair_contacts.
  subroutine sphere_pair_powers_at_end(p, x, a, al, pairs, np, f_keep, hh, tally)
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: x(:, :), a(:, :), al(:, :)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(in), contiguous :: f_keep(:, :)
    real(wp), intent(in) :: hh
    type(tally_t), intent(inout) :: tally
    real(wp) :: p_normal(MAX_BLOCKS), p_friction(MAX_BLOCKS)   !! of each block [W]
    integer :: nb, b
    nb = block_count(np, PAIRS_PER_BLOCK)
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
    tally%p_normal_granule = tally%p_normal_granule + p_normal(1)
    tally%p_friction_granule = tally%p_friction_granule + p_friction(1)
  contains
    !> Block b of the pass (gd_blocks), its contacts in their order.
    subroutine run_block(b)
      integer, intent(in) :: b
      integer :: first, last
      call block_range(np, nb, b, first, last)
      call sphere_pair_powers(a, al, pairs, first, last, f_keep, hh, p_normal(b), p_friction(b))
    end subroutine run_block
  end subroutine sphere_pair_powers_at_end

  !> The powers at the step's end of the sphere pairs first:last
  !! (sphere_pair_powers_at_end): p_n, p_f [W] summed from zero in their order.
  subroutine sphere_pair_powers(a, al, pairs, first, last, f_keep, hh, p_n, p_f)
    real(wp), intent(in), contiguous :: a(:, :), al(:, :)
    integer, intent(in) :: pairs(:, :), first, last
    real(wp), intent(in), contiguous :: f_keep(:, :)
    real(wp), intent(in) :: hh
    real(wp), intent(out) :: p_n, p_f                !! [W]
    real(wp) :: pn, pf                               !! (in registers, not shared)
    real(wp) :: n(3), da(3), sa(3), dn
    integer :: k, i, j
    pn = 0.0_wp; pf = 0.0_wp
    do k = first, last
      if (f_keep(8, k) == 0.0_wp) cycle           ! open (a closed contact has a_i > 0)
      i = pairs(1, k); j = pairs(2, k)
      n = f_keep(5:7, k)
      da = a(i, 1:3) - a(j, 1:3)
      dn = -(da(1)*n(1) + da(2)*n(2) + da(3)*n(3))
      sa = da - cross(f_keep(8, k)*al(i, 1:3) + f_keep(9, k)*al(j, 1:3), n) + dn*n
      pf = pf - (f_keep(1, k)*sa(1) + f_keep(2, k)*sa(2) + f_keep(3, k)*sa(3))*hh
      pn = pn + f_keep(4, k)*dn*hh
    end do
    p_n = pn; p_f = pf
    end subroutine sphere_pair_powers

  pure function cross(a, b) result(c)
    real(wp), intent(in) :: a(3), b(3)
    real(wp) :: c(3)
    c = [a(2)*b(3) - a(3)*b(2), a(3)*b(1) - a(1)*b(3), a(1)*b(2) - a(2)*b(1)]
  end function cross
end module gd_pair_contacts
