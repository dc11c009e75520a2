/* fuzz_y4m.c - the YUV4MPEG2 reader (rw_source_open_y4m and its read()),
 * on the input as a file, frame by frame through rw_source_read to the end;
 * small frames then go through the core's converter (rw_convert_frame) as
 * in the replay.
 *
 * Properties checked:
 *   - a refused header is one line naming the file; an accepted one gives a
 *     size of 1..16384 per side and a finite, non-negative rate;
 *   - every frame returned has the stream's size and format, strides of at
 *     least its plane widths, and planes that can be read whole (every byte
 *     is summed, so AddressSanitizer sees any short buffer);
 *   - the frames returned never hold more bytes than the file after its
 *     header: the reader cannot invent data;
 *   - the end (RW_EEOF) and every error other than RW_ESIZE are sticky;
 *     every message is one line naming the file; the frame counter counts
 *     the frames returned;
 *   - the converter accepts each frame of the size it was laid out for. */
#include "fuzz_common.h"
#include "rw_arena.h"
#include "rw_convert.h"
#include "rw_error.h"
#include "rw_source.h"

#define MAX_FRAMES 64
#define CONVERT_MAX_PIXELS (1 << 16)

static volatile uint32_t sink;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_memfile(data, size);
    rw_source *src = NULL;
    char err[768];
    memset(err, 0x55, sizeof err);
    int rc = rw_source_open_y4m(&src, path, err, sizeof err);
    if (rc != RW_OK) {
        FUZZ_CHECK(src == NULL, "failed open returns a source");
        fuzz_check_message(err, sizeof err, path);
        return 0;
    }
    FUZZ_CHECK(src->width >= 1 && src->width <= 16384 && src->height >= 1 && src->height <= 16384,
               "size %dx%d", src->width, src->height);
    FUZZ_CHECK(src->fps >= 0 && src->fps < 1e10, "fps %g", src->fps);
    const uint8_t *nl = memchr(data, '\n', size);
    FUZZ_CHECK(nl != NULL, "a header without its newline was accepted");
    size_t after_header = size - (size_t)(nl + 1 - data);

    /* the converter, for frames small enough to be quick */
    rw_convert conv;
    void *mem = NULL;
    size_t npix = (size_t)src->width * (size_t)src->height;
    if (npix <= CONVERT_MAX_PIXELS) {
        int w, h;
        rw_work_size(src->width, src->height, 64, &w, &h);
        rw_arena a;
        rw_arena_measure(&a);
        rw_convert_layout(&conv, &a, src->width, src->height, w, h);
        mem = malloc(a.used);
        FUZZ_CHECK(mem != NULL, "out of memory");
        rw_arena_init(&a, mem, a.used);
        rw_convert_layout(&conv, &a, src->width, src->height, w, h);
        FUZZ_CHECK(!a.failed, "converter layout does not fit its own measure");
        rw_convert_init(&conv);
    }

    size_t delivered_bytes = 0;
    long good = 0;
    int last = RW_OK;
    for (int k = 0; k < MAX_FRAMES; k++) {
        rw_frame f;
        rc = rw_source_read(src, &f);
        if (rc != RW_OK) {
            fuzz_check_message(src->err, sizeof src->err, path);
            last = rc;
            if (rc != RW_ESIZE)
                break;
            continue;
        }
        FUZZ_CHECK(f.width == src->width && f.height == src->height,
                   "frame %dx%d in a %dx%d stream", f.width, f.height, src->width, src->height);
        FUZZ_CHECK(f.fmt == RW_PIX_GRAY8 || f.fmt == RW_PIX_YUV420 || f.fmt == RW_PIX_YUV444,
                   "format %d", (int)f.fmt);
        int planes = f.fmt == RW_PIX_GRAY8 ? 1 : 3;
        int cw = f.fmt == RW_PIX_YUV420 ? (f.width + 1) / 2 : f.width;
        int ch = f.fmt == RW_PIX_YUV420 ? (f.height + 1) / 2 : f.height;
        uint32_t sum = 0;
        size_t bytes = 0;
        for (int p = 0; p < planes; p++) {
            int pw = p == 0 ? f.width : cw, ph = p == 0 ? f.height : ch;
            FUZZ_CHECK(f.plane[p] != NULL && f.stride[p] >= pw, "plane %d stride %d for width %d",
                       p, f.stride[p], pw);
            for (int y = 0; y < ph; y++)
                for (int x = 0; x < pw; x++)
                    sum += f.plane[p][(size_t)y * (size_t)f.stride[p] + (size_t)x];
            bytes += (size_t)pw * (size_t)ph;
        }
        sink = sum;
        delivered_bytes += bytes + 6; /* "FRAME\n" at least */
        FUZZ_CHECK(delivered_bytes <= after_header,
                   "frames hold %zu bytes, the file has %zu after its header", delivered_bytes,
                   after_header);
        FUZZ_CHECK(src->frames == ++good, "frames counter %ld after %ld frames", src->frames, good);
        if (mem) {
            int crc = rw_convert_frame(&conv, &f);
            FUZZ_CHECK(crc == RW_OK, "converter refuses a frame of its size: %d", crc);
        }
    }
    if (last != RW_OK && last != RW_ESIZE) {
        rw_frame f;
        int again = rw_source_read(src, &f);
        FUZZ_CHECK(again == last, "read after %d gives %d (not sticky)", last, again);
    }
    rw_source_close(src);
    free(mem);
    return 0;
}
