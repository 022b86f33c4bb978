/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * profile.h - per-joint command profiles: bang-bang, piecewise segments
 * from the YAML, or a user CSV of (time, volts).  Built at init from the
 * frozen config; evaluated in the tick with no allocation and no I/O.
 */
#ifndef FLEXRIG_PROFILE_H
#define FLEXRIG_PROFILE_H

#include <stddef.h>
#include <stdint.h>

#include "config/cfg.h"
#include "model/shaper.h"

#define PROFILE_CSV_MAX	 1000000 /* rows of a CSV profile, at most */
#define PROFILE_LINE_MAX 4096    /* bytes of one of its lines, newline included, at most */

struct profile {
	enum cfg_profile_kind kind;
	enum cfg_interp interp;
	double amplitude_V, start_s, switch_s, stop_s; /* bang-bang */
	int n;                                          /* points (segments, csv) */
	double *t_s, *volts;                            /* n points, ascending t */
	int cursor;                                     /* last segment used: O(1) per tick */
	/* setpoints (closed loop), rad: from origin at start_s to target */
	double target, move_s, accel_fraction;
	double origin; /* where the hub was at tick 0; 0 open loop */
	/* profile.shaper: u(t) = sum A_i raw(t - t_i); n = 0 unshaped */
	struct shaper shaper;                           /* on multiples of the period */
	long long shaper_ticks[SHAPER_MAX];             /* t_i in periods */
	int shaper_cursor[SHAPER_MAX];                  /* each delayed copy's cursor */
	int64_t period_ns;                              /* the loop's */
};

/*
 * profile_init - build joint @joint's profile from @c.  A CSV profile is
 * read here, whole, and profile.shaper designed (from the model: both
 * joints get the same shaper); every bad row is an error "FILE:LINE: message"
 * (non-numeric, NaN/inf, not two columns, times not strictly increasing,
 * fewer than two rows, more than PROFILE_CSV_MAX, a line longer than
 * PROFILE_LINE_MAX, volts outside the DAC range of the config); a path
 * that is not a regular file is refused without blocking (openfile_fd).
 * Context: init.  Return: 0, or -EINVAL / -errno with @err set.
 */
int profile_init(struct profile *p, const struct cfg *c, int joint, char *err, size_t errlen);

/*
 * profile_init_fd - profile_init, a CSV profile read from @csv_fd (a
 * descriptor its client opened and passed; -1: open its path) instead of
 * its path, which then only names it in messages.  Context: init.
 */
int profile_init_fd(struct profile *p, const struct cfg *c, int joint, int csv_fd, char *err,
		    size_t errlen);

/*
 * profile_volts - the command at experiment time @t_s: volts open loop, the
 * hub-angle setpoint in rad with control.type pid.  Before the first
 * point and after the last, the profile holds its end values; bang-bang
 * is 0 outside [start, stop).  Shaped, it is the sum of the shaper's
 * weights times the profile delayed by each impulse's time: a move ends
 * later by the shaper's duration.  Context: RT.
 */
double profile_volts(struct profile *p, double t_s);

/*
 * profile_set_origin - where a setpoint move starts, and what `zero`
 * holds: the hub angle read at the experiment's first tick (closed loop).
 * Context: RT.
 */
void profile_set_origin(struct profile *p, double origin);

/*
 * profile_rate - the setpoint's rate at @t_s, rad/s, for the derivative
 * term: by a central difference of profile_volts over +/-0.1 ms for the
 * smooth moves (trapezoid, min-jerk); 0 for every other kind, a step
 * included.  Context: RT.
 */
double profile_rate(struct profile *p, double t_s);

/* profile_free - release what init allocated; safe on a zeroed struct.  Context: init. */
void profile_free(struct profile *p);

#endif
