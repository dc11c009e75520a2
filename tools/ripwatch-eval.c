/* ripwatch-eval.c - scores a rip likelihood map against a truth mask with the
 * paper's pixel precision-recall curve and prints one JSON line.
 *
 *   ripwatch-eval --likelihood L.pgm --truth T.pgm [--water W.pgm] [--curve C.csv]
 *
 * The computation is src/rw_eval.c; this file only reads and writes files. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_eval.h"
#include "rw_file.h"
#include "rw_pnm.h"

static const char *prog = "ripwatch-eval";

static void usage(FILE *to)
{
    fprintf(
        to,
        "usage: %s --likelihood FILE.pgm --truth FILE.pgm [--water FILE.pgm] [--curve FILE.csv]\n"
        "\n"
        "Pixel precision-recall of a rip-current likelihood map (8-bit PGM) against a truth\n"
        "mask, as in the paper: for a = 1..255 the detected region is R^a = {likelihood >= a};\n"
        "a pixel is a rip in the truth where truth >= 128. With --water only pixels where\n"
        "water >= 128 are evaluated. All images must have the same size.\n"
        "\n"
        "Prints one JSON line:\n"
        "  auc_pr          area under the PR curve: points in order of recall, the point\n"
        "                  (recall 0, precision of the highest non-empty threshold) prepended,\n"
        "                  trapezoids between points; thresholds with an empty R^a are left\n"
        "                  out and nothing is added beyond the largest recall reached, so the\n"
        "                  area only runs to recall 1 when every truth pixel has likelihood >= 1\n"
        "  max_recall      that largest recall (reached at the lowest non-empty threshold)\n"
        "  ap              average precision: sum over thresholds high to low of\n"
        "                  (R_n - R_{n-1}) * P_n, R_0 = 0\n"
        "  best_f1, best_threshold, iou_at_best_f1\n"
        "                  the best F1 over thresholds (ties: highest threshold) and the IoU\n"
        "                  of R^a with the truth there\n"
        "  positives, pixels   truth-positive and evaluated pixel counts\n"
        "  flagged_fraction_0.3  fraction of evaluated pixels with likelihood >= 77 (0.3*255)\n"
        "With no truth-positive pixel (a no-rip clip) auc_pr, max_recall, ap, best_f1,\n"
        "best_threshold and iou_at_best_f1 are null; judge it by flagged_fraction_0.3.\n"
        "\n"
        "--curve writes CSV \"threshold,precision,recall,f1,iou\", thresholds high to low, one\n"
        "row per non-empty R^a (recall, f1 and iou are nan without positives).\n"
        "Exit status: 0 done, 2 bad arguments or unreadable/mismatched input.\n",
        prog);
}

static int bad_arg(const char *fmt, const char *arg)
{
    fprintf(stderr, "%s: ", prog);
    fprintf(stderr, fmt, arg);
    fprintf(stderr, " (try --help)\n");
    return 2;
}

typedef struct {
    const char *path;
    uint8_t *pix;
    int w, h;
} gray_image;

static int load_pgm(const char *role, gray_image *im)
{
    int ch = 0;
    const char *why = NULL;
    int rc = rw_pnm_read(im->path, &im->pix, &im->w, &im->h, &ch, &why);
    if (rc != RW_OK) {
        const char *text = (why && *why) ? why : rw_strerror(rc);
        fprintf(stderr, "%s: %s (%s): cannot read: %s\n", prog, im->path, role, text);
        return 2;
    }
    if (ch != 1) {
        fprintf(stderr, "%s: %s (%s): is a colour PPM, expected an 8-bit greyscale PGM (P5)\n",
                prog, im->path, role);
        return 2;
    }
    return 0;
}

static void json_num(char *buf, size_t n, double v, int valid)
{
    if (valid)
        snprintf(buf, n, "%.10g", v);
    else
        snprintf(buf, n, "null");
}

int main(int argc, char **argv)
{
    gray_image lik = {0}, tru = {0}, wat = {0};
    const char *curve = NULL;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return 0;
        }
        const char **dst = NULL;
        if (!strcmp(a, "--likelihood"))
            dst = &lik.path;
        else if (!strcmp(a, "--truth"))
            dst = &tru.path;
        else if (!strcmp(a, "--water"))
            dst = &wat.path;
        else if (!strcmp(a, "--curve"))
            dst = &curve;
        else
            return bad_arg("unknown argument '%s'", a);
        if (i + 1 >= argc || !argv[i + 1][0])
            return bad_arg("%s needs a file name", a);
        *dst = argv[++i];
    }
    if (!lik.path || !tru.path)
        return bad_arg("%s", "--likelihood and --truth are required");

    int rc = load_pgm("likelihood", &lik);
    if (!rc)
        rc = load_pgm("truth", &tru);
    if (!rc && wat.path)
        rc = load_pgm("water", &wat);
    if (!rc) {
        const gray_image *other[2] = {&tru, wat.path ? &wat : NULL};
        for (int k = 0; k < 2 && !rc; k++) {
            if (!other[k] || (other[k]->w == lik.w && other[k]->h == lik.h))
                continue;
            fprintf(stderr, "%s: size mismatch: %s is %dx%d but %s is %dx%d\n", prog, lik.path,
                    lik.w, lik.h, other[k]->path, other[k]->w, other[k]->h);
            rc = 2;
        }
    }
    rw_eval_hist hist;
    rw_pr_point pts[RW_EVAL_MAX_POINTS];
    rw_eval_summary sum;
    int n = 0;
    if (!rc) {
        rw_eval_hist_clear(&hist);
        rw_eval_hist_add(&hist, lik.pix, tru.pix, wat.path ? wat.pix : NULL,
                         (size_t)lik.w * (size_t)lik.h);
        n = rw_eval_curve(&hist, pts);
        rw_eval_summarize(&hist, pts, n, &sum);
        if (sum.pixels == 0) {
            fprintf(stderr, "%s: %s: the water mask has no pixel >= 128, nothing to evaluate\n",
                    prog, wat.path);
            rc = 2;
        }
    }
    if (!rc && curve) {
        size_t cap = 64 + (size_t)n * 128, len = 0;
        char *csv = malloc(cap);
        if (!csv) {
            fprintf(stderr, "%s: %s: out of memory\n", prog, curve);
            rc = 2;
        } else {
            len += (size_t)snprintf(csv + len, cap - len, "threshold,precision,recall,f1,iou\n");
            for (int i = 0; i < n; i++) {
                if (sum.positives)
                    len += (size_t)snprintf(csv + len, cap - len, "%d,%.10g,%.10g,%.10g,%.10g\n",
                                            pts[i].threshold, pts[i].precision, pts[i].recall,
                                            pts[i].f1, pts[i].iou);
                else
                    len += (size_t)snprintf(csv + len, cap - len, "%d,%.10g,nan,nan,nan\n",
                                            pts[i].threshold, pts[i].precision);
            }
            int wr = rw_file_write_atomic(curve, csv, len);
            if (wr) {
                fprintf(stderr, "%s: %s: cannot write: %s\n", prog, curve, rw_strerror(wr));
                rc = 2;
            }
            free(csv);
        }
    }
    if (!rc) {
        int ok = sum.positives > 0;
        int okt = ok && sum.best_threshold >= 0;
        char auc[40], mr[40], ap[40], f1[40], thr[40], iou[40];
        json_num(auc, sizeof auc, sum.auc_pr, ok);
        json_num(mr, sizeof mr, sum.max_recall, ok);
        json_num(ap, sizeof ap, sum.ap, ok);
        json_num(f1, sizeof f1, sum.best_f1, ok);
        json_num(thr, sizeof thr, sum.best_threshold, okt);
        json_num(iou, sizeof iou, sum.iou_at_best_f1, okt);
        printf("{\"auc_pr\":%s,\"max_recall\":%s,\"ap\":%s,\"best_f1\":%s,\"best_threshold\":%s,"
               "\"iou_at_best_f1\":%s,\"positives\":%llu,\"pixels\":%llu,\"flagged_fraction_0.3\":%"
               ".10g}\n",
               auc, mr, ap, f1, thr, iou, (unsigned long long)sum.positives,
               (unsigned long long)sum.pixels, sum.flagged_fraction);
    }
    free(lik.pix);
    free(tru.pix);
    free(wat.pix);
    return rc;
}
