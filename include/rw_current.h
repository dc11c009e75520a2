/* rw_current.h - evidence that accumulates: the time-mean surface current
 * per cell and how confidently its offshore part exceeds a minimum
 * (docs/evidence.md has the derivation).
 *
 * A rip is a persistent offshore mean flow; waves, swash and noise swing
 * around it. Each flow frame, the flow of the valid pixels of a cell
 * (cell x cell working pixels, in the anchor frame's coordinates) is
 * averaged into one sample: the cell's mean flow vector (fx, fy) and its
 * component along the offshore unit vector, w = f . o. Per cell the module
 * keeps, over the clip or an exponential window of 2^ds flow frames:
 *   n    the sample weights' sum            Q8  (256 per sample)
 *   n2   the sum of their squares           Q8  (decays at twice the rate)
 *   sw, sx, sy  sums of w, fx, fy           Q10 (units of the flow)
 *   sww  the sum of w^2                     Q20 (int64)
 *   sl[k], nl[k]  sums of w_t w_(t-L_k) and their pair counts (t every
 *        RW_CUR_LAG_EVERY-th flow frame, decaying by 2^-(ds - 2) then), for the
 *        lags L_k: with d = ceil(corr_max / RW_CUR_EVEN_LAGS), 1, 2, 4, ...
 *        below d, then d, 2d, ... up to corr_max flow frames
 *   ring the last L_max + 1 samples (Q10, RW_CUR_NONE where none)
 * From them (rw_current_stats, at output time, in double):
 *   mean m = sw / n, variance s^2 = sww / n - m^2,
 *   autocorrelation r(L_k) = (sl[k] / nl[k] - m^2) / s^2,
 *   the long-run variance's time scale with the Parzen kernel: tau =
 *     integral over 0..K of k(L / K) r(L) dL, k(x) = 1 - 6x^2 + 6x^3 up to
 *     1/2, 2 (1 - x)^3 beyond, K the
 *     longest lag (at most a quarter of the record), r exponential between
 *     r(0) = 1 and the measured lags where it decays, linear otherwise, and
 *     not cut where it is small; at least half a frame,
 *   effective samples N = (n^2 / n2) / (2 tau), standard error
 *   se = s / sqrt(N), and the evidence
 *     z = (m - m_min) / sqrt(se^2 + (rel m_min)^2)
 *   with m_min the minimum current and rel the relative error of the
 *   ground scale (the pose's height and pitch uncertainty); the mean's own
 *   uncertainty (sigma) is sqrt(se^2 + (rel m)^2).
 * z grows as sqrt(watching time) for a steady current above m_min and
 * stays at or below zero for zero-mean motion.
 *
 * Fixed point: flow Q10 (|f| < 32 px or m per step), unit vectors Q14;
 * w = round((fx ox + fy oy) / 2^14) per pixel, int32 cell sums (at most
 * 64 x 64 px of |w| < 2^15: < 2^27); the cell mean is the sum times a Q16
 * reciprocal table entry of the pixel count, rounded half up (no division);
 * samples are clipped to +-clip (Q10). Per cell: n, n2, sw, sx, sy are
 * int32 added with explicit saturation (in clip mode, no decay, they
 * saturate only after 2^31 / 2^15 = 65536 samples at the clip bound, which
 * the clip keeps rare: a sample is at most clip); sww and sl are int64 (a
 * product < 2^30, so 2^33 samples). Decay: v -= v 2^-ds, rounded half up.
 * Memory: rw_current_layout() assigns from an arena; nothing else allocates.
 */
#ifndef RW_CURRENT_H
#define RW_CURRENT_H

#include <stdint.h>

#include "rw_arena.h"
#include "rw_fixed.h"

#define RW_CUR_EVEN_LAGS 16 /* evenly spaced lags up to corr_max */
#define RW_CUR_MAX_LAGS 24  /* with the log-spaced ones below their spacing */
/* The lagged products are summed on every 4th flow frame (their sums decay
 * 4 times as fast then): the samples are correlated over many frames, so
 * the autocorrelation loses little, and the kernel's cost is a quarter. */
