!> A case's namelist text, and the slice of it each part of the model reads.
!!
!! A case is namelist groups (`&primary mass = 20 /`).  No one module owns a whole group:
!! each part of the model (a contact sub-model, the container, the stepper...) owns the
!! fields it reads, declares them in a namelist of its own and reads them with the
!! compiler's namelist reader from its *slice* of the group: the group with only the
!! items that name its fields (`group_slice`).  So a field is declared once, in the
!! module whose physics it sets, and every value is read as gfortran reads namelists.
!! An item no part asked for is an unknown name (`claim_check`, once every part of a
!! group has read it), reported with the names the group allows.
!!
!! Writing (`echo_t`): each part writes its namelist; the writes of one group are
!! joined into that group, so the echo of a case is every field with its value.
module gd_namelist
  use gd_kinds, only: wp
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT, msg_len
  use gd_text, only: lower, int_str, word_count, word, has_word
  implicit none
  private
  public :: namelist_t, read_namelist, group_slice, claim_check, nml_status, path_fits
  public :: repeated_fields
  public :: echo_t, echo_group, echo_text, name_len, path_len

  integer, parameter :: name_len = 32
  integer, parameter :: path_len = 1024
  integer, parameter :: line_len = 2048
  character(len=*), parameter :: name_chars = &
    'abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_'
  character(len=*), parameter :: letters = &
    'abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ'

  !> One item of a group: `name = value`, as written (comments removed).
  type :: item_t
    character(len=name_len) :: group = ''     !! its group, lower case
    character(len=name_len) :: name = ''      !! its name, lower case, without a subscript
    character(len=:), allocatable :: text     !! the item; lines joined by new_line
    logical :: claimed = .false.              !! some part of the model read it
  end type item_t

  !> The fields some part of the model asked for in one group (for the allowed lists).
  type :: asked_t
    character(len=name_len) :: group = ''
    character(len=:), allocatable :: names    !! blank-separated, in the order asked
  end type asked_t

  !> A case's text, parsed into its groups' items.
  type :: namelist_t
    character(len=:), allocatable :: groups   !! the groups a case may hold, blank-separated
    type(item_t), allocatable :: items(:)
    integer :: count = 0
    type(asked_t), allocatable :: asked(:)
  end type namelist_t

  !> The item lines of one group of a case being written back, joined.
  type :: group_text_t
    character(len=name_len) :: group = ''
    character(len=:), allocatable :: body
  end type group_text_t

  !> A case being written back: the item lines of each group, as its parts write them.
  type :: echo_t
    type(group_text_t), allocatable :: g(:)
  end type echo_t

