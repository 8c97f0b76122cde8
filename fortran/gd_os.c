/* The operating-system services granudamp-solve needs around its result file, called
 * from Fortran through bind(C) (gd_hdf5.f90): the output's advisory lock, the room left
 * for it, the part files killed writers left beside it, the reason of the last failed
 * call, an exit that skips HDF5's own clean-up (which, for a file whose write failed,
 * writes again and crashes), and the signals that stop a run.
 *
 * Signals: SIGINT, SIGTERM and SIGHUP (one the solver was started with ignored, as
 * under nohup, stays ignored).  From the lock's taking until the result file opens,
 * one ends the process at once: the lock removed, one line said, status 128 + signal
 * (nothing has been written).  From then on (gd_note_stop_signals) the handler only
 * records the signal's number in `stop_signal`; the run loop reads it through
 * gd_stop_signal() between two kernel chunks, writes what it has computed, closes the
 * file and exits with 128 + signal.  `stop_signal` is process state, owned by this OS
 * layer (a signal is delivered to the process, not to a run): the Fortran holds none.
 * The noting handler is SA_RESETHAND: a second signal of the kind while the run stops
 * takes the default action (a second Ctrl-C ends the process at once; the file keeps
 * its last committed block, as after kill -9, and `granudamp run --resume` reads it).
 *
 * The lock is the one granudamp.safefile takes in Python: an exclusive, non-blocking
 * flock(2) on OUT.lock, whose content is the holder's pid; the holder removes it
 * while still holding it; a taker checks that the file it locked is still the one of
 * that name (its last holder may have removed it in between). */
#define _GNU_SOURCE
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <time.h>
#include <unistd.h>

static char held_lock[4096];         /* the lock held, removed if a signal ends the run */
static char early_words[4200];       /* the line said by a signal before the file opens */
static size_t early_len;

/* The signal that asked the run to stop (0: none): set by on_stop_signal only. */
static volatile sig_atomic_t stop_signal = 0;

static const int stop_signals[] = {SIGINT, SIGTERM, SIGHUP};

/* Before the result file opens: remove the lock, say so, end (async-signal-safe calls
 * only: unlink, write, _exit). */
static void on_signal(int sig)
{
    if (held_lock[0] != '\0')
        unlink(held_lock);
    if (early_len > 0) {
        ssize_t w = write(STDERR_FILENO, early_words, early_len);
        (void)w;
    }
    _exit(128 + sig);
}

/* While the result file is open: note the signal, nothing else. */
static void on_stop_signal(int sig)
{
    stop_signal = sig;
}

/* Install `handler` (flags `flags`) for the stop signals, except one inherited ignored. */
static void handle_stop_signals(void (*handler)(int), int flags)
{
    struct sigaction sa, old;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = handler;
    sa.sa_flags = flags;
    sigemptyset(&sa.sa_mask);
    for (size_t i = 0; i < sizeof stop_signals / sizeof stop_signals[0]; i++) {
        if (sigaction(stop_signals[i], NULL, &old) == 0 && old.sa_handler == SIG_IGN)
            continue;                /* nohup, or a background job's SIGINT: stays so */
        sigaction(stop_signals[i], &sa, NULL);
    }
}

/* Until the file opens, Ctrl-C, SIGTERM and SIGHUP end the run at once (status
 * 128 + signal), the lock file removed. */
static void end_on_signals(const char *lock_path)
{
    size_t n = strlen(lock_path);
    if (n >= sizeof held_lock)
        return;
    memcpy(held_lock, lock_path, n + 1);
    int k = snprintf(early_words, sizeof early_words,
                     "granudamp-solve: interrupted before the run's first sample; "
                     "%.*s was not written\n", (int)(n > 5 ? n - 5 : n), lock_path);
    early_len = k > 0 && (size_t)k < sizeof early_words ? (size_t)k : 0;
    handle_stop_signals(on_signal, 0);
}

/* From now on (the result file about to open) a stop signal is only noted, for the run
 * loop to read through gd_stop_signal(); a second one of the kind takes the default
 * action.  SA_RESTART: no system call of HDF5 or of the Fortran runtime fails with
 * EINTR because of it. */
