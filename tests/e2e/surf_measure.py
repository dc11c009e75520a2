#!/usr/bin/env python3
"""surf_measure.py - an independent look at a ripwatch-surf clip, from the
pixels: python3 standard library only, nothing shared with the renderer but
the files it writes (video.y4m, pose.ini, scene.json).

    python3 tests/e2e/surf_measure.py DIR CHECK... [--control=DIR0]

CHECK is one of
  geometry  this script's own pinhole camera (pose.ini's conventions, the ENU
            mapping stated in scene.json) puts each rip's neck, peak and truth
            centroid within 1.5 px of the pixels scene.json gives, and the
            truth centroid's latitude/longitude within 0.5 m of its own
  gap       the breaking band has a gap at each rip: the time-mean luma over
            the bar at the rip is lower than at 25-45 m to either side
  drift     the water in each rip's neck moves offshore: at 0.6, 0.7, 0.8 and
            0.9 of the bar's distance on its axis, the mean displacement
            between frames 0.4 s apart (patch cross-correlation of blurred
            luma, averaged over pairs every 4 frames over whole wave periods,
            so the waves' orbital back-and-forth cancels) against the current
            scene.json's parameters give there (its stream function,
            recomputed here, times its amplitude per frame), in pixels: the
            median of the offshore components' ratios is 0.5-2.5. With
            --control=DIR0 (the same scene and seed with --rip-scale 0: the
            same waves, no current) DIR0's displacement at the same patches
            and frames is subtracted first: the waves' Stokes drift moves the
            texture shoreward, and a patch's cross-correlation reads part of
            it (docs/surf.md), the same in both clips
  still     the control for drift: before a rip's onset (scene onset) its neck
            drifts offshore by less than half of what the developed rip gives
            (the median over the same four points): no rip, no drift
  waves     the wave fronts move shoreward at roughly the linear phase speed:
            on a cross-shore line away from the rips (a timestack with the
            camera offsets removed), the shift that best aligns the
            whitewater's changes 0.6 s apart gives a speed within 35 % of the
            linear phase speed where the fronts are seen
Each check prints one line with its numbers; the status is 1 if any failed."""
import configparser
import json
import math
import sys


