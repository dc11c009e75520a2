/* rw_source.h - the one frame-source interface every input implements
 * (Y4M file or pipe, OpenCV VideoCapture, V4L2 capture, libcamera).
 *
 * A source is a struct of function pointers (as OpenMV's camera and
 * libmodbus' backends). Buffers are allocated at open; read() fills an
 * rw_frame that points into them, valid until the next read().
 *
 * Errors: read() returns RW_EEOF at a clean end, or a negative code and a
 * one-line message in src->err naming the file, the frame number and the
 * problem, e.g. "clip.y4m: frame 41: file ends in the middle of the frame
 * (got 1200 of 115200 bytes)". After RW_EEOF or any error other than
 * RW_ESIZE, read() keeps returning that code (RW_ESIZE: the odd frame is
 * consumed and the next read() goes on).
 *
 * A video (OpenCV + FFmpeg) ends where its decoder ends, whatever frame count
 * the container states: RW_EEOF when FFmpeg reported no error while decoding,
 * RW_ETRUNC ("video ends early or is corrupt", naming the frame of the first
 * decoder error) when it did - a cut or damaged file. */
#ifndef RW_SOURCE_H
#define RW_SOURCE_H

#include <stddef.h>

#include "rw_frame.h"

typedef struct rw_source rw_source;

typedef struct {
    const char *kind; /* "y4m", "opencv", ... */
    int (*read)(rw_source *src, rw_frame *out);
    void (*close)(rw_source *src); /* frees everything, src included */
} rw_source_ops;

struct rw_source {
    const rw_source_ops *ops;
    char name[512]; /* path or device as the user gave it */
    int width, height;
    double fps;           /* 0 when the source does not know (image sequences; videos
                        that state no rate, or one above 1000) */
    long frames;          /* frames delivered so far */
    long frames_expected; /* the container's estimate or the file size (progress only: a
                             video may hold fewer frames than it states), -1 unknown */
    int sequence;         /* 1: an image sequence (frames_%04d.png) */
    long start_number;    /* sequence: the number of its first image */
    char err[768];        /* last error, one line, no newline */
    void *impl;
};

/* Open by name: "-" = Y4M on standard input, "*.y4m" = Y4M file, anything
 * else through OpenCV (video files, image sequences such as img_%04d.png).
 * On failure *out is NULL and err holds the message.
 *
 * Image sequences: one printf number (%d, %04d, %u) in the file name. The
 * first image is the smallest number whose file is in the folder (the
 * folder is listed, so any start works: gimbal0_%04d.jpg from 2000); the
 * sequence runs while the next number's file exists (the first gap ends
 * it), as in ffmpeg's image2 demuxer. rw_source_open_at() takes the first
 * number instead (start_number >= 0; -1 = find it); it is ignored for
 * anything that is not a sequence. */
int rw_source_open(rw_source **out, const char *name, char *err, size_t errlen);
int rw_source_open_at(rw_source **out, const char *name, long start_number, char *err,
                      size_t errlen);
int rw_source_read(rw_source *src, rw_frame *out);
void rw_source_close(rw_source *src);

/* The individual openers (used by rw_source_open and the tests). */
int rw_source_open_y4m(rw_source **out, const char *path, char *err, size_t errlen);
int rw_source_open_opencv(rw_source **out, const char *path, long start_number, char *err,
                          size_t errlen);

#endif
