/* fuzz_srt.c - DJI .SRT flight logs: rw_srt_parse on the input, rw_srt_load
 * on the same bytes as a file, then the pose look-ups the replay does.
 *
 * Properties checked (the promises of platform/rw_srt.h):
 *   - parse and load agree (code and samples);
 *   - a refusal is one of RW_EFORMAT, RW_ETRUNC, RW_ERANGE, RW_EUNSUP (no
 *     fix in any block), RW_ENOMEM with one line "fuzz.srt:LINE: ..." and an
 *     empty result;
 *   - an accepted log has at least one block and one GPS fix (n_fix counts
 *     the blocks with has_pos, has_pos is "not 0, 0"; N/A is kept as 0, 0);
 *     fix_before / fix_after name the nearest fixed blocks; n_gaps counts the
 *     runs of blocks without a fix; the notes are whole lines "fuzz.srt: ...";
 *     every latitude,
 *     longitude (also HOME), altitude and angle is finite and inside the
 *     documented range; block lines increase; in a timed log every block
 *     has 0 <= start <= end and starts do not go backwards; has_frames and
 *     frames_increasing say what the samples hold;
 *   - rw_srt_find picks the block the header describes (timed: the last one
 *     starting at or before the middle of the frame, or the first; else the
 *     block with FrameCnt = frame + 1), or says RW_ERANGE / RW_EUNSUP;
 *   - rw_srt_position_at: a fixed block's position; in a gap of a timed log
 *     of at most RW_SRT_INTERP_MAX_S (+ 2 ms) a point between the fixes
 *     around it (latitude between theirs); otherwise NAN;
 *   - rw_srt_pose_at gives that position (or NAN for both), finite heights and
 *     angles, yaw in [0, 360) from a gimbal. */
#include <math.h>

#include "fuzz_common.h"
#include "rw_error.h"
#include "rw_srt.h"

#define NAME "fuzz.srt"

static void check_sample(const rw_srt *s, size_t i)
{
    const rw_srt_sample *b = &s->v[i];
    FUZZ_CHECK(isfinite(b->lat_deg) && fabs(b->lat_deg) <= 90, "block %zu latitude %g", i,
               b->lat_deg);
    FUZZ_CHECK(isfinite(b->lon_deg) && fabs(b->lon_deg) <= 180, "block %zu longitude %g", i,
               b->lon_deg);
    FUZZ_CHECK(b->has_pos == !(b->lat_deg == 0 && b->lon_deg == 0), "block %zu has_pos %d", i,
               b->has_pos);
    if (b->has_rel_alt)
        FUZZ_CHECK(isfinite(b->rel_alt_m) && fabs(b->rel_alt_m) <= 100000, "rel_alt %g",
                   b->rel_alt_m);
    if (b->has_abs_alt)
        FUZZ_CHECK(isfinite(b->abs_alt_m) && fabs(b->abs_alt_m) <= 100000, "abs_alt %g",
                   b->abs_alt_m);
    if (b->has_alt)
        FUZZ_CHECK(isfinite(b->alt_m) && fabs(b->alt_m) <= 100000, "alt %g", b->alt_m);
    if (b->has_gimbal)
        FUZZ_CHECK(fabs(b->gimbal_yaw_deg) <= 360 && fabs(b->gimbal_pitch_deg) <= 360 &&
                       fabs(b->gimbal_roll_deg) <= 360,
                   "block %zu gimbal angles", i);
    if (b->has_aircraft)
        FUZZ_CHECK(fabs(b->aircraft_yaw_deg) <= 360 && fabs(b->aircraft_pitch_deg) <= 360 &&
                       fabs(b->aircraft_roll_deg) <= 360,
                   "block %zu aircraft angles", i);
    if (b->has_home)
        FUZZ_CHECK(fabs(b->home_lat_deg) <= 90 && fabs(b->home_lon_deg) <= 180, "block %zu home",
                   i);
    if (b->has_time) {
        FUZZ_CHECK(isfinite(b->t_start_s) && isfinite(b->t_end_s) && b->t_start_s >= 0 &&
                       b->t_start_s <= b->t_end_s,
                   "block %zu times %g..%g", i, b->t_start_s, b->t_end_s);
    }
    if (b->has_clock)
        FUZZ_CHECK(isfinite(b->clock_s), "block %zu clock", i);
    FUZZ_CHECK(b->line >= 1, "block %zu line %d", i, b->line);
    if (b->has_pos)
        FUZZ_CHECK(b->fix_before == i && b->fix_after == i, "fixed block %zu: fixes %zu, %zu", i,
                   b->fix_before, b->fix_after);
    else
        FUZZ_CHECK(
            (b->fix_before == RW_SRT_NONE || (b->fix_before < i && s->v[b->fix_before].has_pos)) &&
                (b->fix_after == RW_SRT_NONE ||
                 (b->fix_after > i && b->fix_after < s->n && s->v[b->fix_after].has_pos)),
            "block %zu without a fix: fixes %zu, %zu", i, b->fix_before, b->fix_after);
    if (i > 0 && !b->has_pos)
        FUZZ_CHECK(b->fix_before == s->v[i - 1].fix_before,
                   "block %zu: fix before differs from block %zu's", i, i - 1);
    if (i > 0) {
        const rw_srt_sample *p = &s->v[i - 1];
        FUZZ_CHECK(b->line > p->line, "block %zu at line %d after line %d", i, b->line, p->line);
        if (s->timed)
            FUZZ_CHECK(b->t_start_s >= p->t_start_s, "block %zu starts before the previous", i);
        if (s->frames_increasing)
            FUZZ_CHECK(b->frame > p->frame, "frames_increasing but %ld after %ld", b->frame,
                       p->frame);
    }
    if (s->timed)
        FUZZ_CHECK(b->has_time, "timed log, block %zu without a time", i);
    if (s->has_frames)
        FUZZ_CHECK(b->frame >= 0, "has_frames, block %zu without FrameCnt", i);
}

