/* rw_error.h - ripwatch error codes.
 *
 * Every ripwatch function that can fail returns 0 on success or one of the
 * negative codes below. Errors that come from the operating system are
 * converted at the platform edge with RW_ERRNO(e) so that rw_strerror() can
 * still describe them; the core itself never looks at errno.
 */
#ifndef RW_ERROR_H
#define RW_ERROR_H

#include <stdarg.h>
#include <stddef.h>

enum {
    RW_OK = 0,
    RW_EINVAL = -1,     /* invalid argument or configuration value */
    RW_ENOMEM = -2,     /* the memory block is too small */
    RW_ERANGE = -3,     /* value out of range */
    RW_EFORMAT = -4,    /* malformed input data */
    RW_ETRUNC = -5,     /* input ends in the middle of a record or frame */
    RW_EIO = -6,        /* read or write failed */
    RW_ESIZE = -7,      /* frame size differs from the one expected */
    RW_EUNSUP = -8,     /* well-formed but unsupported input */
    RW_EEOF = -9,       /* clean end of stream (not an error for callers that loop) */
    RW_ENODEV = -10,    /* device or source not available */
    RW_ECHECKSUM = -11, /* checksum mismatch */
    RW_ESYNTAX = -12,   /* configuration syntax error */
    RW_EKEY = -13,      /* unknown configuration key */
    RW_ELAST = -14,
    RW_ERRNO_BASE = 1000 /* codes -(RW_ERRNO_BASE + errno) carry an OS errno */
};

/* Convert a positive errno value to a ripwatch error code. */
#define RW_ERRNO(e) (-(RW_ERRNO_BASE + (e)))

/* A static, human-readable text for an error code (never NULL). */
const char *rw_strerror(int err);

/* Format a message into err (len bytes, cut to fit and always terminated;
 * nothing when err is NULL or len is 0) as one printable line: every
 * control byte in the result (below 0x20, and 0x7f: a newline, a lone CR or
 * an escape from a file name or quoted bad input) becomes '?'. What every
 * module uses for its "char *err, size_t errlen" messages. */
void rw_errf(char *err, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
void rw_verrf(char *err, size_t len, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));

#endif
