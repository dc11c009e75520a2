/* rw_config.c - the configuration table, INI parser and reference writer. */
#include "rw_config.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rw_error.h"
#include "rw_camera.h"
#include "rw_runner.h"
#include "rw_shore.h"

typedef enum { K_INT, K_DBL, K_ENUM, K_STR } ktype;

typedef struct {
    const char *section, *key;
    ktype type;
    size_t off;
    double def, min, max;
    const char *unit;
    const char *names; /* K_ENUM: "a|b|c", value = index; K_STR: the default */
    const char *doc;
} rw_key;

#define OFF(f) offsetof(rw_config, f)

static const rw_key keys[] = {
    {"input", "max_side", K_INT, OFF(max_side), 480, 16, 4096, "px", NULL,
     "Working resolution: frames are area-downscaled so that their longer side is at most this "
     "(never upscaled)."},
    {"input", "fps", K_DBL, OFF(fps), 0, 0, 1000, "frames/s", NULL,
     "Frame rate of the input (--fps sets it), 0 or 0.1 .. 1000; 0 takes the input's own rate. "
     "It overrides a rate the input states (the summary line says so)."},
    {"input", "fps_default", K_DBL, OFF(fps_default), 30, 0.1, 1000, "frames/s", NULL,
     "Frame rate assumed when fps is 0 and the input states none (image sequences; videos "
     "whose rate is missing, 0 or above 1000); the summary line says it was assumed."},
    {"flow", "method", K_ENUM, OFF(flow_method), RW_FLOW_HS, 0, 0, "", "hs|lk|hor-hs|hor-lk",
     "Optical-flow method (docs/flow.md): hs = Horn-Schunck, lk = dense Lucas-Kanade, hor-hs "
     "and hor-lk = their variants with the paper's high-order (second-derivative) smoothness; "
     "all fixed point."},
    {"flow", "alpha", K_DBL, OFF(alpha), 15, 0.1, 500, "grey levels", NULL,
     "Horn-Schunck smoothness weight (the alpha of alpha^2 |grad u|^2, in the units of the "
     "8-bit image the flow sees: the texture frame when texture_px > 0); larger = smoother "
     "flow. 15 suits the texture frame at texture_contrast 5 (docs/flow.md)."},
    {"flow", "iterations", K_INT, OFF(iterations), 10, 1, 2000, "", NULL,
     "Horn-Schunck iterations per frame (SOR or Jacobi, see omega; with warm start, few are "
     "needed)."},
    {"flow", "step", K_INT, OFF(step), 2, 0, 60, "frames", NULL,
     "fusion.mode share: flow is measured between frame t and frame t - step (mode current "
     "uses fusion.step_s): rips move a fraction of a pixel per "
     "frame, so a step above 1 lifts the motion above the noise; but swell crests then move "
     "several pixels per step, past what the single-level solver follows. 0 = auto: with a "
     "camera pose, the smallest step over which a current of step_speed_ms moves "
     "step_target_px at the image centre; without one, 2 (docs/motion.md has the measured "
     "trade-off)."},
    {"flow", "step_speed_ms", K_DBL, OFF(step_speed_ms), 0.5, 0.05, 10, "m/s", NULL,
     "The slowest current the automatic step (step = 0) and flow memory (flow_memory_s = -1) "
     "are chosen to show."},
    {"flow", "step_target_px", K_DBL, OFF(step_target_px), 0.5, 0.05, 4, "px (working)", NULL,
     "step = 0: how far that current should move over one step."},
    {"flow", "step_max", K_INT, OFF(step_max), 30, 1, 60, "frames", NULL,
     "step = 0: the longest step chosen (memory: one prepared frame per step)."},
    {"flow", "texture_px", K_INT, OFF(texture_px), -1, -1, 16, "px (working)", NULL,
     "The flow is computed on the frame minus its mean over a (2r+1)^2 box of this radius r: "
     "the fine pattern that moves with the water stays, smooth shading (swell crests, clouds) "
     "goes (docs/flow.md). 0 = on the grey frame itself. -1 = auto: 4 in fusion.mode current "
     "relative to the water along the shore (fusion.relative, the default with a camera "
     "pose), whose reference cancels the onshore run of the longer chop the wider box keeps "
     "and which needs the tracers' metre-scale patches; 2 otherwise (docs/evidence.md)."},
    {"flow", "texture_contrast", K_DBL, OFF(texture_contrast), 5, 0, 100, "grey levels", NULL,
     "texture_px > 0: the texture is scaled so its mean absolute value is this (followed over "
     "about a second), so alpha means the same in sun and overcast; 0 = no scaling."},
    {"flow", "presmooth", K_INT, OFF(presmooth), 1, 0, 1, "0/1", NULL,
     "Smooth the grey frames with a 5x5 binomial filter before the derivatives."},
    {"flow", "warm_start", K_INT, OFF(warm_start), 1, 0, 1, "0/1", NULL,
     "Start each frame's iterations from the previous frame's flow."},
    {"flow", "beta", K_DBL, OFF(beta), 8, 0, 400, "grey levels", NULL,
     "hor-hs, hor-lk: weight of the second-order smoothness (beta^2 |Laplacian u|^2); alpha "
     "then adds first-order smoothness (keep it small)."},
    {"flow", "levels", K_INT, OFF(levels), 1, 1, 6, "", NULL,
     "Pyramid levels, coarse to fine with warping (1 = single scale: the classic streaming "
     "Horn-Schunck, whose iteration state carries over from frame to frame)."},
    {"flow", "warps", K_INT, OFF(warps), 1, 1, 20, "", NULL,
     "Warps per pyramid level: frame 2 is resampled at the current flow and an increment "
     "solved, this many times."},
    {"flow", "median", K_INT, OFF(median), 0, 0, 1, "0/1", NULL,
     "3x3 median filter of the flow after each warp (removes outliers at motion edges)."},
    {"flow", "omega", K_DBL, OFF(omega), 1.9, 0, 1.99, "", NULL,
     "hs: how the equations are iterated. 1 .. 1.99 = red-black successive over-relaxation "
     "with this factor: converges in far fewer iterations than Jacobi (10 SOR iterations per "
     "frame score better on every synthetic clip but two-rips than 30 Jacobi ones, "
     "docs/flow.md); 0 = Jacobi (every pixel from the previous iterate; the paper's). Values "
     "between 0 and 1 are refused. The other methods ignore it: they iterate Jacobi."},
    {"flow", "robust", K_DBL, OFF(robust), 0, 0, 10, "px per px", NULL,
     "hs with SOR, coarse to fine (levels > 1 or warps > 1): edge-stopping smoothness. Each "
     "warp weighs the smoothness across an edge by eps / sqrt(d^2 + eps^2), d the current "
     "flow's difference across it and eps this value (at least 1/16), so the flow is not "
     "smoothed across motion boundaries (docs/flow.md). 0 = quadratic smoothness; the "
     "single-level streaming loop ignores it."},
    {"flow", "gradient", K_DBL, OFF(gradient), 0, 0, 100, "", NULL,
     "hs: weight of gradient constancy in the data term, next to brightness constancy: the "
     "frames' second derivatives must match too, which holds where the brightness changes "
     "between frames (shading, glare), each pixel's term normalised by "
     "gradient_zeta^2 / (|Hessian|^2 + gradient_zeta^2) (docs/flow.md). 0 = brightness "
     "constancy only (the paper's Horn-Schunck). Its coefficient rows cost about 23 ns a "
     "pixel per warp here (AVX2), 3 ms a 480x270 frame, too slow for the streaming loop's "
     "frame rate; ripwatch-flow's two-frame preset uses it. The other methods refuse it."},
    {"flow", "brightness", K_DBL, OFF(brightness), 1, 0, 100, "", NULL,
     "hs with gradient > 0: the weight of the brightness constancy term beside it (alpha "
     "weighs the smoothness against both). Unused when gradient is 0."},
    {"flow", "gradient_zeta", K_DBL, OFF(gradient_zeta), 4, 0.01, 1000, "grey/px^2", NULL,
     "hs with gradient > 0: the normalisation of the gradient term; where the Hessian is "
     "far above it, the term's weight falls as 1/|Hessian|^2."},
    {"flow", "lk_radius", K_INT, OFF(lk_radius), 2, 1, 7, "px", NULL,
     "lk, hor-lk: the least-squares window is (2 r + 1)^2 pixels."},
    {"flow", "lk_min_eig", K_DBL, OFF(lk_min_eig), 1, 0, 10000, "(grey/px)^2", NULL,
     "lk: the smaller eigenvalue of the window's structure tensor (per pixel) must reach this, "
     "else the flow there is 0 (the aperture problem: no texture, no flow)."},
    {"flow", "conf_min", K_DBL, OFF(conf_min), -1, -1, 1, "0..1", NULL,
     "The fusion ignores pixels whose flow confidence is below this (flat water, glare, "
     "a brightness change the flow does not explain); 0 uses every pixel. -1 = auto: 0.05 "
     "in fusion.mode share; 0 in mode current, whose mean needs the flow over smooth water "
     "too (a rip's channel and head carry little foam; the smoothness carries the flow of "
     "their edges and chop into them, and the mean over minutes, not one frame's flow, is "
     "tested: docs/evidence.md)."},
    {"flow", "conf_texture", K_DBL, OFF(conf_texture), 4, 0, 10000, "(grey/px)^2", NULL,
     "Texture at which the confidence's texture factor is 1/2 (det/trace of the 5x5 "
     "structure tensor)."},
    {"flow", "conf_residual", K_DBL, OFF(conf_residual), 24, 0.1, 255, "grey levels", NULL,
     "Brightness residual |frame2(x + flow) - frame1(x)| at which the confidence is 0."},
    {"mask", "water_hue_min", K_DBL, OFF(water_hue_min), 140, 0, 360, "degrees", NULL,
     "Lowest hue of sea water (HSV hue, 0..360)."},
    {"mask", "water_hue_max", K_DBL, OFF(water_hue_max), 250, 0, 360, "degrees", NULL,
     "Highest hue of sea water; if below water_hue_min the range wraps through 0."},
    {"mask", "water_sat_min", K_DBL, OFF(water_sat_min), 0.04, 0, 1, "0..1", NULL,
     "Lowest saturation of sea water. Overcast water is nearly grey (saturation 0.09 on the "
     "real CIRN Duck frame, under sand's 0.16): the hue range keeps sand out."},
    {"mask", "water_val_min", K_DBL, OFF(water_val_min), 0.08, 0, 1, "0..1", NULL,
     "Lowest value (brightness) of sea water; darker pixels are not water."},
    {"mask", "foam_sat_max", K_DBL, OFF(foam_sat_max), 0.2, 0, 1, "0..1", NULL,
     "Breaking-wave foam: saturation at most this ..."},
    {"mask", "foam_val_min", K_DBL, OFF(foam_val_min), 0.72, 0, 1, "0..1", NULL,
     "... and value at least this."},
    {"mask", "sea_memory_s", K_DBL, OFF(sea_memory_s), 2, 0, 600, "s", NULL,
     "Time constant of the persistent sea mask (a pixel is sea when it was water or foam in most "
     "recent frames); 0 uses each frame alone."},
    {"mask", "cue", K_ENUM, OFF(water_cue), RW_CUE_AUTO, 0, 0, "", "auto|colour|motion",
     "What decides water and land. colour: the HSV thresholds above. motion: water is what "
     "moves and flickers once the camera's motion is removed, land is still (works without "
     "colour contrast: overcast, glare, dark sand). auto: colour, unless it disagrees with "
     "the motion cue and the motion cue is clear (docs/masks.md); rips.json says which decided."},
    {"mask", "activity_s", K_DBL, OFF(activity_s), 1.5, 0.1, 60, "s", NULL,
     "Time constant of the per-pixel activity (aligned frame difference) behind the motion "
     "cue; the cue is used after this long."},
    {"shore", "canny_low", K_INT, OFF(canny_low), 100, 0, 1530, "", NULL,
     "Canny low threshold on the Sobel |gx|+|gy| of the blurred 0/255 sea mask (a straight "
     "sea/land edge gives 636)."},
    {"shore", "canny_high", K_INT, OFF(canny_high), 300, 0, 1530, "", NULL,
     "Canny high threshold (must not be below canny_low)."},
    {"shore", "land_side", K_ENUM, OFF(land_side), RW_SIDE_AUTO, 0, 0, "",
     "auto|bottom|top|left|right",
     "Image edge on the land side, used where the shoreline is broken or leaves the frame; auto "
     "detects it from the land mask."},
    {"shore", "structure_m", K_DBL, OFF(structure_m), 8, 0, 100, "m", NULL,
     "With a camera pose: land narrower than this (a jetty, groyne or pier) and land not "
     "connected to the coast (a detached breakwater, a boat) is not coast for the offshore "
     "direction, so a rip running along a structure still points offshore (docs/masks.md). "
     "0 = every land edge is coast, as the paper."},
    {"shore", "structure_px", K_INT, OFF(structure_px), 0, 0, 33, "px (working)", NULL,
     "The same in the image plane (no camera pose), in working pixels; 0 = off."},
    {"shore", "interval", K_INT, OFF(shore_interval), 15, 1, 100000, "frames", NULL,
     "Frames between shoreline and offshore-direction updates."},
    {"fusion", "speed_min", K_DBL, OFF(speed_min), 0.08, 0, 10, "px/frame", NULL,
     "mode share: noise floor: flow slower than this (per frame, whatever the step) never "
     "counts as a hit (mode current counts every sample: a floor would bias its mean)."},
    {"fusion", "flow_memory_s", K_DBL, OFF(flow_memory_s), -1, -1, 60, "s", NULL,
     "The fusion tests an exponential average of the flow with this time constant (steady "
     "currents survive it, wave-by-wave and noise motion averages out); 0 tests each frame's "
     "flow as the paper does. -1 = auto: with a camera pose, when a current of "
     "flow.step_speed_ms moves less than speed_min per frame (a high or distant camera), the "
     "time it takes that current to cross one pixel (at most 2 s), else 0 (docs/motion.md)."},
    {"fusion", "half_angle_deg", K_DBL, OFF(half_angle_deg), 60, 1, 89, "degrees", NULL,
     "A hit is flow within +- this angle of the offshore direction (paper: 60)."},
    {"fusion", "window_s", K_DBL, OFF(window_s), 0, 0, 3600, "s", NULL,
     "0: likelihood over the whole clip; otherwise over a sliding window of the last window_s "
     "seconds (fixed memory: one bit per pixel per frame of the window)."},
    {"fusion", "speed_min_ms", K_DBL, OFF(speed_min_ms), 0.08, 0, 20, "m/s", NULL,
     "mode share, with a camera pose: the slowest ground current that counts; the "
     "image-plane floor speed_min applies as well."},
    {"fusion", "mode", K_ENUM, OFF(fusion_mode), RW_FUSION_CURRENT, 0, 0, "", "share|current",
     "What the likelihood measures. current: the evidence that the time-mean current of each "
     "cell flows offshore faster than current_min_ms (current_min_px without a pose), from its "
     "mean, scatter and correlation time (docs/evidence.md); 0.5 is the evidence evidence_z. "
     "share: the paper's share of frames whose flow lies within +-half_angle_deg of offshore."},
    {"fusion", "current_min_ms", K_DBL, OFF(current_min_ms), 0.1, 0, 10, "m/s", NULL,
     "mode current, with a camera pose: the slowest mean offshore current that counts as a "
     "rip; the evidence is how confidently the mean exceeds it."},
    {"fusion", "current_min_px", K_DBL, OFF(current_min_px), 0.01, 0, 10, "px/frame", NULL,
     "mode current, without a camera pose: the same in working pixels per frame."},
    {"fusion", "foam", K_INT, OFF(current_foam), 1, 0, 1, "0/1", NULL,
     "mode current: 1 = foam on the persistent sea counts as water (it is a tracer the "
     "current carries); 0 = foam is left out, as in mode share."},
    {"fusion", "min_watch_s", K_DBL, OFF(min_watch_s), 10, 0, 600, "s", NULL,
     "mode current: a cell has evidence only after this much watching (in samples: its "
     "valid frames, decayed): a record shorter than a few wave periods shows too little of "
     "the waves' scatter, and its mean looks surer than it is."},
    {"fusion", "flow_gain", K_DBL, OFF(flow_gain), -1, -1, 2, "", NULL,
     "mode current: the streaming flow's gain at sub-pixel motion (measured flow / true "
     "motion), divided out of the mean current in m/s; its spread of 0.05 is part of the "
     "speed's uncertainty. -1 = auto, as measured on real water texture for the texture "
     "frame's radius in use (tests/test_subpixel.c): 1.10 at flow.texture_px 2 or less "
     "(1.09-1.11), 1.06 above (1.05-1.08 at 4). Otherwise 0.5 .. 2."},
    {"fusion", "relative", K_INT, OFF(current_relative), -1, -1, 1, "-1/0/1", NULL,
     "mode current: 1 = each cell's time-mean offshore current is measured against that of "
     "the water along the shore on both its sides (between rel_exclude_m and rel_reach_m "
     "away, sun glitter left out; the larger of the two sides' means is subtracted): what the "
     "water does together along the shore (wind chop running shoreward, the waves' drift, a "
     "drift the camera compensation missed) cancels and a rip, which is narrow, stands out "
     "(docs/evidence.md); 0 = absolute. -1 = auto: 1 with a camera pose, 0 in the image plane "
     "(without a pose a rip's width in pixels is unknown, so no exclusion can be known to "
     "keep the reference outside it)."},
    {"fusion", "rel_exclude_m", K_DBL, OFF(rel_exclude_m), 15, 0, 1000, "m", NULL,
     "fusion.relative: water nearer than this along the shore is not part of a cell's "
     "reference (more than half the widest rip neck)."},
    {"fusion", "rel_reach_m", K_DBL, OFF(rel_reach_m), 45, 1, 5000, "m", NULL,
     "fusion.relative: the reference reaches this far along the shore on each side."},
    {"fusion", "rel_exclude_px", K_DBL, OFF(rel_exclude_px), 30, 0, 4096, "px (working)", NULL,
     "fusion.relative without a camera pose: rel_exclude_m in working pixels."},
    {"fusion", "rel_reach_px", K_DBL, OFF(rel_reach_px), 90, 1, 4096, "px (working)", NULL,
     "fusion.relative without a camera pose: rel_reach_m in working pixels."},
    {"fusion", "step_s", K_DBL, OFF(current_step_s), 0.2, 0.01, 2, "s", NULL,
     "mode current: the flow is measured between frames this far apart (rounded to whole "
     "frames, at most 60): long enough that a sub-pixel current moves measurably over one "
     "step, short enough that a breaking wave's front (4-6 m/s) stays within what the "
     "single-level solver follows (docs/evidence.md)."},
    {"fusion", "evidence_z", K_DBL, OFF(evidence_z), 3, 0.5, 50, "sigma", NULL,
     "mode current: the evidence (mean offshore current above the minimum, in standard "
     "errors) that maps to likelihood 0.5, the region threshold's default; chosen from the "
     "false-alarm rate on clips without a rip (docs/evidence.md)."},
    {"fusion", "cell_px", K_INT, OFF(cell_px), 4, 1, 64, "px (working)", NULL,
     "mode current: the side of the cells whose mean flow is one sample per frame."},
    {"fusion", "corr_max_s", K_DBL, OFF(corr_max_s), 20, 0, 60, "s", NULL,
     "mode current: the longest lag of the autocorrelation from which each cell's correlation "
     "time (and so its effective number of independent samples) is measured, at most a quarter "
     "of the record: about two swell periods, so that the kernel sees the orbital motion swing "
     "back (a shorter one takes the first half-period for a lasting correlation and "
     "understates the evidence; docs/evidence.md)."},
    {"fusion", "clip_ms", K_DBL, OFF(clip_ms), 1.5, 0.01, 50, "m/s", NULL,
     "mode current, with a camera pose: a cell's sample (its mean flow in one frame) is "
     "clipped to +- this, so a passing bore or a glint does not outweigh many frames."},
    {"fusion", "clip_px", K_DBL, OFF(clip_px), 0.5, 0.001, 30, "px/frame", NULL,
     "mode current, without a camera pose: the same in working pixels per frame."},
    {"fusion", "margin_px", K_INT, OFF(margin_px), 16, 0, 1024, "px (working)", NULL,
     "mode current: pixels this near the frame's edge give no sample: there the flow's "
     "smoothness, its texture filter and the shore's distance transform are cut by the "
     "frame, and the mean current can read offshore where none flows (docs/evidence.md). "
     "At most an eighth of the working frame's shorter side. 0 = every pixel."},
    {"timex", "reach_m", K_DBL, OFF(timex_reach_m), 25, 1, 1000, "m", NULL,
     "The time-averaged foam (Argus timex) shows a rip channel as a gap in the bright band "
     "of breaking: a pixel's gap score is how much brighter the band is within this distance "
     "on both sides along the shore (with a camera pose; wider than half the widest channel)."},
    {"timex", "reach_px", K_DBL, OFF(timex_reach_px), 40, 1, 4096, "px (working)", NULL,
     "The same without a camera pose, in working pixels."},
    {"glare", "level", K_INT, OFF(glare_level), 215, 31, 255, "V (0..255)", NULL,
     "Sun glitter: a glint is born at a pixel when its brightness (V = max(R, G, B)) reaches "
     "this from below level - 30 in the frame before (the camera's motion taken out); a glint "
     "appears from dark water from one frame to the next, foam stays bright for seconds "
     "(docs/evidence.md)."},
    {"glare", "rate_min", K_DBL, OFF(glare_rate_min), 0.3, 0, 100, "per pixel per second", NULL,
     "A block of the working frame is under glitter when glints are born on its sea pixels at "
     "least this often (over the clip, or decayed over fusion.window_s). A breaking wave's "
     "front lights a pixel up at most once a wave period (0.1-0.125 per second) and glitter "
     "dozens of times more often. The glitter's texture moves with the chop, not the water: a "
     "rip under it can go unseen, so glare.pgm, rips.json, status.json and the log report the "
     "sea under glitter (docs/evidence.md)."},
    {"glare", "block_px", K_INT, OFF(glare_block_px), 8, 1, 128, "px (working)", NULL,
     "Side of the blocks the glitter rate is measured over."},
    {"glare", "warn", K_DBL, OFF(glare_warn), 0.1, 0, 1, "share of the sea", NULL,
     "A warning is logged when at least this share of the sea in view is under glitter (turn "
     "the camera away from the sun); 0 = never."},
    {"motion", "compensate", K_INT, OFF(motion_compensate), 1, 0, 1, "0/1", NULL,
     "Remove the camera's own image motion (gimbal jitter, a hovering drone's drift or slow "
     "yaw): one global translation per frame, estimated on the land in view, is taken out of "
     "the flow, and the likelihood stays registered to the ground (docs/motion.md)."},
    {"motion", "radius_px", K_INT, OFF(motion_radius_px), 24, 1, 64, "px (working)", NULL,
     "Largest camera motion between two consecutive frames that is searched for."},
    {"motion", "reanchor_px", K_INT, OFF(motion_reanchor_px), 48, 1, 4096, "px (working)", NULL,
     "The likelihood is kept in the coordinates of the first frame (the heatmap's background "
     "in replay); once the camera has moved further than this from it, the accumulated "
     "likelihood is shifted to follow (nothing is reset)."},
    {"motion", "water_hp_s", K_DBL, OFF(motion_water_hp_s), 2, 0.1, 600, "s", NULL,
     "When the land in view is too small or too smooth to vote, the water's median motion "
     "decides; it carries the water's own steady motion (a longshore current, waves "
     "running shoreward) besides the camera's jitter, so only its changes faster than this "
     "time constant are taken for the camera's (a slow drift of the camera is then not "
     "removed)."},
    {"regions", "threshold", K_DBL, OFF(threshold), 0.5, 0, 1, "likelihood", NULL,
     "Rip regions are connected pixels with likelihood at least this. Flow in random "
     "directions scores about 1/3 (120 of 360 degrees), so useful thresholds lie above that."},
    {"regions", "min_aspect", K_DBL, OFF(min_aspect), 0.5, 0, 100, "", NULL,
     "mode current: a region must reach at least this far across the shore for each metre "
     "along it (the standard deviations of its pixels' positions, on the ground with a "
     "pose): a rip is a jet across the surf zone; a strip along the breaker line (the "
     "seaward edge of the breaking) is not. 0 = any shape."},
    {"regions", "need_core", K_INT, OFF(need_core), -1, -1, 1, "-1/0/1", NULL,
     "mode current: 1 = a region must hold a core, a cell whose evidence reaches twice "
     "fusion.evidence_z (the level at which a region with several cores is split): the "
     "threshold gives a region's extent, the core its existence (hysteresis); chosen from "
     "the clips without a rip on the absolute evidence (docs/evidence.md). 0 = every region "
     "above the threshold. -1 = auto: 1 with the absolute evidence, 0 with the evidence "
     "relative to the water along the shore (fusion.relative), on which the clips without a "
     "rip raise no region without it."},
    {"regions", "min_area_px", K_INT, OFF(min_area_px), 150, 1, 10000000, "px (working)", NULL,
     "Smallest region reported, in pixels of the working resolution."},
    {"regions", "min_area_m2", K_DBL, OFF(min_area_m2), 50, 0, 1e9, "m^2", NULL,
     "With a camera pose: smallest region reported, in square metres of ground (as well as "
     "min_area_px)."},
    {"regions", "max_regions", K_INT, OFF(max_regions), 32, 1, 1024, "", NULL,
     "At most this many regions are reported (largest first)."},
    {"output", "heatmap_alpha", K_DBL, OFF(heatmap_alpha), 0.6, 0, 1, "0..1", NULL,
     "Opacity of the colour map over the frame in heatmap.png at likelihood 1."},
    {"camera", "width", K_INT, OFF(cam_width), 0, 0, 16384, "px", NULL,
     "Frame width the intrinsics (fx, fy, cx, cy) refer to, and the frame size where no video "
     "gives one (ripwatch-lut). A video's own size wins: of the same aspect ratio, the "
     "intrinsics are scaled to it and the mismatch is reported; of another, it is refused."},
    {"camera", "height", K_INT, OFF(cam_height), 0, 0, 16384, "px", NULL,
     "Frame height, as width."},
    {"camera", "hfov_deg", K_DBL, OFF(hfov_deg), NAN, 1, 179, "degrees", NULL,
     "Horizontal field of view; gives fx = fy = (W/2)/tan(hfov/2) and the principal point at "
     "the image centre. Give either this or fx and fy."},
    {"camera", "fx", K_DBL, OFF(fx), NAN, 1, 1e6, "px", NULL, "Focal length in pixels (x)."},
    {"camera", "fy", K_DBL, OFF(fy), NAN, 1, 1e6, "px", NULL, "Focal length in pixels (y)."},
    {"camera", "cx", K_DBL, OFF(cx), NAN, -1e5, 1e5, "px", NULL,
     "Principal point x; unset = (W-1)/2. Pixel (0,0) is the centre of the top-left pixel."},
    {"camera", "cy", K_DBL, OFF(cy), NAN, -1e5, 1e5, "px", NULL,
     "Principal point y; unset = (H-1)/2."},
    {"camera", "k1", K_DBL, OFF(k1), 0, -10, 10, "", NULL,
     "Brown radial distortion (OpenCV's k1)."},
    {"camera", "k2", K_DBL, OFF(k2), 0, -10, 10, "", NULL, "Radial distortion k2."},
    {"camera", "p1", K_DBL, OFF(p1), 0, -1, 1, "", NULL, "Tangential distortion p1."},
    {"camera", "p2", K_DBL, OFF(p2), 0, -1, 1, "", NULL, "Tangential distortion p2."},
    {"camera", "k3", K_DBL, OFF(k3), 0, -10, 10, "", NULL, "Radial distortion k3."},
    {"pose", "lat_deg", K_DBL, OFF(lat_deg), NAN, -90, 90, "degrees", NULL,
     "Camera latitude (WGS84). With lon_deg, height_m, yaw_deg and pitch_deg it enables the "
     "ground plane; without a pose ripwatch works in the image plane."},
    {"pose", "lon_deg", K_DBL, OFF(lon_deg), NAN, -180, 180, "degrees", NULL, "Camera longitude."},
    {"pose", "height_m", K_DBL, OFF(height_m), NAN, 0.5, 20000, "m", NULL,
     "Camera height above the water surface."},
    {"pose", "yaw_deg", K_DBL, OFF(yaw_deg), NAN, -360, 360, "degrees", NULL,
     "Heading of the optical axis, clockwise from true north."},
    {"pose", "pitch_deg", K_DBL, OFF(pitch_deg), NAN, -90, 90, "degrees", NULL,
     "Optical axis above the horizon; -90 looks straight down."},
    {"pose", "roll_deg", K_DBL, OFF(roll_deg), 0, -180, 180, "degrees", NULL,
     "Rotation about the optical axis, clockwise seen from behind the camera."},
    {"pose", "takeoff_height_m", K_DBL, OFF(takeoff_height_m), 0, -1000, 10000, "m", NULL,
     "Flight logs: height of the take-off point above the water; added to a log's altitude "
     "relative to take-off."},
    {"pose", "water_level_m", K_DBL, OFF(water_level_m), NAN, -1000, 10000, "m", NULL,
     "Flight logs without a relative altitude: the water level in the log's altitude datum, "
     "subtracted from its absolute altitude."},
    {"pose", "height_sigma_m", K_DBL, OFF(height_sigma_m), 3, 0, 1000, "m", NULL,
     "Uncertainty of the height above the water (a barometric height is often off by "
     "several metres): a ground speed scales with it, so it widens the current's "
     "uncertainty in rips.json and the alerts."},
    {"pose", "pitch_sigma_deg", K_DBL, OFF(pitch_sigma_deg), 1, 0, 45, "degrees", NULL,
     "Uncertainty of the camera's pitch (a gimbal that reports its set-point rather than a "
     "measurement: 2 or more); widens the current's uncertainty through the ground scale."},
    {"pose", "yaw_sigma_deg", K_DBL, OFF(yaw_sigma_deg), 3, 0, 180, "degrees", NULL,
     "Uncertainty of the camera's heading: the uncertainty of a rip's reported heading."},
    {"ground", "max_range_m", K_DBL, OFF(max_range_m), 1000, 1, 100000, "m", NULL,
     "Ground farther than this from the camera's nadir is not used (near the horizon a pixel "
     "covers too much sea to measure)."},
    {"ground", "cell_m", K_DBL, OFF(cell_m), 0, 0, 100, "m", NULL,
     "Cell of the ground raster on which the shoreline and the distance transform are "
     "computed; 0 = the median ground sample distance (coarsened to fit max_cells)."},
    {"ground", "max_cells", K_INT, OFF(max_cells), 0, 0, 50000000, "cells", NULL,
     "Capacity of the ground raster; 0 = twice the working pixels."},
    {"ground", "lut_rows_per_frame", K_INT, OFF(lut_rows_per_frame), 16, 1, 100000, "rows", NULL,
     "When the pose changes (flight log), the new lookup table is built this many rows per "
     "frame into a second table, then swapped in."},
    {"modbus", "device", K_STR, OFF(mb_device), 0, 1, sizeof(((rw_config *)0)->mb_device) - 1, "",
     "",
     "The link to the base station for ripwatch run when its command line gives no --modbus: a "
     "serial device "
     "(Modbus RTU, e.g. /dev/ttyUSB0) or tcp:HOST:PORT (Modbus TCP). Unset: no link."},
    {"modbus", "baud", K_INT, OFF(mb_baud), 115200, 300, 4000000, "bit/s", NULL,
     "Modbus RTU serial speed (ripwatch --modbus DEVICE); docs/modbus.md has the register map."},
    {"modbus", "parity", K_ENUM, OFF(mb_parity), RW_PARITY_NONE, 0, 0, "", "none|even|odd",
     "Modbus RTU parity."},
    {"modbus", "data_bits", K_INT, OFF(mb_data_bits), 8, 7, 8, "bits", NULL,
     "Modbus RTU data bits (the standard says 8)."},
    {"modbus", "stop_bits", K_INT, OFF(mb_stop_bits), 1, 1, 2, "bits", NULL,
     "Modbus RTU stop bits (the standard: 1 with parity, 2 without; radios often use 1)."},
    {"modbus", "slave_id", K_INT, OFF(mb_slave_id), 1, 1, 247, "", NULL,
     "Modbus RTU slave address of ripwatch; requests for other addresses are ignored."},
    {"modbus", "rs485", K_INT, OFF(mb_rs485), 0, 0, 1, "0/1", NULL,
     "1 = put the serial port in RS-485 half-duplex mode (the driver toggles RTS)."},
    {"modbus", "heatmap_w", K_INT, OFF(mb_heat_w), 64, 1, 256, "cells", NULL,
     "Width of the likelihood grid served over Modbus (area average of the working-resolution "
     "likelihood; one byte a cell)."},
    {"modbus", "heatmap_h", K_INT, OFF(mb_heat_h), 36, 1, 256, "cells", NULL,
     "Height of that grid."},
    {"modbus", "retry_s", K_DBL, OFF(mb_retry_s), 1, 0.1, 60, "s", NULL,
     "A serial device that is missing, unplugged or fails is re-opened after this; detection "
     "goes on meanwhile."},
    {"mavlink", "link", K_STR, OFF(mav_link), 0, 1, sizeof(((rw_config *)0)->mav_link) - 1, "", "",
     "MAVLink to the autopilot for ripwatch run when its command line gives no --mavlink: "
     "serial:DEVICE:BAUD (e.g. serial:/dev/ttyAMA0:921600), udp:HOST:PORT (listen, e.g. "
     "udp:0.0.0.0:14540) or udpout:HOST:PORT. The camera pose then comes from the autopilot and "
     "the alerts go to the ground station as STATUSTEXT (docs/mavlink.md). Unset: no link."},
    {"mavlink", "sysid", K_INT, OFF(mav_sysid), 0, 0, 255, "", NULL,
     "The vehicle's MAVLink system id; ripwatch uses it as its own. 0 = the first autopilot "
     "heard."},
    {"mavlink", "compid", K_INT, OFF(mav_compid), 191, 1, 255, "", NULL,
     "ripwatch's component id (191 = MAV_COMP_ID_ONBOARD_COMPUTER)."},
    {"mavlink", "rate_hz", K_DBL, OFF(mav_rate_hz), 10, 1, 100, "Hz", NULL,
     "Rate asked of the autopilot (SET_MESSAGE_INTERVAL) for GLOBAL_POSITION_INT, ATTITUDE and "
     "the gimbal's attitude."},
    {"mavlink", "stale_s", K_DBL, OFF(mav_stale_s), 2, 0.1, 600, "s", NULL,
     "A pose older than this is stale: the lookup table keeps its position, status.json, the "
     "Modbus status and the link say so, and alerts carry no position until it is fresh."},
    {"mavlink", "frame_latency_s", K_DBL, OFF(mav_frame_latency_s), 0, 0, 10, "s", NULL,
     "Time from a frame's exposure to its arrival in ripwatch (camera, encoder, pipe): the "
     "pose is taken at the arrival time minus this."},
    {"mavlink", "gimbal", K_ENUM, OFF(mav_gimbal), 0, 0, 0, "", "auto|measured|setpoint|none",
     "The gimbal's attitude: auto = measured when it comes from a gimbal component (154, "
     "171-175), a set-point when the autopilot reports it for a gimbal without feedback; "
     "setpoint widens [pose] pitch_sigma_deg and yaw_sigma_deg to at least setpoint_sigma_deg; "
     "none = the camera is fixed to the vehicle ([pose] yaw_deg and pitch_deg its mount)."},
    {"mavlink", "setpoint_sigma_deg", K_DBL, OFF(mav_setpoint_sigma_deg), 3, 0, 45, "degrees", NULL,
     "The angle uncertainty of a gimbal that reports its set-point."},
    {"mavlink", "text_gap_s", K_DBL, OFF(mav_text_gap_s), 1, 0, 3600, "s", NULL,
     "Least time between two STATUSTEXT alerts (a queue of 16 holds the rest)."},
    {"mavlink", "repeat_s", K_DBL, OFF(mav_repeat_s), 60, 0, 86400, "s", NULL,
     "The same STATUSTEXT is not sent again within this."},
    {"mavlink", "wait_s", K_DBL, OFF(mav_wait_s), 0, 0, 86400, "s", NULL,
     "Without a [pose] in the configuration, ripwatch run waits for the autopilot's first "
     "pose before it starts; after this many seconds (0 = no limit) it starts in the image "
     "plane."},
    {"alerts", "max", K_INT, OFF(alert_max), 8, 1, 32, "alerts", NULL,
     "Alert slots in the register map; at most this many rips are reported (strongest kept)."},
    {"alerts", "update_frames", K_INT, OFF(alert_update_frames), 15, 1, 100000, "frames", NULL,
     "During a run with --modbus, the likelihood and the regions are recomputed every this many "
     "frames (working resolution) to track alerts."},
    {"alerts", "min_area_m2", K_DBL, OFF(alert_min_area_m2), 100, 0, 1000000, "m^2", NULL,
     "With a camera pose: regions smaller than this on the ground raise no alert (a rip neck is "
     "10-30 m wide and longer than wide; small blobs early in a run are noise)."},
    {"alerts", "persist_s", K_DBL, OFF(alert_persist_s), 3, 0, 600, "s", NULL,
     "A region must be seen in every update for this long before it becomes an alert."},
    {"alerts", "clear_s", K_DBL, OFF(alert_clear_s), 3, 0, 600, "s", NULL,
     "An alert is cleared only when its region has not been seen for this long (hysteresis: "
     "one missed update does not clear it)."},
    {"alerts", "match_m", K_DBL, OFF(alert_match_m), 25, 0.1, 10000, "m", NULL,
     "With a camera pose: a region whose centroid is within this of an alert's is the same rip."},
    {"alerts", "match_px", K_DBL, OFF(alert_match_px), 40, 0.1, 100000, "px (input)", NULL,
     "Without a camera pose: the same in input pixels."},
    {"live", "source", K_STR, OFF(live_source), 0, 1, sizeof(((rw_config *)0)->live_source) - 1, "",
     "v4l2:/dev/video0",
     "Frames for ripwatch run: v4l2:/dev/videoN (V4L2 capture), libcamera:N (camera N of "
     "libcamera, 0 = the first), file:PATH or PATH (a recording), - (a Y4M stream on standard "
     "input). The command line's --source wins."},
    {"live", "out_dir", K_STR, OFF(live_out_dir), 0, 1, sizeof(((rw_config *)0)->live_out_dir) - 1,
     "", "/var/lib/ripwatch",
     "Directory of the snapshots (likelihood.pgm, heatmap.png, rips.json, rips.geojson), each "
     "replaced atomically. The command line's --out wins."},
    {"live", "snapshot_s", K_DBL, OFF(live_snapshot_s), 10, 0.2, 86400, "s", NULL,
     "Seconds between snapshots; one more is written when ripwatch run stops."},
    {"live", "reconnect_max_s", K_DBL, OFF(live_reconnect_max_s), 30, 0.1, 3600, "s", NULL,
     "A camera that fails (unplugged, I/O error, no frame within v4l2.timeout_s) is reopened "
     "after 0.5 s, then doubling up to this; the likelihood window is kept meanwhile."},
    {"live", "log_repeat_s", K_DBL, OFF(live_log_repeat_s), 60, 1, 86400, "s", NULL,
     "A fault that repeats is logged once, then at most once per this many seconds with the "
     "count of repeats."},
    {"v4l2", "width", K_INT, OFF(cap_width), 0, 0, 16384, "px", NULL,
     "Capture width asked of the camera (V4L2 and libcamera); 0 keeps the driver's current "
     "size. The driver may pick the nearest size it has: the log says what was granted."},
    {"v4l2", "height", K_INT, OFF(cap_height), 0, 0, 16384, "px", NULL,
     "Capture height, as width."},
    {"v4l2", "fps", K_DBL, OFF(cap_fps), 0, 0, 1000, "frames/s", NULL,
     "Capture frame rate asked of the camera; 0 keeps the driver's."},
    {"v4l2", "format", K_ENUM, OFF(cap_format), 0, 0, 0, "", "auto|yuyv|nv12|grey|mjpeg",
     "Pixel format: auto takes the first the device offers of NV12, YUYV, GREY; mjpeg is "
     "refused with a message (not decoded yet)."},
    {"v4l2", "buffers", K_INT, OFF(cap_buffers), 4, 2, 32, "buffers", NULL,
     "Memory-mapped capture buffers asked for (at least 3 are advised; fewer than 2 granted is "
     "an error)."},
    {"v4l2", "timeout_s", K_DBL, OFF(cap_timeout_s), 2, 0.05, 600, "s", NULL,
     "No frame for this long is a stalled device: it is reported and reopened."},
    {"run", "threads", K_INT, OFF(threads), 0, 0, RW_MAX_BANDS, "", NULL,
     "Threads of the frame loop (ripwatch replay and run): its row-independent stages (frame "
     "conversion and masks, the texture frame, the Horn-Schunck coefficient rows and "
     "iterations, the flow's confidence, the cell sums, the timex gap score) run as row bands "
     "on a pool of this many threads, started once (a reload of ripwatch run keeps them); 0 = "
     "the processors online. Every output is the same, bit for bit, for any count "
     "(docs/architecture.md, \"Threads\"), so rips.json does not list it."},
    {"run", "calibrate", K_INT, OFF(calibrate), 1, 0, 1, "0/1", NULL,
     "ripwatch run: unless input.max_side is set (in the file or with --set), time the first "
     "10 frames through the pipeline, on the threads of [run] threads, at the working sizes "
     "calibrate_max_side (480) and those of 960, 720, 480, 360, 240 below it (never above the "
     "input's own), largest first, and keep the largest whose time per frame (the mean push "
     "of the last 6, with the flow between neighbouring frames, plus one region update over "
     "alerts.update_frames) is at most calibrate_load "
     "of the frame interval (the smallest when none is); one log line gives each time and the "
     "choice, status.json and rips.json's \"working\" record them. 0 = input.max_side as it "
     "is, as with --lut (a saved table is for one working size). Replay is never calibrated "
     "(its outputs do not depend on the machine)."},
    {"run", "calibrate_max_side", K_INT, OFF(calibrate_max_side), 480, 16, 4096, "px", NULL,
     "calibrate = 1: the largest working size tried (input.max_side). 480: the size the "
     "detection is evaluated at; at 960 the independent renderer's scenes find fewer rips and "
     "raise alerts off them (docs/detection.md, \"The working size\"), so a faster board only "
     "tries more with this raised (720, 960)."},
    {"run", "calibrate_fps", K_DBL, OFF(calibrate_fps), 0, 0, 1000, "frames/s", NULL,
     "calibrate = 1: the frame rate to keep up with; 0 = the input's (input.fps, the source's "
     "own, or input.fps_default)."},
    {"run", "calibrate_load", K_DBL, OFF(calibrate_load), 0.7, 0.05, 1, "0..1", NULL,
     "calibrate = 1: the share of the frame interval a frame may take; the rest is headroom "
     "for the frame that carries the region update, the shoreline update's steps, a "
     "lookup-table step and the snapshots."},
};

