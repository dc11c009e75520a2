/* ripwatch-pictures - what the masks and the shoreline make of real frames.
 *
 *   ripwatch-pictures --image FRAME.jpg [--image FRAME2.jpg] --out DIR
 *                     [--config FILE] [--set S.K=V]...
 *
 * One image: the core's conversion, the HSV water and foam masks and the
 * shoreline (Gaussian + Canny + distance transform) of that frame. Two
 * images of the same scene (frames of one video): the pipeline itself runs
 * on them alternately for a few seconds' worth of frames, so the camera's
 * motion between them is estimated and the colour-free water cue (water
 * changes between the frames, land does not) can decide, as in a replay;
 * the pictures show the water that decided. At the working resolution:
 *   DIR/water.png      water tinted blue over the frame
 *   DIR/foam.png       breaking-wave foam tinted red
 *   DIR/shoreline.png  land tinted brown, the shoreline in yellow, offshore
 *                      arrows in green
 * Pictures for a person to judge the masks against a real frame (e.g.
 * tests/data/cirn-duck/00001000.jpg and 00001005.jpg).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_cfgfile.h"
#include "rw_cv.h"
#include "rw_error.h"
#include "rw_file.h"
#include "rw_pipeline.h"

static int write_png(const char *dir, const char *name, const uint8_t *rgb, int w, int h)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    uint8_t *png;
    size_t len;
    int rc = rw_cv_encode_png(rgb, w, h, 3, &png, &len);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: %s: %s\n", path, rw_cv_last_error());
        return 1;
    }
    rc = rw_file_write_atomic(path, png, len);
    free(png);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: %s: %s\n", path, rw_strerror(rc));
        return 1;
    }
    printf("%s\n", path);
    return 0;
}

static void tint(uint8_t *px, int r, int g, int b)
{
    px[0] = (uint8_t)((px[0] + r) / 2);
    px[1] = (uint8_t)((px[1] + g) / 2);
    px[2] = (uint8_t)((px[2] + b) / 2);
}

static void dot(uint8_t *rgb, int w, int h, int x, int y, int r, int g, int b)
{
    if (x < 0 || y < 0 || x >= w || y >= h)
        return;
    uint8_t *p = rgb + ((size_t)y * w + x) * 3;
    p[0] = (uint8_t)r;
    p[1] = (uint8_t)g;
    p[2] = (uint8_t)b;
}

/* An image file as the BGR frame the core reads; NULL after a message. */
static uint8_t *read_bgr(const char *path, int *W, int *H)
{
    uint8_t *rgb;
    if (rw_cv_read_image(path, 3, &rgb, W, H) != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: %s: %s\n", path, rw_cv_last_error());
        return NULL;
    }
    size_t n = (size_t)*W * *H;
    uint8_t *bgr = malloc(n * 3);
    if (!bgr) {
        fprintf(stderr, "ripwatch-pictures: %s: out of memory\n", path);
        free(rgb);
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        bgr[3 * i] = rgb[3 * i + 2];
        bgr[3 * i + 1] = rgb[3 * i + 1];
        bgr[3 * i + 2] = rgb[3 * i];
    }
    free(rgb);
    return bgr;
}

