/* fault_inject.c - LD_PRELOAD fault injector at the system-call boundary.
 *
 * It stands in for the operating system where the tests cannot make the
 * real fault happen (a full disk, a failing read of a video, an allocation
 * that fails, a device ioctl that errors): it wraps the libc entry points
 * that ripwatch and its libraries call through the dynamic linker, and
 * makes chosen calls fail with a chosen errno, exactly as the kernel or
 * the allocator would report it. Everything else passes through to the
 * real function. Used by tests/e2e/faults.sh; build/fault_inject.so.
 *
 *   RW_FAULT="RULE[;RULE...]"     the faults (unset: nothing is changed)
 *   RULE = CALL:ERRNO[:OPTION...]
 *   CALL   read write open fsync rename unlink mkdir close ioctl
 *          malloc calloc realloc        (open covers open, open64, openat,
 *          openat64 and creat)
 *   ERRNO  a name (ENOSPC, EIO, ENOMEM, EACCES, EROFS, ENODEV, EDQUOT, ...)
 *          or a number; 0 with sleep= only slows the call down
 *   OPTIONs
 *     path=TEXT  only calls on a path containing TEXT: open, rename (either
 *                name), unlink, mkdir by their path; read, write, fsync,
 *                close, ioctl by the path their descriptor was opened with
 *     after=N    let the first N matching calls through (default 0)
 *     nth=N      fail only the Nth matching call (same as after=N-1 count=1)
 *     count=K    fail at most K calls, then pass again (default: all)
 *     min=BYTES  malloc, calloc, realloc, read, write: only requests of at
 *                least BYTES
 *     from=main  malloc, calloc, realloc: only calls made by ripwatch's own
 *                code (the main program's text), not by the libraries
 *     short      read, write: the first failing call moves half the bytes
 *                and returns that count (a short write, as a filling disk
 *                gives); the following ones fail with ERRNO
 *     req=NUM    ioctl: only this request number (decimal or 0x hex)
 *     sleep=MS   the call first waits MS milliseconds (a slow disk or device);
 *                with ERRNO 0 it then goes through, otherwise it fails
 *   RW_FAULT_LOG=FILE   one line per injected fault, e.g.
 *                "fault write(fd 5 /tmp/x/out/likelihood.pgm.tmp.42) = -1 ENOSPC",
 *                and at exit one line per rule: "rule 1 write: 7 matching calls, 1 failed"
 *                (a sweep learns from it how many calls there are to fail)
 *
 * Examples:
 *   RW_FAULT=write:ENOSPC:path=/out/:after=3      the disk fills on the 4th write
 *   RW_FAULT=malloc:ENOMEM:from=main:nth=1        ripwatch's first allocation fails
 *   RW_FAULT=read:EIO:path=clip.y4m:after=5       the video's 6th read fails
 *
 * Robustness: the allocation wrappers call glibc's __libc_malloc & co.
 * directly (as tests/support/malloc_count.c), so they never recurse and
 * need no dlsym; the other wrappers find the real function with
 * dlsym(RTLD_NEXT) (which may itself allocate: that goes to the allocation
 * wrappers, fine). The rules are parsed once, into static storage, without
 * allocating. Counters are atomic (ripwatch's Modbus server is a thread).
 * Calls that libc makes internally (fopen's own open, for instance) do not
 * go through the dynamic linker and are not seen: ripwatch's output and
 * input paths use open/read/write/fsync/rename directly. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <link.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);

enum {
    C_READ,
    C_WRITE,
    C_OPEN,
    C_FSYNC,
    C_RENAME,
    C_UNLINK,
    C_MKDIR,
    C_CLOSE,
    C_IOCTL,
    C_MALLOC,
    C_CALLOC,
    C_REALLOC,
    C_N
};
static const char *const call_names[C_N] = {"read",   "write",  "open",   "fsync",
                                            "rename", "unlink", "mkdir",  "close",
                                            "ioctl",  "malloc", "calloc", "realloc"};

/* The real function, found once. */
#define REAL(name)                                                                                 \
    static __typeof__(&name) real_##name;                                                          \
    if (!real_##name)                                                                              \
        real_##name = (__typeof__(&name))dlsym(RTLD_NEXT, #name);

#define MAX_RULES 8
typedef struct {
    int call, err;
    char path[192];
    long after, count; /* count < 0: unlimited */
    size_t min;
    int from_main, shortio;
    int has_req;
    unsigned long req;
    long sleep_ms;
    long seen, failed; /* atomic */
} rule;

static rule rules[MAX_RULES];
static int nrules, parsed;
static uintptr_t main_lo, main_hi; /* the main program's executable segments */

/* The path each descriptor was opened with (descriptors below FD_MAX). */
#define FD_MAX 1024
#define FD_PATH 192
static char fd_path[FD_MAX][FD_PATH];

static const struct {
    const char *name;
    int value;
} errnos[] = {{"EPERM", EPERM},   {"ENOENT", ENOENT},   {"EINTR", EINTR},        {"EIO", EIO},
              {"ENXIO", ENXIO},   {"EBADF", EBADF},     {"EAGAIN", EAGAIN},      {"ENOMEM", ENOMEM},
              {"EACCES", EACCES}, {"EBUSY", EBUSY},     {"EEXIST", EEXIST},      {"EXDEV", EXDEV},
              {"ENODEV", ENODEV}, {"ENOTDIR", ENOTDIR}, {"EISDIR", EISDIR},      {"EINVAL", EINVAL},
              {"EMFILE", EMFILE}, {"EFBIG", EFBIG},     {"ENOSPC", ENOSPC},      {"EROFS", EROFS},
              {"EPIPE", EPIPE},   {"EDQUOT", EDQUOT},   {"ETIMEDOUT", ETIMEDOUT}};

static const char *errno_name(int e)
{
    for (size_t i = 0; i < sizeof errnos / sizeof errnos[0]; i++)
        if (errnos[i].value == e)
            return errnos[i].name;
    return "E?";
}

static void die_spec(const char *why, const char *spec)
{
    /* a wrong RW_FAULT is a broken test: say so loudly and stop */
    char buf[512];
    int n = snprintf(buf, sizeof buf, "fault_inject: RW_FAULT: %s in '%s'\n", why, spec);
    if (n > 0 && write(2, buf, (size_t)n) < 0) {
        /* nothing else to do */
    }
    _exit(125);
}

static int find_main(struct dl_phdr_info *info, size_t size, void *data)
{
    (void)size;
    (void)data;
    /* the first object is the main program */
    for (int i = 0; i < info->dlpi_phnum; i++) {
        const ElfW(Phdr) *ph = &info->dlpi_phdr[i];
        if (ph->p_type == PT_LOAD && (ph->p_flags & PF_X)) {
            uintptr_t lo = info->dlpi_addr + ph->p_vaddr, hi = lo + ph->p_memsz;
            if (!main_lo || lo < main_lo)
                main_lo = lo;
            if (hi > main_hi)
                main_hi = hi;
        }
    }
    return 1; /* stop after the first */
}

static void parse(void)
{
    if (parsed)
        return;
    parsed = 1;
    const char *spec = getenv("RW_FAULT");
    if (!spec || !*spec)
        return;
    char buf[1024];
    if (strlen(spec) >= sizeof buf)
        die_spec("too long", spec);
    strcpy(buf, spec);
    char *save = NULL;
    for (char *r = strtok_r(buf, ";", &save); r; r = strtok_r(NULL, ";", &save)) {
        if (nrules == MAX_RULES)
            die_spec("more than 8 rules", spec);
        rule *ru = &rules[nrules];
        memset(ru, 0, sizeof *ru);
        ru->call = -1;
        ru->count = -1;
        char *s2 = NULL;
        int field = 0;
        for (char *f = strtok_r(r, ":", &s2); f; f = strtok_r(NULL, ":", &s2), field++) {
            if (field == 0) {
                for (int c = 0; c < C_N; c++)
                    if (!strcmp(f, call_names[c]))
                        ru->call = c;
                if (ru->call < 0)
                    die_spec("unknown call", spec);
            } else if (field == 1) {
                for (size_t i = 0; i < sizeof errnos / sizeof errnos[0]; i++)
                    if (!strcmp(f, errnos[i].name))
                        ru->err = errnos[i].value;
                if (!ru->err)
                    ru->err = (int)strtol(f, NULL, 0);
                if (ru->err < 0 || (ru->err == 0 && strcmp(f, "0")))
                    die_spec("unknown errno", spec);
            } else if (!strncmp(f, "path=", 5)) {
                if (strlen(f + 5) >= sizeof ru->path)
                    die_spec("path too long", spec);
                strcpy(ru->path, f + 5);
            } else if (!strncmp(f, "after=", 6)) {
                ru->after = strtol(f + 6, NULL, 10);
            } else if (!strncmp(f, "nth=", 4)) {
                ru->after = strtol(f + 4, NULL, 10) - 1;
                ru->count = 1;
                if (ru->after < 0)
                    die_spec("nth counts from 1", spec);
            } else if (!strncmp(f, "count=", 6)) {
                ru->count = strtol(f + 6, NULL, 10);
            } else if (!strncmp(f, "min=", 4)) {
                ru->min = (size_t)strtoull(f + 4, NULL, 10);
            } else if (!strcmp(f, "from=main")) {
                ru->from_main = 1;
            } else if (!strcmp(f, "short")) {
                ru->shortio = 1;
            } else if (!strncmp(f, "sleep=", 6)) {
                ru->sleep_ms = strtol(f + 6, NULL, 10);
            } else if (!strncmp(f, "req=", 4)) {
                ru->has_req = 1;
                ru->req = strtoul(f + 4, NULL, 0);
            } else {
                die_spec("unknown option", spec);
            }
        }
        if (field < 2)
            die_spec("a rule needs CALL:ERRNO", spec);
        if (ru->err == 0 && ru->sleep_ms <= 0)
            die_spec("ERRNO 0 needs sleep=MS", spec);
        nrules++;
    }
    dl_iterate_phdr(find_main, NULL);
}

__attribute__((constructor)) static void init(void)
{
    parse();
}

static void log_fault(const char *call, const char *what, int err)
{
    const char *path = getenv("RW_FAULT_LOG");
    if (!path)
        return;
    static int (*real_open)(const char *, int, ...);
    static ssize_t (*real_write)(int, const void *, size_t);
    static int (*real_close)(int);
    if (!real_open) {
        real_open = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open");
        real_write = (ssize_t(*)(int, const void *, size_t))dlsym(RTLD_NEXT, "write");
        real_close = (int (*)(int))dlsym(RTLD_NEXT, "close");
    }
    char line[512];
    int n = snprintf(line, sizeof line, "fault %s(%s) = -1 %s\n", call, what, errno_name(err));
    int fd = real_open(path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd >= 0) {
        if (n > 0 && real_write(fd, line, (size_t)n) < 0) {
            /* nothing to do */
        }
        real_close(fd);
    }
}

__attribute__((destructor)) static void report(void)
{
    const char *path = getenv("RW_FAULT_LOG");
    if (!path || !nrules)
        return;
    REAL(open);
    REAL(write);
    REAL(close);
    int fd = real_open(path, O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0)
        return;
    for (int i = 0; i < nrules; i++) {
        char line[128];
        long seen = __atomic_load_n(&rules[i].seen, __ATOMIC_RELAXED);
        long failed = seen - rules[i].after;
        if (failed < 0)
            failed = 0;
        if (rules[i].count >= 0 && failed > rules[i].count)
            failed = rules[i].count;
        int n = snprintf(line, sizeof line, "rule %d %s: %ld matching calls, %ld failed\n", i + 1,
                         call_names[rules[i].call], seen, failed);
        if (n > 0 && real_write(fd, line, (size_t)n) < 0)
            break;
    }
    real_close(fd);
}

/* Should this call fail? Returns the rule (to fail with) or NULL. */
static rule *decide(int call, const char *path, const char *path2, size_t bytes, uintptr_t caller,
                    int has_req, unsigned long req)
{
    if (!parsed)
        parse();
    for (int i = 0; i < nrules; i++) {
        rule *r = &rules[i];
        if (r->call != call)
            continue;
        if (r->path[0]) {
            int hit = (path && strstr(path, r->path)) || (path2 && strstr(path2, r->path));
            if (!hit)
                continue;
        }
        if (r->min && bytes < r->min)
            continue;
        if (r->from_main && !(caller >= main_lo && caller < main_hi))
            continue;
        if (r->has_req && (!has_req || req != r->req))
            continue;
        long k = __atomic_fetch_add(&r->seen, 1, __ATOMIC_RELAXED);
        if (k < r->after)
            continue;
        if (r->count >= 0) {
            long f = __atomic_fetch_add(&r->failed, 1, __ATOMIC_RELAXED);
            if (f >= r->count)
                continue;
        } else {
            __atomic_fetch_add(&r->failed, 1, __ATOMIC_RELAXED);
        }
        if (r->sleep_ms > 0) {
            struct timespec ts = {r->sleep_ms / 1000, (r->sleep_ms % 1000) * 1000000L};
            while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
            }
        }
        if (r->err == 0)
            return NULL; /* slowed down only */
        return r;
    }
    return NULL;
}