void gd_note_stop_signals(void)
{
    handle_stop_signals(on_stop_signal, SA_RESTART | SA_RESETHAND);
    /* stderr through a pipe whose reader a Ctrl-C ended (`... 2>&1 | tee log`): a write
     * fails with EPIPE, which the run's messages ignore, instead of SIGPIPE ending the
     * run before its file is closed */
    signal(SIGPIPE, SIG_IGN);
}

/* The signal that asked the run to stop, 0 if none has. */
int gd_stop_signal(void)
{
    return (int)stop_signal;
}

/* Take the lock `lock_path`.  Returns its file descriptor (>= 0); -1 if another
 * process holds it (*holder: its pid, or 0 if unknown); -2 on another failure
 * (*holder: errno). */
int gd_lock_acquire(const char *lock_path, int *holder)
{
    *holder = 0;
    for (;;) {
        int fd = open(lock_path, O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0) {
            *holder = errno;
            return -2;
        }
        if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
            int e = errno;
            char buf[32] = {0};
            if (e == EWOULDBLOCK || e == EAGAIN || e == EACCES) {
                ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
                if (n > 0)
                    *holder = atoi(buf);
                close(fd);
                return -1;
            }
            close(fd);
            *holder = e;
            return -2;
        }
        struct stat a, b;
        if (stat(lock_path, &a) == 0 && fstat(fd, &b) == 0 && a.st_ino == b.st_ino &&
            a.st_dev == b.st_dev) {
            char pid[32];
            int n = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
            if (ftruncate(fd, 0) == 0 && n > 0) {
                ssize_t w = pwrite(fd, pid, (size_t)n, 0);
                (void)w;             /* a full disk: the lock holds, only the pid is missing */
            }
            end_on_signals(lock_path);
            return fd;
        }
        close(fd);                   /* removed by its last holder meanwhile: again */
    }
}

/* Release the lock taken as `fd` on `lock_path` (removed first, while still held). */
void gd_lock_release(int fd, const char *lock_path)
{
    if (fd < 0)
        return;
    held_lock[0] = '\0';
    unlink(lock_path);
    close(fd);
}

double gd_free_bytes(const char *path);

/* 1 if `nbytes` more can be written to the file `path` (the file system's free space
 * and the process's file-size limit), else 0 with *reason the errno to report. */
int gd_room(const char *path, double nbytes, int *reason)
{
    *reason = 0;
    double free_bytes = gd_free_bytes(path);
    if (free_bytes >= 0.0 && free_bytes < nbytes) {
        *reason = ENOSPC;
        return 0;
    }
    struct rlimit r;
    if (getrlimit(RLIMIT_FSIZE, &r) == 0 && r.rlim_cur != RLIM_INFINITY) {
        struct stat s;
        double size = stat(path, &s) == 0 ? (double)s.st_size : 0.0;
        if (size + nbytes > (double)r.rlim_cur) {
            *reason = EFBIG;
            return 0;
        }
    }
    return 1;
}

/* Free bytes of the file system holding `path`'s directory (-1 if unknown). */
double gd_free_bytes(const char *path)
{
    char dir[4096];
    size_t len = strlen(path);
    if (len >= sizeof dir)
        return -1.0;
    memcpy(dir, path, len + 1);
    char *slash = strrchr(dir, '/');
    if (slash == NULL)
        strcpy(dir, ".");
    else if (slash == dir)
        dir[1] = '\0';
    else
        *slash = '\0';
    struct statvfs v;
    if (statvfs(dir, &v) != 0)
        return -1.0;
    return (double)v.f_bavail * (double)v.f_frsize;
}

/* The current errno (the reason of the last failed system call). */
int gd_errno(void)
{
    return errno;
}

/* The process's id. */
int gd_pid(void)
{
    return (int)getpid();
}

/* rename(2): 0, or -1 with errno set. */
int gd_rename(const char *from, const char *to)
{
    return rename(from, to);
}