#define RW_CUR_LAG_SHIFT 2
#define RW_CUR_LAG_EVERY (1 << RW_CUR_LAG_SHIFT)
#define RW_CUR_MAX_CELL 64
#define RW_CUR_TRAP 16 /* trapezoids per lag segment of the long-run variance's integral */
#define RW_CUR_NONE INT16_MIN

typedef struct {
    int w, h;         /* pixels (anchor frame) */
    int cell;         /* cell side, px */
    int cw, ch;       /* cells: ceil((w + cell - 1) / cell) etc. (room for the offset) */
    int off_x, off_y; /* anchor pixel x is in cell (x + off_x) / cell */
    int decay_shift;  /* 0 = no decay (whole clip) */
    int nlag;
    int lag[RW_CUR_MAX_LAGS]; /* flow frames */
    int ring_len;             /* lag[nlag - 1] + 1 */
    int ring_pos;             /* slot of the newest sample */
    int32_t clip_q10;         /* samples clipped to +-this */
    long frames;              /* samples offered (flow frames) */
    /* per cell */
    int32_t *n, *n2, *sw, *sx, *sy;
    int32_t *nv;                 /* weights of the mean vector's samples (sx, sy) */
    int16_t *raw;                /* the newest own offshore parts (scratch) */
    rw_q14_t *tan_x, *tan_y;     /* the shore's direction, in cells (rw_current_set_shore) */
    uint8_t *rel_ex, *rel_reach; /* cells left out / reached along it */
    int relative;                /* rw_current_set_shore was given (rw_current_reference) */
    int64_t *sww;
    int64_t *sl;   /* nlag per cell */
    int32_t *nl;   /* nlag per cell */
    int16_t *ring; /* ring_len planes of cw*ch */
    /* per-frame cell sums (scratch) */
    int32_t *acc_w, *acc_x, *acc_y, *acc_n;
    int16_t *cell_of_x, *cell_of_y; /* w and h entries */
    uint32_t recip_q16[RW_CUR_MAX_CELL * RW_CUR_MAX_CELL + 1];
    /* the Parzen kernel at the integral's points of each lag segment for the
     * longest lag as K (rw_current_stats; the cells with a record long
     * enough for it all use these) */
    double kw[RW_CUR_MAX_LAGS][RW_CUR_TRAP + 1];
} rw_current;

/* One cell's statistics (rw_current_stats). Units: those of the flow
 * (px or m) per flow step; times in flow frames. */
typedef struct {
    double weight;         /* n / 256: samples, decayed (0: no statistics) */
    double n_eff;          /* effective independent samples */
    double mean_w;         /* mean offshore component */
    double mean_x, mean_y; /* mean flow vector */
    double sd;             /* standard deviation of the samples' offshore component */
    double tau;            /* integral time scale, flow frames */
    double se;             /* standard error of mean_w */
    double sigma;          /* se and the scale error together */
    double z;              /* evidence */
} rw_current_cell;

/* cell: side in pixels (1 .. RW_CUR_MAX_CELL); window: decay time in flow
 * frames, rounded down to a power of two (0 = whole clip); corr_max: the
 * longest lag in flow frames (lags 1, 2, 4, ... below d = ceil(corr_max /
 * RW_CUR_EVEN_LAGS), then d, 2d, ... <= corr_max; at least 1). The ring
 * holds corr_max + 1 planes of cells: the layout's size grows with it. */
void rw_current_layout(rw_current *c, rw_arena *a, int w, int h, int cell, int window,
                       int corr_max);
/* clip: the sample bound in the flow's Q10 units (0 = 32767). */
void rw_current_reset(rw_current *c, int32_t clip_q10);
/* The geometry of the reference along the shore (rw_current_reference):
 * per cell, the shore's direction in the cell grid (Q14 unit; (0, 0): the
 * cell has no reference) and how many cells to leave out (ex) and to reach
 * (reach) along it on each side. The samples stay the cells' own; call
 * again when the shoreline changes. */