_Static_assert(sizeof keys / sizeof keys[0] <= RW_CONFIG_KEYS_MAX,
               "rw_config.explicit_keys has a bit per key: raise RW_CONFIG_KEYS_MAX");

#define NKEYS (sizeof keys / sizeof keys[0])

void rw_config_defaults(rw_config *c)
{
    memset(c, 0, sizeof *c);
    for (size_t i = 0; i < NKEYS; i++) {
        const rw_key *k = &keys[i];
        char *p = (char *)c + k->off;
        if (k->type == K_DBL)
            *(double *)p = k->def;
        else if (k->type == K_STR)
            snprintf(p, (size_t)k->max + 1, "%s", k->names);
        else
            *(int *)p = (int)k->def;
    }
}

static const rw_key *find_key(const char *section, const char *key, int *section_known)
{
    *section_known = 0;
    for (size_t i = 0; i < NKEYS; i++) {
        if (strcmp(keys[i].section, section) == 0) {
            *section_known = 1;
            if (strcmp(keys[i].key, key) == 0)
                return &keys[i];
        }
    }
    return NULL;
}

/* Index of name in "a|b|c", or -1. */
static int enum_index(const char *names, const char *v)
{
    int idx = 0;
    size_t vl = strlen(v);
    const char *p = names;
    while (*p) {
        const char *bar = strchr(p, '|');
        size_t n = bar ? (size_t)(bar - p) : strlen(p);
        if (n == vl && strncmp(p, v, n) == 0)
            return idx;
        idx++;
        if (!bar)
            break;
        p = bar + 1;
    }
    return -1;
}