static const char *path_of(int fd)
{
    return fd >= 0 && fd < FD_MAX && fd_path[fd][0] ? fd_path[fd] : NULL;
}

static void remember(int fd, const char *path)
{
    if (fd >= 0 && fd < FD_MAX) {
        size_t n = strlen(path);
        if (n >= FD_PATH) /* keep the end: the file name matters most */
            path += n - (FD_PATH - 1);
        memcpy(fd_path[fd], path, strlen(path) + 1);
    }
}

/* ---- allocation ---------------------------------------------------------- */

void *malloc(size_t n)
{
    if (nrules) {
        rule *r = decide(C_MALLOC, NULL, NULL, n, (uintptr_t)__builtin_return_address(0), 0, 0);
        if (r) {
            char w[64];
            snprintf(w, sizeof w, "%zu", n);
            log_fault("malloc", w, r->err);
            errno = r->err;
            return NULL;
        }
    }
    return __libc_malloc(n);
}

void *calloc(size_t a, size_t b)
{
    if (nrules) {
        rule *r = decide(C_CALLOC, NULL, NULL, a * b, (uintptr_t)__builtin_return_address(0), 0, 0);
        if (r) {
            char w[64];
            snprintf(w, sizeof w, "%zu, %zu", a, b);
            log_fault("calloc", w, r->err);
            errno = r->err;
            return NULL;
        }
    }
    return __libc_calloc(a, b);
}