static void check_find(const rw_srt *s, long frame, double fps)
{
    size_t idx = (size_t)-1;
    int rc = rw_srt_find(s, frame, fps, &idx);
    if (rc == RW_ERANGE || rc == RW_EUNSUP) {
        if (rc == RW_EUNSUP)
            FUZZ_CHECK(!s->timed && !s->has_frames, "RW_EUNSUP for a log with times or frames");
        if (rc == RW_ERANGE && s->timed)
            FUZZ_CHECK(!((frame + 0.5) / fps < s->v[s->n - 1].t_end_s), "RW_ERANGE inside the log");
        return;
    }
    FUZZ_CHECK(rc == RW_OK, "rw_srt_find(%ld, %g) = %d", frame, fps, rc);
    FUZZ_CHECK(idx < s->n, "index %zu of %zu", idx, s->n);
    if (s->timed) {
        double t = (frame + 0.5) / fps;
        FUZZ_CHECK(idx == 0 || s->v[idx].t_start_s <= t, "block %zu starts after t = %g", idx, t);
        FUZZ_CHECK(idx + 1 == s->n || s->v[idx + 1].t_start_s > t, "a later block starts before t");
    } else {
        FUZZ_CHECK(s->v[idx].frame == frame + 1, "frame %ld gave block with FrameCnt %ld", frame,
                   s->v[idx].frame);
    }
    const rw_srt_sample *b = &s->v[idx];
    double lat = 0, lon = 0;
    int kind = -1;
    FUZZ_CHECK(rw_srt_position_at(s, frame, fps, &lat, &lon, &kind) == RW_OK,
               "position_at fails where find succeeds");
    if (kind == RW_SRT_FIX) {
        FUZZ_CHECK(b->has_pos && lat == b->lat_deg && lon == b->lon_deg, "fix from block %zu", idx);
    } else if (kind == RW_SRT_INTERP) {
        FUZZ_CHECK(s->timed && !b->has_pos && b->fix_before != RW_SRT_NONE &&
                       b->fix_after != RW_SRT_NONE,
                   "interpolated in block %zu", idx);
        const rw_srt_sample *a = &s->v[b->fix_before], *z = &s->v[b->fix_after];
        FUZZ_CHECK(z->t_start_s - a->t_end_s <= RW_SRT_INTERP_MAX_S + 0.002,
                   "interpolated over %g s", z->t_start_s - a->t_end_s);
        double lo = fmin(a->lat_deg, z->lat_deg), hi = fmax(a->lat_deg, z->lat_deg);
        FUZZ_CHECK(isfinite(lat) && lat >= lo - 1e-9 && lat <= hi + 1e-9,
                   "latitude %g outside %g..%g", lat, lo, hi);
        FUZZ_CHECK(isfinite(lon) && fabs(lon) <= 180, "longitude %g", lon);
    } else {
        FUZZ_CHECK(kind == RW_SRT_NOPOS && !b->has_pos && isnan(lat) && isnan(lon),
                   "kind %d in block %zu", kind, idx);
    }
    rw_pose def = {10, 20, 50, 90, -45, 0}, out;
    int prc = rw_srt_pose_at(s, frame, fps, 5.0, 2.0, &def, &out);
    FUZZ_CHECK(prc == RW_OK, "pose_at fails where find succeeds");
    FUZZ_CHECK(kind == RW_SRT_NOPOS ? isnan(out.lat_deg) && isnan(out.lon_deg)
                                    : out.lat_deg == lat && out.lon_deg == lon,
               "pose position differs from position_at");
    FUZZ_CHECK(isfinite(out.height_m) && isfinite(out.yaw_deg) && isfinite(out.pitch_deg) &&
                   isfinite(out.roll_deg),
               "pose not finite");
    if (s->v[idx].has_gimbal)
        FUZZ_CHECK(out.yaw_deg >= 0 && out.yaw_deg < 360, "yaw %.17g", out.yaw_deg);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    rw_srt s;
    char err[512];
    memset(err, 0x55, sizeof err);
    int rc = rw_srt_parse((const char *)data, size, NAME, &s, err, sizeof err);

    rw_srt s2;
    char err2[512];
    const char *path = fuzz_memfile(data, size);
    int rc2 = rw_srt_load(path, &s2, err2, sizeof err2);
    FUZZ_CHECK(rc2 == rc, "rw_srt_load gives %d, rw_srt_parse %d", rc2, rc);

    if (rc != RW_OK) {
        FUZZ_CHECK(rc == RW_EFORMAT || rc == RW_ETRUNC || rc == RW_ERANGE || rc == RW_EUNSUP ||
                       rc == RW_ENOMEM,
                   "undocumented code %d", rc);
        FUZZ_CHECK(s.n == 0 && s.v == NULL && s2.n == 0 && s2.v == NULL, "failure leaves samples");
        fuzz_check_message(err, sizeof err, NAME ":");
        fuzz_check_message(err2, sizeof err2, path);
        return 0;
    }
    FUZZ_CHECK(s2.n == s.n && memcmp(s2.v, s.v, s.n * sizeof *s.v) == 0, "load and parse differ");
    rw_srt_free(&s2);

    FUZZ_CHECK(s.n >= 1 && s.v != NULL && s.n <= s.cap, "n %zu cap %zu", s.n, s.cap);
    size_t fixes = 0, gaps = 0;
    for (size_t i = 0; i < s.n; i++) {
        check_sample(&s, i);
        fixes += s.v[i].has_pos != 0;
        gaps += !s.v[i].has_pos && (i == 0 || s.v[i - 1].has_pos);
    }
    FUZZ_CHECK(fixes == s.n_fix && fixes >= 1, "n_fix %zu, counted %zu", s.n_fix, fixes);
    FUZZ_CHECK(gaps == s.n_gaps, "n_gaps %zu, counted %zu", s.n_gaps, gaps);
    /* notes: whole lines "fuzz.srt: ...\n", one about the gaps when there are any */
    FUZZ_CHECK(memchr(s.notes, '\0', sizeof s.notes) != NULL, "notes not terminated");
    int gap_lines = 0;
    for (const char *p = s.notes; *p;) {
        const char *e = strchr(p, '\n');
        FUZZ_CHECK(e != NULL, "note without a newline: \"%s\"", p);
        FUZZ_CHECK(strncmp(p, NAME ": ", sizeof NAME ": " - 1) == 0, "note \"%.*s\"", (int)(e - p),
                   p);
        for (const char *q = p; q < e; q++)
            FUZZ_CHECK((unsigned char)*q >= 0x20, "control byte in a note");
        gap_lines += strncmp(p, NAME ": no GPS fix in ", sizeof NAME ": no GPS fix in " - 1) == 0;
        p = e + 1;
    }
    FUZZ_CHECK(gap_lines == (gaps > 0), "%d gap lines for %zu gaps", gap_lines, gaps);
    if (s.frames_increasing)
        FUZZ_CHECK(s.has_frames, "frames_increasing without has_frames");

    static const double fps[] = {29.97, 1.0, 60.0};
    for (int k = 0; k < 3; k++)
        for (long f = 0; f < 8; f++)
            check_find(&s, f * (k + 1) * 7, fps[k]);
    if (s.v[s.n - 1].frame > 0)
        check_find(&s, s.v[s.n - 1].frame - 1, 30.0);
    rw_srt_free(&s);
    FUZZ_CHECK(s.n == 0 && s.v == NULL, "rw_srt_free leaves samples");
    return 0;
}