static void enum_name(const char *names, int idx, char *out, size_t len)
{
    const char *p = names;
    for (int i = 0; i < idx && p; i++) {
        p = strchr(p, '|');
        if (p)
            p++;
    }
    if (!p) {
        snprintf(out, len, "?");
        return;
    }
    const char *bar = strchr(p, '|');
    size_t n = bar ? (size_t)(bar - p) : strlen(p);
    snprintf(out, len, "%.*s", (int)n, p);
}

static void range_text(const rw_key *k, char *out, size_t len)
{
    if (k->type == K_ENUM) {
        snprintf(out, len, "one of %s", k->names);
        for (char *q = out; *q; q++)
            if (*q == '|')
                *q = ',';
    } else if (k->type == K_STR) {
        snprintf(out, len, "text of %.0f to %.0f bytes", k->min, k->max);
    } else if (k->type == K_INT) {
        snprintf(out, len, "an integer from %.0f to %.0f", k->min, k->max);
    } else {
        snprintf(out, len, "a number from %g to %g", k->min, k->max);
    }
}

static int set_value(rw_config *c, const rw_key *k, const char *value, char *err, size_t errlen);

int rw_config_set(rw_config *c, const char *section, const char *key, const char *value, char *err,
                  size_t errlen)
{
    int sk;
    const rw_key *k = find_key(section, key, &sk);
    if (!k) {
        if (!sk)
            rw_errf(err, errlen, "unknown section [%s]", section);
        else
            rw_errf(err, errlen, "unknown key '%s' in [%s]", key, section);
        return RW_EKEY;
    }
    int rc = set_value(c, k, value, err, errlen);
    if (rc == RW_OK) {
        size_t i = (size_t)(k - keys);
        c->explicit_keys[i / 8] |= (unsigned char)(1u << (i % 8));
    }
    return rc;
}

