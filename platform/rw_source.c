/* rw_source.c - open a frame source by name and the calls every source
 * shares (see rw_source.h). */
#include "rw_source.h"

#include <stdio.h>
#include <string.h>

#include "rw_error.h"
#include "rw_libcamera.h"
#include "rw_v4l2.h"

/* C-only builds (make CROSS=...: no OpenCV, no C++ shims) define
 * RW_HAVE_CXX=0. */
#ifndef RW_HAVE_CXX
#define RW_HAVE_CXX 1
#endif

/* "*.y4m" in any letter case. */
static int ends_with_y4m(const char *name)
{
    size_t n = strlen(name);
    if (n < 4)
        return 0;
    const char *e = name + n - 4;
    return e[0] == '.' && (e[1] == 'y' || e[1] == 'Y') && (e[2] == '4') &&
           (e[3] == 'm' || e[3] == 'M');
}

int rw_source_open(rw_source **out, const char *name, char *err, size_t errlen)
{
    return rw_source_open_at(out, name, -1, err, errlen);
}

int rw_source_open_at(rw_source **out, const char *name, long start_number, char *err,
                      size_t errlen)
{
    if (err && errlen)
        err[0] = '\0';
    if (!out)
        return RW_EINVAL;
    *out = NULL;
    if (!name || !*name) {
        if (err && errlen)
            snprintf(err, errlen,
                     "no input given (a .y4m file, '-' for standard input, or a video)");
        return RW_EINVAL;
    }
    /* Prefixed names: a camera, or an explicit file (a file literally
     * called "v4l2:x" is file:v4l2:x). */
    if (strncmp(name, "v4l2:", 5) == 0)
        return rw_source_open_v4l2(out, name + 5, NULL, err, errlen);
    if (strncmp(name, "libcamera:", 10) == 0) {
#if RW_HAVE_CXX
        return rw_source_open_libcamera(out, name + 10, NULL, err, errlen);
#else
        if (err && errlen)
            snprintf(err, errlen, "%s: this build has no C++ shims, so no libcamera", name);
        return RW_EUNSUP;
#endif
    }
    if (strncmp(name, "file:", 5) == 0) {
        name += 5;
        if (!*name) {
            if (err && errlen)
                snprintf(err, errlen, "file: needs a path (file:PATH)");
            return RW_EINVAL;
        }
    }
    if (strcmp(name, "-") == 0 || ends_with_y4m(name))
        return rw_source_open_y4m(out, name, err, errlen);
#if RW_HAVE_CXX
    return rw_source_open_opencv(out, name, start_number, err, errlen);
#else
    (void)start_number;
    if (err && errlen)
        snprintf(err, errlen, "%s: this build has no OpenCV, so it reads Y4M only (.y4m or '-')",
                 name);
    return RW_EUNSUP;
#endif
}

int rw_source_read(rw_source *src, rw_frame *out)
{
    if (!src || !out)
        return RW_EINVAL;
    int rc = src->ops->read(src, out);
    if (rc == RW_OK)
        src->frames++;
    return rc;
}

void rw_source_close(rw_source *src)
{
    if (src)
        src->ops->close(src);
}
