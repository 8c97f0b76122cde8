!> The drive (&excitation): the prescribed motion of the driven part (the base under the
!! primary, or the container itself), sinusoidal with a smooth ramp or a measured
!! acceleration (gd_signal), and where the container is at a time (docs/model.md,
!! Sects. 5 and 9).
module gd_drive
  use gd_kinds, only: wp, pi
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, msg_len
  use gd_text, only: lower, real_str
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, path_fits, &
    name_len, path_len
  use gd_fields, only: fields_t, describe, names_of, bad, check_nonneg
  use gd_signal, only: signal_t, load_signal, signal_value
  use gd_primary, only: primary_t
  implicit none
  private
  public :: drive_input_t, drive_t, drive_fields, drive_namelist, make_drive, rest_position
  public :: drive_motion, container_motion, frame_acceleration, DRIVE_BASE, DRIVE_CONTAINER
  public :: drive_info_names, drive_info_units, drive_info

  !> What moves by prescription: the base under the primary (paper Eq. 1), or the
  !! container itself (the damper on its own, docs/model.md, Sect. 9)
  integer, parameter :: DRIVE_BASE = 1, DRIVE_CONTAINER = 2
  character(len=*), parameter :: drive_info_names = 'omega frequency ramp_time'
  character(len=*), parameter :: drive_info_units = 'rad/s Hz s'

  !> The drive as given (&excitation), SI.
  type :: drive_input_t
    character(len=name_len) :: drive = 'base'
    real(wp) :: acceleration = 1.0_wp           !! [m/s^2]
    real(wp) :: frequency = 0.0_wp              !! [Hz]; 0: natural frequency
    real(wp) :: ramp_cycles = 5.0_wp            !! [-]
    character(len=path_len) :: signal_file = ''
  end type drive_input_t

  !> The drive.
  type :: drive_t
    integer :: kind = DRIVE_BASE        !! DRIVE_BASE or DRIVE_CONTAINER
    real(wp) :: a_drive = 0.0_wp        !! driven part's acceleration amplitude [m/s^2]
    real(wp) :: omega = 0.0_wp          !! [rad/s]
    real(wp) :: t_ramp = 0.0_wp         !! [s]
    !> A measured acceleration of the driven part replaces the sine: the model then works
    !! in the driven part's frame (its acceleration a body force, docs/model.md, Sect. 9)
    logical :: measured = .false.
    type(signal_t) :: signal
  end type drive_t