contains

  !> Parse namelist text (lines separated by newline characters) whose groups may be
  !! those of `groups` (blank-separated): its structure is checked (each group known,
  !! given once and closed, outside quotes and comments) and its items are found.
  subroutine read_namelist(text, groups, nml, err)
    character(len=*), intent(in) :: text, groups
    type(namelist_t), intent(out) :: nml
    type(error_t), intent(inout) :: err
    character(len=:), allocatable :: lines(:)
    nml%groups = groups
    allocate (nml%items(16), nml%asked(word_count(groups)))
    call split_lines(text, lines)
    call check_groups(lines, groups, err)
    if (err%code /= 0) return
    call find_items(lines, nml)
  end subroutine read_namelist

  !> The slice of group `group` a part of the model reads: the group's items that name
  !! one of `names` (blank-separated), as the lines of a namelist group of their own
  !! ('&group', the items, '/'); those items are claimed, and the names are recorded
  !! as fields of the group.  A group without such items gives an empty group.
  subroutine group_slice(nml, group, names, lines)
    type(namelist_t), intent(inout) :: nml
    character(len=*), intent(in) :: group, names
    character(len=:), allocatable, intent(out) :: lines(:)
    character(len=:), allocatable :: joined
    integer :: k
    call ask(nml, group, names)
    joined = '&'//group//new_line('a')
    do k = 1, nml%count
      if (nml%items(k)%group /= group) cycle
      if (.not. has_word(names, nml%items(k)%name)) cycle
      nml%items(k)%claimed = .true.
      joined = joined//nml%items(k)%text//new_line('a')
    end do
    joined = joined//'/'
    call split_lines(joined, lines)
  end subroutine group_slice

  !> An item of group `group` that no part of the model read is an unknown name: one
  !! sentence naming it and the names the group allows.
  subroutine claim_check(nml, group, err)
    type(namelist_t), intent(in) :: nml
    character(len=*), intent(in) :: group
    type(error_t), intent(inout) :: err
    integer :: k
    do k = 1, nml%count
      if (nml%items(k)%group /= group .or. nml%items(k)%claimed) cycle
      call set_error(err, GD_BAD_INPUT, 'unknown name '''//trim(nml%items(k)%name)// &
        ''' in namelist group &'//group//' (allowed: '//allowed_names(nml, group)//')')
      return
    end do
  end subroutine claim_check

  !> A field given more than once in one group (`&run dt = 1e-6, dt = 2e-6 /`): the
  !! reader takes each in turn and the last holds, and a case rarely means that.  One
  !! line a field so given, naming the group, the field, every value and the one that
  !! holds (the last that is not a null value, `dt = ,`); the lines joined by new_line
  !! ('' when every field is given once).  A field is its name with its subscript
  !! (`x(1)` and `x(2)` are two), in any case and whatever blanks, line breaks or
  !! comments stand before its '=' (`DT` on one line and `= 2e-6` on the next is dt);
  !! a string value holding `dt = 1` is a value (items_of).
  function repeated_fields(nml) result(notes)
    type(namelist_t), intent(in) :: nml
    character(len=:), allocatable :: notes
    character(len=:), allocatable :: key, values, last, given
    integer :: k, j, times
    logical :: said
    notes = ''
    do k = 1, nml%count
      key = item_key(nml%items(k)%text)
      said = .false.
      do j = 1, k - 1                     ! said with the first time it is given
        if (nml%items(j)%group == nml%items(k)%group) then
          if (item_key(nml%items(j)%text) == key) said = .true.
        end if
        if (said) exit
      end do
      if (said) cycle
      times = 1; values = key//' = '//item_value(nml%items(k)%text)
      last = item_value(nml%items(k)%text)
      do j = k + 1, nml%count
        if (nml%items(j)%group /= nml%items(k)%group) cycle
        if (item_key(nml%items(j)%text) /= key) cycle
        times = times + 1
        given = item_value(nml%items(j)%text)
        values = values//', then '//key//' = '//given
        if (len(given) > 0) last = given   ! a null value keeps the one before
      end do
      if (times == 1 .or. len(last) == 0) cycle     ! (no value at all: the default stands)
      if (len(notes) > 0) notes = notes//new_line('a')
      notes = notes//'namelist group &'//trim(nml%items(k)%group)//' gives '//key
      if (times == 2) then
        notes = notes//' twice'
      else
        notes = notes//' '//int_str(times)//' times'
      end if
      if (len(given) > 0) then
        notes = notes//' ('//values//'): the last, '//key//' = '//last// &
          ', holds (give each field once)'
      else
        notes = notes//' ('//values//'): '//key//' = '//last//' holds, an empty value '// &
          'keeping the one before (give each field once)'
      end if
    end do
  contains
    function item_key(text) result(s)     ! the name and subscript, lower case, no blanks
      character(len=*), intent(in) :: text
      character(len=:), allocatable :: s
      integer :: i, e
      e = index(text, '=')
      s = ''
      do i = 1, e - 1
        if (text(i:i) /= ' ' .and. text(i:i) /= new_line('a')) s = s//text(i:i)
      end do
      s = lower(s)
    end function item_key
    function item_value(text) result(s)   ! as written, on one line
      character(len=*), intent(in) :: text
      character(len=:), allocatable :: s
      integer :: i
      s = text(index(text, '=') + 1:)
      do i = 1, len(s)
        if (s(i:i) == new_line('a')) s(i:i) = ' '
      end do
      s = trim(adjustl(s))
    end function item_value
  end function repeated_fields

  !> The fields asked for in `group`, comma-separated.
  function allowed_names(nml, group) result(s)
    type(namelist_t), intent(in) :: nml
    character(len=*), intent(in) :: group
    character(len=:), allocatable :: s
    integer :: g, k
    s = ''
    do g = 1, size(nml%asked)
      if (nml%asked(g)%group /= group) cycle
      do k = 1, word_count(nml%asked(g)%names)
        if (k > 1) s = s//', '
        s = s//word(nml%asked(g)%names, k)
      end do
    end do
  end function allowed_names

  !> Record `names` as fields of `group`.
  subroutine ask(nml, group, names)
    type(namelist_t), intent(inout) :: nml
    character(len=*), intent(in) :: group, names
    integer :: g, k
    do g = 1, size(nml%asked)
      if (nml%asked(g)%group == group .or. len_trim(nml%asked(g)%group) == 0) exit
    end do
    if (g > size(nml%asked)) return
    if (len_trim(nml%asked(g)%group) == 0) then
      nml%asked(g)%group = group
      nml%asked(g)%names = ''
    end if
    do k = 1, word_count(names)
      if (.not. has_word(nml%asked(g)%names, word(names, k))) &
        nml%asked(g)%names = trim(nml%asked(g)%names)//' '//word(names, k)
    end do
  end subroutine ask

  ! ---------------------------------------------------------------- parsing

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
  !! one of `groups`, given once and closed by '/' (outside quotes and comments).
  subroutine check_groups(lines, groups, err)
    character(len=*), intent(in) :: lines(:), groups
    type(error_t), intent(inout) :: err
    integer :: k, i, j, found
    logical :: open_group
    logical, allocatable :: seen(:)
    character(len=len(lines)) :: s
    character(len=name_len) :: g, current
    character :: quote
    allocate (seen(word_count(groups)))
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
              '" is not followed by a namelist group name (allowed: '//group_list()//')')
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
                ' (allowed: '//group_list()//')')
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
        ' groups such as "&granules total_mass = 5.0 /" (allowed: '//group_list()//')')
    end if
  contains
    integer function group_index(name)
      character(len=*), intent(in) :: name
      integer :: w
      group_index = 0
      do w = 1, word_count(groups)
        if (trim(name) == word(groups, w)) then
          group_index = w
          return
        end if
      end do
    end function group_index
    function group_list() result(t)
      character(len=:), allocatable :: t
      integer :: w
      t = ''
      do w = 1, word_count(groups)
        if (w > 1) t = t//', '
        t = t//'&'//word(groups, w)
      end do
    end function group_list
  end subroutine check_groups

  !> The items of every group of `lines` (whose structure check_groups has checked):
  !! each group's text between its name and its end ('/' or &end, outside quotes),
  !! comments removed, cut where a name followed by '=' begins an item.
  subroutine find_items(lines, nml)
    character(len=*), intent(in) :: lines(:)
    type(namelist_t), intent(inout) :: nml
    character(len=:), allocatable :: body
    character(len=name_len) :: group
    character :: quote
    logical :: inside
    integer :: k, i, j, n
    inside = .false.; quote = ' '; body = ''; group = ''
    do k = 1, size(lines)
      n = len_trim(lines(k))
      i = 1
      do while (i <= n)
        associate (c => lines(k) (i:i))
          if (.not. inside) then
            if ((c == '&' .or. c == '$') .and. quote == ' ') then
              j = verify(lines(k) (i + 1:)//' ', name_chars) - 1
              if (j > 0) then
                group = lower(lines(k) (i + 1:i + min(j, name_len)))
                if (trim(group) /= 'end') then
                  inside = .true.; body = ''
                end if
                i = i + j
              end if
            else if (c == "'" .or. c == '"') then
              if (quote == ' ') then
                quote = c
              else if (quote == c) then
                quote = ' '
              end if
            else if (c == '!' .and. quote == ' ') then
              exit
            end if
          else if (quote /= ' ') then
            body = body//c
            if (c == quote) quote = ' '
          else if (c == "'" .or. c == '"') then
            quote = c; body = body//c
          else if (c == '!') then
            exit
          else if (c == '/') then
            call items_of(group, body, nml)
            inside = .false.
          else if ((c == '&' .or. c == '$') .and. lower(lines(k) (i + 1:min(i + 3, n))) == 'end') then
            call items_of(group, body, nml)
            inside = .false.
            i = i + 3
          else
            body = body//c
          end if
        end associate
        i = i + 1
      end do
      if (inside) body = body//new_line('a')
    end do
  end subroutine find_items

  !> Cut the text `body` of group `group` into its items: an item begins where a name
  !! (a letter, then letters, digits or _; an optional subscript or %component) followed
  !! by '=' stands after a blank, comma or line break, outside quotes and parentheses.
  !! As gfortran reads it, blanks and line breaks (and so comments, removed before) may
  !! stand between the name, its subscript and the '='; an item keeps that part on one
  !! line (`dt` and `= 2e-6` on two lines are the item `dt  = 2e-6`).
  subroutine items_of(group, body, nml)
    character(len=*), intent(in) :: group, body
    type(namelist_t), intent(inout) :: nml
    integer :: i, start, name_end, depth, eq
    character :: quote
    character(len=name_len) :: name, next_name
    logical :: begins
    start = 0; name = ''; quote = ' '; depth = 0; eq = 0
    i = 1
    do while (i <= len(body))
      associate (c => body(i:i))
        if (quote /= ' ') then
          if (c == quote) quote = ' '
        else if (c == "'" .or. c == '"') then
          quote = c
        else if (c == '(') then
          depth = depth + 1
        else if (c == ')') then
          depth = max(depth - 1, 0)
        else if (depth == 0 .and. index(letters, c) > 0) then
          begins = i == 1
          if (.not. begins) begins = index(' ,;'//new_line('a'), body(i - 1:i - 1)) > 0
          if (begins) then
            call item_name(i, next_name, name_end)
            if (name_end > 0) then
              if (start > 0) call add_item(start, i - 1, name, eq)
              start = i; name = next_name; eq = name_end
              i = name_end
            end if
          end if
        end if
      end associate
      i = i + 1
    end do
    if (start > 0) call add_item(start, len(body), name, eq)
  contains
    !> The name of an item beginning at `at`, and where its '=' is (0: not an item).
    subroutine item_name(at, nm, eq)
      integer, intent(in) :: at
      character(len=name_len), intent(out) :: nm
      integer, intent(out) :: eq
      integer :: j, d
      eq = 0; nm = ''
      j = at + verify(body(at:)//'=', name_chars) - 1     ! past the name
      nm = lower(body(at:min(j - 1, at + name_len - 1)))
      do                                                  ! subscripts and %components
        do while (j <= len(body))                         ! (blanks and line breaks between)
          if (body(j:j) /= ' ' .and. body(j:j) /= new_line('a')) exit
          j = j + 1
        end do
        if (j > len(body)) return
        if (body(j:j) == '(') then
          d = 0
          do while (j <= len(body))
            if (body(j:j) == '(') d = d + 1
            if (body(j:j) == ')') d = d - 1
            j = j + 1
            if (d == 0) exit
          end do
        else if (body(j:j) == '%') then
          j = j + 1
          j = j + verify(body(j:)//'=', name_chars) - 1
        else
          exit
        end if
      end do
      if (j > len(body)) return
      if (body(j:j) /= '=') return
      if (j < len(body)) then
        if (body(j + 1:j + 1) == '=') return
      end if
      eq = j
    end subroutine item_name
    subroutine add_item(a, b, nm, at)      ! body(a:b), its '=' at `at`
      integer, intent(in) :: a, b, at
      character(len=*), intent(in) :: nm
      type(item_t), allocatable :: grown(:)
      integer :: last, p
      last = b
      do while (last >= a)
        if (index(' ,'//new_line('a'), body(last:last)) == 0) exit
        last = last - 1
      end do
      if (nml%count == size(nml%items)) then
        allocate (grown(2*size(nml%items)))
        grown(1:nml%count) = nml%items(1:nml%count)
        call move_alloc(grown, nml%items)
      end if
      nml%count = nml%count + 1
      nml%items(nml%count)%group = group
      nml%items(nml%count)%name = nm
      nml%items(nml%count)%text = body(a:last)
      do p = 1, at - a                    ! the name, subscript and '=' on one line
        if (nml%items(nml%count)%text(p:p) == new_line('a')) nml%items(nml%count)%text(p:p) = ' '
      end do
      nml%items(nml%count)%claimed = .false.
    end subroutine add_item
  end subroutine items_of

  !> Turn the reader's status into one clear sentence naming the group and the names
  !! `allowed` (blank-separated) in the slice read.  `integers`
  !! (blank-separated) are the slice's integer fields: the reader takes 'cycles = 6.7'
  !! for cycles = 6 and a name '.7' (or 'e3' of 1e3), so an unknown name is first looked
  !! for as the rest of a value of one of them that is not a whole number, in `lines`.
  subroutine nml_status(group, allowed, ios, iomsg, err, lines, integers)
    character(len=*), intent(in) :: group, allowed, iomsg
    integer, intent(in) :: ios
    type(error_t), intent(inout) :: err
    character(len=*), intent(in), optional :: lines(:), integers
    integer :: i
    character(len=:), allocatable :: names, field, value, part
    character(len=*), parameter :: hint = ': a number is written 20.0 or 2e1, text in '// &
      'quotes (''history''), a logical .true. or .false., a unit or a note after ''!'''
    if (ios <= 0) return   ! 0: read; < 0: group absent, defaults stand
    names = ''
    do i = 1, word_count(allowed)
      if (i > 1) names = names//', '
      names = names//word(allowed, i)
    end do
    i = index(iomsg, 'name ')
    if (index(iomsg, 'Cannot match namelist object name') > 0 .and. i > 0) then
      if (present(lines) .and. present(integers)) then
        call not_integer(group, lines, integers, err)
        if (err%code /= 0) return
      end if
      if (present(lines)) then    ! the name is the rest of a value the reader cannot read
        call item_holding(lines, allowed, trim(iomsg(i + 5:)), field, value, part)
        if (len(field) > 0 .and. len(part) > 0) then
          call set_error(err, GD_BAD_INPUT, group//'.'//field//' = '//value// &
            ' cannot be read: '''//part//''' is not part of a value'//hint)
          return
        else if (len(field) > 0) then
          call set_error(err, GD_BAD_INPUT, group//'.'//field//' = '//value// &
            ' cannot be read'//hint)
          return
        end if
      end if
      call set_error(err, GD_BAD_INPUT, 'unknown name '''//trim(iomsg(i + 5:))// &
        ''' in namelist group &'//group//' (allowed: '//names//')')
    else
      if (present(lines)) then    ! a value of the wrong kind: the item the reader names
        call item_holding(lines, allowed, '', field, value, part, reader_item(iomsg))
        if (len(field) > 0) then
          call set_error(err, GD_BAD_INPUT, group//'.'//field//' = '//value// &
            ' cannot be read ('//reader_reason(iomsg)//')'//hint)
          return
        end if
      end if
      call set_error(err, GD_BAD_INPUT, 'cannot read namelist group &'//group//': '// &
        trim(iomsg)//' (allowed names: '//names//')')
    end if
  end subroutine nml_status

  !> The item the reader's message names ('Bad real number in item 2 of list input':
  !! the slice's second item, counted as the reader reads them, one a name); 0: none.
  integer function reader_item(iomsg)
    character(len=*), intent(in) :: iomsg
    integer :: i, j, ios
    reader_item = 0
    i = index(iomsg, ' in item ')
    if (i == 0) return
    i = i + len(' in item ')
    j = verify(iomsg(i:)//' ', '0123456789') + i - 2
    if (j < i) return
    read (iomsg(i:j), *, iostat=ios) reader_item
    if (ios /= 0) reader_item = 0
  end function reader_item

  !> The reader's message without where in the slice it was ('Bad real number'): the
  !! item it counts is one of the slice, not of the group as the case writes it.
  function reader_reason(iomsg) result(s)
    character(len=*), intent(in) :: iomsg
    character(len=:), allocatable :: s
    integer :: i
    i = index(iomsg, ' in item ')
    if (i == 0) then
      s = trim(iomsg)
    else
      s = iomsg(1:i - 1)
    end if
  end function reader_reason

  !> The item of the slice `lines` ('&group', its items, '/'; each item begins a line
  !! with `name =`, `name` one of `allowed`) whose value holds `bad`, the text the reader
  !! took for a name: its field, its value as written and the part of it that is `bad`.
  !! The reader joins a value's rest to the next item's name ('abc' then 'radius = ...'
  !! gives 'abcradius') and drops commas and a leading '.', so an item also holds `bad`
  !! when an end of its value, without blanks and commas, begins it.  When `bad` is
  !! blank or in no value: the slice's only item, or its item `nth` (counted from 1, as
  !! the reader counts them) where given and there (field blank: none of these).
  subroutine item_holding(lines, allowed, bad, field, value, part, nth)
    character(len=*), intent(in) :: lines(:), allowed, bad
    character(len=:), allocatable, intent(out) :: field, value, part
    integer, intent(in), optional :: nth
    type :: one_t
      character(len=:), allocatable :: f, v
    end type one_t
    type(one_t) :: it(size(lines))
    character(len=:), allocatable :: t, b, v
    integer :: k, j, e, items, p
    field = ''; value = ''; part = ''; items = 0
    b = lower(trim(adjustl(bad)))
    do k = 2, size(lines) - 1
      t = trim(adjustl(lines(k)))
      if (len(t) == 0) cycle
      j = verify(t//' ', name_chars) - 1        ! a leading name, then blanks and '='
      e = 0
      if (j > 0 .and. j < len(t)) then
        e = j + verify(t(j + 1:)//'=', ' ')
        if (e > len(t)) then
          e = 0
        else if (t(e:e) /= '=' .or. .not. has_word(allowed, lower(t(1:j)))) then
          e = 0
        end if
      end if
      if (e > 0) then                           ! an item begins
        items = items + 1
        it(items)%f = lower(t(1:j)); it(items)%v = trim(adjustl(t(e + 1:)))
      else if (items > 0) then                  ! a line more of the current item
        it(items)%v = it(items)%v//' '//t
      end if
    end do
    if (len(b) > 0) then
      do k = 1, items                           ! the value holds it as it stands
        if (index(lower(it(k)%v), b) > 0) then
          field = it(k)%f; value = it(k)%v; part = trim(adjustl(bad))
          return
        end if
      end do
      do k = 1, items                           ! or an end of the value begins it
        v = squeezed(lower(it(k)%v))
        do p = 1, len(v)
          if (index(b, v(p:)) == 1) then
            field = it(k)%f; value = it(k)%v; part = v(p:)
            return
          end if
        end do
      end do
    end if
    if (items == 1) then
      field = it(1)%f; value = it(1)%v
    else if (present(nth)) then
      if (nth >= 1 .and. nth <= items) then
        field = it(nth)%f; value = it(nth)%v
      end if
    end if
  contains
    function squeezed(s) result(r)               ! without blanks and commas
      character(len=*), intent(in) :: s
      character(len=:), allocatable :: r
      integer :: i
      r = ''
      do i = 1, len(s)
        if (s(i:i) /= ' ' .and. s(i:i) /= ',') r = r//s(i:i)
      end do
    end function squeezed
  end subroutine item_holding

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

  !> The reader cuts a longer string to the variable without a word: a path that fills
  !! it may have been cut, and is refused.
  subroutine path_fits(field, path, err)
    character(len=*), intent(in) :: field, path
    type(error_t), intent(inout) :: err
    if (len_trim(path) >= path_len) call set_error(err, GD_BAD_INPUT, field//' is '// &
      'not allowed: a path may have at most '//int_str(path_len - 1)//' bytes')
  end subroutine path_fits

  ! ---------------------------------------------------------------- writing

  !> Take the namelist group a part of the model wrote to the scratch unit u (one
  !! group: its name, its items, '/') into the echo, after the items of that group
  !! written before; the unit is closed.
  subroutine echo_group(echo, u)
    type(echo_t), intent(inout) :: echo
    integer, intent(in) :: u
    character(len=line_len) :: line
    character(len=name_len) :: group
    character(len=:), allocatable :: items
    type(group_text_t), allocatable :: grown(:)
    integer :: ios, g, j
    rewind (u)
    read (u, '(a)', iostat=ios) line
    if (ios /= 0) then
      close (u)
      return
    end if
    line = adjustl(line)
    j = verify(line(2:)//' ', name_chars)
    group = lower(line(2:j))
    items = ''
    do
      read (u, '(a)', iostat=ios) line
      if (ios /= 0) exit
      if (trim(adjustl(line)) == '/') exit
      items = items//trim(line)//new_line('a')
    end do
    close (u)
    if (.not. allocated(echo%g)) allocate (echo%g(0))
    do g = 1, size(echo%g)
      if (echo%g(g)%group == group) exit
    end do
    if (g > size(echo%g)) then
      allocate (grown(g))
      grown(1:g - 1) = echo%g
      grown(g)%group = group
      grown(g)%body = ''
      call move_alloc(grown, echo%g)
    end if
    echo%g(g)%body = echo%g(g)%body//items
  end subroutine echo_group

  !> The echo as namelist text, its groups in the order of `groups` (blank-separated).
  function echo_text(echo, groups) result(text)
    type(echo_t), intent(in) :: echo
    character(len=*), intent(in) :: groups
    character(len=:), allocatable :: text
    integer :: w, g
    text = ''
    if (.not. allocated(echo%g)) return
    do w = 1, word_count(groups)
      do g = 1, size(echo%g)
        if (echo%g(g)%group /= word(groups, w)) cycle
        text = text//'&'//trim(echo%g(g)%group)//new_line('a')//echo%g(g)%body//'/'// &
          new_line('a')
      end do
    end do
  end function echo_text
end module gd_namelist