/* Does process `pid` run?  kill(pid, 0) succeeds, or fails only for want of permission. */
static int pid_alive(long pid)
{
    return kill((pid_t)pid, 0) == 0 || errno == EPERM;
}

/* Remove the parts `path`.<pid>.part (beside `path`) that a writer killed before it
 * renamed its new file into place left: those whose pid no longer runs.  A live
 * writer's part and this process's own stay; errno is kept. */
void gd_remove_stale_parts(const char *path)
{
    int e = errno;
    const char *slash = strrchr(path, '/');
    const char *base = slash != NULL ? slash + 1 : path;
    size_t nbase = strlen(base);
    if (nbase == 0)                              /* a folder, not a file: nothing is its part */
        return;
    char dir[4096];
    size_t ndir = slash == NULL ? 1 : slash == path ? 1 : (size_t)(slash - path);
    if (ndir >= sizeof dir)
        return;
    memcpy(dir, slash == NULL ? "." : path, ndir);
    dir[ndir] = '\0';
    DIR *d = opendir(dir);
    if (d == NULL) {
        errno = e;
        return;
    }
    struct dirent *entry;
    while ((entry = readdir(d)) != NULL) {
        const char *name = entry->d_name;
        size_t n = strlen(name);
        if (n <= nbase + 6 || strncmp(name, base, nbase) != 0 || name[nbase] != '.' ||
            strcmp(name + n - 5, ".part") != 0)
            continue;
        size_t digits = n - nbase - 6;           /* between NAME. and .part */
        const char *pid = name + nbase + 1;
        if (digits > 9 || strspn(pid, "0123456789") != digits)
            continue;
        long p = strtol(pid, NULL, 10);
        if (p > 0 && p != (long)getpid() && !pid_alive(p))
            unlinkat(dirfd(d), name, 0);
    }
    closedir(d);
    errno = e;
}

/* Set errno to 0: before a call whose failure's errno is to be read. */
void gd_clear_errno(void)
{
    errno = 0;
}

/* After an open of `path` that failed: 1 if it failed because another process holds
 * the file open (HDF5's lock: EAGAIN from flock; EACCES from fcntl locks, when the file
 * is there and writable, so that EACCES is not the file's permission) and less than
 * `limit` [s] has passed since the first call of this wait (*since < 0 on that call:
 * set to now), after a sleep of 10 ms (try again); 2 if it is so held and the wait is
 * over; 0 if it failed for another reason.  errno is kept.  A reader that looks into a
 * run's file (granudamp analyze, a notebook) holds it for milliseconds; the solver waits
 * for it rather than fail. */
int gd_retry_while_held(const char *path, double *since, double limit)
{
    int e = errno;
    struct timespec now;
    int locked = e == EAGAIN || e == EWOULDBLOCK ||
                 (e == EACCES && access(path, W_OK) == 0);
    if (!locked) {
        errno = e;
        return 0;
    }
    clock_gettime(CLOCK_MONOTONIC, &now);
    double t = (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
    if (*since < 0.0)
        *since = t;
    if (t - *since >= limit) {
        errno = e;
        return 2;
    }
    struct timespec pause = {0, 10000000L};
    nanosleep(&pause, NULL);
    errno = e;
    return 1;
}

/* The words for error number `e` into buf[0:n) (blank padded, for Fortran). */
void gd_strerror(int e, char *buf, int n)
{
    const char *s = strerror(e);
    int k = 0;
    for (; k < n && s[k] != '\0'; k++)
        buf[k] = s[k];
    for (; k < n; k++)
        buf[k] = ' ';
}

/* 1 if `path` names an existing file (or anything), else 0. */
int gd_exists(const char *path)
{
    struct stat s;
    return lstat(path, &s) == 0;
}

/* 1 if the two paths name one file (same device and inode). */
int gd_same_file(const char *a, const char *b)
{
    struct stat x, y;
    if (stat(a, &x) != 0 || stat(b, &y) != 0)
        return 0;
    return x.st_ino == y.st_ino && x.st_dev == y.st_dev;
}

/* End the process now with `status`, without the library's exit handlers. */
void gd_exit_now(int status)
{
    fflush(NULL);
    _exit(status);
}