void *realloc(void *p, size_t n)
{
    if (nrules) {
        rule *r = decide(C_REALLOC, NULL, NULL, n, (uintptr_t)__builtin_return_address(0), 0, 0);
        if (r) {
            char w[64];
            snprintf(w, sizeof w, "%p, %zu", p, n);
            log_fault("realloc", w, r->err);
            errno = r->err;
            return NULL; /* the old block stays valid, as with a real failure */
        }
    }
    return __libc_realloc(p, n);
}

/* ---- files and descriptors ------------------------------------------------ */

static int open_common(int dirfd, const char *path, int flags, mode_t mode, int at)
{
    rule *r = decide(C_OPEN, path, NULL, 0, 0, 0, 0);
    if (r) {
        log_fault("open", path, r->err);
        errno = r->err;
        return -1;
    }
    int fd;
    if (at) {
        REAL(openat);
        fd = real_openat(dirfd, path, flags, mode);
    } else {
        REAL(open);
        fd = real_open(path, flags, mode);
    }
    if (fd >= 0)
        remember(fd, path);
    return fd;
}

int open(const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | __O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    return open_common(AT_FDCWD, path, flags, mode, 0);
}

int open64(const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | __O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    return open_common(AT_FDCWD, path, flags, mode, 0);
}

int openat(int dirfd, const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | __O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    return open_common(dirfd, path, flags, mode, 1);
}