contains

  subroutine drive_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'excitation', 'drive', '-', "'base', 'container'", '', &
      '''base'': the base under the primary moves (paper Eq. 1); ''container'': the'// &
      ' container follows x_c = -(a/w^2) R(t) sin(w t), M, K, C unused')
    call describe(fl, 'excitation', 'acceleration', 'm/s^2', '>= 0', '', &
      'a, amplitude of the driven part''s acceleration (base or container); old name'// &
      ' base_acceleration')
    call describe(fl, 'excitation', 'frequency', 'Hz', '>= 0', '0: natural frequency', &
      'excitation frequency; 0: natural frequency with rigid granules')
    call describe(fl, 'excitation', 'ramp_cycles', '-', '>= 0', '', &
      'cycles of smooth (quintic) amplitude ramp at the start')
    call describe(fl, 'excitation', 'signal_file', '-', 'path', ''''': the sine', &
      'CSV of a measured acceleration of the driven part (t [s], a [m/s^2]; header'// &
      ' optional; comma or whitespace; uniformly sampled) replacing the sine and its ramp;'// &
      ' frequency still sets the analysis')
  end subroutine drive_fields

  !> Read (nml) or write (echo) &excitation.  `base_acceleration` (the name before drives
  !! other than the base existed) is read as a synonym of `acceleration`; giving both,
  !! different, is an error.  It is written as `acceleration`.
  subroutine drive_namelist(inp, err, nml, echo)
    type(drive_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    real(wp), parameter :: unset = -huge(1.0_wp)
    character(len=name_len) :: drive
    character(len=path_len) :: signal_file
    real(wp) :: acceleration, base_acceleration, frequency, ramp_cycles
    namelist /excitation/ drive, acceleration, base_acceleration, frequency, ramp_cycles, &
      signal_file
    character(len=:), allocatable :: lines(:), names
    character(len=msg_len) :: iomsg
    type(fields_t) :: fl
    integer :: ios
    drive = inp%drive; frequency = inp%frequency; ramp_cycles = inp%ramp_cycles
    signal_file = inp%signal_file
    if (present(echo)) then
      call write_excitation()
      return
    end if
    call drive_fields(fl); names = names_of(fl, 'excitation')//' base_acceleration'
    call group_slice(nml, 'excitation', names, lines)
    acceleration = unset; base_acceleration = unset
    iomsg = ''
    read (lines, nml=excitation, iostat=ios, iomsg=iomsg)
    call nml_status('excitation', names, ios, iomsg, err, lines)
    if (acceleration /= unset .and. base_acceleration /= unset .and. &
        .not. acceleration == base_acceleration .and. err%code == 0) then
      call set_error(err, GD_BAD_INPUT, 'excitation.base_acceleration = '// &
        real_str(base_acceleration)//' and excitation.acceleration = '//real_str(acceleration)// &
        ' are not allowed together: base_acceleration is the old name of acceleration;'// &
        ' give one of them')
    end if
    if (acceleration /= unset) then
      inp%acceleration = acceleration
    else if (base_acceleration /= unset) then
      inp%acceleration = base_acceleration
    end if
    inp%drive = lower(drive); inp%frequency = frequency; inp%ramp_cycles = ramp_cycles
    inp%signal_file = signal_file
    call path_fits('excitation.signal_file', signal_file, err)
  contains
    !> Written without the synonym.
    subroutine write_excitation()
      integer :: u
      namelist /excitation/ drive, acceleration, frequency, ramp_cycles, signal_file
      acceleration = inp%acceleration
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=excitation)
      call echo_group(echo, u)
    end subroutine write_excitation
  end subroutine drive_namelist

  !> The drive of `inp`, checked, for the primary `primary` carrying granules of total
  !! mass m_total [kg] (the natural frequency when none is given); `signal`: the case's
  !! measured signal already read, which the drive then owns; absent, the signal file is
  !! read here.
  subroutine make_drive(inp, primary, m_total, drive, err, signal)
    type(drive_input_t), intent(in) :: inp
    type(primary_t), intent(in) :: primary
    real(wp), intent(in) :: m_total
    type(drive_t), intent(out) :: drive
    type(error_t), intent(inout) :: err
    type(signal_t), intent(in), optional :: signal
    real(wp) :: period
    call check_nonneg(err, 'excitation.acceleration', inp%acceleration, 'm/s^2')
    call check_nonneg(err, 'excitation.frequency', inp%frequency, 'Hz (0: natural frequency)')
    call check_nonneg(err, 'excitation.ramp_cycles', inp%ramp_cycles, 'cycles')
    select case (inp%drive)
    case ('base'); drive%kind = DRIVE_BASE
    case ('container'); drive%kind = DRIVE_CONTAINER
    case default
      call bad(err, 'excitation.drive = '''//trim(inp%drive)//''' is not allowed: it must be'// &
        ' ''base'' (the primary on a moving base) or ''container'' (prescribed container motion)')
    end select
    if (err%code /= 0) return
    if (inp%frequency > 0.0_wp) then
      drive%omega = 2.0_wp*pi*inp%frequency
    else
      drive%omega = sqrt(primary%K/(primary%M + m_total))
    end if
    period = 2.0_wp*pi/drive%omega
    drive%a_drive = inp%acceleration
    drive%t_ramp = inp%ramp_cycles*period
    drive%measured = len_trim(inp%signal_file) > 0
    if (drive%measured) then
      if (present(signal)) then
        drive%signal = signal
      else
        call load_signal(trim(inp%signal_file), drive%signal, err)
        if (err%code /= 0) return
      end if
      drive%a_drive = maxval(abs(drive%signal%a))     ! the amplitude, for the impact speed
      drive%t_ramp = 0.0_wp                           ! the signal is the whole excitation
    end if
  end subroutine make_drive

  !> The container's rest position along its axis [m]: a vertical primary on a moving
  !! base rests at its static deflection under its own and the granules' weight
  !! -(M + m) g/K; otherwise 0.
  pure real(wp) function rest_position(primary, drive, m_total, g) result(x_rest)
    type(primary_t), intent(in) :: primary
    type(drive_t), intent(in) :: drive
    real(wp), intent(in) :: m_total, g     !! [kg], [m/s^2]
    x_rest = 0.0_wp
    if (primary%vertical .and. drive%kind == DRIVE_BASE) &
      x_rest = -(primary%M + m_total)*g/primary%K
  end function rest_position

  !> Acceleration of the driven part's frame [m/s^2] at time t: the measured signal's
  !! (zero without one, or while the bed settles with `fixed`).
  pure real(wp) function frame_acceleration(drive, t, fixed) result(a)
    type(drive_t), intent(in) :: drive
    real(wp), intent(in) :: t
    logical, intent(in) :: fixed
    a = 0.0_wp
    if (drive%measured .and. .not. fixed) a = signal_value(drive%signal, t)
  end function frame_acceleration

  !> Motion of the driven part (the base, or the container for drive = 'container'):
  !! u = -(a/w^2) R(t) sin(w t) with a quintic ramp R (C2), and its exact first and
  !! second derivatives.  [m], [m/s], [m/s^2]
  pure subroutine drive_motion(drive, t, xb, vb, ab)
    type(drive_t), intent(in) :: drive
    real(wp), intent(in) :: t
    real(wp), intent(out) :: xb, vb, ab
    real(wp) :: x0, s, c, rr, r1, r2, tau, w
    w = drive%omega
    x0 = drive%a_drive/w**2
    s = sin(w*t); c = cos(w*t)
    if (drive%t_ramp > 0.0_wp .and. t < drive%t_ramp) then
      tau = max(t, 0.0_wp)/drive%t_ramp
      rr = tau**3*(10.0_wp - 15.0_wp*tau + 6.0_wp*tau**2)
      r1 = 30.0_wp*tau**2*(1.0_wp - tau)**2/drive%t_ramp
      r2 = 60.0_wp*tau*(1.0_wp - tau)*(1.0_wp - 2.0_wp*tau)/drive%t_ramp**2
    else
      rr = 1.0_wp; r1 = 0.0_wp; r2 = 0.0_wp
    end if
    xb = -x0*rr*s
    vb = -x0*(r1*s + rr*w*c)
    ab = -x0*(r2*s + 2.0_wp*r1*w*c - rr*w*w*s)
  end subroutine drive_motion

  !> The container along the primary's axis at time t: position [m], velocity [m/s]
  !! (the state's for the base drive, the prescribed motion for drive = 'container').
  pure subroutine container_motion(drive, primary, t, x_m, v_m, fixed, xm, vm, am)
    type(drive_t), intent(in) :: drive
    type(primary_t), intent(in) :: primary
    real(wp), intent(in) :: t
    real(wp), intent(in) :: x_m, v_m    !! the state's container position [m] and velocity [m/s]
    logical, intent(in) :: fixed
    real(wp), intent(out) :: xm, vm, am   !! am: prescribed acceleration (0 for the base
                                          !! drive and for a measured frame: see rhs)
    am = 0.0_wp
    if (drive%measured) then    ! the driven part's frame: the state's (a driven container rests)
      xm = x_m; vm = v_m
    else if (drive%kind == DRIVE_CONTAINER .and. .not. fixed) then
      call drive_motion(drive, t, xm, vm, am)
      xm = xm + primary%x_rest
    else
      xm = x_m; vm = v_m
    end if
  end subroutine container_motion

  !> The drive's derived quantities, in the order of `drive_info_names` (SI).
  pure function drive_info(drive) result(info)
    type(drive_t), intent(in) :: drive
    real(wp) :: info(3)
    info = [drive%omega, drive%omega/(2.0_wp*pi), drive%t_ramp]
  end function drive_info
end module gd_drive
