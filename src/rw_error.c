/* rw_error.c - texts for ripwatch error codes, and the messages' formatter. */
#include "rw_error.h"

#include <stdio.h>
#include <string.h>

const char *rw_strerror(int err)
{
    switch (err) {
    case RW_OK:
        return "success";
    case RW_EINVAL:
        return "invalid argument";
    case RW_ENOMEM:
        return "not enough memory";
    case RW_ERANGE:
        return "value out of range";
    case RW_EFORMAT:
        return "malformed data";
    case RW_ETRUNC:
        return "truncated data";
    case RW_EIO:
        return "input/output error";
    case RW_ESIZE:
        return "frame size does not match";
    case RW_EUNSUP:
        return "unsupported format";
    case RW_EEOF:
        return "end of stream";
    case RW_ENODEV:
        return "no such device or source";
    case RW_ECHECKSUM:
        return "checksum mismatch";
    case RW_ESYNTAX:
        return "syntax error";
    case RW_EKEY:
        return "unknown key";
    default:
        break;
    }
    if (err <= -RW_ERRNO_BASE)
        return strerror(-err - RW_ERRNO_BASE);
    return "unknown error";
}

void rw_verrf(char *err, size_t len, const char *fmt, va_list ap)
{
    if (!err || len == 0)
        return;
    vsnprintf(err, len, fmt, ap);
    for (char *p = err; *p; p++)
        if ((unsigned char)*p < 0x20 || *p == 0x7f)
            *p = '?';
}

void rw_errf(char *err, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    rw_verrf(err, len, fmt, ap);
    va_end(ap);
}
