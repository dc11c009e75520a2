/* rw_georip.c - rip regions in metres and degrees (see rw_georip.h). */
#include "rw_georip.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_geo.h"

typedef struct {
    double x, y;
} pt;

static int cmp_pt(const void *a, const void *b)
{
    const pt *p = a, *q = b;
    if (p->x != q->x)
        return p->x < q->x ? -1 : 1;
    return p->y < q->y ? -1 : (p->y > q->y);
}

static double cross(pt o, pt a, pt b)
{
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/* Andrew's monotone chain; hull gets at most n + 1 points, returns count
 * (counter-clockwise, not closed). */
static int convex_hull(pt *v, int n, pt *hull)
{
    if (n < 3) {
        memcpy(hull, v, sizeof(pt) * (size_t)n);
        return n;
    }
    qsort(v, (size_t)n, sizeof *v, cmp_pt);
    int k = 0;
    for (int i = 0; i < n; i++) {
        while (k >= 2 && cross(hull[k - 2], hull[k - 1], v[i]) <= 0)
            k--;
        hull[k++] = v[i];
    }
    for (int i = n - 2, t = k + 1; i >= 0; i--) {
        while (k >= t && cross(hull[k - 2], hull[k - 1], v[i]) <= 0)
            k--;
        hull[k++] = v[i];
    }
    return k - 1;
}

void rw_georegions_free(rw_georegion *g, int n)
{
    for (int i = 0; i < n; i++) {
        free(g[i].poly_lat);
        free(g[i].poly_lon);
        g[i].poly_lat = g[i].poly_lon = NULL;
    }
}

static int georegions(const rw_pipeline *p, rw_georegion *out, int outline);

int rw_georegions(const rw_pipeline *p, rw_georegion *out)
{
    return georegions(p, out, 1);
}

int rw_georegions_stats(const rw_pipeline *p, rw_georegion *out)
{
    return georegions(p, out, 0);
}

static int georegions(const rw_pipeline *p, rw_georegion *out, int outline)
{
    const rw_lut *l = p->lut;
    if (!l)
        return RW_EINVAL;
    int w = p->w, h = p->h;
    size_t n = (size_t)w * h;
    double steps_per_s = p->fps / p->cfg.step;
    for (int r = 0; r < p->regions.n; r++) {
        const rw_region *rg = &p->regions.reg[r];
        rw_georegion *g = &out[r];
        memset(g, 0, sizeof *g);
        pt *v = NULL, *hull = NULL;
        if (outline) {
            v = malloc(sizeof(pt) * (size_t)rg->area_px * 4 + sizeof(pt));
            hull = malloc(sizeof(pt) * ((size_t)rg->area_px * 4 + 2));
        }
        if (outline && (!v || !hull)) {
            free(v);
            free(hull);
            return RW_ENOMEM;
        }
        int nv = 0;
        double ax = 0, ay = 0, aw = 0, fx = 0, fy = 0, nv8 = 0, off = 0, offw = 0;
        for (int y = rg->y0; y <= rg->y1; y++)
            for (int x = rg->x0; x <= rg->x1; x++) {
                size_t i = (size_t)y * w + x;
                /* the likelihood is in the anchor frame's pixels, the
                 * table in the newest frame's (camera-motion compensation) */
                long ic = rw_pipeline_cur_index(p, x, y);
                if (i >= n || ic < 0 || p->regions.label[i] != rg->label || l->cell[ic] < 0)
                    continue;
                const int32_t *J = l->jac + 4 * ic;
                double area = fabs((double)J[0] * J[3] - (double)J[1] * J[2]) / 4294967296.0;
                double gx = l->pos_x[ic] / 256.0, gy = l->pos_y[ic] / 256.0;
                ax += area * gx;
                ay += area * gy;
                aw += area;
                if (p->cfg.fusion_mode == RW_FUSION_SHARE) {
                    fx += p->fusion.mean_x[i];
                    fy += p->fusion.mean_y[i];
                    nv8 += p->fusion.n_valid[i];
                }
                if (p->cfg.fusion_mode == RW_FUSION_SHARE && p->fusion.n_valid[i] > 0 &&
                    p->fused_ox) {
                    /* this pixel's mean current along its offshore direction */
                    double me = (double)p->fusion.mean_x[i] / p->fusion.n_valid[i];
                    double mn = (double)p->fusion.mean_y[i] / p->fusion.n_valid[i];
                    off += area * (me * p->fused_ox[i] + mn * p->fused_oy[i]) / 16384.0;
                    offw += area;
                }
                if (!outline)
                    continue;
                /* the pixel's corners on the ground, for the outline */
                double ju = J[0] / 65536.0 / 2, jv = J[1] / 65536.0 / 2;
                double ku = J[2] / 65536.0 / 2, kv = J[3] / 65536.0 / 2;
                v[nv++] = (pt){gx - ju - jv, gy - ku - kv};
                v[nv++] = (pt){gx + ju - jv, gy + ku - kv};
                v[nv++] = (pt){gx + ju + jv, gy + ku + kv};
                v[nv++] = (pt){gx - ju + jv, gy - ku + kv};
            }
        if (aw > 0) {
            g->east = ax / aw;
            g->north = ay / aw;
        }
        g->area_m2 = aw;
        if (p->cfg.fusion_mode == RW_FUSION_CURRENT) {
            /* the cells' mean current under the region (metres per step) */
            g->speed_m_s = hypot(rg->cur_x, rg->cur_y) * steps_per_s;
            double hd = atan2(rg->cur_x, rg->cur_y) * 180.0 / 3.14159265358979323846;
            g->heading_deg = hd < 0 ? hd + 360 : hd;
            g->offshore_m_s = rg->cur_w * steps_per_s;
            g->offshore_sigma_m_s = rg->cur_sigma * steps_per_s;
        } else if (nv8 > 0) {
            /* the mean current: sums are Q8 metres per flow step, counts Q8 */
            double me = fx / nv8, mn = fy / nv8;
            g->speed_m_s = sqrt(me * me + mn * mn) * steps_per_s;
            double hd = atan2(me, mn) * 180.0 / 3.14159265358979323846;
            g->heading_deg = hd < 0 ? hd + 360 : hd;
        }
        if (p->cfg.fusion_mode != RW_FUSION_CURRENT)
            g->offshore_m_s = offw > 0 ? off / offw * steps_per_s : 0;
        rw_geo_aeqd_reverse(l->q0_lat, l->q0_lon, g->east, g->north, &g->lat, &g->lon);
        if (!outline)
            continue;
        int nh = convex_hull(v, nv, hull);
        g->poly_lat = malloc(sizeof(double) * (size_t)(nh > 0 ? nh : 1));
        g->poly_lon = malloc(sizeof(double) * (size_t)(nh > 0 ? nh : 1));
        if (!g->poly_lat || !g->poly_lon) {
            free(v);
            free(hull);
            return RW_ENOMEM;
        }
        for (int k = 0; k < nh; k++)
            rw_geo_aeqd_reverse(l->q0_lat, l->q0_lon, hull[k].x, hull[k].y, &g->poly_lat[k],
                                &g->poly_lon[k]);
        g->npoly = nh;
        free(v);
        free(hull);
    }
    return RW_OK;
}
