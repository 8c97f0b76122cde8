!> The equations of motion: the state's rate from the drive (gd_drive), the contacts
!! between granules (gd_pair_contacts) and with the container's walls
!! (gd_wall_contacts), both through one contact law (gd_contact), and the torques of
!! its rolling and twisting resistance when it has them (gd_torque_contacts), the primary system
!! (paper Eq. 1, horizontal or vertical), and the rates of the ledger and the force
!! fundamentals (gd_ledger).  `dynamics_t` holds everything they need.
module gd_dynamics
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group
  use gd_fields, only: fields_t, describe, check_nonneg
  use gd_state, only: layout_t, view_t, view, container_of
  use gd_stage, only: stage_t, take3
  use gd_particles, only: particles_t
  use gd_container, only: container_t
  use gd_contact, only: contact_t, tally_t, law_for
  use gd_geometry, only: reduced, wall_reduced
  use gd_tangential, only: stored_energy, stored_energy_of, has_history, FRICTION_MINDLIN
  use gd_blocks, only: sum_of_squares, fill, block_load_t
  use gd_primary, only: primary_t
  use gd_drive, only: drive_t, drive_motion, container_motion, frame_acceleration, &
    DRIVE_CONTAINER
  use gd_ledger, only: ledger_rates, impulse_rates, book_shed
  use gd_pair_contacts, only: pair_contacts, sphere_pair_contacts, pair_powers_at_end, &
    sphere_pair_powers_at_end, n_keep, n_keep_2d
  use gd_wall_contacts, only: wall_contacts, sphere_wall_contacts, wall_powers_at_end, &
    sphere_wall_powers_at_end
  use gd_torque_contacts, only: pair_torques, sphere_pair_torques, wall_torques, &
    sphere_wall_torques, pair_torque_powers_at_end, sphere_pair_torque_powers_at_end, &
    wall_torque_powers_at_end, sphere_wall_torque_powers_at_end
  implicit none
  private
  public :: dynamics_t, dynamics_fields, gravity_namelist, rhs, container_offset, n_diag
  public :: slip_spring_energies, rhs_scratch_t

  integer, parameter :: n_diag = 6   !! entries of rhs's diagnostics

  !> The arrays of the bed's size that a force evaluation fills, kept by the stepper from
  !! step to step.  Allocated and freed at each evaluation, an array of more than the C
  !! library's 32 MiB (Verlet's per-contact forces of some 80,000 spheres) is mapped fresh
  !! from the system each time and costs a page fault every 4 KiB it is written: at
  !! 1,000,000 spheres more time than the step's arithmetic.
  type :: rhs_scratch_t
    real(wp), allocatable :: f3(:, :), tq3(:, :)   !! spheres: force [N], torque [N m] (n, 3)
    real(wp), allocatable :: f2(:, :)    !! discs: force x, y [N] and torque [N m] (n, 3)
    !> velocity Verlet: each closed contact's forces and torques for its powers at the
    !! step's end (allocated only in the evaluations that advance the springs)
    real(wp), allocatable :: f_pair(:, :), f_wall(:, :, :), t_pair(:, :), t_wall(:, :, :)
    type(block_load_t), allocatable :: loads(:)   !! the pair blocks' loads (gd_blocks)
  end type rhs_scratch_t

  !> Everything the equations of motion need.
  type :: dynamics_t
    type(particles_t) :: p              !! the granules: radius, mass, inertia
    type(container_t) :: box            !! the container and its walls
    type(contact_t) :: wall, gran       !! the contact laws granule-wall and granule-granule
    type(primary_t) :: primary          !! M, K, C, its axis and rest position
    type(drive_t) :: drive              !! the prescribed motion
    type(layout_t) :: s                 !! where each part of the state vector is
    real(wp) :: g = 9.81_wp             !! gravity [m/s^2]
  end type dynamics_t

