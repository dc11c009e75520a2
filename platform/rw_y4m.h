/* rw_y4m.h - YUV4MPEG2 (.y4m) clips: the reader is a frame source
 * (rw_source_open_y4m in rw_source.h); the writer below is what the
 * synthetic clip maker uses.
 *
 * The writer streams to "PATH.tmp" and renames it to PATH on a successful
 * rw_y4m_writer_close(), so a half-written clip never appears under the
 * final name. Every header it writes labels the clip studio range
 * ("XCOLORRANGE=LIMITED", BT.601 16..235); frames' full_range field is not
 * looked at. Nothing is allocated per frame. */
#ifndef RW_Y4M_H
#define RW_Y4M_H

#include <stddef.h>

#include "rw_frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Bytes the Y4M reader src has read from its file but not yet delivered
 * (0 for any other source): a reader that polls the descriptor before
 * reading (ripwatch run on standard input) must not wait while frames sit
 * here. */
struct rw_source;
size_t rw_y4m_buffered(const struct rw_source *src);

typedef struct rw_y4m_writer rw_y4m_writer;

/* Create PATH.tmp and write the stream header. fmt is RW_PIX_GRAY8
 * ("Cmono"), RW_PIX_YUV420 ("C420mpeg2") or RW_PIX_YUV444 ("C444"); sizes
 * 1..16384; fps_num and fps_den > 0. On failure *w is NULL and nothing is
 * left on disk. */
int rw_y4m_writer_open(rw_y4m_writer **w, const char *path, int width, int height, int fps_num,
                       int fps_den, rw_pixfmt fmt);

/* Append one frame. f must have the writer's format and size (RW_EINVAL /
 * RW_ESIZE otherwise); planes are read row by row with their strides. After
 * a write error every later call returns that error. */
int rw_y4m_writer_frame(rw_y4m_writer *w, const rw_frame *f);

/* Flush, fsync, close and rename PATH.tmp to PATH; frees w. If any write
 * failed (now or earlier) the temporary file is removed, PATH is left
 * untouched and the error is returned. NULL is a no-op. */
int rw_y4m_writer_close(rw_y4m_writer *w);

/* Give up: close and remove PATH.tmp, free w. NULL is a no-op. */
void rw_y4m_writer_abort(rw_y4m_writer *w);

#ifdef __cplusplus
}
#endif

#endif