int openat64(int dirfd, const char *path, int flags, ...)
{
    mode_t mode = 0;
    if (flags & (O_CREAT | __O_TMPFILE)) {
        va_list ap;
        va_start(ap, flags);
        mode = (mode_t)va_arg(ap, int);
        va_end(ap);
    }
    return open_common(dirfd, path, flags, mode, 1);
}

int creat(const char *path, mode_t mode)
{
    return open_common(AT_FDCWD, path, O_WRONLY | O_CREAT | O_TRUNC, mode, 0);
}

static char *fd_desc(char *w, size_t n, int fd)
{
    const char *p = path_of(fd);
    snprintf(w, n, "fd %d%s%s", fd, p ? " " : "", p ? p : "");
    return w;
}

ssize_t read(int fd, void *buf, size_t n)
{
    REAL(read);
    if (nrules) {
        rule *r = decide(C_READ, path_of(fd), NULL, n, 0, 0, 0);
        if (r) {
            char w[256];
            if (r->shortio && n > 1 && __atomic_load_n(&r->failed, __ATOMIC_RELAXED) == 1)
                return real_read(fd, buf, n / 2);
            log_fault("read", fd_desc(w, sizeof w, fd), r->err);
            errno = r->err;
            return -1;
        }
    }
    return real_read(fd, buf, n);
}