int rw_config_explicit(const rw_config *c, const char *section, const char *key)
{
    int sk;
    const rw_key *k = find_key(section, key, &sk);
    if (!k)
        return 0;
    size_t i = (size_t)(k - keys);
    return (c->explicit_keys[i / 8] >> (i % 8)) & 1;
}

static int set_value(rw_config *c, const rw_key *k, const char *value, char *err, size_t errlen)
{
    const char *section = k->section, *key = k->key;
    char *p = (char *)c + k->off;
    char range[128];
    range_text(k, range, sizeof range);
    if (k->type == K_ENUM) {
        int idx = enum_index(k->names, value);
        if (idx < 0) {
            rw_errf(err, errlen, "[%s] %s must be %s, got '%s'", section, key, range, value);
            return RW_ERANGE;
        }
        *(int *)p = idx;
        return RW_OK;
    }
    if (k->type == K_STR) {
        size_t n = strlen(value);
        if (n < (size_t)k->min || n > (size_t)k->max) {
            rw_errf(err, errlen, "[%s] %s must be %s, got %zu", section, key, range, n);
            return RW_ERANGE;
        }
        memcpy(p, value, n + 1);
        return RW_OK;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(value, &end);
    int bad = (end == value || *end != '\0' || errno == ERANGE || !isfinite(v));
    if (!bad && k->type == K_INT && v != floor(v))
        bad = 1;
    if (bad || v < k->min || v > k->max) {
        rw_errf(err, errlen, "[%s] %s must be %s, got '%s'", section, key, range, value);
        return RW_ERANGE;
    }
    if (k->type == K_DBL)
        *(double *)p = v;
    else
        *(int *)p = (int)v;
    return RW_OK;
}

static char *trim(char *s)
{
    while (*s && isspace((unsigned char)*s))
        s++;
    size_t n = strlen(s);
    while (n > 0 && isspace((unsigned char)s[n - 1]))
        s[--n] = '\0';
    return s;
}

int rw_config_parse(rw_config *c, const char *text, size_t len, const char *name, char *err,
                    size_t errlen)
{
    char section[64] = "";
    char line[1024];
    size_t pos = 0;
    int lineno = 0;
    while (pos < len) {
        size_t start = pos;
        while (pos < len && text[pos] != '\n')
            pos++;
        size_t n = pos - start;
        if (pos < len)
            pos++; /* the newline */
        lineno++;
        if (n >= sizeof line) {
            rw_errf(err, errlen, "%s:%d: line longer than %zu characters", name, lineno,
                    sizeof line - 1);
            return RW_ESYNTAX;
        }
        memcpy(line, text + start, n);
        line[n] = '\0';
        if (memchr(line, '\0', n)) {
            rw_errf(err, errlen, "%s:%d: NUL byte in text", name, lineno);
            return RW_ESYNTAX;
        }
        /* Comments: '#' or ';' at the line start or after white space. */
        for (size_t i = 0; i < n; i++) {
            if ((line[i] == '#' || line[i] == ';') &&
                (i == 0 || isspace((unsigned char)line[i - 1]))) {
                line[i] = '\0';
                break;
            }
        }
        char *s = trim(line);
        if (*s == '\0')
            continue;
        if (*s == '[') {
            char *close = strchr(s, ']');
            if (!close || *trim(close + 1) != '\0') {
                rw_errf(err, errlen, "%s:%d: malformed section header '%s'", name, lineno, s);
                return RW_ESYNTAX;
            }
            *close = '\0';
            char *sec = trim(s + 1);
            int known = 0;
            for (size_t i = 0; i < NKEYS; i++)
                if (strcmp(keys[i].section, sec) == 0)
                    known = 1;
            if (!known || strlen(sec) >= sizeof section) {
                rw_errf(err, errlen, "%s:%d: unknown section [%s]", name, lineno, sec);
                return RW_EKEY;
            }
            strcpy(section, sec);
            continue;
        }
        char *eq = strchr(s, '=');
        if (!eq) {
            rw_errf(err, errlen, "%s:%d: expected 'key = value', got '%s'", name, lineno, s);
            return RW_ESYNTAX;
        }
        *eq = '\0';
        char *key = trim(s), *val = trim(eq + 1);
        if (!section[0]) {
            rw_errf(err, errlen, "%s:%d: key '%s' before any [section]", name, lineno, key);
            return RW_ESYNTAX;
        }
        if (*val == '\0') {
            rw_errf(err, errlen, "%s:%d: [%s] %s has no value", name, lineno, section, key);
            return RW_ESYNTAX;
        }
        char msg[256];
        int rc = rw_config_set(c, section, key, val, msg, sizeof msg);
        if (rc != RW_OK) {
            rw_errf(err, errlen, "%s:%d: %s", name, lineno, msg);
            return rc;
        }
    }
    /* cross-key checks: no one line is to blame, the file is named */
    char msg[256];
    if (rw_config_validate(c, msg, sizeof msg) != RW_OK) {
        rw_errf(err, errlen, "%s: %s", name, msg);
        return RW_ERANGE;
    }
    return RW_OK;
}

int rw_config_set_arg(rw_config *c, const char *arg, char *err, size_t errlen)
{
    char buf[256];
    if (strlen(arg) >= sizeof buf) {
        rw_errf(err, errlen, "option too long: '%.40s...'", arg);
        return RW_EINVAL;
    }
    strcpy(buf, arg);
    char *dot = strchr(buf, '.'), *eq = strchr(buf, '=');
    if (!dot || !eq || dot > eq) {
        rw_errf(err, errlen, "expected section.key=value, got '%s'", arg);
        return RW_ESYNTAX;
    }
    *dot = '\0';
    *eq = '\0';
    return rw_config_set(c, trim(buf), trim(dot + 1), trim(eq + 1), err, errlen);
}

int rw_config_has_pose(const rw_config *c)
{
    return !isnan(c->lat_deg) && !isnan(c->lon_deg) && !isnan(c->height_m) && !isnan(c->yaw_deg) &&
           !isnan(c->pitch_deg);
}

int rw_config_camera(const rw_config *c, int width, int height, rw_intrinsics *in, rw_pose *ps,
                     char *err, size_t errlen)
{
    /* The frame's own size wins. Intrinsics given for another size of the
     * same aspect ratio are scaled to it (the caller reports the mismatch);
     * another aspect ratio cannot be the same camera mode. */
    double scale = 1;
    if (c->cam_width && (c->cam_width != width || (c->cam_height && c->cam_height != height))) {
        int ch = c->cam_height ? c->cam_height : height;
        if ((long)c->cam_width * height != (long)ch * width) {
            rw_errf(err, errlen, "[camera] width/height %dx%d do not match the frame size %dx%d",
                    c->cam_width, ch, width, height);
            return RW_ESIZE;
        }
        scale = (double)width / c->cam_width;
    }
    if (!isnan(c->fx) || !isnan(c->fy)) {
        if (isnan(c->fx) || isnan(c->fy)) {
            rw_errf(err, errlen, "[camera] needs both fx and fy");
            return RW_EKEY;
        }
        in->width = width;
        in->height = height;
        in->fx = c->fx * scale;
        in->fy = c->fy * scale;
        /* pixel centres: u' + 0.5 = (u + 0.5) scale */
        in->cx = isnan(c->cx) ? (width - 1) / 2.0 : (c->cx + 0.5) * scale - 0.5;
        in->cy = isnan(c->cy) ? (height - 1) / 2.0 : (c->cy + 0.5) * scale - 0.5;
        in->k1 = c->k1;
        in->k2 = c->k2;
        in->p1 = c->p1;
        in->p2 = c->p2;
        in->k3 = c->k3;
    } else if (!isnan(c->hfov_deg)) {
        rw_intrinsics_from_hfov(in, width, height, c->hfov_deg);
        in->k1 = c->k1;
        in->k2 = c->k2;
        in->p1 = c->p1;
        in->p2 = c->p2;
        in->k3 = c->k3;
    } else {
        rw_errf(err, errlen, "[camera] needs hfov_deg, or fx and fy");
        return RW_EKEY;
    }
    if (!rw_config_has_pose(c)) {
        rw_errf(err, errlen, "[pose] needs lat_deg, lon_deg, height_m, yaw_deg and pitch_deg");
        return RW_EKEY;
    }
    ps->lat_deg = c->lat_deg;
    ps->lon_deg = c->lon_deg;
    ps->height_m = c->height_m;
    ps->yaw_deg = c->yaw_deg;
    ps->pitch_deg = c->pitch_deg;
    ps->roll_deg = c->roll_deg;
    return RW_OK;
}

int rw_config_validate(const rw_config *c, char *err, size_t errlen)
{
    if (c->canny_low > c->canny_high) {
        rw_errf(err, errlen, "[shore] canny_low (%d) must not exceed canny_high (%d)", c->canny_low,
                c->canny_high);
        return RW_ERANGE;
    }
    if ((c->flow_method == RW_FLOW_HOR_HS || c->flow_method == RW_FLOW_HOR_LK) && !(c->beta > 0)) {
        rw_errf(err, errlen, "[flow] method %s needs beta > 0",
                c->flow_method == RW_FLOW_HOR_HS ? "hor-hs" : "hor-lk");
        return RW_ERANGE;
    }
    if (c->fps != 0 && c->fps < 0.1) {
        rw_errf(err, errlen, "[input] fps %g: 0 takes the input's own rate, else 0.1 .. 1000",
                c->fps);
        return RW_ERANGE;
    }
    if (c->omega != 0 && c->omega < 1) {
        rw_errf(err, errlen, "[flow] omega %g: 0 for Jacobi, or 1 .. 1.99 for SOR", c->omega);
        return RW_ERANGE;
    }
    if (c->flow_gain != -1 && c->flow_gain < 0.5) {
        rw_errf(err, errlen, "[fusion] flow_gain %g: -1 for auto, or 0.5 .. 2", c->flow_gain);
        return RW_ERANGE;
    }
    if (c->alpha * c->alpha + 1.25 * c->beta * c->beta > 500.0 * 500.0) {
        rw_errf(err, errlen,
                "[flow] alpha^2 + 1.25 beta^2 must not exceed 500^2 (alpha %g, beta %g)", c->alpha,
                c->beta);
        return RW_ERANGE;
    }
    return RW_OK;
}

/* Append to a bounded buffer, counting what would have been written. */
typedef struct {
    char *buf;
    size_t len, n;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    size_t room = b->n < b->len ? b->len - b->n : 0;
    int w = vsnprintf(room ? b->buf + b->n : NULL, room, fmt, ap);
    va_end(ap);
    if (w > 0)
        b->n += (size_t)w;
}

static void default_text(const rw_key *k, char *out, size_t len)
{
    if (k->type == K_DBL && isnan(k->def))
        snprintf(out, len, "unset");
    else if (k->type == K_ENUM)
        enum_name(k->names, (int)k->def, out, len);
    else if (k->type == K_STR && !k->names[0])
        snprintf(out, len, "unset");
    else if (k->type == K_STR)
        snprintf(out, len, "`%s`", k->names);
    else
        snprintf(out, len, "%g", k->def);
}

size_t rw_config_markdown(char *buf, size_t len)
{
    sbuf b = {buf, len, 0};
    sb_printf(&b, "# Configuration reference\n\n");
    sb_printf(&b, "Generated from the key table in `src/rw_config.c` by `ripwatch config "
                  "--markdown`; `make test` checks that this file matches it.\n\n");
    sb_printf(&b, "The file is INI-style: `[section]` headers, `key = value` lines, comments "
                  "from `#` or `;` (at the line start or after white space). An unknown section "
                  "or key, a value that is not of the key's type or is out of its range is "
                  "refused with `file:line: message`. On the command line, `--set "
                  "section.key=value` overrides the file (any number of times).\n");
    const char *cur = "";
    for (size_t i = 0; i < NKEYS; i++) {
        const rw_key *k = &keys[i];
        if (strcmp(cur, k->section) != 0) {
            cur = k->section;
            sb_printf(&b,
                      "\n## [%s]\n\n| key | unit | default | range | meaning |\n"
                      "| --- | --- | --- | --- | --- |\n",
                      cur);
        }
        char def[64], range[128];
        default_text(k, def, sizeof def);
        range_text(k, range, sizeof range);
        sb_printf(&b, "| `%s` | %s | %s | %s | %s |\n", k->key, k->unit[0] ? k->unit : "-", def,
                  range, k->doc);
    }
    if (len)
        buf[b.n < len ? b.n : len - 1] = '\0';
    return b.n;
}

size_t rw_config_json(const rw_config *c, char *buf, size_t len)
{
    sbuf b = {buf, len, 0};
    sb_printf(&b, "{");
    const char *cur = "";
    int first_sec = 1, first_key = 1;
    for (size_t i = 0; i < NKEYS; i++) {
        const rw_key *k = &keys[i];
        const char *p = (const char *)c + k->off;
        if (strcmp(k->section, "run") == 0)
            continue; /* how it ran, not what it computed */
        if (strcmp(cur, k->section) != 0) {
            if (!first_sec)
                sb_printf(&b, "}");
            sb_printf(&b, "%s\"%s\":{", first_sec ? "" : ",", k->section);
            cur = k->section;
            first_sec = 0;
            first_key = 1;
        }
        sb_printf(&b, "%s\"%s\":", first_key ? "" : ",", k->key);
        first_key = 0;
        if (k->type == K_DBL && isnan(*(const double *)p)) {
            sb_printf(&b, "null");
        } else if (k->type == K_DBL) {
            sb_printf(&b, "%.10g", *(const double *)p);
        } else if (k->type == K_INT) {
            sb_printf(&b, "%d", *(const int *)p);
        } else if (k->type == K_STR) {
            sb_printf(&b, "\"");
            for (const unsigned char *q = (const unsigned char *)p; *q; q++) {
                if (*q == '"' || *q == '\\')
                    sb_printf(&b, "\\%c", *q);
                else if (*q < 0x20)
                    sb_printf(&b, "\\u%04x", *q);
                else
                    sb_printf(&b, "%c", *q);
            }
            sb_printf(&b, "\"");
        } else {
            char nm[32];
            enum_name(k->names, *(const int *)p, nm, sizeof nm);
            sb_printf(&b, "\"%s\"", nm);
        }
    }
    sb_printf(&b, "%s}", first_sec ? "" : "}");
    if (len)
        buf[b.n < len ? b.n : len - 1] = '\0';
    return b.n;
}

int rw_config_texture_px(const rw_config *c, int relative)
{
    if (c->texture_px >= 0)
        return c->texture_px;
    return c->fusion_mode == RW_FUSION_CURRENT && relative ? 4 : 2;
}

double rw_config_flow_gain(const rw_config *c, int texture_px)
{
    if (c->flow_gain > 0)
        return c->flow_gain;
    return texture_px > 2 ? 1.06 : 1.10;
}

int rw_config_auto_step(const rw_config *c, double gsd_m, double fps)
{
    if (c->fusion_mode == RW_FUSION_CURRENT) {
        /* mode current: its own time base, in seconds */
        double k = fps > 0 ? floor(c->current_step_s * fps + 0.5) : 2;
        return k < 1 ? 1 : (k > 60 ? 60 : (int)k);
    }
    if (c->step > 0)
        return c->step;
    if (!(gsd_m > 0) || !(fps > 0))
        return 2;
    double per_frame = c->step_speed_ms / gsd_m / fps; /* px per frame */
    double k = ceil(c->step_target_px / per_frame - 1e-9);
    if (k < 1)
        k = 1;
    if (k > c->step_max)
        k = c->step_max;
    return (int)k;
}

double rw_config_auto_memory(const rw_config *c, double gsd_m, double fps)
{
    if (c->flow_memory_s >= 0)
        return c->flow_memory_s;
    if (!(gsd_m > 0) || !(fps > 0))
        return 0;
    double per_frame = c->step_speed_ms / gsd_m / fps; /* px per frame */
    if (per_frame >= c->speed_min)
        return 0;
    double t = gsd_m / c->step_speed_ms; /* seconds to cross one pixel */
    return t > 2 ? 2 : t;
}
