!> Normal elastic sub-models: the spring that pushes two overlapping bodies apart, chosen
!! by name (`&contact normal_law`).
!!
!! A sub-model (its own module: gd_hertz, gd_hooke) owns its fields, their checks, its constant
!! and its force and stored energy; it keeps no history.  This module registers the
!! laws by name and dispatches to them; the laws composed with a damping and a
!! tangential sub-model into a contact law are gd_contact's.  Besides the force, every
!! normal law gives the scales of an impact on it (its length and time, its largest
!! overlap, its stiffness at an overlap), which the damping and friction laws and the
!! time step are made from, so that none of them assumes a particular spring.
module gd_normal
  use gd_kinds, only: wp
  use gd_errors, only: error_t, msg_len
  use gd_text, only: lower, choice_text
  use gd_namelist, only: namelist_t, echo_t, group_slice, nml_status, echo_group, name_len
  use gd_fields, only: fields_t, describe, names_of, bad
  use gd_hertz, only: hertz_input_t, hertz_fields, hertz_namelist, check_hertz, &
    hertz_stiffness, hertz_force, hertz_energy, hertz_unit_force, hertz_impact_length, &
    hertz_impact_time, hertz_peak_overlap, hertz_stiffness_at, hertz_static_overlap
  use gd_hooke, only: hooke_input_t, hooke_fields, hooke_namelist, check_hooke, &
    hooke_stiffness, hooke_force, hooke_energy, hooke_unit_force, hooke_impact_length, &
    hooke_impact_time, hooke_peak_overlap, hooke_stiffness_at, hooke_static_overlap
  implicit none
  private
  public :: normal_input_t, normal_t, normal_fields, normal_namelist, normal_model
  public :: prepare_normal, given_constant, elastic_force, elastic_energy, unit_force, impact_length
  public :: impact_time, peak_overlap, stiffness_at, static_overlap
  public :: NORMAL_HERTZ, NORMAL_HOOKE, normal_laws

  !> The registered laws, by name, in the order of their numbers
  integer, parameter :: NORMAL_HERTZ = 1, NORMAL_HOOKE = 2
  character(len=*), parameter :: normal_laws = 'hertz hooke'

  !> The normal law as given: its name and each law's fields.
  type :: normal_input_t
    character(len=name_len) :: law = 'hertz'
    type(hertz_input_t) :: hertz
    type(hooke_input_t) :: hooke
  end type normal_input_t

  !> The spring of one contact: its law and constant.
  type :: normal_t
    integer :: model = NORMAL_HERTZ
    real(wp) :: k = 0.0_wp      !! Hertz: [N/m^1.5]; Hooke: [N/m]
  end type normal_t

