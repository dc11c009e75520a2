/* rw_cv_tools.h - the OpenCV shim's part for the tools and tests, callable
 * from C: OpenCV's dense optical flow (Farneback, DIS) beside ripwatch's
 * own, its thread count, and a Motion-JPEG video writer with a test
 * pattern. The implementation (rw_cv_tools.cpp) is in libripwatch_tools.a,
 * which only the tools and tests link, with OpenCV's video module; the
 * program (build/ripwatch) does not. As for rw_cv.h, every entry point
 * catches all C++ exceptions and returns a ripwatch error code instead,
 * with a one-line message for rw_cv_last_error(). */
#ifndef RW_CV_TOOLS_H
#define RW_CV_TOOLS_H

#include <stddef.h>
#include <stdint.h>

#include "rw_cv.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Dense optical flow from prev to next (w x h 8-bit gray, rows packed) with
 * cv::calcOpticalFlowFarneback(pyr_scale 0.5, levels 3, winsize 15,
 * iterations 3, poly_n 5, poly_sigma 1.2, flags 0). flow gets w*h*2 floats,
 * interleaved u, v in pixels per frame. */
int rw_cv_farneback(const uint8_t *prev, const uint8_t *next, int w, int h, float *flow);

/* Dense optical flow from prev to next with cv::DISOpticalFlow at a preset:
 * 0 = ULTRAFAST, 1 = FAST, 2 = MEDIUM (OpenCV's own parameters for each).
 * The instance for a preset is made on first use and kept (per thread), so
 * timing a call measures the flow, not the set-up. flow as for Farneback. */
int rw_cv_dis(const uint8_t *prev, const uint8_t *next, int w, int h, int preset, float *flow);

/* cv::setNumThreads(n): 0 = no threading, negative = OpenCV's default. */
int rw_cv_set_threads(int n);

/* For tests: the synthetic BGR frame number index (0-based) that
 * rw_cv_write_test_video() writes, w x h x 3 bytes, rows packed:
 *   B = x * 255 / (w - 1), G = y * 255 / (h - 1), R = (40 + 23 * index) % 256
 * (smooth, so a lossy codec keeps it close). */
void rw_cv_test_pattern(uint8_t *bgr, int w, int h, int index);

/* For tests: write nframes of rw_cv_test_pattern() to path as a Motion-JPEG
 * AVI (fourcc MJPG) at fps, through cv::VideoWriter (FFmpeg backend, or
 * OpenCV's built-in MJPEG writer if FFmpeg is absent). */
int rw_cv_write_test_video(const char *path, int w, int h, int nframes, double fps);

/* A Motion-JPEG AVI writer (FFmpeg backend, OpenCV's own MJPEG writer as a
 * fallback): frames are w x h BGR, rows packed. Used by ripwatch-synth
 * --avi so replay can be tested on a real encoded video. */
typedef struct rw_cv_writer rw_cv_writer;
int rw_cv_writer_open(rw_cv_writer **w, const char *path, int width, int height, double fps);
int rw_cv_writer_frame(rw_cv_writer *w, const uint8_t *bgr);
int rw_cv_writer_close(rw_cv_writer *w);

#ifdef __cplusplus
}
#endif

#endif
