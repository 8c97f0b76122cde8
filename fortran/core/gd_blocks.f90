!> Fixed blocks of a loop over contacts, so that OpenMP threads can share the loop and
!! the numbers stay the same bit for bit for any number of threads (docs/performance.md,
!! "Threads"), and the passes over long arrays that threads share entry by entry.
!!
!! A loop that adds each pair's force to both of its granules as it goes cannot be run
!! by two threads at once (both might add to one granule), and a reduction over
!! threads adds in an order that depends on their number.  Instead the loop is cut into
!! blocks fixed by its length alone, never by the threads: the contacts of a block are
!! added in their order into the block's own load (the first block's into the granules'
!! loads themselves), and the other blocks' loads are then added to the granules in
!! block order.  Any thread may run any block; each granule receives the same sums in
!! the same order.  A loop shorter than two blocks is one block: the plain serial loop.
module gd_blocks
  use gd_kinds, only: wp
  !$ use omp_lib, only: omp_get_max_threads
  implicit none
  private
  public :: block_count, block_range, listed_range, threads_on, PAIRS_PER_BLOCK, GRANULES_PER_BLOCK
  public :: block_load_t, keep_loads, open_load, add_loads, MAX_BLOCKS
  public :: copy_into, fill, sum_of_squares, shared, ENTRIES_SHARED
  public :: kept_axpy, axpy_drift

  !> contacts of a pair block (a loop of fewer than twice this many is one block)
  integer, parameter :: PAIRS_PER_BLOCK = 1024
  !> granules of a block of the wall contacts' loop (small: a bed lists only its outer
  !! granules near the walls, and two threads need two blocks of them)
  integer, parameter :: GRANULES_PER_BLOCK = 128
  !> blocks of a loop at most (the threads that can share it)
  integer, parameter :: MAX_BLOCKS = 64
  !> entries of an array pass below which one thread does it all: where two threads
  !! that spin briefly before they sleep (the package's wait policy) do a light pass no
  !! slower than one (benchmarks/bench_region_cost.py, docs/performance.md "Threads")
  integer, parameter :: ENTRIES_SHARED = 32768
  !> entries of a block of sum_of_squares (fixed by itself, not by the threads: the sums'
  !! grouping, so their bits)
  integer, parameter :: ENTRIES_SUMMED = 8192

  !> The load (forces, torques: its components) a pair block gives the granules lo:hi
  !! its pairs touch, added up from zero in the block's order.
  type :: block_load_t
    integer :: lo = 1, hi = 0
    real(wp), allocatable :: f(:, :)    !! (lo:hi, components) [N] or [N m]
  end type block_load_t

contains

  !> The blocks of a loop over n items, at about `per_block` items a block: 1 below two
  !! blocks, at most MAX_BLOCKS.
  pure integer function block_count(n, per_block) result(nb)
    integer, intent(in) :: n, per_block
    nb = max(1, min(MAX_BLOCKS, n/per_block))
  end function block_count

  !> Items first:last of block b of nb over n items (the blocks differ by at most one).
  pure subroutine block_range(n, nb, b, first, last)
    integer, intent(in) :: n, nb, b
    integer, intent(out) :: first, last
    first = int(int(b - 1, 8)*n/nb) + 1
    last = int(int(b, 8)*n/nb)
  end subroutine block_range

  !> Entries first:last of `listed` (granules, increasing) in block b of the granules 1:n
  !! cut into nb blocks (block_range): a block of listed granules is bounded by the
  !! granules' numbers, so that which other granules are listed moves no block's bounds
  !! (the wall list keeps granules listed after they leave the walls, gd_wall_list).
  pure subroutine listed_range(listed, n, nb, b, first, last)
    integer, intent(in) :: listed(:), n, nb, b
    integer, intent(out) :: first, last
    integer :: g_first, g_last
    call block_range(n, nb, b, g_first, g_last)
    first = first_from(g_first)
    last = first_from(g_last + 1) - 1
  contains
    !> The first entry of `listed` at granule g or above (size + 1 if none): bisection.
    pure integer function first_from(g) result(q)
      integer, intent(in) :: g
      integer :: lo, hi, mid
      lo = 1; hi = size(listed) + 1          ! listed(lo - 1) < g <= listed(hi)
      do while (lo < hi)
        mid = (lo + hi)/2
        if (listed(mid) < g) then
          lo = mid + 1
        else
          hi = mid
        end if
      end do
      q = lo
    end function first_from
  end subroutine listed_range

  !> The loads of a loop's nb blocks, kept by the caller from call to call: made again
  !! only when the count changes (each load keeps its array too: open_load).
  subroutine keep_loads(loads, nb)
    type(block_load_t), intent(inout), allocatable :: loads(:)
    integer, intent(in) :: nb
    if (allocated(loads)) then
      if (size(loads) == nb) return
      deallocate (loads)
    end if
    allocate (loads(nb))
  end subroutine keep_loads

  !> The load of the block of pairs first:last, of `components` components, zero over
  !! the granules the block touches (a short stretch where the list is sorted by first
  !! granule and the granules are numbered in space).  Its array is kept from call to call
  !! and allocated again only where that stretch changes (a new pair list).
  pure subroutine open_load(load, pairs, first, last, components)
    type(block_load_t), intent(inout) :: load
    integer, intent(in) :: pairs(:, :), first, last, components
    integer :: k
    load%lo = pairs(1, first); load%hi = pairs(1, first)
    do k = first, last            ! (both granules of each pair in one pass)
      load%lo = min(load%lo, pairs(1, k), pairs(2, k))
      load%hi = max(load%hi, pairs(1, k), pairs(2, k))
    end do
    if (allocated(load%f)) then
      if (lbound(load%f, 1) /= load%lo .or. ubound(load%f, 1) /= load%hi .or. &
          size(load%f, 2) /= components) deallocate (load%f)
    end if
    if (.not. allocated(load%f)) allocate (load%f(load%lo:load%hi, components))
    load%f = 0.0_wp
  end subroutine open_load

  !> The loads of blocks 2, 3, ... added to the granules' x1, x2, x3 (the loads'
  !! components first, first + 1, first + 2; block 1's already in them) [N] or [N m],
  !! block after block: the same order for any number of threads, which share the
  !! granules out in stretches of GRANULES_PER_BLOCK (any stretch gives the same sums).
  !! Discs: fx, fy, tq from components 1:3; spheres: f(:, 1:3) from 1:3, tq(:, 1:3) from 4:6.
  subroutine add_loads(loads, x1, x2, x3, first)
    type(block_load_t), intent(in) :: loads(:)
    real(wp), intent(inout), contiguous :: x1(:), x2(:), x3(:)
    integer, intent(in) :: first
    integer :: c, nc
    nc = (size(x1) + GRANULES_PER_BLOCK - 1)/GRANULES_PER_BLOCK
    if (threads_on()) then
      !$omp parallel do schedule(static)
      do c = 1, nc
        call add_stretch(c)
      end do
      !$omp end parallel do
    else                               ! one thread: the stretches in turn, outside OpenMP
      do c = 1, nc
        call add_stretch(c)
      end do
    end if
  contains
    !> Stretch c of the granules (GRANULES_PER_BLOCK of them), every later block's load in it.
    subroutine add_stretch(c)
      integer, intent(in) :: c
      integer :: b, i, lo, hi
      lo = (c - 1)*GRANULES_PER_BLOCK + 1; hi = min(size(x1), c*GRANULES_PER_BLOCK)
      do b = 2, size(loads)
        do i = max(lo, loads(b)%lo), min(hi, loads(b)%hi)
          x1(i) = x1(i) + loads(b)%f(i, first)
          x2(i) = x2(i) + loads(b)%f(i, first + 1)
          x3(i) = x3(i) + loads(b)%f(i, first + 2)
        end do
      end do
    end subroutine add_stretch
  end subroutine add_loads

  !> y = y + a x and keep = x, entry by entry, in one pass (the same numbers however the
  !! entries are shared out).
  subroutine kept_axpy(y, a, x, keep)
    real(wp), intent(inout), contiguous :: y(:)
    real(wp), intent(in) :: a
    real(wp), intent(in), contiguous :: x(:)
    real(wp), intent(out), contiguous :: keep(:)
    integer :: i
    if (.not. shared(size(y))) then
      keep = x; y = y + a*x
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(y)
      keep(i) = x(i); y(i) = y(i) + a*x(i)
    end do
    !$omp end parallel do simd
  end subroutine kept_axpy

  !> y = y + a x, then z = z + b y on the first size(z) entries of y, in one pass (the
  !! same numbers as the two passes one after the other, however shared out).
  subroutine axpy_drift(y, a, x, z, b)
    real(wp), intent(inout), contiguous :: y(:), z(:)
    real(wp), intent(in) :: a, b
    real(wp), intent(in), contiguous :: x(:)
    integer :: i
    if (.not. shared(size(y))) then
      y = y + a*x
      z = z + b*y(1:size(z))
      return
    end if
    !$omp parallel
    !$omp do simd schedule(static)
    do i = 1, size(z)
      y(i) = y(i) + a*x(i); z(i) = z(i) + b*y(i)
    end do
    !$omp end do simd nowait
    !$omp do simd schedule(static)
    do i = size(z) + 1, size(y)
      y(i) = y(i) + a*x(i)
    end do
    !$omp end do simd
    !$omp end parallel
  end subroutine axpy_drift

  !> y = x, entry by entry.
  subroutine copy_into(y, x)
    real(wp), intent(out), contiguous :: y(:)
    real(wp), intent(in), contiguous :: x(:)
    integer :: i
    if (.not. shared(size(y))) then
      y = x
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(y)
      y(i) = x(i)
    end do
    !$omp end parallel do simd
  end subroutine copy_into

  !> y = v, every entry.
  subroutine fill(y, v)
    real(wp), intent(out), contiguous :: y(:)
    real(wp), intent(in) :: v
    integer :: i
    if (.not. shared(size(y))) then
      y = v
      return
    end if
    !$omp parallel do simd schedule(static)
    do i = 1, size(y)
      y(i) = v
    end do
    !$omp end parallel do simd
  end subroutine fill

  !> The sum of the squares of x, in fixed blocks of ENTRIES_SUMMED entries added in
  !! order (one block, below two: the plain sum in the entries' order).  With `listed`
  !! (increasing), only the listed records of `per` entries hold nonzero entries (record
  !! g is x((g-1)*per + 1 : g*per)): each block then adds only the listed records'
  !! entries in it, in their order, the same sum bit for bit (a zero entry adds nothing
  !! exactly) at the cost of the listed entries.
  function sum_of_squares(x, per, listed) result(s)
    real(wp), intent(in), contiguous :: x(:)
    integer, intent(in), optional :: per
    integer, intent(in), optional, contiguous :: listed(:)
    real(wp) :: s
    real(wp), allocatable :: part(:)
    integer :: nb, b
    nb = block_count(size(x), ENTRIES_SUMMED)
    if (nb == 1) then
      s = block_sum(1, size(x))
      return
    end if
    allocate (part(nb))
    if (shared(size(x))) then
      !$omp parallel do schedule(static)
      do b = 1, nb
        part(b) = part_sum(b)
      end do
      !$omp end parallel do
    else                               ! one thread, or too few entries to share
      do b = 1, nb
        part(b) = part_sum(b)
      end do
    end if
    s = part(1)
    do b = 2, nb
      s = s + part(b)
    end do
  contains
    !> The sum of block b of the nb blocks of x (block_sum).
    real(wp) function part_sum(b)
      integer, intent(in) :: b
      integer :: first, last
      call block_range(size(x), nb, b, first, last)
      part_sum = block_sum(first, last)
    end function part_sum

    !> The sum of the squares of x(first:last) (with `listed`: of the listed records'
    !! entries among them), in order.
    real(wp) function block_sum(first, last) result(t)
      integer, intent(in) :: first, last
      integer :: lo, hi, mid, q, e, base
      if (.not. present(listed)) then
        t = sum(x(first:last)**2)
        return
      end if
      lo = 1; hi = size(listed) + 1       ! the first listed record ending at or after `first`
      do while (lo < hi)
        mid = (lo + hi)/2
        if (listed(mid)*per < first) then
          lo = mid + 1
        else
          hi = mid
        end if
      end do
      t = 0.0_wp
      do q = lo, size(listed)
        base = (listed(q) - 1)*per
        if (base >= last) exit
        do e = max(first, base + 1), min(last, base + per)
          t = t + x(e)**2
        end do
      end do
    end function block_sum
  end function sum_of_squares

  !> Is a pass over n entries long enough to share between threads, and are there threads
  !! to share it?  (A shorter pass runs as plain array arithmetic, without OpenMP.)
  logical function shared(n)
    integer, intent(in) :: n
    shared = n >= ENTRIES_SHARED
    if (shared) shared = threads_on()
  end function shared

  !> Does the run have more than one thread to share its loops (run.threads)?
  logical function threads_on()
    threads_on = .false.
    !$ threads_on = omp_get_max_threads() > 1
  end function threads_on
end module gd_blocks