void rw_current_set_shore(rw_current *c, const rw_q14_t *tx, const rw_q14_t *ty, const uint8_t *ex,
                          const uint8_t *reach);
/* One flow frame: u, v (Q10), ox, oy (Q14 unit), valid (0/1 per pixel),
 * all w x h in the anchor frame's pixels. A cell with fewer than half its
 * pixels valid (of those inside the frame) gives no sample this frame. */
void rw_current_add(rw_current *c, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                    const rw_q14_t *oy, const uint8_t *valid);
/* rw_current_add in two parts, for row bands: the cell sums of cell rows
 * cy0 .. cy1 - 1 from their pixels (bands of cell rows may run at the same
 * time: each writes only its cells' sums), then, once, the samples and
 * statistics from them. */
void rw_current_gather(rw_current *c, const rw_qf_t *u, const rw_qf_t *v, const rw_q14_t *ox,
                       const rw_q14_t *oy, const uint8_t *valid, int cy0, int cy1);
void rw_current_fold(rw_current *c);
/* rw_current_fold in parts, for bands of cell rows: pass 0 (each cell's
 * decay and own sample) of cell rows cy0 .. cy1 - 1 for every band, then
 * pass 1 (the sample's sums and lagged products) likewise, then once the
 * frame's end. Each pass writes only its cells. */
void rw_current_fold_rows(rw_current *c, int pass, int cy0, int cy1);
void rw_current_fold_done(rw_current *c);
/* Statistics of cell k (0 .. cw*ch-1): m_min the minimum current and rel
 * the relative scale error (see above); min_weight: fewer samples (n/256)
 * give weight 0 and z 0. */
void rw_current_stats(const rw_current *c, int k, double m_min, double rel, double min_weight,
                      rw_current_cell *out);
/* The time-mean offshore current of the water along the shore beside cell
 * k, for evidence relative to it (fusion.relative): per side, the mean of
 * st[].mean_w over the cells from ex + 1 to reach cells away along the
 * shore's direction (rw_current_set_shore) that have statistics, and the
 * mean of their standard errors st[].se (not divided down by their number:
 * the flow is smooth, so neighbouring cells' errors are correlated). *ref
 * and *ref_se are those of the side with the larger mean: a cell must flow
 * offshore faster than the water on both of its sides. st holds every
 * cell's statistics (rw_current_stats). glare (per cell, or NULL): cells
 * under sun glitter, whose flow is the glitter's, are left out, and a side
 * with more of them than cells left in is no reference; nor is a side with
 * fewer than (reach - ex) / 4 cells left in (the frame's edge, land, the
 * margin). Returns 0, with nothing written, when a side is no reference or
 * the cell has no geometry. */
int rw_current_reference(const rw_current *c, const rw_current_cell *st, const uint8_t *glare,
                         int k, double *ref, double *ref_se);
/* Cell statistics st made relative to a reference (rw_current_reference):
 * mean_w becomes the excess mean_w - ref, se the two errors together
 * (sqrt(se^2 + ref_se^2)), sigma and z as rw_current_stats gives them for
 * that excess (m_min, rel in st's units). */
void rw_current_excess(rw_current_cell *st, double ref, double ref_se, double m_min, double rel);
/* A new decay time (flow frames, rounded down to a power of two, >= 1):
 * the sums carry on and forget at the new rate. */
void rw_current_set_window(rw_current *c, int window);
/* The cell of anchor pixel (x, y). */
static inline int rw_current_cell_index(const rw_current *c, int x, int y)
{
    return c->cell_of_y[y] * c->cw + c->cell_of_x[x];
}
/* The camera moved: what was at anchor pixel (x + sx, y + sy) is now at
 * (x, y). Cells move by whole cells; the rest goes into the offset, so
 * every pixel stays with the cell it was in. */
void rw_current_shift(rw_current *c, int sx, int sy);

#endif