class Clip:
    def __init__(self, d):
        self.d = d
        self.control = None  # the --rip-scale 0 twin (--control=DIR0), for drift
        self.s = json.load(open(d + "/scene.json"))
        ini = configparser.ConfigParser()
        ini.read(d + "/pose.ini")
        c, p = ini["camera"], ini["pose"]
        self.W, self.H = int(c["width"]), int(c["height"])
        self.F = (self.W / 2) / math.tan(math.radians(float(c["hfov_deg"])) / 2)
        self.cx, self.cy = (self.W - 1) / 2, (self.H - 1) / 2
        self.h = float(p["height_m"])
        Y, P, R = (math.radians(float(p[k])) for k in ("yaw_deg", "pitch_deg", "roll_deg"))
        self.lat, self.lon = float(p["lat_deg"]), float(p["lon_deg"])
        # docs/embedding.md: forward, right, up in east/north/up
        f = (math.sin(Y) * math.cos(P), math.cos(Y) * math.cos(P), math.sin(P))
        r0 = (math.cos(Y), -math.sin(Y), 0.0)
        u0 = (-math.sin(Y) * math.sin(P), -math.cos(Y) * math.sin(P), math.cos(P))
        self.f = f
        self.r = tuple(r0[i] * math.cos(R) - u0[i] * math.sin(R) for i in range(3))
        self.u = tuple(u0[i] * math.cos(R) + r0[i] * math.sin(R) for i in range(3))
        e = self.s["enu"]
        self.b = math.radians(e["shore_normal_heading_deg"])
        # the camera's nadir in the ground frame
        self.nx, self.ny = self.s["camera"]["position_ground_m"]
        self._frames = None

    def enu(self, x, y):  # ground frame -> east/north of the shoreline origin
        return (x * math.cos(self.b) + y * math.sin(self.b), -x * math.sin(self.b) + y * math.cos(self.b))

    def pixel(self, x, y):
        e, n = self.enu(x, y)
        e0, n0 = self.enu(self.nx, self.ny)
        p = (e - e0, n - n0, -self.h)
        zc = sum(p[i] * self.f[i] for i in range(3))
        xc = sum(p[i] * self.r[i] for i in range(3))
        yc = -sum(p[i] * self.u[i] for i in range(3))
        return self.cx + self.F * xc / zc, self.cy + self.F * yc / zc

    def latlon(self, x, y):
        e, n = self.enu(x, y)
        a, fl = 6378137.0, 1 / 298.257223563
        e2 = fl * (2 - fl)
        lat0 = math.radians(self.s["enu"]["origin_lat_deg"])
        w = 1 - e2 * math.sin(lat0) ** 2
        M, N = a * (1 - e2) / w ** 1.5, a / math.sqrt(w)
        return (self.s["enu"]["origin_lat_deg"] + math.degrees(n / M),
                self.s["enu"]["origin_lon_deg"] + math.degrees(e / (N * math.cos(lat0))))

    def frames(self):
        if self._frames is None:
            raw = open(self.d + "/video.y4m", "rb").read()
            hl = raw.index(b"\n") + 1
            fs = self.W * self.H + 2 * (self.W // 2) * (self.H // 2)
            n = (len(raw) - hl) // (fs + 6)
            self._frames = [raw[hl + k * (fs + 6) + 6: hl + k * (fs + 6) + 6 + self.W * self.H] for k in range(n)]
        return self._frames


def box_mean(fr, W, u0, v0, u1, v1):
    s = n = 0
    for v in range(v0, v1):
        row = fr[v * W + u0: v * W + u1]
        s += sum(row)
        n += len(row)
    return s / max(n, 1)


def check_geometry(c):
    worst = 0.0
    for r in c.s["rips"]:
        for key in ("neck_at_shore", "peak", "truth_centroid"):
            pt = r[key]
            if pt["pixel"] is None:
                continue
            u, v = c.pixel(*pt["ground_m"])
            worst = max(worst, math.hypot(u - pt["pixel"][0], v - pt["pixel"][1]))
        lat, lon = c.latlon(*r["truth_centroid"]["ground_m"])
        dm = math.hypot((lat - r["truth_centroid"]["lat_deg"]) * 111320.0,
                        (lon - r["truth_centroid"]["lon_deg"]) * 111320.0 * math.cos(math.radians(lat)))
        if dm > 0.5:
            print("  geometry: rip %d centroid %.2f m from its own lat/lon" % (r["id"], dm))
            return False
        tc = r["truth_centroid_px"]
        if tc:
            # the mask's pixel centroid is near the projection of its ground centroid (perspective: loose)
            u, v = c.pixel(*r["truth_centroid"]["ground_m"])
            if math.hypot(u - tc[0], v - tc[1]) > 0.25 * c.H:
                print("  geometry: rip %d mask centroid %s far from its ground centroid's pixel (%.1f, %.1f)" %
                      (r["id"], tc, u, v))
                return False
    print("  geometry: own projection within %.3f px of scene.json's pixels" % worst)
    return worst <= 1.5


def check_gap(c):
    fr = c.frames()
    T = c.s["waves"]["period_s"]
    n = min(len(fr), int(round(2 * T * c.s["fps"])))
    bar = c.s["bathymetry"]["bar_y_m"]
    ok = True
    for r in c.s["rips"]:
        x0 = r["peak"]["ground_m"][0]
        def mean_at(x):
            u, v = c.pixel(x, bar)
            half = max(3, int(0.012 * c.W))
            u0, v0 = int(u) - half, int(v) - half
            if u0 < 0 or v0 < 0 or u0 + 2 * half >= c.W or v0 + 2 * half >= c.H:
                return None
            return sum(box_mean(fr[k], c.W, u0, v0, u0 + 2 * half, v0 + 2 * half) for k in range(0, n, 3)) / len(range(0, n, 3))
        at = mean_at(x0)
        sides = [m for m in (mean_at(x0 + d) for d in (-45, -35, -25, 25, 35, 45)) if m is not None]
        if at is None or not sides:
            print("  gap: rip %d: the bar at the rip is not in view" % r["id"])
            ok = False
            continue
        side = sum(sides) / len(sides)
        print("  gap: rip %d: time-mean luma over the bar %.1f at the rip, %.1f on either side (%d boxes)" %
              (r["id"], at, side, len(sides)))
        ok = ok and at < side - 4.0
    return ok


def blurred(fr, W, H, u0, v0, w, h, s):
    """s x s block means of the w x h patch at (u0, v0), box-blurred 3x3"""
    bw, bh = w // s, h // s
    blk = [[0.0] * bw for _ in range(bh)]
    for j in range(bh):
        for i in range(bw):
            t = 0
            for dv in range(s):
                o = (v0 + j * s + dv) * W + u0 + i * s
                t += sum(fr[o:o + s])
            blk[j][i] = t / (s * s)
    out = [[0.0] * bw for _ in range(bh)]
    for j in range(bh):
        for i in range(bw):
            t = n = 0
            for dj in (-1, 0, 1):
                for di in (-1, 0, 1):
                    if 0 <= j + dj < bh and 0 <= i + di < bw:
                        t += blk[j + dj][i + di]
                        n += 1
            out[j][i] = t / n
    return out


def xcorr_peak(a, b, rad):
    """displacement (di, dj) of b relative to a maximising the normalised
    correlation of a's inner part; parabolic sub-cell peak"""
    h, w = len(a), len(a[0])
    inner = [(j, i) for j in range(rad, h - rad) for i in range(rad, w - rad)]
    ma = sum(a[j][i] for j, i in inner) / len(inner)
    va = math.sqrt(sum((a[j][i] - ma) ** 2 for j, i in inner)) or 1.0
    best, cs = None, {}
    for dj in range(-rad, rad + 1):
        for di in range(-rad, rad + 1):
            vals = [b[j + dj][i + di] for j, i in inner]
            mb = sum(vals) / len(vals)
            vb = math.sqrt(sum((x - mb) ** 2 for x in vals)) or 1.0
            cc = sum((a[j][i] - ma) * (vals[k] - mb) for k, (j, i) in enumerate(inner)) / (va * vb)
            cs[(di, dj)] = cc
            if best is None or cc > cs[best]:
                best = (di, dj)
    def sub(c0, cm, cp):
        d = cm - 2 * c0 + cp
        return 0.0 if d >= 0 else 0.5 * (cm - cp) / d
    di, dj = best
    fx = sub(cs[best], cs.get((di - 1, dj), cs[best]), cs.get((di + 1, dj), cs[best])) if abs(di) < rad else 0.0
    fy = sub(cs[best], cs.get((di, dj - 1), cs[best]), cs.get((di, dj + 1), cs[best])) if abs(dj) < rad else 0.0
    return di + fx, dj + fy, cs[best]


DRIFT_AT = (0.6, 0.7, 0.8, 0.9)  # the patches: on the rip's axis at these fractions of the bar's distance


def neck_drift(c, r, k0, nper, L, at, developed=False):
    """the mean displacement (px, camera offsets removed) in rip r's neck
    between frames L apart, pairs every 4 frames over nper wave periods from
    frame k0, and the displacement its current gives there (times its mean
    amplitude over those frames; the check 'still' passes amplitude 1);
    None when the neck is not in view"""
    fr = c.frames()
    fps = c.s["fps"]
    nT = int(round(c.s["waves"]["period_s"] * fps))
    s = max(1, c.W // 480)  # work at about 480 px across
    sk = math.tan(math.radians(r["skew_deg"]))
    y = at * c.s["bathymetry"]["bar_y_m"]
    x = r["neck_at_shore"]["ground_m"][0] + y * sk
    u, v = c.pixel(x, y)
    V = current(c, r, x, y)
    u2, v2 = c.pixel(x + V[0] * L / fps, y + V[1] * L / fps)
    half = 10 * s
    u0, v0 = int(u) - half, int(v) - half
    if u0 < 0 or v0 < 0 or u0 + 2 * half >= c.W or v0 + 2 * half >= c.H:
        return None
    # pairs every 4 frames over whole wave periods: the waves' orbital
    # back-and-forth averages out, the drift remains
    ks = list(range(k0, k0 + nper * nT, 4))
    # the rip's amplitude over those pairs (onset ramp and pulsation)
    amp = 1.0 if developed else sum(r["amplitude_per_frame"][k] for k in ks) / len(ks)
    u2, v2 = c.pixel(x + amp * V[0] * L / fps, y + amp * V[1] * L / fps)
    def mean_shift(cl):
        fr, off = cl.frames(), cl.s["camera_offsets_px"]
        sx = sy = 0.0
        for k in ks:
            a = blurred(fr[k], cl.W, cl.H, u0, v0, 2 * half, 2 * half, s)
            b = blurred(fr[k + L], cl.W, cl.H, u0, v0, 2 * half, 2 * half, s)
            di, dj, _ = xcorr_peak(a, b, 3)
            # frame k shows the scene moved by minus its camera offset: add
            # the offsets' change back, what is left is the water's motion
            sx += di * s + off[k + L][0] - off[k][0]
            sy += dj * s + off[k + L][1] - off[k][1]
        return sx / len(ks), sy / len(ks)
    mx, my = mean_shift(c)
    if c.control is not None:
        # the same waves without the current: their Stokes drift and the
        # patch's bias with it cancel in the difference
        cx, cy = mean_shift(c.control)
        mx, my = mx - cx, my - cy
    return (u, v), (mx, my), (u2 - u, v2 - v), (amp * V[0], amp * V[1]), len(ks)


def check_drift(c):
    fps = c.s["fps"]
    nT = int(round(c.s["waves"]["period_s"] * fps))
    L = max(2, int(round(0.4 * fps)))  # frames between the two of a pair
    ok = True
    for r in c.s["rips"]:
        on = r["onset_s"] + r["ramp_s"]
        k0 = int(on * fps) + 1 if on > 0 else 0
        nper = (len(c.frames()) - k0 - L - 1) // nT
        if nper < 1:
            print("  drift: rip %d: less than a wave period of the developed rip in the clip" % r["id"])
            ok = False
            continue
        ratios = []
        for at in DRIFT_AT:
            res = neck_drift(c, r, k0, nper, L, at)
            if res is None:
                continue
            (u, v), (mx, my), (ex, ey), V, npairs = res
            en = math.hypot(ex, ey)
            along = (mx * ex + my * ey) / en
            ratios.append(along / en)
            print("  drift: rip %d: in its neck at %.1f of the bar's distance (%.0f, %.0f), frames %d apart, %d pairs "
                  "over %d wave period(s): measured (%.3f, %.3f) px, expected (%.3f, %.3f) px from its %.2f m/s "
                  "offshore then: ratio %.2f" % (r["id"], at, u, v, L, npairs, nper, mx, my, ex, ey, V[1], along / en))
        if len(ratios) < 3:
            print("  drift: rip %d: its neck is not in view" % r["id"])
            ok = False
            continue
        med = sorted(ratios)[len(ratios) // 2]
        print("  drift: rip %d: median ratio %.2f" % (r["id"], med))
        ok = ok and 0.5 <= med <= 2.5
    return ok


def check_still(c):
    """the control: before a rip's onset its neck does not drift offshore
    (less than half of what the developed rip gives, measured the same way)"""
    fps = c.s["fps"]
    nT = int(round(c.s["waves"]["period_s"] * fps))
    L = max(2, int(round(0.4 * fps)))
    ok = True
    late = [r for r in c.s["rips"] if r["onset_s"] > 0]
    if not late:
        print("  still: no rip with an onset")
        return False
    for r in late:
        nper = (int(r["onset_s"] * fps) - L - 1) // nT
        if nper < 1:
            print("  still: rip %d starts before a wave period has passed" % r["id"])
            ok = False
            continue
        ratios = []
        for at in DRIFT_AT:
            res = neck_drift(c, r, 0, nper, L, at, developed=True)
            if res is None:
                continue
            (u, v), (mx, my), (ex, ey), V, npairs = res
            en = math.hypot(ex, ey)
            ratios.append((mx * ex + my * ey) / en / en)
        if len(ratios) < 3:
            print("  still: rip %d: its neck is not in view" % r["id"])
            ok = False
            continue
        med = sorted(ratios)[len(ratios) // 2]
        print("  still: rip %d: before its onset at %.0f s, in its neck (%s of the bar's distance): ratios %s to what "
              "the developed rip would give, median %.2f" % (r["id"], r["onset_s"], ", ".join("%.1f" % a for a in DRIFT_AT),
                                                            ", ".join("%.2f" % x for x in ratios), med))
        along, en = med, 1.0
        ok = ok and along / en < 0.5
    return ok


def current(c, r, x, y):
    """rip r's surface current at (x, y), fully developed, from scene.json's
    parameters and its documented stream function (u = -dpsi/dy, v = dpsi/dx
    by central differences)"""
    cu = c.s["currents"]
    m = 5.0
    yp, Lh, Ls = cu["y_peak_m"], cu["L_head_m"], cu["L_spread_m"]
    s0, V = r["sigma_m"], r["peak_speed_m_s"] / (1 - 1 / m)
    ts = math.tan(math.radians(r["skew_deg"]))
    x0 = r["neck_at_shore"]["ground_m"][0]
    def psi(x, y):
        if y <= 0:
            return 0.0
        P = math.sin(0.5 * math.pi * y / yp) ** 2 if y <= yp else math.exp(-((y - yp) / Lh) ** 2)
        sg = s0 * (1 + max(0.0, y - yp) / Ls)
        xi = (x - x0 - y * ts) / sg
        e = math.sqrt(math.pi / 2) * (math.erf(xi / math.sqrt(2)) - math.erf(xi / (m * math.sqrt(2))))
        return V * s0 * P * e
    h = 0.05
    return (-(psi(x, y + h) - psi(x, y - h)) / (2 * h), (psi(x + h, y) - psi(x - h, y)) / (2 * h))


def check_waves(c):
    fr = c.frames()
    fps = c.s["fps"]
    g = 9.81
    w = 2 * math.pi / c.s["waves"]["period_s"]
    b = c.s["bathymetry"]
    off = c.s["camera_offsets_px"]
    # a cross-shore line in view, as far from the rips' channels as possible
    y0, y1 = 0.3 * b["bar_y_m"], 1.15 * b["bar_y_m"]
    xs = [r["neck_at_shore"]["ground_m"][0] + b["bar_y_m"] * math.tan(math.radians(r["skew_deg"]))
          for r in c.s["rips"]]
    # in view in every frame (frame k samples at the pixel minus its camera
    # offset: a drifting camera moves the line across the image)
    oxs, oys = [o[0] for o in off[:len(fr)]], [o[1] for o in off[:len(fr)]]
    best = None
    for xi in range(-100, 101, 5):
        ends = [c.pixel(xi, y0), c.pixel(xi, y1)]
        if all(4 <= u - max(oxs) and u - min(oxs) < c.W - 5 and 4 <= v - max(oys) and
               v - min(oys) < c.H - 5 for u, v in ends):
            d = min([abs(xi - xr) for xr in xs] or [100.0])
            if best is None or d > best[1]:
                best = (xi, d)
    if best is None or best[1] < 25.0:
        print("  waves: no cross-shore line in view 25 m from the rips")
        return False
    x = float(best[0])
    n = 240
    dy = (y1 - y0) / (n - 1)
    pix = [c.pixel(x, y0 + dy * i) for i in range(n)]
    nk = len(fr)

    def sample(f, u, v):  # bilinear
        iu, iv = int(u), int(v)
        a, bq = u - iu, v - iv
        o = iv * c.W + iu
        return (f[o] * (1 - a) + f[o + 1] * a) * (1 - bq) + (f[o + c.W] * (1 - a) + f[o + c.W + 1] * a) * bq

    # the line's timestack, each frame sampled where frame 0's camera saw
    # the ground (the camera offsets removed); whitewater only: luma above
    # its median over the clip plus 15 (chop, glint and noise stay below)
    S = [[sample(fr[k], u - off[k][0], v - off[k][1]) for u, v in pix] for k in range(nk)]
    for i in range(n):
        med = sorted(S[k][i] for k in range(nk))[nk // 2]
        for k in range(nk):
            S[k][i] = max(0.0, S[k][i] - med - 15.0)
    # its change over 4 frames: the fronts' passages (sloshing foam moves at
    # the orbital speed, at most ~1.3 m/s, and reverses)
    D = [[S[k + 2][i] - S[k - 2][i] for i in range(n)] for k in range(2, nk - 2)]
    dk = int(round(0.6 * fps))
    smin, smax = max(1, int(1.8 * dk / fps / dy)), int(8.0 * dk / fps / dy) + 2
    cc = {}
    for sh in range(smin - 1, smax + 2):  # shoreward: toward smaller y
        t = 0.0
        for k in range(len(D) - dk):
            a, bb = D[k], D[k + dk]
            t += sum(a[i] * bb[i - sh] for i in range(sh, n)) / (n - sh)
        cc[sh] = t
    j = max(range(smin, smax + 1), key=lambda i: cc[i])
    d2 = cc[j - 1] - 2 * cc[j] + cc[j + 1]
    f = 0.5 * (cc[j - 1] - cc[j + 1]) / d2 if d2 < 0 else 0.0
    speed = (j + f) * dy / (dk / fps)

    def depth(y):
        return b["slope"] * y - b["bar_h_m"] * math.exp(-0.5 * ((y - b["bar_y_m"]) / b["bar_sigma_m"]) ** 2)

    def cphase(h):  # linear dispersion w^2 = g k tanh(k h), by bisection
        h = max(h, 0.05)
        lo, hi = 1e-6, 10.0
        for _ in range(80):
            k = 0.5 * (lo + hi)
            if g * k * math.tanh(k * h) < w * w:
                lo = k
            else:
                hi = k
        return w / k
    # the expected speed where the fronts are seen: the phase speed along the
    # line weighted by each point's front signal
    wt = [sum(D[k][i] ** 2 for k in range(len(D))) for i in range(n)]
    cexp = sum(wt[i] * cphase(depth(y0 + dy * i)) for i in range(n)) / (sum(wt) or 1.0)
    ratio = speed / cexp
    edge = " (at the edge of the search)" if j in (smin, smax) else ""
    print("  waves: on x = %.0f m, y = %.0f..%.0f m: the fronts (whitewater changes, %d frames apart) move %.2f m/s "
          "shoreward%s; the linear phase speed where they are seen %.2f m/s: ratio %.2f" %
          (x, y0, y1, dk, speed, edge, cexp, ratio))
    return 0.65 <= ratio <= 1.35 and not edge


def main():
    d = sys.argv[1]
    c = Clip(d)
    checks = []
    for a in sys.argv[2:]:
        if a.startswith("--control="):
            c.control = Clip(a[len("--control="):])
        else:
            checks.append(a)
    ok = True
    for chk in checks:
        ok = globals()["check_" + chk](c) and ok
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
