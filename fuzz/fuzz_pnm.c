/* fuzz_pnm.c - binary PGM/PPM files (rw_pnm_read): the expert truth masks
 * of ripwatch-eval and the frames of the tools.
 *
 * Properties checked:
 *   - a refusal is RW_EFORMAT, RW_EUNSUP or RW_ETRUNC with a reason, and no
 *     pixels;
 *   - an accepted file is P5 (1 channel) or P6 (3 channels), maxval 255,
 *     with a positive size, a header made of the magic, three decimal
 *     numbers and comments separated by white space and ended by exactly
 *     one white-space byte (Netpbm), and pixels that are the w h ch bytes
 *     right after that byte;
 *   - rw_pnm_write of the image gives a file that reads back to the same
 *     size, channels and pixels. */
#include <unistd.h>

#include "fuzz_common.h"
#include "rw_error.h"
#include "rw_pnm.h"

static int is_ws(uint8_t c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/* The Netpbm header, parsed independently: returns the offset of the
 * pixels or 0 when the header is not one. */
static size_t netpbm_header(const uint8_t *d, size_t n, long v[3])
{
    if (n < 2 || d[0] != 'P' || (d[1] != '5' && d[1] != '6'))
        return 0;
    size_t p = 2;
    for (int k = 0; k < 3; k++) {
        int sep = 0;
        for (;;) {
            if (p < n && is_ws(d[p])) {
                p++;
                sep = 1;
            } else if (p < n && d[p] == '#') { /* to the end of the line */
                while (p < n && d[p] != '\n')
                    p++;
            } else {
                break;
            }
        }
        if (!sep || p >= n || d[p] < '0' || d[p] > '9')
            return 0;
        long x = 0;
        while (p < n && d[p] >= '0' && d[p] <= '9' && x <= 100000000)
            x = x * 10 + (d[p++] - '0');
        v[k] = x;
    }
    if (p >= n || !is_ws(d[p]))
        return 0;
    return p + 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_memfile(data, size);
    uint8_t *pix = (uint8_t *)"not touched";
    int w = -1, h = -1, ch = -1;
    const char *why = NULL;
    int rc = rw_pnm_read(path, &pix, &w, &h, &ch, &why);
    if (rc != RW_OK) {
        FUZZ_CHECK(rc == RW_EFORMAT || rc == RW_EUNSUP || rc == RW_ETRUNC, "code %d", rc);
        FUZZ_CHECK(pix == NULL, "pixels after a refusal");
        FUZZ_CHECK(why && why[0], "refused without a reason");
        return 0;
    }
    FUZZ_CHECK(w > 0 && h > 0 && (ch == 1 || ch == 3), "%dx%d, %d channels", w, h, ch);
    FUZZ_CHECK(ch == (data[1] == '5' ? 1 : 3), "channels %d for P%c", ch, data[1]);
    long v[3];
    size_t off = netpbm_header(data, size, v);
    FUZZ_CHECK(off > 0, "accepted a header that is not a Netpbm header: \"%.*s\"",
               (int)(size < 40 ? size : 40), (const char *)data);
    FUZZ_CHECK(v[0] == w && v[1] == h && v[2] == 255, "header says %ldx%ld max %ld, read %dx%d",
               v[0], v[1], v[2], w, h);
    size_t body = (size_t)w * (size_t)h * (size_t)ch;
    FUZZ_CHECK(off + body <= size, "pixels beyond the end of the file");
    FUZZ_CHECK(memcmp(pix, data + off, body) == 0, "pixels are not the bytes after the header");

    /* written back and read again (in /dev/shm when there is one: the write
     * is atomic, with an fsync) */
    char out[64];
    snprintf(out, sizeof out, "%s/ripwatch-fuzz-pnm.%ld.pnm",
             access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp", (long)getpid());
    FUZZ_CHECK(rw_pnm_write(out, pix, w, h, ch) == RW_OK, "rw_pnm_write %s", out);
    uint8_t *pix2;
    int w2, h2, ch2;
    FUZZ_CHECK(rw_pnm_read(out, &pix2, &w2, &h2, &ch2, &why) == RW_OK, "written file refused: %s",
               why);
    FUZZ_CHECK(w2 == w && h2 == h && ch2 == ch && memcmp(pix, pix2, body) == 0,
               "round trip differs");
    unlink(out);
    free(pix2);
    free(pix);
    return 0;
}