ssize_t write(int fd, const void *buf, size_t n)
{
    REAL(write);
    if (nrules) {
        rule *r = decide(C_WRITE, path_of(fd), NULL, n, 0, 0, 0);
        if (r) {
            char w[256];
            if (r->shortio && n > 1 && __atomic_load_n(&r->failed, __ATOMIC_RELAXED) == 1)
                return real_write(fd, buf, n / 2);
            log_fault("write", fd_desc(w, sizeof w, fd), r->err);
            errno = r->err;
            return -1;
        }
    }
    return real_write(fd, buf, n);
}

int fsync(int fd)
{
    REAL(fsync);
    rule *r = decide(C_FSYNC, path_of(fd), NULL, 0, 0, 0, 0);
    if (r) {
        char w[256];
        log_fault("fsync", fd_desc(w, sizeof w, fd), r->err);
        errno = r->err;
        return -1;
    }
    return real_fsync(fd);
}

int close(int fd)
{
    REAL(close);
    rule *r = nrules ? decide(C_CLOSE, path_of(fd), NULL, 0, 0, 0, 0) : NULL;
    if (fd >= 0 && fd < FD_MAX)
        fd_path[fd][0] = '\0';
    int rc = real_close(fd); /* Linux frees the descriptor even when close fails */
    if (r) {
        char w[64];
        snprintf(w, sizeof w, "fd %d", fd);
        log_fault("close", w, r->err);
        errno = r->err;
        return -1;
    }
    return rc;
}

int rename(const char *from, const char *to)
{
    REAL(rename);
    rule *r = decide(C_RENAME, from, to, 0, 0, 0, 0);
    if (r) {
        char w[400];
        snprintf(w, sizeof w, "%s, %s", from, to);
        log_fault("rename", w, r->err);
        errno = r->err;
        return -1;
    }
    return real_rename(from, to);
}

int unlink(const char *path)
{
    REAL(unlink);
    rule *r = decide(C_UNLINK, path, NULL, 0, 0, 0, 0);
    if (r) {
        log_fault("unlink", path, r->err);
        errno = r->err;
        return -1;
    }
    return real_unlink(path);
}

int mkdir(const char *path, mode_t mode)
{
    REAL(mkdir);
    rule *r = decide(C_MKDIR, path, NULL, 0, 0, 0, 0);
    if (r) {
        log_fault("mkdir", path, r->err);
        errno = r->err;
        return -1;
    }
    return real_mkdir(path, mode);
}

int ioctl(int fd, unsigned long req, ...)
{
    REAL(ioctl);
    va_list ap;
    va_start(ap, req);
    void *arg = va_arg(ap, void *);
    va_end(ap);
    rule *r = decide(C_IOCTL, path_of(fd), NULL, 0, 0, 1, req);
    if (r) {
        char w[300], d[256];
        snprintf(w, sizeof w, "%s, 0x%lx", fd_desc(d, sizeof d, fd), req);
        log_fault("ioctl", w, r->err);
        errno = r->err;
        return -1;
    }
    return real_ioctl(fd, req, arg);
}