contains

  subroutine dynamics_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'run', 'gravity', 'm/s^2', '>= 0', '', 'g')
  end subroutine dynamics_fields

  !> Read (nml) or write (echo) the gravity [m/s^2] of &run, checked when read.
  subroutine gravity_namelist(g, err, nml, echo)
    real(wp), intent(inout) :: g
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp) :: gravity
    namelist /run/ gravity
    character(len=:), allocatable :: lines(:)
    character(len=msg_len) :: iomsg
    integer :: ios, u
    gravity = g
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=run)
      call echo_group(echo, u)
      return
    end if
    call group_slice(nml, 'run', 'gravity', lines)
    iomsg = ''
    read (lines, nml=run, iostat=ios, iomsg=iomsg)
    call nml_status('run', 'gravity', ios, iomsg, err, lines)
    g = gravity
  end subroutine gravity_namelist

  !> Where the container is at time t in state y [m] (x, y, z): along the primary's axis
  !! the state's position or the prescribed motion (held where y has it with `fixed`).
  function container_offset(dyn, t, y, fixed) result(c)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: t
    real(wp), intent(in) :: y(:)
    logical, intent(in) :: fixed
    real(wp) :: c(3)
    real(wp) :: x_m, v_m, um, vm, am
    call container_of(dyn%s, y, x_m, v_m)
    call container_motion(dyn%drive, dyn%primary, t, x_m, v_m, fixed, um, vm, am)
    c = 0.0_wp; c(merge(2, 1, dyn%primary%vertical)) = um
  end function container_offset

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
  !! energy [J], largest overlap [m], its granule, container acceleration along the axis [m/s^2]],
  !! when asked for (a sample): without it the contacts do not sum their elastic energy
  !! nor look for the largest overlap.
  !! With `near` (gd_wall_list) only those granules are looked at for wall contacts, and
  !! only their wall springs' rates are written; without it, every granule.  With
  !! `stage` (RK4, gd_stage) the granules' rates go to the stage's arithmetic instead of
  !! dy (whose granule block is then left as it was).
  subroutine rhs(dyn, t, y, dy, pairs, np, fixed, project, diag, advance, near, stage, scratch)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: t
    real(wp), intent(inout), target, contiguous :: y(:)
    real(wp), intent(out), target, contiguous :: dy(:)
    integer, intent(in) :: pairs(:, :), np
    logical, intent(in) :: fixed, project
    real(wp), intent(out), optional :: diag(n_diag)
    real(wp), intent(in), optional :: advance   !! h [s]: advance the springs by slip*h first
    integer, intent(in), optional, target, contiguous :: near(:)   !! may meet a wall, increasing
    type(stage_t), intent(in), optional :: stage   !! RK4's stage, for the granules' rates
    type(rhs_scratch_t), intent(inout), optional, target :: scratch   !! the caller's, kept
    !> discs: force [N] and torque [N m] on each (the scratch's f2)
    real(wp), pointer, contiguous :: fx(:), fy(:), tq(:)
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
    !> the scratch when the caller keeps none (allocatable: an evaluation with the caller's
    !! neither builds nor frees one)
    type(rhs_scratch_t), allocatable, target :: own
    type(rhs_scratch_t), pointer :: sc
    real(wp), pointer, contiguous :: f3(:, :), tq3(:, :)   !! spheres: force [N], torque [N m] (n, 3)
    real(wp), pointer, contiguous :: x3(:, :), v3(:, :), w3(:, :), a3(:, :), al3(:, :)
    integer, pointer, contiguous :: listed(:)   !! the granules looked at for wall contacts
    integer, allocatable, target :: every(:)    !! (without `near`: all of them)
    integer :: i
    h = 0.0_wp
    if (present(advance)) h = advance
    tally%measure = present(diag)
    if (present(near)) then
      listed => near
    else
      every = [(i, i = 1, dyn%p%n)]
      listed => every
    end if

    call view(dyn%s, y, np, s); call view(dyn%s, dy, np, r)
    if (present(scratch)) then
      sc => scratch
    else
      allocate (own)
      sc => own
    end if
    call make_room(dyn, size(pairs, 2), h > 0.0_wp, sc)
    xb = 0.0_wp; vb = 0.0_wp; ab = 0.0_wp
    a_frame = frame_acceleration(dyn%drive, t, fixed)
    if (.not. dyn%drive%measured .and. .not. fixed .and. dyn%drive%kind /= DRIVE_CONTAINER) &
      call drive_motion(dyn%drive, t, xb, vb, ab)
    call container_motion(dyn%drive, dyn%primary, t, s%x_m, s%v_m, fixed, um, vm, am)
    if (dyn%drive%measured .and. dyn%drive%kind == DRIVE_CONTAINER) then   ! it rests in its own frame
      vm = 0.0_wp; am = a_frame
    end if
    axis = merge(2, 1, dyn%primary%vertical)
    c = 0.0_wp; cv = 0.0_wp
    c(axis) = um; cv(axis) = vm
    ! slip rates of open contacts (walls': below); velocity Verlet advances the spheres'
    ! springs inside the contacts and never reads their rates: those of open pairs unset
    call fill(r%xi_pair, 0.0_wp)
    if (h == 0.0_wp .and. size(r%xi_pair3) > 0) call fill(r%pair_histories, 0.0_wp)
    if (dyn%gran%turns) r%torque_pair = 0.0_wp  ! (and the rates of their torque laws' springs)
    if (dyn%p%dim == 3) then
      f3 => sc%f3; tq3 => sc%tq3
      call sphere_body_loads(dyn, a_frame, f3, tq3)
      call columns(s, x3, v3, w3)
      call sphere_pair_contacts(dyn%gran, dyn%p, x3, v3, w3, s%xi_pair3, r%xi_pair3, pairs, np, &
                                project, h, f3, tq3, tally, sc%f_pair, sc%loads)
      call sphere_wall_contacts(dyn%wall, dyn%box%walls, dyn%p, listed, x3, v3, w3, s%xi_wall3, r%xi_wall3, &
                                c, cv, project, h, f3, tq3, fg, tally, sc%f_wall)
      if (dyn%gran%turns) call sphere_pair_torques(dyn%gran, dyn%p, x3, v3, w3, s%torque_pair, &
        r%torque_pair, pairs, np, project, h, tq3, tally, sc%t_pair)
      if (dyn%wall%turns) call sphere_wall_torques(dyn%wall, dyn%box%walls, dyn%p, listed, x3, v3, &
        w3, s%torque_wall, r%torque_wall, c, cv, project, h, tq3, tally, sc%t_wall)
    else
      fx => sc%f2(:, 1); fy => sc%f2(:, 2); tq => sc%f2(:, 3)
      call disc_body_loads(dyn, a_frame, fx, fy, tq)
      call pair_contacts(dyn%gran, dyn%p, s%z_h, s%z_v, s%v_h, s%v_v, s%omega, s%xi_pair, &
                         r%xi_pair, pairs, np, project, h, fx, fy, tq, tally, sc%f_pair, &
                         sc%loads)
      call wall_contacts(dyn%wall, dyn%box%walls, dyn%p, dyn%p%radius, listed, s%z_h, s%z_v, s%v_h, s%v_v, &
                         s%omega, s%xi_wall, r%xi_wall, c(1:2), cv(1:2), project, h, fx, fy, tq, &
                         fg(1), fg(2), tally, sc%f_wall)
      fg(3) = 0.0_wp
      if (dyn%gran%turns) call pair_torques(dyn%gran, dyn%p, s%z_h, s%z_v, s%v_h, s%v_v, s%omega, &
        s%torque_pair, r%torque_pair, pairs, np, project, h, tq, tally, sc%t_pair)
      if (dyn%wall%turns) call wall_torques(dyn%wall, dyn%box%walls, dyn%p, listed, s%z_h, s%z_v, &
        s%v_h, s%v_v, s%omega, s%torque_wall, r%torque_wall, c(1:2), cv(1:2), project, h, tq, &
        tally, sc%t_wall)
    end if

    ! the container along its axis: paper Eq. 1 (base drive) or the prescribed motion
    f_axis = fg(axis)
    x = um - xb; xd = vm - vb
    if (fixed) then
      r%x_m = 0.0_wp; r%v_m = 0.0_wp; am = 0.0_wp
    else if (dyn%drive%kind == DRIVE_CONTAINER .and. dyn%drive%measured) then   ! the frame's walls rest
      r%x_m = 0.0_wp; r%v_m = 0.0_wp
    else if (dyn%drive%kind == DRIVE_CONTAINER) then
      r%x_m = vm; r%v_m = am
    else      ! paper Eq. 1; in a measured frame x = u_m, with the pseudo-force -M a
      am = (-dyn%primary%K*x - dyn%primary%C*xd + f_axis - merge(dyn%primary%M*dyn%g, 0.0_wp, &
        dyn%primary%vertical) - dyn%primary%M*a_frame)/dyn%primary%M
      r%x_m = vm; r%v_m = am
      am = am + a_frame            ! reported: the container's absolute acceleration
    end if
    ! the accelerations, into the rate; RK4 takes the granules' rates, three columns at a
    ! time, into its stage
    if (dyn%p%dim == 3) then
      call columns(r, a3, al3)
      call sphere_accelerations(dyn%p, f3, tq3, a3, al3)
      if (present(stage)) then
        call take3(stage, 1, v3(:, 1), v3(:, 2), v3(:, 3))
        call take3(stage, 4, a3(:, 1), a3(:, 2), a3(:, 3))
        call take3(stage, 7, al3(:, 1), al3(:, 2), al3(:, 3))
      else if (h == 0.0_wp) then   ! (Verlet, h > 0, drifts by the velocities themselves)
        r%z_h = s%v_h; r%z_v = s%v_v; r%z_d = s%v_d
      end if
    else
      call disc_accelerations(dyn%p, fx, fy, tq, r%v_h, r%v_v, r%omega)
      if (present(stage)) then
        call take3(stage, 1, s%v_h, s%v_v, s%omega)
        call take3(stage, 4, r%v_h, r%v_v, r%omega)
      else if (h == 0.0_wp) then
        r%z_h = s%v_h; r%z_v = s%v_v; r%theta = s%omega
      end if
    end if
    if (h > 0.0_wp) then
      ! Verlet applies these forces over two half kicks, in which the velocities end at
      ! the step's end: their work on the bodies is h F . v(t + h) exactly, v(t + h) =
      ! v + (h/2) dv/dt, so the contacts' powers are booked at those velocities.  The
      ! walls' acceleration is the container's as kicked (the base drive; a prescribed
      ! or held container's walls move at the velocity the contacts saw).
      ac = 0.0_wp
      if (.not. fixed .and. dyn%drive%kind /= DRIVE_CONTAINER) ac = r%v_m
      ca = 0.0_wp; ca(axis) = ac
      if (dyn%p%dim == 3) then
        call sphere_pair_powers_at_end(dyn%p, x3, a3, al3, pairs, np, sc%f_pair, 0.5_wp*h, tally)
        call sphere_wall_powers_at_end(dyn%box%walls, listed, x3, a3, al3, c, ca, sc%f_wall, 0.5_wp*h, &
                                       tally)
        if (dyn%gran%turns) call sphere_pair_torque_powers_at_end(al3, pairs, np, sc%t_pair, 0.5_wp*h, &
                                                                  tally)
        if (dyn%wall%turns) call sphere_wall_torque_powers_at_end(dyn%box%walls, listed, al3, sc%t_wall, &
                                                                  0.5_wp*h, tally)
      else
        call pair_powers_at_end(dyn%p%uniform, dyn%p%radius, r%v_h, r%v_v, r%omega, pairs, np, &
                                sc%f_pair, 0.5_wp*h, tally)
        call wall_powers_at_end(dyn%box%walls, dyn%p%radius, listed, s%z_h, s%z_v, r%v_h, r%v_v, r%omega, &
                                c(1:2), ca(1:2), sc%f_wall, 0.5_wp*h, tally)
        if (dyn%gran%turns) call pair_torque_powers_at_end(r%omega, pairs, np, sc%t_pair, 0.5_wp*h, tally)
        if (dyn%wall%turns) call wall_torque_powers_at_end(dyn%box%walls, listed, r%omega, sc%t_wall, &
                                                           0.5_wp*h, tally)
      end if
    end if
    if (h > 0.0_wp) then      ! Verlet: forces times the velocities at the step's end
      if (dyn%primary%vertical) then
        call ledger_rates(dyn%drive, dyn%primary, dyn%p, fixed, x, xd, vb, vm, f_axis, &
                          a_frame, s%v_v, tally, r%ledger, xd_end=xd + 0.5_wp*h*r%v_m, &
                          vm_end=vm + 0.5_wp*h*r%v_m, a_axis=r%v_v, hh=0.5_wp*h)
      else
        call ledger_rates(dyn%drive, dyn%primary, dyn%p, fixed, x, xd, vb, vm, f_axis, &
                          a_frame, s%v_h, tally, r%ledger, xd_end=xd + 0.5_wp*h*r%v_m, &
                          vm_end=vm + 0.5_wp*h*r%v_m, a_axis=r%v_h, hh=0.5_wp*h)
      end if
    else if (dyn%primary%vertical) then
      call ledger_rates(dyn%drive, dyn%primary, dyn%p, fixed, x, xd, vb, vm, f_axis, a_frame, &
                        s%v_v, tally, r%ledger)
    else
      call ledger_rates(dyn%drive, dyn%primary, dyn%p, fixed, x, xd, vb, vm, f_axis, a_frame, &
                        s%v_h, tally, r%ledger)
    end if
    call impulse_rates(dyn%drive%omega, t, fixed, f_axis, r%impulse)
    if (project) call book_shed(tally, s%ledger)
    if (present(diag)) diag = [fg(1), fg(2), tally%u_el, tally%dmax, real(tally%imax, wp), am]
  end subroutine rhs

  !> The scratch sized for the bed and a pair list of `capacity` slots: the granules' loads,
  !! and Verlet's per-contact forces when the evaluation advances the springs (`keep`),
  !! not otherwise (the contacts keep them exactly when they are allocated).  Allocated
  !! only where the shape changes: a step of a long run allocates none of them.
  subroutine make_room(dyn, capacity, keep, sc)
    type(dynamics_t), intent(in) :: dyn
    integer, intent(in) :: capacity
    logical, intent(in) :: keep
    type(rhs_scratch_t), intent(inout) :: sc
    integer :: n, turn
    n = dyn%p%n
    turn = merge(3, 1, dyn%p%dim == 3)        ! a torque's components
    if (dyn%p%dim == 3) then
      call fit2(sc%f3, n, 3); call fit2(sc%tq3, n, 3)
    else
      call fit2(sc%f2, n, 3)
    end if
    if (.not. keep) then
      if (allocated(sc%f_pair)) deallocate (sc%f_pair, sc%f_wall)
      if (allocated(sc%t_pair)) deallocate (sc%t_pair)
      if (allocated(sc%t_wall)) deallocate (sc%t_wall)
      return
    end if
    ! (the contacts write every entry of a closed contact, and of an open one the entries
    ! the power passes test: spheres the first arm, discs ft and fn - fel)
    if (dyn%p%dim == 3) then
      call fit2(sc%f_pair, n_keep, capacity); call fit3(sc%f_wall, n_keep, dyn%s%wall_slots, n)
    else
      call fit2(sc%f_pair, n_keep_2d, capacity); call fit3(sc%f_wall, 2, dyn%s%wall_slots, n)
    end if
    if (dyn%gran%turns) call fit2(sc%t_pair, turn, capacity)
    if (dyn%wall%turns) call fit3(sc%t_wall, turn, dyn%s%wall_slots, n)
  contains
    subroutine fit2(a, n1, n2)
      real(wp), intent(inout), allocatable :: a(:, :)
      integer, intent(in) :: n1, n2
      if (allocated(a)) then
        if (all(shape(a) == [n1, n2])) return
        deallocate (a)
      end if
      allocate (a(n1, n2))
    end subroutine fit2
    subroutine fit3(a, n1, n2, n3)
      real(wp), intent(inout), allocatable :: a(:, :, :)
      integer, intent(in) :: n1, n2, n3
      if (allocated(a)) then
        if (all(shape(a) == [n1, n2, n3])) return
        deallocate (a)
      end if
      allocate (a(n1, n2, n3))
    end subroutine fit3
  end subroutine make_room

  !> The loads on the discs before their contacts (frame_load): forces fx, fy [N], no
  !! torque tq [N m].  One pass over the discs on one thread: a pass this light costs
  !! less than waking a second thread for it (benchmarks/bench_region_cost.py).
  subroutine disc_body_loads(dyn, a_frame, fx, fy, tq)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: a_frame                   !! [m/s^2]
    real(wp), intent(out), contiguous :: fx(:), fy(:), tq(:)
    integer :: i
    do i = 1, size(fx)
      call frame_load(dyn, a_frame, dyn%p%mass(i), fx(i), fy(i))
      tq(i) = 0.0_wp
    end do
  end subroutine disc_body_loads

  !> The same for spheres: forces f (n, 3) [N], no torques tq (n, 3) [N m].
  subroutine sphere_body_loads(dyn, a_frame, f, tq)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: a_frame                   !! [m/s^2]
    real(wp), intent(out), contiguous :: f(:, :), tq(:, :)
    integer :: i
    do i = 1, size(f, 1)
      call frame_load(dyn, a_frame, dyn%p%mass(i), f(i, 1), f(i, 2))
    end do
    f(:, 3) = 0.0_wp; tq = 0.0_wp
  end subroutine sphere_body_loads

  !> The load on a granule of mass m [kg] before its contacts: its weight along -y and,
  !! in a measured frame of acceleration a_frame [m/s^2], the frame's pseudo-force
  !! -m a_frame along the primary's axis (fx, fy [N]).
  pure subroutine frame_load(dyn, a_frame, m, fx, fy)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in) :: a_frame, m
    real(wp), intent(out) :: fx, fy
    fx = 0.0_wp; fy = -m*dyn%g
    if (dyn%drive%measured) then
      if (dyn%primary%vertical) then
        fy = fy - m*a_frame
      else
        fx = -m*a_frame
      end if
    end if
  end subroutine frame_load

  !> The discs' accelerations from their loads: ah = fx/m, av = fy/m [m/s^2] and
  !! al = tq/I [rad/s^2].  One pass, on one thread (as disc_body_loads).
  subroutine disc_accelerations(p, fx, fy, tq, ah, av, al)
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: fx(:), fy(:), tq(:)     !! [N], [N m]
    real(wp), intent(out), contiguous :: ah(:), av(:), al(:)
    integer :: i
    do i = 1, size(fx)
      ah(i) = fx(i)*p%inv_mass(i); av(i) = fy(i)*p%inv_mass(i); al(i) = tq(i)*p%inv_inertia(i)
    end do
  end subroutine disc_accelerations

  !> The spheres' accelerations a = f/m [m/s^2] and al = tq/I [rad/s^2], (n, 3) each.
  subroutine sphere_accelerations(p, f, tq, a, al)
    type(particles_t), intent(in) :: p
    real(wp), intent(in), contiguous :: f(:, :), tq(:, :)       !! [N], [N m]
    real(wp), intent(out), contiguous :: a(:, :), al(:, :)
    integer :: k
    do k = 1, 3
      a(:, k) = f(:, k)/p%mass; al(:, k) = tq(:, k)/p%inertia
    end do
  end subroutine sphere_accelerations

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
  !> Energy held by the slip springs of constant stiffness in a state y with np pairs in
  !! use, k_t |xi|^2/2 each with its contact's k_t: of the wall contacts (u_wall) and of
  !! the pair contacts (u_pair) [J].  (A spring whose stiffness follows the overlap,
  !! mindlin's, is its contact's: 0 here.)  With `near` (a stepper's wall list,
  !! gd_wall_list), only the listed granules' wall springs are read: the others are
  !! zero, so the sums are the same.
  subroutine slip_spring_energies(dyn, y, pairs, np, u_wall, u_pair, near)
    type(dynamics_t), intent(in) :: dyn
    real(wp), intent(in), target, contiguous :: y(:)
    integer, intent(in) :: pairs(:, :), np
    real(wp), intent(out) :: u_wall, u_pair
    integer, intent(in), optional, contiguous :: near(:)   !! increasing
    real(wp), pointer, contiguous :: xi_w(:, :), xi_p(:, :)
    type(view_t) :: sv
    type(contact_t) :: lw
    integer :: i, k, h
    u_wall = 0.0_wp; u_pair = 0.0_wp
    if (.not. (holds(dyn%wall) .or. holds(dyn%gran))) return   ! sgn, regularized, mindlin
    call view(dyn%s, y, np, sv)
    h = dyn%s%hist
    if (dyn%p%uniform) then
      u_wall = stored_energy_of(dyn%wall%tangential, sum_of_squares(sv%wall_histories, &
                                                                    h*dyn%s%wall_slots, near))
      u_pair = stored_energy_of(dyn%gran%tangential, sum_of_squares(sv%pair_histories))
      return
    end if
    xi_w(1:h*dyn%s%wall_slots, 1:dyn%p%n) => sv%wall_histories
    xi_p(1:h, 1:np) => sv%pair_histories
    if (present(near)) then
      do k = 1, size(near)
        u_wall = u_wall + wall_spring(near(k))
      end do
    else
      do i = 1, dyn%p%n
        u_wall = u_wall + wall_spring(i)
      end do
    end if
    do k = 1, np
      lw = law_for(dyn%gran, reduced(dyn%p%radius(pairs(1, k)), dyn%p%radius(pairs(2, k))), &
        reduced(dyn%p%mass(pairs(1, k)), dyn%p%mass(pairs(2, k))))
      u_pair = u_pair + stored_energy(lw%tangential, xi_p(:, k))
    end do
  contains
    !> The energy of granule g's wall springs [J].
    real(wp) function wall_spring(g) result(u)
      integer, intent(in) :: g
      type(contact_t) :: lg          !! granule g's wall law
      lg = law_for(dyn%wall, wall_reduced(dyn%p%radius(g)), wall_reduced(dyn%p%mass(g)))
      u = stored_energy(lg%tangential, xi_w(:, g))
    end function wall_spring
    !> Does the law keep a slip spring of constant stiffness?
    pure logical function holds(cp)
      type(contact_t), intent(in) :: cp
      holds = has_history(cp%tangential) .and. cp%tangential%model /= FRICTION_MINDLIN
    end function holds
  end subroutine slip_spring_energies
end module gd_dynamics