contains

  subroutine normal_fields(fl)
    type(fields_t), intent(inout) :: fl
    call describe(fl, 'contact', 'normal_law', '-', "'hertz', 'hooke'", &
      '''hooke'' needs damping_law = ''linear''', '''hertz'': F = k delta^1.5 (the'// &
      ' paper''s Hertz spring) or ''hooke'': F = k delta (a linear spring, LAMMPS''s hooke)')
    call hertz_fields(fl)
    call hooke_fields(fl)
  end subroutine normal_fields

  !> Read (nml) or write (echo) the normal law's fields of &contact.
  subroutine normal_namelist(inp, err, nml, echo)
    type(normal_input_t), intent(inout) :: inp
    type(error_t), intent(inout) :: err
    type(namelist_t), intent(inout), optional :: nml
    type(echo_t), intent(inout), optional :: echo
    character(len=name_len) :: normal_law
    namelist /contact/ normal_law
    character(len=msg_len) :: iomsg
    integer :: ios, u
    character(len=:), allocatable :: lines(:)
    normal_law = inp%law
    if (present(echo)) then
      open (newunit=u, status='scratch', action='readwrite', form='formatted', delim='apostrophe')
      write (u, nml=contact)
      call echo_group(echo, u)
      call hertz_namelist(inp%hertz, err, echo=echo)
      call hooke_namelist(inp%hooke, err, echo=echo)
      return
    end if
    call group_slice(nml, 'contact', 'normal_law', lines)
    iomsg = ''
    read (lines, nml=contact, iostat=ios, iomsg=iomsg)
    call nml_status('contact', 'normal_law', ios, iomsg, err, lines)
    inp%law = lower(normal_law)
    call hertz_namelist(inp%hertz, err, nml=nml)
    call hooke_namelist(inp%hooke, err, nml=nml)
  end subroutine normal_namelist

  !> The registered law of `inp`, every law's fields checked (0 and a refusal for an
  !! unknown name).
  integer function normal_model(inp, err) result(model)
    type(normal_input_t), intent(in) :: inp
    type(error_t), intent(inout) :: err
    model = 0
    call check_hertz(inp%hertz, err)
    call check_hooke(inp%hooke, err)
    select case (inp%law)
    case ('hertz'); model = NORMAL_HERTZ
    case ('hooke'); model = NORMAL_HOOKE
    case default
      call bad(err, 'contact.normal_law = '''//trim(inp%law)//''' is not allowed: it must'// &
        ' be '//choice_text(normal_laws))
    end select
  end function normal_model

  !> The constant the case gives the law of `inp` for a granule-wall contact (`wall`) or a
  !! granule-granule one: Hertz's k_wall or k_granule [N/m^1.5], Hooke's hooke_k_wall or
  !! hooke_k_granule [N/m] (0: from the materials).
  pure real(wp) function given_constant(inp, wall) result(k_given)
    type(normal_input_t), intent(in) :: inp
    logical, intent(in) :: wall
    if (inp%law == 'hooke') then
      k_given = merge(inp%hooke%k_wall, inp%hooke%k_granule, wall)
    else
      k_given = merge(inp%hertz%k_wall, inp%hertz%k_granule, wall)
    end if
  end function given_constant

  !> The spring of a contact of law `model` and given constant k_given (`given_constant`)
  !! between bodies of effective modulus e_eff [Pa] and reduced radius r_eff [m]; a law
  !! whose constant follows from an impact takes the impact at v_ref [m/s] of the
  !! contact's reduced mass m_eff [kg].
  pure function prepare_normal(model, k_given, e_eff, r_eff, m_eff, v_ref) result(np)
    integer, intent(in) :: model
    real(wp), intent(in) :: k_given, e_eff, r_eff, m_eff, v_ref
    type(normal_t) :: np
    np%model = model
    select case (model)
    case (NORMAL_HOOKE)
      np%k = hooke_stiffness(k_given, e_eff, r_eff, m_eff, v_ref)
    case default
      np%k = hertz_stiffness(k_given, e_eff, r_eff)
    end select
  end function prepare_normal

  !> Elastic force [N] at overlap `delta` > 0 [m], given sd = sqrt(delta) [m^0.5].
  pure real(wp) function elastic_force(np, delta, sd) result(fel)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: delta, sd
    select case (np%model)
    case (NORMAL_HOOKE)
      fel = hooke_force(np%k, delta)
    case default
      fel = hertz_force(np%k, delta, sd)
    end select
  end function elastic_force

  !> Energy stored in the spring [J] at overlap delta [m], where its force is fel [N].
  pure real(wp) function elastic_energy(np, delta, fel) result(u)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: delta, fel
    select case (np%model)
    case (NORMAL_HOOKE)
      u = hooke_energy(delta, fel)
    case default
      u = hertz_energy(delta, fel)
    end select
  end function elastic_energy

  !> The force of law `model` in an impact's units at overlap u (L and T of
  !! `impact_length`, `impact_time`: m delta'' = -F becomes u'' = -unit_force(u)).
  pure real(wp) function unit_force(model, u) result(f)
    integer, intent(in) :: model
    real(wp), intent(in) :: u
    select case (model)
    case (NORMAL_HOOKE)
      f = hooke_unit_force(u)
    case default
      f = hertz_unit_force(u)
    end select
  end function unit_force

  !> The length scale L of an impact at v [m/s] of reduced mass m [kg] [m].
  pure real(wp) function impact_length(np, m, v) result(length)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: m, v
    select case (np%model)
    case (NORMAL_HOOKE)
      length = hooke_impact_length(np%k, m, v)
    case default
      length = hertz_impact_length(np%k, m, v)
    end select
  end function impact_length

  !> A duration s in the time units T = L/v of an impact at v [m/s] of reduced mass m
  !! [kg], in seconds.
  pure real(wp) function impact_time(np, s, m, v) result(t)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: s, m, v
    select case (np%model)
    case (NORMAL_HOOKE)
      t = hooke_impact_time(np%k, s, m)
    case default
      t = hertz_impact_time(np%k, s, m, v)
    end select
  end function impact_time

  !> The largest overlap of an undamped impact at v [m/s] of reduced mass m [kg] [m].
  pure real(wp) function peak_overlap(np, m, v) result(delta)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: m, v
    select case (np%model)
    case (NORMAL_HOOKE)
      delta = hooke_peak_overlap(np%k, m, v)
    case default
      delta = hertz_peak_overlap(np%k, m, v)
    end select
  end function peak_overlap

  !> factor times the spring's stiffness dF/d(delta) at overlap delta [m] [N/m].
  pure real(wp) function stiffness_at(np, factor, delta) result(s)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: factor, delta
    select case (np%model)
    case (NORMAL_HOOKE)
      s = hooke_stiffness_at(np%k, factor)
    case default
      s = hertz_stiffness_at(np%k, factor, delta)
    end select
  end function stiffness_at

  !> The overlap at which the spring carries a force f [N] [m].
  pure real(wp) function static_overlap(np, f) result(delta)
    type(normal_t), intent(in) :: np
    real(wp), intent(in) :: f
    select case (np%model)
    case (NORMAL_HOOKE)
      delta = hooke_static_overlap(np%k, f)
    case default
      delta = hertz_static_overlap(np%k, f)
    end select
  end function static_overlap
end module gd_normal
