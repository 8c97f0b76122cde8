!> A measured acceleration of the driven part (`&excitation signal_file`): read from a
!! CSV file (t [s], a [m/s^2]; header optional; comma or whitespace) and reconstructed
!! between its samples by a natural cubic spline.  A spline reproduces cubics (error
!! ~ (h w)^4/384 for a component of circular frequency w, h the sampling interval) and
!! puts almost nothing above the signal's band: the images of a component at f near
!! k/h +- f are attenuated like (f h)^4, where a linear interpolation's kinks leave
!! them at (f h)^2 (measured in tests/test_signal.py).  A windowed sinc (Lanczos)
!! was tried first: it does not reproduce a straight line, and was 1e-3 off on a
!! signal sampled 667 times a period.
!!
!! The signal's own time axis is shifted so that its first sample is at t = 0, the
!! start of the excitation.  It must be uniformly sampled (each time within 1 % of a
!! sample interval of the uniform grid: printing rounds times).  A file is read when
!! its model is built.
module gd_signal
  use gd_kinds, only: wp, i8
  use gd_errors, only: error_t, set_error, GD_BAD_INPUT
  use gd_config, only: real_str, int_str
  implicit none
  private
  public :: signal_t, load_signal, signal_value

  type :: signal_t
    real(wp) :: dt = 0.0_wp                  !! sampling interval [s]
    real(wp) :: span = 0.0_wp                !! last sample time - first [s]
    real(wp), allocatable :: a(:)            !! samples, a(1) at t = 0 [m/s^2]
    real(wp), allocatable :: curvature(:)    !! the spline's second derivatives [m/s^4]
  end type signal_t

  ! the cache: one file

