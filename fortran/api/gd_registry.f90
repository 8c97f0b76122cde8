!> The models the Python extension holds open, by handle.
!!
!! f2py cannot hand a derived type to Python, so the extension keeps each model it builds
!! here (with the dampings earlier builds found, `memo`) and gives Python an integer handle for it: a case is read, checked and derived once
!! (gd_model) and every later call finds it by handle.  This registry is the extension's
!! only state; the kernel beneath it keeps none.
module gd_registry
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_text, only: int_str
  use gd_model, only: model_t
  use gd_damping, only: damping_memo_t
  implicit none
  private
  public :: register, lookup, release, memo, check_sizes

  type :: entry_t
    logical :: used = .false.
    type(model_t) :: m
  end type entry_t

  type(entry_t), allocatable, target, save :: entries(:)
  !> dampings of restitution coefficients found by earlier builds
  type(damping_memo_t), save :: memo

contains

  !> Keep model m; its handle (>= 1).
  subroutine register(m, handle)
    type(model_t), intent(in) :: m
    integer, intent(out) :: handle
    type(entry_t), allocatable :: grown(:)
    integer :: i
    if (.not. allocated(entries)) allocate (entries(8))
    do i = 1, size(entries)
      if (.not. entries(i)%used) exit
    end do
    if (i > size(entries)) then
      allocate (grown(2*size(entries)))
      grown(1:size(entries)) = entries
      call move_alloc(grown, entries)
    end if
    entries(i)%m = m
    entries(i)%used = .true.
    handle = i
  end subroutine register

  !> The model of a handle, or null() if the handle holds none.
  function lookup(handle) result(m)
    integer, intent(in) :: handle
    type(model_t), pointer :: m
    m => null()
    if (.not. allocated(entries)) return
    if (handle < 1 .or. handle > size(entries)) return
    if (entries(handle)%used) m => entries(handle)%m
  end function lookup

  !> Let go of a handle's model (an unknown handle: nothing happens).
  subroutine release(handle)
    integer, intent(in) :: handle
    type(model_t) :: empty
    if (.not. allocated(entries)) return
    if (handle < 1 .or. handle > size(entries)) return
    entries(handle)%m = empty
    entries(handle)%used = .false.
  end subroutine release

  !> Check that a model was found (m associated; `handle` names it in the message) and
  !! the sizes of a state vector (ny) and, when given, pair list (cap) handed in for it.
  subroutine check_sizes(m, handle, ny, cap, err)
    type(model_t), pointer, intent(in) :: m
    integer, intent(in) :: handle, ny
    integer, intent(in), optional :: cap
    type(error_t), intent(inout) :: err
    if (.not. associated(m)) then
      call set_error(err, GD_BAD_INPUT, 'no model is open under handle '//int_str(handle))
    else if (.not. present(cap)) then
      if (ny /= m%dyn%s%size) call set_error(err, GD_BAD_INPUT, 'the state vector has '// &
        int_str(ny)//' entries, but this case needs '//int_str(m%dyn%s%size))
    else if (ny /= m%dyn%s%size .or. cap /= m%pl%cap) then
      call set_error(err, GD_BAD_INPUT, 'the state vector has '//int_str(ny)// &
        ' entries and the pair list '//int_str(cap)//' slots, but this case needs '// &
        int_str(m%dyn%s%size)//' and '//int_str(m%pl%cap))
    end if
  end subroutine check_sizes
end module gd_registry
