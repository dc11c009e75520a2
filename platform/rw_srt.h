/* rw_srt.h - DJI flight-log sidecars (.SRT subtitle files): parse every block
 * into a sample (time, frame number, position, altitudes, angles) and give
 * the camera pose for a video frame.
 *
 * A DJI .SRT is a SubRip file with one block per video frame (newer models)
 * or per second (older ones):
 *
 *     12                                   <- block number
 *     00:00:00,367 --> 00:00:00,400        <- when the block is shown
 *     <font size="36">FrameCnt: 12, ...    <- free text, in one of many
 *     [latitude: 41.424727] [longitude: 2.234121] [rel_alt: 1.2 abs_alt: 3.4]
 *                                          <- blank line ends the block
 *
 * Formats read (the samples in tests/data/dji-srt are the reference; each
 * block is read in its own style, so a file whose format changes part-way,
 * e.g. comma-style blocks followed by bracket-style ones, is read whole):
 *   - bracket style "[key: value]", several "key: value" pairs in one
 *     bracket allowed ("[rel_alt: 5.4 abs_alt: -124.7]", "[gb_yaw: -162.8
 *     gb_pitch: 0.0 gb_roll: 0.0]"), with or without spaces around ':', the
 *     "longtitude" misspelling, "FrameCnt" (Mavic 3, Avata, Air 2S, Mini);
 *   - the legacy "GPS(lon,lat,sats) BAROMETER:h" with "HOME(lon,lat)"
 *     (Mavic Pro, Phantom) and the older "Hb:h";
 *   - the Matrice 300 "GPS(lat,lon,0.0M) BAROMETER:h M" (latitude FIRST);
 *   - the comma style "F/2.8, SS 30, ISO 100, EV 0, GPS (lon, lat, sats),
 *     D 221m, H 200.7m, ..." (Mavic Mini, Phantom 4 RTK) with the P4 RTK's
 *     "F.PRY (pitch, roll, yaw)" aircraft and "G.PRY (...)" gimbal angles;
 *   - files without time lines (only a date per block; "mavic_2_style").
 * Around that: CRLF, LF or CR line ends, a UTF-8 byte-order mark, HTML tags
 * such as <font ...> (removed before reading), any order of the fields.
 *
 * Meanings (decided by reading the samples):
 *   - GPS(a, b, c): when c carries a unit or a decimal point ("0.0M",
 *     "69.800") it is an altitude and the order is (lat, lon, alt) - the
 *     Matrice 300 / Avata 2 dialect; when c is a whole number it is the
 *     satellite count and the order is (lon, lat, sats) - every legacy
 *     model. HOME(...) follows the block's GPS(...): (lat, lon) in the
 *     lat-first dialect, else (lon, lat[, alt]). Nothing is ever swapped
 *     to make a value fit its range: out of range is an error.
 *   - Altitude relative to take-off: "rel_alt", "BAROMETER" (barometric,
 *     zeroed at take-off: 0.3 m on the ground in matrice_300, 1.9 m in
 *     mavic_pro), "Hb", and the comma style's "H" (height above home).
 *   - Absolute altitude: "abs_alt" (its datum is the drone's; the Avata 360
 *     sample writes -124.7 m at a Dutch beach, so it is only used when asked).
 *   - "[altitude: Z]" (Air 2S, Mavic Air 2, Mini 2) does not say its datum:
 *     it is kept in alt_m and never used as a height (see rw_srt_pose_at).
 *   - The altitude inside the Matrice 300's GPS(...) is 0.0 in every block
 *     of the sample (a placeholder) and is not kept.
 *   - [latitude: 0] [longitude: 0], GPS(0, 0, n) and GPS(N/A, N/A, n) (also
 *     "[latitude: N/A] [longitude: N/A]") are how DJI writes "no fix": such a
 *     block is kept with has_pos = 0 and lat/lon 0 (its times, altitudes and
 *     angles are used as in any block) as long as some block in the file has
 *     a fix. A position of exactly (0, 0) is always "no fix". HOME(N/A, N/A)
 *     is no home point.
 *   - Gaps in the fix (runs of no-fix blocks): in a timed file a gap between
 *     two fixed blocks that lasts at most RW_SRT_INTERP_MAX_S (from the end of
 *     the fixed block before it to the start of the one after it) is
 *     interpolated linearly in time; frames in a longer gap, before the first
 *     fix or after the last have no position (rw_srt_position_at). Files
 *     without time lines are never interpolated.
 *   - Several recordings joined in one file: FrameCnt starts again part-way
 *     while the subtitle times run on. Frames are placed by the times (as a
 *     video player does), never by FrameCnt, in every timed file.
 *   - Angles are kept as written (degrees; DJI gimbal yaw in -180..180,
 *     clockwise from north; pitch 0 = level, -90 = straight down, which is
 *     rw_pose's pitch).
 *
 * Notes: what is read but worth a word goes into `notes`, one line each
 * ("NAME: ...\n"), for the caller to print: the gaps in the fix (one line:
 * how many blocks, the first gaps with their lengths and whether they are
 * interpolated), the first place FrameCnt does not increase (frames are
 * matched by time), the first block whose style differs from the block
 * before it.
 *
 * Refused, with one message "NAME:LINE: what is wrong": an empty or
 * white-space file, a non-text file (control bytes), a line that should be a
 * block number and is not, a bad time line, a block whose times run
 * backwards or that starts before the previous one, a block without a
 * position field (in the middle: "block N has no GPS position"; the last one:
 * "file ends inside block N"), a block that lacks a field group every block
 * of its style before it had (altitude, gimbal, aircraft angles, frame
 * number: a cut or damaged block), a block without a time line after blocks
 * with one (or the reverse), a latitude outside -90..90, a longitude outside
 * -180..180, an angle beyond +-360, an altitude beyond +-100 km, a field that
 * is not a number ("latitude '4x.5' is not a number"), N/A for only one of
 * latitude and longitude, an unclosed '[' or '(', partial angle sets; and,
 * with RW_EUNSUP, a well-formed file in which no block has a GPS fix
 * ("NAME:1: no block has a GPS fix (every position is 0, 0 or N/A)"): it has
 * no position at all.
 * Fields that are only informative (iso, fnum, focal length) are read when
 * they are numbers and otherwise ignored.
 *
 * This is platform code: the sample array is malloc'd and grows as needed
 * (no limit on the number of blocks); rw_srt_free releases it. */