contains

  !> The signal of `path`.
  subroutine load_signal(path, sig, err)
    character(len=*), intent(in) :: path
    type(signal_t), intent(out) :: sig
    type(error_t), intent(inout) :: err
    call read_signal(path, sig, err)
  end subroutine load_signal

  !> Read and check a CSV signal: every problem is one sentence naming the file and line.
  subroutine read_signal(path, sig, err)
    character(len=*), intent(in) :: path
    type(signal_t), intent(out) :: sig
    type(error_t), intent(inout) :: err
    real(wp), allocatable :: t(:), a(:)
    character(len=:), allocatable :: line
    integer :: u, ios, lineno, n, k, ntok
    real(wp) :: tv, av, dt
    character(len=256) :: iomsg
    character(len=64) :: bad
    logical :: first
    open (newunit=u, file=path, status='old', action='read', form='formatted', iostat=ios, &
          iomsg=iomsg)
    if (ios /= 0) then
      call fail('cannot be opened: '//trim(iomsg))
      return
    end if
    allocate (t(1024), a(1024))
    n = 0; lineno = 0; first = .true.
    do
      call read_line(u, line, ios)
      if (ios /= 0) exit
      lineno = lineno + 1
      call normalise(line)
      if (len_trim(line) == 0) cycle
      call parse(line, tv, av, ntok, bad, ios)
      if (ios /= 0 .or. ntok /= 2) then
        if (first .and. n == 0) then      ! a header line
          first = .false.
          cycle
        end if
        if (ntok /= 2 .and. ios == 0) then
          call fail('line '//int_str(lineno)//' has '//int_str(ntok)//' cells: a line is'// &
            ' t [s] and a [m/s^2], comma- or space-separated')
        else
          call fail('line '//int_str(lineno)//': '''//trim(bad)//''' is not a number')
        end if
        close (u)
        return
      end if
      first = .false.
      if (.not. (abs(tv) <= huge(tv) .and. abs(av) <= huge(av))) then
        if (.not. abs(tv) <= huge(tv)) then
          call fail('line '//int_str(lineno)//': the time is not a finite number (NaN or inf)')
        else
          call fail('line '//int_str(lineno)//': the acceleration is not a finite number'// &
            ' (NaN or inf)')
        end if
        close (u)
        return
      end if
      if (n > 0) then
        if (.not. tv > t(n)) then
          call fail('line '//int_str(lineno)//': time '//real_str(tv)// &
            ' s is not after the previous '//real_str(t(n))//' s (time must increase)')
          close (u)
          return
        end if
      end if
      if (n == size(t)) call grow()
      n = n + 1
      t(n) = tv; a(n) = av
    end do
    close (u)
    if (n < 2) then
      call fail('holds '//int_str(n)//' sample(s): at least two are needed')
      return
    end if
    dt = (t(n) - t(1))/(n - 1)
    do k = 1, n
      if (abs(t(k) - (t(1) + (k - 1)*dt)) > 0.01_wp*dt) then
        call fail('the sampling is not uniform near t = '//real_str(t(k))//' s (sample '// &
          int_str(k)//' is '//real_str(abs(t(k) - (t(1) + (k - 1)*dt))/dt)// &
          ' intervals off a uniform grid of '//real_str(dt)//' s); resample it uniformly')
        return
      end if
    end do
    sig%dt = dt
    sig%span = t(n) - t(1)
    sig%a = a(1:n)
    call spline(sig)
  contains
    subroutine fail(what)
      character(len=*), intent(in) :: what
      call set_error(err, GD_BAD_INPUT, 'excitation.signal_file '''//path//''' '//what)
    end subroutine fail
    subroutine grow()
      real(wp), allocatable :: tt(:), aa(:)
      allocate (tt(2*size(t)), aa(2*size(a)))
      tt(1:n) = t(1:n); aa(1:n) = a(1:n)
      call move_alloc(tt, t); call move_alloc(aa, a)
    end subroutine grow
  end subroutine read_signal

  !> One line of any length (non-advancing reads).
  subroutine read_line(u, line, ios)
    integer, intent(in) :: u
    character(len=:), allocatable, intent(out) :: line
    integer, intent(out) :: ios
    character(len=256) :: chunk
    integer :: got
    line = ''
    do
      read (u, '(a)', advance='no', iostat=ios, size=got) chunk
      line = line//chunk(1:got)
      if (is_iostat_eor(ios)) then
        ios = 0
        return
      end if
      if (ios /= 0) then
        if (is_iostat_end(ios) .and. len(line) > 0) ios = 0
        return
      end if
    end do
  end subroutine read_line

  !> Commas, semicolons, tabs and carriage returns become blanks.
  pure subroutine normalise(line)
    character(len=*), intent(inout) :: line
    integer :: i
    do i = 1, len(line)
      select case (line(i:i))
      case (',', ';', achar(9), achar(13)); line(i:i) = ' '
      end select
    end do
  end subroutine normalise

  !> The numbers of a blank-separated line: ntok cells, the first two read into t, a;
  !! ios /= 0 and `bad` = the first cell that is not a number.
  subroutine parse(line, t, a, ntok, bad, ios)
    character(len=*), intent(in) :: line
    real(wp), intent(out) :: t, a
    integer, intent(out) :: ntok, ios
    character(len=*), intent(out) :: bad
    integer :: i, j, n
    real(wp) :: v(2), x
    ntok = 0; ios = 0; bad = ''; t = 0.0_wp; a = 0.0_wp
    i = 1; n = len_trim(line)
    do while (i <= n)
      if (line(i:i) == ' ') then
        i = i + 1
        cycle
      end if
      j = i
      do while (j < n)
        if (line(j + 1:j + 1) == ' ') exit
        j = j + 1
      end do
      ntok = ntok + 1
      if (scan(line(i:j), '/') > 0) then     ! '/' would end a list-directed read quietly
        ios = 1
      else
        read (line(i:j), *, iostat=ios) x
      end if
      if (ios /= 0) then
        bad = line(i:j)
        return
      end if
      if (ntok <= 2) v(ntok) = x
      i = j + 1
    end do
    if (ntok >= 2) then
      t = v(1); a = v(2)
    end if
  end subroutine parse

  !> The natural cubic spline through the samples (uniform spacing dt): second
  !! derivatives from the tridiagonal system  c(k-1) + 4 c(k) + c(k+1) =
  !! 6 (a(k-1) - 2 a(k) + a(k+1))/dt^2, c = 0 at both ends (Thomas algorithm).
  pure subroutine spline(sig)
    type(signal_t), intent(inout) :: sig
    real(wp), allocatable :: diag(:), rhs(:)
    integer :: n, k
    n = size(sig%a)
    allocate (sig%curvature(n))
    sig%curvature = 0.0_wp
    if (n < 3) return
    allocate (diag(n), rhs(n))
    diag = 4.0_wp
    do k = 2, n - 1
      rhs(k) = 6.0_wp*(sig%a(k - 1) - 2.0_wp*sig%a(k) + sig%a(k + 1))/sig%dt**2
    end do
    do k = 3, n - 1                       ! forward elimination (off-diagonals are 1)
      diag(k) = diag(k) - 1.0_wp/diag(k - 1)
      rhs(k) = rhs(k) - rhs(k - 1)/diag(k - 1)
    end do
    sig%curvature(n - 1) = rhs(n - 1)/diag(n - 1)
    do k = n - 2, 2, -1
      sig%curvature(k) = (rhs(k) - sig%curvature(k + 1))/diag(k)
    end do
  end subroutine spline

  !> a(t) [m/s^2] on the spline; zero before the first and after the last sample.
  pure real(wp) function signal_value(sig, t) result(v)
    type(signal_t), intent(in) :: sig
    real(wp), intent(in) :: t
    real(wp) :: u, p, q, h2
    integer :: k, n
    v = 0.0_wp
    n = size(sig%a)
    u = t/sig%dt
    if (u < 0.0_wp .or. u > real(n - 1, wp)) return
    k = min(int(u), n - 2) + 1          ! the interval [k, k+1] (1-based samples)
    q = u - (k - 1); p = 1.0_wp - q     ! weights of the right and left sample
    h2 = sig%dt**2/6.0_wp
    v = p*sig%a(k) + q*sig%a(k + 1) + h2*((p**3 - p)*sig%curvature(k) + &
      (q**3 - q)*sig%curvature(k + 1))
  end function signal_value
end module gd_signal