int main(int argc, char **argv)
{
    const char *image = NULL, *image2 = NULL, *out = NULL, *config = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--image") && i + 1 < argc && !image)
            image = argv[++i];
        else if (!strcmp(argv[i], "--image") && i + 1 < argc && !image2)
            image2 = argv[++i];
        else if (!strcmp(argv[i], "--out") && i + 1 < argc)
            out = argv[++i];
        else if (!strcmp(argv[i], "--config") && i + 1 < argc)
            config = argv[++i];
        else if (!strcmp(argv[i], "--set") && i + 1 < argc)
            i++;
        else {
            printf(
                "usage: ripwatch-pictures --image FRAME [--image FRAME2] --out DIR [--config "
                "FILE]\n"
                "                         [--set S.K=V]...\n"
                "Writes water.png, foam.png and shoreline.png at the working resolution, over the\n"
                "frame. One frame: its HSV masks and shoreline. Two frames of one scene: the\n"
                "pipeline runs on them alternately (camera motion, the colour-free water cue, as\n"
                "in a replay) and the pictures show the water cue that decided.\n");
            return strcmp(argv[i], "--help") ? 2 : 0;
        }
    }
    if (!image || !out) {
        fprintf(stderr, "ripwatch-pictures: --image and --out are required (see --help)\n");
        return 2;
    }
    rw_config cfg;
    char err[768];
    if (rw_config_load(&cfg, config, argc, argv, err, sizeof err) != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: %s\n", err);
        return 2;
    }
    int W, H, W2 = 0, H2 = 0;
    uint8_t *bgr = read_bgr(image, &W, &H), *bgr2 = image2 ? read_bgr(image2, &W2, &H2) : NULL;
    if (!bgr || (image2 && !bgr2))
        return 1;
    if (image2 && (W2 != W || H2 != H)) {
        fprintf(stderr, "ripwatch-pictures: %s is %dx%d, %s is %dx%d: not frames of one video\n",
                image, W, H, image2, W2, H2);
        return 2;
    }
    rw_frame f = {RW_PIX_BGR24, W, H, {bgr, NULL, NULL}, {3 * W, 0, 0}, 0};
    rw_frame f2 = {RW_PIX_BGR24, W, H, {bgr2, NULL, NULL}, {3 * W, 0, 0}, 0};
    if (!image2)
        cfg.sea_memory_s = 0; /* one frame: no memory */
    double fps = cfg.fps_default;
    size_t need = rw_pipeline_need(&cfg, W, H, fps);
    void *block = malloc(need);
    rw_pipeline *p;
    if (!block || rw_pipeline_init(&p, block, need, &cfg, W, H, fps) != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: cannot set up the pipeline\n");
        return 1;
    }
    if (image2) {
        /* the two frames in turn, each twice (the water cue samples every
         * other frame), until the cue has averaged long enough (and a little
         * more), as a replay would see them */
        int frames = (int)(cfg.activity_s * fps) + 8;
        for (int k = 0; k < frames; k++) {
            int second = (k >> 1) & 1;
            if (rw_pipeline_push(p, second ? &f2 : &f) != RW_OK) {
                fprintf(stderr, "ripwatch-pictures: %s: the pipeline failed\n",
                        second ? image2 : image);
                return 1;
            }
        }
        /* the pictures are of the first frame: convert it again, keep the
         * decided sea mask (the frame's own foam) */
        if (rw_convert_frame(&p->conv, &f) != RW_OK)
            return 1;
    } else {
        if (rw_convert_frame(&p->conv, &f) != RW_OK) {
            fprintf(stderr, "ripwatch-pictures: %s: conversion failed\n", image);
            return 1;
        }
        rw_mask_update(&p->mask, p->conv.hue2, p->conv.sat, p->conv.val, &p->mask_p);
    }
    if (rw_shore_update(&p->shore, p->mask.sea, &p->shore_p) != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: shoreline failed\n");
        return 1;
    }
    int w = p->w, h = p->h;
    size_t n = (size_t)w * h;
    /* the frame at the working resolution, as RGB */
    uint8_t *base = malloc(n * 3), *img = malloc(n * 3);
    for (size_t i = 0; i < n; i++) {
        /* grey-scale background keeps the tints readable */
        uint8_t g = p->conv.gray[i];
        base[3 * i] = base[3 * i + 1] = base[3 * i + 2] = g;
    }
    long nw = 0, nf = 0;
    int rc = rw_mkdir_p(out);
    if (rc != RW_OK) {
        fprintf(stderr, "ripwatch-pictures: %s: %s\n", out, rw_strerror(rc));
        return 1;
    }
    memcpy(img, base, n * 3);
    /* one frame: the HSV water; two: the sea mask the decided cue gave */
    const uint8_t *water = image2 ? p->mask.sea : p->mask.water;
    for (size_t i = 0; i < n; i++)
        if (water[i]) {
            tint(img + 3 * i, 0, 90, 255);
            nw++;
        }
    int status = write_png(out, "water.png", img, w, h);
    memcpy(img, base, n * 3);
    for (size_t i = 0; i < n; i++)
        if (p->mask.foam[i]) {
            tint(img + 3 * i, 255, 0, 0);
            nf++;
        }
    status |= write_png(out, "foam.png", img, w, h);
    memcpy(img, base, n * 3);
    for (size_t i = 0; i < n; i++)
        if (!p->mask.sea[i])
            tint(img + 3 * i, 160, 120, 40);
    for (size_t i = 0; i < n; i++)
        if (p->shore.edge[i])
            dot(img, w, h, (int)(i % w), (int)(i / w), 255, 230, 0);
    int step = w / 24 > 8 ? w / 24 : 8;
    for (int y = step / 2; y < h; y += step)
        for (int x = step / 2; x < w; x += step) {
            size_t i = (size_t)y * w + x;
            double ox = p->shore.off_x[i] / 16384.0, oy = p->shore.off_y[i] / 16384.0;
            if (ox == 0 && oy == 0)
                continue;
            for (int k = 0; k <= step * 2 / 3; k++)
                dot(img, w, h, x + (int)lround(ox * k), y + (int)lround(oy * k), 0, 220, 60);
            dot(img, w, h, x, y, 255, 255, 255);
        }
    status |= write_png(out, "shoreline.png", img, w, h);
    printf("%s: %dx%d working, water %.1f %%, foam %.1f %%, sea %.1f %%, %d shoreline points%s",
           image, w, h, 100.0 * nw / n, 100.0 * nf / n, 100.0 * p->mask.n_sea / n, p->shore.n_canny,
           p->shore.used_fallback ? " (land-side edge used)" : "");
    if (image2)
        printf("; water decided by the %s cue (agreement with colour %.2f, its water in "
               "colour's %.2f, motion-cue separation %.2f), camera moved %.2f px between the "
               "frames",
               p->st.cue_motion ? "motion" : "colour", p->st.cue_agreement, p->st.cue_cover,
               p->st.cue_separation, hypot(p->st.cam_dx, p->st.cam_dy));
    printf("\n");
    free(base);
    free(img);
    free(block);
    free(bgr);
    free(bgr2);
    return status;
}
