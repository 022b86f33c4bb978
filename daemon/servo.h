/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * servo.h - the closed loop's per-joint controller: PID on the hub angle
 * (or the tip estimate), derivative on the filtered rate of the hub,
 * output limits with anti-windup, and optional gauge-deflection feedback.
 * Built at init from the frozen config; stepped in the tick with no
 * allocation, no I/O and no branches that depend on anything but numbers.
 * docs/control-loop.md gives the law and the tuning of the paper preset.
 */
#ifndef FLEXRIG_SERVO_H
#define FLEXRIG_SERVO_H

#include <stdbool.h>

#include "config/cfg.h"

struct servo {
	/* from the config */
	double kp, ki, kd, ks; /* V/rad, V/(rad s), V s/rad, V/m */
	double alpha;          /* rate filter: dt / (tau + dt) */
	double lo_V, hi_V;     /* output limits */
	double dt_s;
	/* state */
	bool primed;           /* a previous feedback sample exists */
	double prev_hub;       /* rad */
	double rate;           /* filtered hub rate, rad/s */
	double integ_V;        /* ki * integral of the error, V */
};

/*
 * servo_init - a controller for joint @j of @c at loop period @dt_s.  The
 * output limits are the tightest of control.joints[j].limit_V, the DAC
 * range and safety.dac_limit_V, so a limited output never trips the
 * supervisor.  Context: init.
 */
void servo_init(struct servo *s, const struct cfg *c, int j, double dt_s);

/* servo_reset - forget the history (start of an experiment).  Context: RT. */
void servo_reset(struct servo *s);

/*
 * servo_step - the command for this tick:
 *   u = kp e + ki sum(e dt) + kd (setpoint rate - rate) + ks defl,
 * e = setpoint - @fb_rad (the hub angle, or the tip estimate), where rate
 * is the hub angle's (@hub_rad) steps through the first-order filter --
 * the damping stays collocated whatever the feedback -- and the setpoint's rate is the profile's own
 * (profile_rate: 0 for a step, so a step gives no derivative kick),
 * clipped to the limits.
 * The integral is only taken while that does not
 * push a clipped output further into its limit (conditional integration)
 * and is itself kept within the limits, so a long saturation leaves no
 * stored error behind.  Context: RT.
 */
double servo_step(struct servo *s, double setpoint_rad, double setpoint_rate_rad_s, double fb_rad,
		  double hub_rad, double defl_m);

#endif
