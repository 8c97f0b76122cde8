!> The granudamp configuration: the namelist groups (docs/model.md), their defaults
!! (the built-in default case) and the one reader used by both front doors.
!!
!! The Python API hands the kernel the namelist text that `Config.to_namelist`
!! writes; the standalone solver reads the same text from a file.  Both go
!! through `read_config`, so the two can never parse a case differently.
module gd_config
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, msg_len
  implicit none
  private
  public :: config_t, read_config, write_config, real_str, int_str, bytes_text, duration_text
  public :: name_len, path_len

  integer, parameter :: name_len = 32
  integer, parameter :: path_len = 1024
  integer, parameter :: line_len = 2048
  character(len=*), parameter :: name_chars = &
    'abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_'

  !> Every field of every group, with its default.  Units are SI.
  type :: config_t
    ! &primary
    real(wp) :: mass = 20.0_wp                 !! M, container (primary) mass [kg]
    real(wp) :: stiffness = 7.1e5_wp           !! K [N/m] (30 Hz with M = 20 kg)
    real(wp) :: damping = 37.7_wp              !! C [N s/m] (0.5 % bare damping ratio)
    character(len=name_len) :: direction = 'horizontal'  !! 'horizontal' (x) | 'vertical' (y)
    ! &container
    real(wp) :: width = 0.201_wp               !! inner width l [m]
    real(wp) :: lid_height = 0.0_wp            !! lid height h [m]; <= 0: open top
    real(wp) :: wall_youngs_modulus = 206.0e9_wp   !! [Pa]
    real(wp) :: wall_poisson_ratio = 0.3_wp        !! [-]
    character(len=name_len) :: container_shape = 'box'  !! 'box' | 'bore' (a vertical cylindrical hole)
    real(wp) :: depth = 0.0_wp                 !! box extent along z, spheres [m]; 0: = width
    ! &granules
    integer :: number = -1                     !! n; < 0: from total_mass
    real(wp) :: total_mass = 5.0_wp            !! m [kg], used when number < 0
    real(wp) :: radius = 0.005_wp              !! r [m]
    real(wp) :: length = 0.05_wp               !! L, axial length [m]
    real(wp) :: density = 7850.0_wp            !! rho [kg/m^3]
    real(wp) :: youngs_modulus = 206.0e9_wp    !! [Pa]
    real(wp) :: poisson_ratio = 0.3_wp         !! [-]
    integer :: columns = 20                    !! q, granules per row [-]
    character(len=name_len) :: layout = 'grid'  !! starting bed: 'grid' | 'hex' | 'random'
    integer :: seed = 1                        !! seed of the 'random' layout and of the radii [-]
    character(len=name_len) :: shape = 'cylinder'  !! 'cylinder' (2-D, the paper's) | 'sphere' (3-D)
    character(len=name_len) :: radius_distribution = 'mono'  !! 'mono' | 'uniform' | 'lognormal'
    real(wp) :: radius_spread = 0.0_wp         !! uniform: half-width / radius; lognormal: sigma of ln r [-]
    ! &contact
    character(len=name_len) :: damping_law = 'linear'   !! 'linear' | 'hertz'
    real(wp) :: c_wall = -1.0_wp               !! linear law [N s/m]; < 0: from restitution_wall
    real(wp) :: c_granule = -1.0_wp            !! linear law [N s/m]; < 0: from restitution_granule
    real(wp) :: restitution_wall = 0.6_wp      !! e granule-wall [-]
    real(wp) :: restitution_granule = 0.6_wp   !! e granule-granule [-]
    real(wp) :: k_wall = 0.0_wp                !! [N/m^1.5]; 0: Hertz from materials
    real(wp) :: k_granule = 0.0_wp             !! [N/m^1.5]; 0: Hertz from materials
    real(wp) :: mu_wall = 0.3_wp               !! mu_a [-]
    real(wp) :: mu_granule = 0.3_wp            !! mu_b [-]
    character(len=name_len) :: friction_law = 'history'  !! 'history' | 'linear_history' | 'sgn' | 'regularized'
    logical :: no_tension = .true.             !! F_n = max(F_n, 0)
    real(wp) :: reference_velocity = 0.1_wp    !! impact speed at which e fixes a linear c [m/s]
    real(wp) :: slip_velocity = 2.0e-4_wp      !! tanh scale of 'regularized' friction [m/s]
    real(wp) :: tangential_stiffness_ratio = 0.2857142857142857_wp  !! 'history': k_t/k_n [-]
    ! &excitation
    character(len=name_len) :: drive = 'base'  !! 'base' (paper Eq. 1) | 'container' (prescribed)
    real(wp) :: acceleration = 1.0_wp          !! amplitude of the driven part's acceleration [m/s^2]
    real(wp) :: frequency = 0.0_wp             !! [Hz]; 0: natural frequency with rigid granules
    real(wp) :: ramp_cycles = 5.0_wp           !! smooth start over this many cycles [-]
    character(len=path_len) :: signal_file = ''   !! measured acceleration (CSV t, a); '': the sine
    ! &run
    real(wp) :: dt = 0.0_wp                    !! [s]; 0: t_c/11 (benchmarks/bench_timestep.py)
    integer :: cycles = 120                    !! excitation cycles [-]
    real(wp) :: duration = 0.0_wp              !! [s]; > 0 overrides cycles
    real(wp) :: settle_time = 0.2_wp           !! longest settling under gravity [s]; 0: none
    integer :: output_every = 0                !! steps per sample; 0: about 100 samples per cycle
    character(len=name_len) :: topology = 'general'     !! 'general' | 'lattice'
    real(wp) :: gravity = 9.81_wp              !! g [m/s^2]
    logical :: allow_unstable_dt = .false.     !! accept dt above the stable step (to measure it)
    character(len=name_len) :: integrator = 'rk4'   !! 'rk4' (the paper) | 'verlet' (LAMMPS's)
    ! &output
    character(len=path_len) :: file = 'granudamp_run.h5'  !! HDF5 result of granudamp-solve
    integer :: granule_every = -1              !! granule snapshots every N samples; 0: none;
                                               !! < 0: about 8 a cycle
  end type config_t

  character(len=*), parameter :: groups = 'primary container granules contact excitation run output'

contains

  !> Parse namelist text (lines separated by newline characters) into `cfg`.
  !! Absent groups and fields keep their defaults; an unknown group or name is an error.
  subroutine read_config(text, cfg, err)
    character(len=*), intent(in) :: text
    type(config_t), intent(out) :: cfg
    type(error_t), intent(inout) :: err
    character(len=:), allocatable :: lines(:)
    call split_lines(text, lines)
    call check_groups(lines, err)
    if (err%code /= 0) return
    call group_primary(cfg, err, lines=lines)
    call group_container(cfg, err, lines=lines)
    call group_granules(cfg, err, lines=lines)
    call group_contact(cfg, err, lines=lines)
    call group_excitation(cfg, err, lines=lines)
    call group_run(cfg, err, lines=lines)
    call group_output(cfg, err, lines=lines)
  end subroutine read_config

  !> Write every field as namelist text (used to compare defaults with Python).
  !! Each `group_*` routine declares its namelist once and serves both directions.
  subroutine write_config(cfg, text)
    type(config_t), intent(in) :: cfg
    character(len=:), allocatable, intent(out) :: text
    integer :: u
    character(len=line_len) :: line
    integer :: ios
    type(config_t) :: c
    type(error_t) :: err
    open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
    c = cfg
    call group_primary(c, err, unit=u)
    call group_container(c, err, unit=u)
    call group_granules(c, err, unit=u)
    call group_contact(c, err, unit=u)
    call group_excitation(c, err, unit=u)
    call group_run(c, err, unit=u)
    call group_output(c, err, unit=u)
    rewind (u)
    text = ''
    do
      read (u, '(a)', iostat=ios) line
      if (ios /= 0) exit
      text = text//trim(line)//new_line('a')
    end do
    close (u)
  end subroutine write_config

  ! ---------------------------------------------------------------- reading

  !> The lines of `text`, each as long as the longest (the namelist reader reads every
  !! character of an internal file, so no longer than that).
  subroutine split_lines(text, lines)
    character(len=*), intent(in) :: text
    character(len=:), allocatable, intent(out) :: lines(:)
    integer :: i, start, nl, k, longest
    nl = 1; longest = 1; start = 1
    do i = 1, len(text)
      if (text(i:i) == new_line('a')) then
        nl = nl + 1
        longest = max(longest, i - start)
        start = i + 1
      end if
    end do
    longest = max(longest, len(text) - start + 1)
    allocate (character(len=longest) :: lines(nl))
    lines = ''
    k = 1; start = 1
    do i = 1, len(text)
      if (text(i:i) == new_line('a')) then
        lines(k) = text(start:i - 1); k = k + 1; start = i + 1
      end if
    end do
    if (start <= len(text)) lines(k) = text(start:)
    do k = 1, nl   ! tabs and carriage returns are blanks to the namelist reader
      do i = 1, len_trim(lines(k))
        if (lines(k) (i:i) == achar(9) .or. lines(k) (i:i) == achar(13)) lines(k) (i:i) = ' '
      end do
    end do
  end subroutine split_lines

  !> The namelist reader skips what it does not know and stops at the end of the text
  !! without a word, so the structure is checked first: at least one group, each group
  !! known, given once and closed by '/' (outside quotes and comments).
  subroutine check_groups(lines, err)
    character(len=*), intent(in) :: lines(:)
    type(error_t), intent(inout) :: err
    integer :: k, i, j, found
    logical :: open_group, seen(7)
    character(len=len(lines)) :: s
    character(len=name_len) :: g, current
    character :: quote
    found = 0; open_group = .false.; seen = .false.; quote = ' '; current = ''
    do k = 1, size(lines)
      s = lines(k)
      i = 1
      do while (i <= len_trim(s))
        if (quote /= ' ') then                    ! inside a string
          if (s(i:i) == quote) quote = ' '
        else if (s(i:i) == "'" .or. s(i:i) == '"') then
          quote = s(i:i)
        else if (s(i:i) == '!') then              ! a comment, to the end of the line
          exit
        else if ((s(i:i) == '&' .or. s(i:i) == '$') .and. i < len_trim(s)) then
          j = verify(s(i + 1:)//' ', name_chars) - 1     ! the group name: letters, digits, _
          if (j == 0) then
            call set_error(err, GD_BAD_INPUT, 'line '//int_str(k)//': "'//s(i:i)// &
              '" is not followed by a namelist group name (allowed: &primary, &container,'// &
              ' &granules, &contact, &excitation, &run, &output)')
            return
          end if
          g = lower(s(i + 1:i + min(j, name_len)))
          if (trim(g) == 'end') then              ! &end closes a group, as '/' does
            open_group = .false.
          else
            if (open_group) then
              call set_error(err, GD_BAD_INPUT, 'namelist group &'//trim(current)// &
                ' is not closed with ''/'' before &'//trim(g)//' begins')
              return
            end if
            j = group_index(g)
            if (j == 0) then
              call set_error(err, GD_BAD_INPUT, 'unknown namelist group &'//trim(g)// &
                ' (allowed: &primary, &container, &granules, &contact, &excitation, &run, &output)')
              return
            end if
            if (seen(j)) then
              call set_error(err, GD_BAD_INPUT, 'namelist group &'//trim(g)// &
                ' appears more than once (give each group once)')
              return
            end if
            seen(j) = .true.; open_group = .true.; current = g; found = found + 1
          end if
          i = i + len_trim(g)
        else if (s(i:i) == '/' .and. open_group) then
          open_group = .false.
        end if
        i = i + 1
      end do
    end do
    if (open_group) then
      call set_error(err, GD_BAD_INPUT, 'namelist group &'//trim(current)// &
        ' is not closed with ''/'' (the text ends inside it)')
    else if (found == 0) then
      call set_error(err, GD_BAD_INPUT, 'no namelist group in the text: a case is made of'// &
        ' groups such as "&granules total_mass = 5.0 /" (allowed: &primary, &container,'// &
        ' &granules, &contact, &excitation, &run, &output)')
    end if
  contains
    integer function group_index(name)
      character(len=*), intent(in) :: name
      integer :: a, b, w
      group_index = 0
      a = 1
      do w = 1, 7
        b = index(groups(a:)//' ', ' ') + a - 2
        if (trim(name) == groups(a:b)) then
          group_index = w
          return
        end if
        a = b + 2
      end do
    end function group_index
  end subroutine check_groups

  !> Turn the reader's status into one clear sentence naming the group.  `integers`
  !! (blank-separated) are the group's integer fields: the reader takes 'cycles = 6.7'
  !! for cycles = 6 and a name '.7' (or 'e3' of 1e3), so an unknown name is first looked
  !! for as the rest of a value of one of them that is not a whole number, in `lines`.
  subroutine nml_status(group, allowed, ios, iomsg, err, lines, integers)
    character(len=*), intent(in) :: group, allowed, iomsg
    integer, intent(in) :: ios
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:), integers
    integer :: i
    if (ios <= 0) return   ! 0: read; < 0: group absent, defaults stand
    i = index(iomsg, 'name ')
    if (index(iomsg, 'Cannot match namelist object name') > 0 .and. i > 0) then
      if (present(lines) .and. present(integers)) then
        call not_integer(group, lines, integers, err)
        if (err%code /= 0) return
      end if
      call set_error(err, GD_BAD_INPUT, 'unknown name '''//trim(iomsg(i + 5:))// &
        ''' in namelist group &'//group//' (allowed: '//allowed//')')
    else
      call set_error(err, GD_BAD_INPUT, 'cannot read namelist group &'//group//': '// &
        trim(iomsg)//' (allowed names: '//allowed//')')
    end if
  end subroutine nml_status

  !> The first of `integers` given a value in group &`group` of `lines` that is not a
  !! whole number: one sentence naming it (nothing when all are whole numbers).
  subroutine not_integer(group, lines, integers, err)
    character(len=*), intent(in) :: group, lines(:), integers
    type(error_t), intent(inout) :: err
    character(len=:), allocatable :: text, w
    integer :: k, i, j, a, b, c
    text = ''
    do k = 1, size(lines)                    ! the text without comments, one line
      i = index(lines(k), '!')
      if (i == 0) i = len(lines(k)) + 1
      text = text//' '//lower(lines(k)(1:i - 1))//' '
    end do
    i = index(text, '&'//group//' ')
    if (i == 0) return
    j = index(text(i:), '/')
    j = merge(len(text), i + j - 2, j == 0)
    text = text(i + len(group) + 1:j)//' '
    a = 1
    do while (a <= len_trim(integers))         ! each integer name
      b = index(integers(a:)//' ', ' ') + a - 2
      w = integers(a:b)
      c = 0
      do
        k = index(text(c + 1:), w)
        if (k == 0) exit
        c = c + k
        if (c > 1) then
          if (index(name_chars, text(c - 1:c - 1)) > 0) cycle
        end if
        i = verify(text(c + len(w):), ' ')      ! '=' after the name and blanks
        if (i == 0) exit
        i = c + len(w) + i - 1
        if (text(i:i) /= '=') cycle
        j = verify(text(i + 1:), ' ')
        if (j == 0) exit
        j = i + j                               ! the value: to a blank, comma or '/'
        k = scan(text(j:), ' ,/') + j - 2
        if (verify(text(j:k), '+-0123456789') /= 0) then
          call set_error(err, GD_BAD_INPUT, group//'.'//w//' = '//text(j:k)// &
            ' is not allowed: it must be an integer')
          return
        end if
      end do
      a = b + 2
    end do
  end subroutine not_integer

  subroutine group_primary(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    real(wp) :: mass, stiffness, damping
    character(len=name_len) :: direction
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /primary/ mass, stiffness, damping, direction
    mass = cfg%mass; stiffness = cfg%stiffness; damping = cfg%damping; direction = cfg%direction
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=primary)
      return
    end if
    read (lines, nml=primary, iostat=ios, iomsg=iomsg)
    call nml_status('primary', 'mass, stiffness, damping, direction', ios, iomsg, err)
    cfg%mass = mass; cfg%stiffness = stiffness; cfg%damping = damping
    cfg%direction = lower(direction)
  end subroutine group_primary

  subroutine group_container(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    real(wp) :: width, lid_height, youngs_modulus, poisson_ratio, depth
    character(len=name_len) :: shape
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /container/ width, lid_height, youngs_modulus, poisson_ratio, shape, depth
    width = cfg%width; lid_height = cfg%lid_height
    youngs_modulus = cfg%wall_youngs_modulus; poisson_ratio = cfg%wall_poisson_ratio
    shape = cfg%container_shape; depth = cfg%depth
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=container)
      return
    end if
    read (lines, nml=container, iostat=ios, iomsg=iomsg)
    call nml_status('container', 'width, lid_height, youngs_modulus, poisson_ratio, shape, '// &
      'depth', ios, iomsg, err)
    cfg%width = width; cfg%lid_height = lid_height
    cfg%wall_youngs_modulus = youngs_modulus; cfg%wall_poisson_ratio = poisson_ratio
    cfg%container_shape = lower(shape); cfg%depth = depth
  end subroutine group_container

  subroutine group_granules(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    integer :: number, columns, seed
    character(len=name_len) :: layout, shape, radius_distribution
    real(wp) :: total_mass, radius, length, density, youngs_modulus, poisson_ratio
    real(wp) :: radius_spread
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /granules/ number, total_mass, radius, length, density, youngs_modulus, &
      poisson_ratio, columns, layout, seed, shape, radius_distribution, radius_spread
    number = cfg%number; total_mass = cfg%total_mass; radius = cfg%radius
    length = cfg%length; density = cfg%density; youngs_modulus = cfg%youngs_modulus
    poisson_ratio = cfg%poisson_ratio; columns = cfg%columns
    layout = cfg%layout; seed = cfg%seed
    shape = cfg%shape; radius_distribution = cfg%radius_distribution
    radius_spread = cfg%radius_spread
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=granules)
      return
    end if
    read (lines, nml=granules, iostat=ios, iomsg=iomsg)
    call nml_status('granules', 'number, total_mass, radius, length, density, '// &
      'youngs_modulus, poisson_ratio, columns, layout, seed, shape, radius_distribution, '// &
      'radius_spread', ios, iomsg, err, lines, 'number columns seed')
    cfg%number = number; cfg%total_mass = total_mass; cfg%radius = radius
    cfg%length = length; cfg%density = density; cfg%youngs_modulus = youngs_modulus
    cfg%poisson_ratio = poisson_ratio; cfg%columns = columns
    cfg%layout = lower(layout); cfg%seed = seed
    cfg%shape = lower(shape); cfg%radius_distribution = lower(radius_distribution)
    cfg%radius_spread = radius_spread
  end subroutine group_granules

  subroutine group_contact(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    character(len=name_len) :: damping_law, friction_law
    real(wp) :: c_wall, c_granule, restitution_wall, restitution_granule, k_wall, k_granule
    real(wp) :: mu_wall, mu_granule, reference_velocity, slip_velocity, tangential_stiffness_ratio
    logical :: no_tension
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /contact/ damping_law, c_wall, c_granule, restitution_wall, restitution_granule, &
      k_wall, k_granule, mu_wall, mu_granule, friction_law, no_tension, reference_velocity, &
      slip_velocity, tangential_stiffness_ratio
    damping_law = cfg%damping_law; c_wall = cfg%c_wall; c_granule = cfg%c_granule
    restitution_wall = cfg%restitution_wall; restitution_granule = cfg%restitution_granule
    k_wall = cfg%k_wall; k_granule = cfg%k_granule; mu_wall = cfg%mu_wall
    mu_granule = cfg%mu_granule; friction_law = cfg%friction_law; no_tension = cfg%no_tension
    reference_velocity = cfg%reference_velocity; slip_velocity = cfg%slip_velocity
    tangential_stiffness_ratio = cfg%tangential_stiffness_ratio
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=contact)
      return
    end if
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', 'damping_law, c_wall, c_granule, restitution_wall, '// &
      'restitution_granule, k_wall, k_granule, mu_wall, mu_granule, friction_law, '// &
      'no_tension, reference_velocity, slip_velocity, tangential_stiffness_ratio', ios, iomsg, err)
    cfg%damping_law = lower(damping_law); cfg%c_wall = c_wall; cfg%c_granule = c_granule
    cfg%restitution_wall = restitution_wall; cfg%restitution_granule = restitution_granule
    cfg%k_wall = k_wall; cfg%k_granule = k_granule; cfg%mu_wall = mu_wall
    cfg%mu_granule = mu_granule; cfg%friction_law = lower(friction_law)
    cfg%no_tension = no_tension; cfg%reference_velocity = reference_velocity
    cfg%slip_velocity = slip_velocity; cfg%tangential_stiffness_ratio = tangential_stiffness_ratio
  end subroutine group_contact

  !> &excitation.  `base_acceleration` (the name before drives other than the base
  !! existed) is read as a synonym of `acceleration`; giving both, different, is an error.
  subroutine group_excitation(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    real(wp), parameter :: unset = -huge(1.0_wp)
    character(len=name_len) :: drive
    character(len=path_len) :: signal_file
    real(wp) :: acceleration, base_acceleration, frequency, ramp_cycles
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /excitation/ drive, acceleration, base_acceleration, frequency, ramp_cycles, &
      signal_file
    drive = cfg%drive; frequency = cfg%frequency; ramp_cycles = cfg%ramp_cycles
    signal_file = cfg%signal_file
    iomsg = ''
    if (present(unit)) then
      call write_excitation()
      return
    end if
    acceleration = unset; base_acceleration = unset
    read (lines, nml=excitation, iostat=ios, iomsg=iomsg)
    call nml_status('excitation', 'drive, acceleration, base_acceleration (its synonym), '// &
      'frequency, ramp_cycles, signal_file', ios, iomsg, err)
    if (acceleration /= unset .and. base_acceleration /= unset .and. &
        .not. acceleration == base_acceleration .and. err%code == 0) then
      call set_error(err, GD_BAD_INPUT, 'excitation.base_acceleration = '// &
        real_str(base_acceleration)//' and excitation.acceleration = '//real_str(acceleration)// &
        ' are not allowed together: base_acceleration is the old name of acceleration;'// &
        ' give one of them')
    end if
    if (acceleration /= unset) then
      cfg%acceleration = acceleration
    else if (base_acceleration /= unset) then
      cfg%acceleration = base_acceleration
    end if
    cfg%drive = lower(drive); cfg%frequency = frequency; cfg%ramp_cycles = ramp_cycles
    cfg%signal_file = signal_file
    call path_fits('excitation.signal_file', signal_file, err)
  contains
    !> Written without the synonym.
    subroutine write_excitation()
      namelist /excitation/ drive, acceleration, frequency, ramp_cycles, signal_file
      acceleration = cfg%acceleration
      write (unit, nml=excitation)
    end subroutine write_excitation
  end subroutine group_excitation

  subroutine group_run(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    real(wp) :: dt, duration, settle_time, gravity
    integer :: cycles, output_every
    character(len=name_len) :: topology, integrator
    logical :: allow_unstable_dt
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /run/ dt, cycles, duration, settle_time, output_every, topology, gravity, &
      allow_unstable_dt, integrator
    dt = cfg%dt; cycles = cfg%cycles; duration = cfg%duration; settle_time = cfg%settle_time
    output_every = cfg%output_every; topology = cfg%topology; gravity = cfg%gravity
    allow_unstable_dt = cfg%allow_unstable_dt; integrator = cfg%integrator
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=run)
      return
    end if
    read (lines, nml=run, iostat=ios, iomsg=iomsg)
    call nml_status('run', 'dt, cycles, duration, settle_time, output_every, topology, gravity, '// &
      'allow_unstable_dt, integrator', ios, iomsg, err, lines, 'cycles output_every')
    cfg%dt = dt; cfg%cycles = cycles; cfg%duration = duration; cfg%settle_time = settle_time
    cfg%output_every = output_every; cfg%topology = lower(topology); cfg%gravity = gravity
    cfg%allow_unstable_dt = allow_unstable_dt; cfg%integrator = lower(integrator)
  end subroutine group_run

  subroutine group_output(cfg, err, lines, unit)
    type(config_t), intent(inout) :: cfg
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:)   !! read from these
    integer, intent(in), optional :: unit                !! or write to this unit
    character(len=path_len) :: file
    integer :: granule_every
    integer :: ios
    character(len=msg_len) :: iomsg
    namelist /output/ file, granule_every
    file = cfg%file; granule_every = cfg%granule_every
    iomsg = ''
    if (present(unit)) then
      write (unit, nml=output)
      return
    end if
    read (lines, nml=output, iostat=ios, iomsg=iomsg)
    call nml_status('output', 'file, granule_every', ios, iomsg, err, lines, 'granule_every')
    cfg%file = file; cfg%granule_every = granule_every
    call path_fits('output.file', file, err)
  end subroutine group_output

  !> The reader cuts a longer string to the variable without a word: a path that fills
  !! it may have been cut, and is refused.
  subroutine path_fits(field, path, err)
    character(len=*), intent(in) :: field, path
    type(error_t), intent(inout) :: err
    if (len_trim(path) >= path_len) call set_error(err, GD_BAD_INPUT, field//' is '// &
      'not allowed: a path may have at most '//int_str(path_len - 1)//' bytes')
  end subroutine path_fits

  ! ---------------------------------------------------------------- text helpers

  pure function lower(s) result(t)
    character(len=*), intent(in) :: s
    character(len=len(s)) :: t
    integer :: i, c
    t = s
    do i = 1, len(s)
      c = iachar(s(i:i))
      if (c >= iachar('A') .and. c <= iachar('Z')) t(i:i) = achar(c + 32)
    end do
  end function lower

  !> Readable form of a real for error messages: 6 significant digits, no trailing zeros.
  function real_str(x) result(s)
    real(wp), intent(in) :: x
    character(len=:), allocatable :: s
    character(len=40) :: buf
    integer :: k, ie, decimals
    if (.not. abs(x) <= huge(x)) then   ! NaN or infinity
      write (buf, '(g0)') x
      s = trim(adjustl(buf))
      return
    end if
    if (x /= 0.0_wp .and. (abs(x) < 1.0e-3_wp .or. abs(x) >= 1.0e7_wp)) then
      write (buf, '(es13.5e3)') x
      ie = index(buf, 'E')
      s = trim(adjustl(buf(1:ie - 1)))
      k = len(s)
      do while (s(k:k) == '0')
        k = k - 1
      end do
      if (s(k:k) == '.') k = k - 1
      write (buf, '(i0)') nint(read_real(buf(ie + 1:)))
      s = s(1:k)//'e'//trim(buf)
      return
    end if
    decimals = 0
    if (x /= 0.0_wp) decimals = max(0, 5 - floor(log10(abs(x))))
    write (buf, '(f0.'//trim(int_str(decimals))//')') x
    s = trim(adjustl(buf))
    if (index(s, '.') > 0) then
      k = len(s)
      do while (s(k:k) == '0')
        k = k - 1
      end do
      if (s(k:k) == '.') k = k - 1
      s = s(1:k)
    end if
    if (s(1:1) == '.') s = '0'//s
    if (s(1:min(2, len(s))) == '-.') s = '-0'//s(2:)
  contains
    real(wp) function read_real(t)
      character(len=*), intent(in) :: t
      read (t, *) read_real
    end function read_real
  end function real_str

  !> A memory size for messages: '3.2 GB', '410 MB' (decimal units).
  function bytes_text(b) result(s)
    real(wp), intent(in) :: b   !! [B]
    character(len=:), allocatable :: s
    if (b >= huge(1.0_wp)) then
      s = 'no limit'
    else if (b >= 1.0e12_wp) then
      s = real_str(real(nint(b/1.0e11_wp), wp)/10.0_wp)//' TB'
    else if (b >= 1.0e9_wp) then
      s = real_str(real(nint(b/1.0e8_wp), wp)/10.0_wp)//' GB'
    else if (b >= 1.0e7_wp) then
      s = real_str(real(nint(b/1.0e6_wp), wp))//' MB'
    else if (b >= 1.0e6_wp) then
      s = real_str(real(nint(b/1.0e5_wp), wp)/10.0_wp)//' MB'
    else
      s = real_str(real(max(1, nint(b/1.0e3_wp)), wp))//' kB'
    end if
  end function bytes_text

  !> A wall time for messages: '45 s', '3 min 20 s', '2.5 h', '12 days'.
  function duration_text(t) result(s)
    real(wp), intent(in) :: t   !! [s]
    character(len=:), allocatable :: s
    if (.not. t < 8.64e9_wp) then
      s = 'more than 100000 days'
    else if (t < 60.0_wp) then
      s = real_str(real(nint(max(t, 1.0_wp)), wp))//' s'
    else if (t < 3600.0_wp) then
      s = int_str(int(t/60.0_wp))//' min '//int_str(nint(t - 60.0_wp*int(t/60.0_wp)))//' s'
    else if (t < 86400.0_wp) then
      s = real_str(real(nint(t/360.0_wp), wp)/10.0_wp)//' h'
    else
      s = real_str(real(nint(t/8640.0_wp), wp)/10.0_wp)//' days'
    end if
  end function duration_text

  function int_str(i) result(s)
    integer, intent(in) :: i
    character(len=:), allocatable :: s
    character(len=24) :: buf
    write (buf, '(i0)') i
    s = trim(buf)
  end function int_str
end module gd_config
