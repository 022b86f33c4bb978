/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tracking.h - how a closed-loop run followed its setpoints, from its
 * run.csv: per joint, the step measures against the final setpoint
 * (overshoot, 2 % settling time, final error) and the tracking error of
 * the hub angle and of the tip estimate (setpoint - tip, the tip being
 * the hub angle plus the observer's tip deflection over the link's
 * length); where the sim recorded its true angles, the step measures of
 * the true hub angle and the bending left after settling.  Shared by
 * `flexrig report` and the tests.
 */
#ifndef FLEXRIG_TRACKING_H
#define FLEXRIG_TRACKING_H

#include <stdbool.h>

#include <jansson.h>

#include "hal/runcsv.h"

struct tracking_joint {
	bool moved;		/* the setpoint changed: the step measures below apply */
	double start_rad;	/* hub angle at the first sample */
	double target_rad;	/* the last setpoint */
	double move_t_s;	/* when the setpoint first left its start value */
	double overshoot_pct;	/* peak beyond target, % of |target - start|; 0 if none */
	double settling_time_s; /* from move_t_s to the last exit from +/-2 % of |target - start| */
	bool settled;		/* the last sample is inside that band */
	double final_error_rad; /* target - hub angle, last sample */
	double hub_rms_rad, hub_max_rad; /* setpoint - hub angle, whole record */
	double tip_rms_rad, tip_max_rad; /* setpoint - tip estimate, whole record */
	double peak_cmd_V;		 /* largest |command| */
	/* on a rig that records its true angles (the sim): the step measures of the true hub,
	 * its final error the mean over the last 10 % of the record */
	bool truth;
	double true_overshoot_pct, true_settling_time_s, true_final_error_rad;
	bool true_settled;
	/* tip - hub angle once settled (the truth's, else the Kalman estimate's); NaN if neither */
	double residual_bend_rms_rad;
};

struct tracking {
	bool ok; /* the setpoint and tip columns were there */
	struct tracking_joint j[2];
};

/*
 * tracking_compute - the measures above from @csv.  Context: init.
 * Return: 0, or -EINVAL (no setpoint, hub or tip columns, or < 2 rows).
 */
int tracking_compute(const struct runcsv *csv, struct tracking *t);

/*
 * tracking_json - {"joints": [{...}, {...}], "band": 0.02}.  Context: init.
 * Return: a new reference, or NULL (out of memory).
 */
json_t *tracking_json(const struct tracking *t);

#endif
