/* rw_alertfeed.h - rip alerts during a run, with or without a link.
 *
 * Every [alerts] update_frames frames: the regions of the likelihood so far
 * (rw_pipeline_update_regions), on the ground when there is a pose
 * (rw_georegions_stats: no outline, nothing allocated), become the
 * observations of the tracker (rw_alerts: persistence, hysteresis, stable
 * ids). Each alert that is raised gets a record in a history: when it was
 * first seen (as a candidate), raised and cleared, its values when raised
 * and those of its strongest observation since. replay writes the history
 * into rips.json; the Modbus feed publishes the tracker's list.
 * Memory: everything at start (rw_alertfeed_start); nothing in the loop.
 */
#ifndef RW_ALERTFEED_H
#define RW_ALERTFEED_H

#include <stddef.h>

#include "rw_alerts.h"
#include "rw_pipeline.h"

#define RW_ALERT_HISTORY 256 /* records kept; later alerts are counted only */

typedef struct {
    uint16_t id;
    double first_seen_s; /* stream time the region was first seen */
    double raised_s;     /* ... raised as an alert */
    double cleared_s;    /* ... cleared; NAN while it is active */
    double last_seen_s;
    rw_alert_obs at_raise; /* the observation that raised it */
    rw_alert_obs best;     /* its observation of highest evidence (share: likelihood) */
} rw_alert_record;

typedef struct rw_alertfeed rw_alertfeed;

/* For the pipeline of the run (its configuration: update interval,
 * persistence, clear time, matching distance, alert area). RW_ENOMEM. */
int rw_alertfeed_start(rw_alertfeed **out, const rw_pipeline *p);
/* After a frame was pushed: an update every update_frames frames. Returns 1
 * when it updated (p->regions and p->lik are then current), else 0. */
int rw_alertfeed_after_frame(rw_alertfeed *f, rw_pipeline *p);
/* An update now (the end of a run). */
void rw_alertfeed_update(rw_alertfeed *f, rw_pipeline *p);
/* known 0: the pose's position is held, not measured (a gap in the flight
 * log's fix, a stale link): from the next update the observations are
 * still matched on the ground but are marked stale, and the alerts publish
 * no latitude/longitude until it is known again. */
void rw_alertfeed_set_position_known(rw_alertfeed *f, int known);
/* The configuration's alert parameters changed (a Modbus settings write). */
void rw_alertfeed_set_params(rw_alertfeed *f, const rw_pipeline *p);
const rw_alerts *rw_alertfeed_alerts(const rw_alertfeed *f);
/* Updates done so far (changes when the tracker's state may have). */
long rw_alertfeed_updates(const rw_alertfeed *f);
/* The history, oldest first; *dropped gets how many raised alerts did not
 * fit (RW_ALERT_HISTORY). */
int rw_alertfeed_history(const rw_alertfeed *f, const rw_alert_record **out, long *dropped);
void rw_alertfeed_stop(rw_alertfeed *f);

#endif