#ifndef RW_SRT_H
#define RW_SRT_H

#include <stddef.h>

#include "rw_camera.h"

typedef struct {
    int index;                    /* the SRT block number */
    int line;                     /* line of the block number in the file (1-based) */
    int has_time;                 /* 0 only in files without time lines */
    double t_start_s, t_end_s;    /* "00:00:01,033 --> 00:00:01,066"; NAN without */
    long frame;                   /* "FrameCnt" (1-based as DJI writes it), or -1 */
    int has_pos;                  /* 0: the block states "no fix" (0, 0 or N/A) */
    double lat_deg, lon_deg;      /* 0, 0 without a fix */
    size_t fix_before, fix_after; /* the nearest blocks with has_pos at or before /
                            * at or after this one (this one when it has a
                            * fix), RW_SRT_NONE when there is none */
    int has_rel_alt;
    double rel_alt_m; /* above the take-off point */
    int has_abs_alt;
    double abs_alt_m; /* absolute, in the drone's datum */
    int has_alt;
    double alt_m; /* "[altitude: Z]": datum not stated, not used */
    int has_gimbal;
    double gimbal_yaw_deg, gimbal_pitch_deg, gimbal_roll_deg;
    int has_aircraft;
    double aircraft_yaw_deg, aircraft_pitch_deg, aircraft_roll_deg;
    int has_home;
    double home_lat_deg, home_lon_deg;
    int has_clock;
    double clock_s; /* the block's date and time as written (the drone's
                            * local clock), seconds since 1970-01-01 00:00 */
    int has_iso, has_fnum, has_focal_len;
    double iso, fnum; /* fnum as an f-number (Air 2S's "280" -> 2.8) */
    double focal_len; /* as written (Air 2S: 240, Avata: 28.00) */
} rw_srt_sample;

typedef struct {
    rw_srt_sample *v; /* n samples, in file order */
    size_t n, cap;
    int timed;             /* every block has a time line */
    int has_frames;        /* every block has FrameCnt */
    int frames_increasing; /* ... strictly increasing (binary search) */
    size_t n_fix;          /* blocks with has_pos */
    size_t n_gaps;         /* runs of blocks without a fix */
    char notes[1024];      /* lines "NAME: ...\n" (see above); "" when none */
} rw_srt;

#define RW_SRT_NONE ((size_t)-1)

