!> Text for messages: numbers, sizes and durations written the way a sentence needs them,
!! and the word lists the namelist and the registries of models are kept in.
module gd_text
  use gd_kinds, only: wp
  implicit none
  private
  public :: lower, real_str, int_str, bytes_text, duration_text, word_count, word, has_word
  public :: choice_text, counted

contains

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

  !> A count and its noun as a person reads them: "1 granule", "3 granules" (`plural`
  !! where given, else `noun`//'s'; granudamp.progress.counted says the same in Python).
  function counted(n, noun, plural) result(s)
    integer, intent(in) :: n
    character(len=*), intent(in) :: noun
    character(len=*), intent(in), optional :: plural
    character(len=:), allocatable :: s
    if (n == 1) then
      s = '1 '//noun
    else if (present(plural)) then
      s = int_str(n)//' '//plural
    else
      s = int_str(n)//' '//noun//'s'
    end if
  end function counted

  !> Words (separated by blanks) in `list`.
  pure integer function word_count(list) result(n)
    character(len=*), intent(in) :: list
    integer :: i
    logical :: inside
    n = 0; inside = .false.
    do i = 1, len(list)
      if (list(i:i) /= ' ') then
        if (.not. inside) n = n + 1
        inside = .true.
      else
        inside = .false.
      end if
    end do
  end function word_count

  !> Word k (1-based) of the blank-separated `list` ('' past its end).
  pure function word(list, k) result(w)
    character(len=*), intent(in) :: list
    integer, intent(in) :: k
    character(len=:), allocatable :: w
    integer :: i, n, start
    logical :: inside
    w = ''; n = 0; inside = .false.; start = 1
    do i = 1, len(list) + 1
      if (i <= len(list)) then
        if (list(i:i) /= ' ') then
          if (.not. inside) then
            n = n + 1; start = i
          end if
          inside = .true.
          cycle
        end if
      end if
      if (inside .and. n == k) then
        w = list(start:i - 1)
        return
      end if
      inside = .false.
    end do
  end function word

  !> Is `w` one of the blank-separated words of `list`?
  pure logical function has_word(list, w)
    character(len=*), intent(in) :: list, w
    integer :: k
    has_word = .false.
    do k = 1, word_count(list)
      if (word(list, k) == trim(w)) then
        has_word = .true.
        return
      end if
    end do
  end function has_word

  !> The words of `list` as a choice in a sentence: "'a', 'b' or 'c'".
  pure function choice_text(list) result(s)
    character(len=*), intent(in) :: list
    character(len=:), allocatable :: s
    integer :: k, n
    n = word_count(list)
    s = ''
    do k = 1, n
      if (k > 1 .and. k < n) s = s//', '
      if (k > 1 .and. k == n) s = s//' or '
      s = s//"'"//word(list, k)//"'"
    end do
  end function choice_text
end module gd_text
