/* rw_cv.h - the OpenCV shim, callable from C: the part the program uses
 * (rw_cv.cpp, in libripwatch_platform.a). The tools' part (optical flow,
 * video writer, test pattern: OpenCV's video module) is rw_cv_tools.h, in
 * libripwatch_tools.a. Every entry point catches all C++ exceptions and
 * returns a ripwatch error code instead, with a one-line message for
 * rw_cv_last_error(). The OpenCV frame source itself is
 * rw_source_open_opencv() in rw_source.h.
 *
 * Unless the environment sets OPENCV_LOG_LEVEL, the shim lowers OpenCV's
 * own console logging to errors only on first use: its warnings duplicate
 * the messages we give. FFmpeg's log (OpenCV's FFmpeg backend) goes to
 * rw_log at RW_LOG_DEBUG, "ffmpeg: CONTEXT: MESSAGE" (shown with
 * --verbose), never straight to stderr; its error lines also decide whether
 * a video ended cleanly (rw_source.h). */
#ifndef RW_CV_H
#define RW_CV_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The message of the last failed rw_cv_* call in this thread ("" if none);
 * names the file where there is one. */
const char *rw_cv_last_error(void);

/* Encode a w x h image as PNG. channels 1 (gray) or 3 (R G B byte order),
 * rows packed (stride w * channels). *out is malloc'd, the caller frees it. */
int rw_cv_encode_png(const uint8_t *pix, int w, int h, int channels, uint8_t **out, size_t *outlen);

/* Read an image file (any format OpenCV decodes) as 8-bit gray
 * (want_channels 1) or R G B (3), rows packed. *pix is malloc'd.
 * Missing file: RW_ERRNO(ENOENT); undecodable: RW_EFORMAT. */
int rw_cv_read_image(const char *path, int want_channels, uint8_t **pix, int *w, int *h);

#ifdef __cplusplus
}
#endif

#endif