/* Longest gap in the fix that is interpolated, in seconds (2 ms more are
 * allowed for DJI's millisecond rounding of the block times). A drone at
 * 10 m/s that turns during a 1 s gap is off the straight line by a few
 * metres at most; over longer gaps a straight line is a guess. */
#define RW_SRT_INTERP_MAX_S 1.0

/* Parse len bytes of SRT text (need not be NUL-terminated). name is used in
 * messages only. On success *out owns its samples (rw_srt_free); on failure
 * *out is empty, err holds "name:line: message" and the return value is
 * RW_EFORMAT (malformed), RW_ETRUNC (file ends inside a block), RW_ERANGE
 * (value out of range), RW_EUNSUP (well-formed, but no block has a GPS fix)
 * or RW_ENOMEM. */
int rw_srt_parse(const char *text, size_t len, const char *name, rw_srt *out, char *err,
                 size_t errlen);

/* Read and parse a file; messages start with the path as given. I/O errors
 * are "path: cannot read: reason". Files above RW_SRT_MAX_BYTES are refused. */
#define RW_SRT_MAX_BYTES ((size_t)1 << 30)
int rw_srt_load(const char *path, rw_srt *out, char *err, size_t errlen);

/* Release the samples; *s becomes empty (safe on an empty or freed rw_srt). */
void rw_srt_free(rw_srt *s);

/* The block for video frame `frame` (0-based) at `fps` frames/s.
 * Timed files (all DJI formats with time lines): the block whose interval
 * holds the middle of the frame, t = (frame + 0.5) / fps - the middle rather
 * than the start because DJI rounds the block boundaries to milliseconds, so
 * frame k's start k/fps sits on a boundary within rounding. Between blocks
 * (a gap in the times) the last block that started before t; before the first block
 * (legacy logs start at 1 s) the first block. After the end of the last block
 * RW_ERANGE (the video is longer than the log).
 * The time wins over FrameCnt: it is what the subtitle track means and it is
 * present in every timed format, while FrameCnt's origin varies by firmware
 * and it starts again in recordings joined into one file.
 * Files without time lines: the block with FrameCnt = frame + 1 (RW_ERANGE if
 * none); without time lines and frame numbers RW_EUNSUP.
 * fps must be > 0 for timed files (RW_EINVAL), frame >= 0. */
int rw_srt_find(const rw_srt *s, long frame, double fps, size_t *index);

/* The position of video frame `frame` (block chosen by rw_srt_find):
 *   RW_SRT_FIX: the block has a fix: its position;
 *   RW_SRT_INTERP: the block is in a gap of at most RW_SRT_INTERP_MAX_S
 *     between fixed blocks a and b of a timed file: the straight line from
 *     a's position at a's end to b's at b's start, at the middle of the frame
 *     (t = (frame + 0.5) / fps; longitude the short way round);
 *   RW_SRT_NOPOS: no position (a longer gap, before the first fix, after the
 *     last, or any gap of a file without time lines): lat/lon NAN.
 * Returns 0 or rw_srt_find's error (outputs untouched then). */
enum { RW_SRT_NOPOS = 0, RW_SRT_FIX = 1, RW_SRT_INTERP = 2 };
int rw_srt_position_at(const rw_srt *s, long frame, double fps, double *lat_deg, double *lon_deg,
                       int *kind);

/* The camera pose for video frame `frame` (block chosen by rw_srt_find):
 *   lat/lon: rw_srt_position_at's; NAN when the frame has no position (the
 *     defaults' position is never put in its place: it is not where a
 *     flying drone is).
 *   height_m above the water: rel_alt + takeoff_height_m when the block has a
 *     relative altitude and takeoff_height_m is a number; else abs_alt -
 *     water_level_m when it has an absolute altitude and water_level_m is a
 *     number (NAN = not configured); else defaults->height_m. "[altitude: Z]"
 *     of unstated datum is never used.
 *   yaw/pitch/roll: the gimbal's when the block has them (yaw normalised to
 *     [0, 360)); else defaults'. The aircraft's angles are not the camera's
 *     (the camera is on a stabilised gimbal) and are not used.
 * Returns 0 or rw_srt_find's error (out untouched then). */
int rw_srt_pose_at(const rw_srt *s, long frame, double fps, double takeoff_height_m,
                   double water_level_m, const rw_pose *defaults, rw_pose *out);

#endif
