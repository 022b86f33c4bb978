/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqr.h - full-state feedback in the tick: the LQR designed at init on
 * the Kalman filter's model (model/lqgdesign.c), applied to the filter's
 * estimate, with a reference that carries the setpoint's planned motion:
 * the quasi-static bending its acceleration causes and the rigid torque
 * it needs.  Output limits as the PID's.  No allocation, no I/O
 * (docs/closed-loop.md, "LQR").
 */
#ifndef FLEXRIG_LQR_H
#define FLEXRIG_LQR_H

#include "config/cfg.h"
#include "model/lqgdesign.h"

struct lqr {
	struct lqg_ctl g;              /* the design (init) */
	double lo_V[2], hi_V[2];       /* output limits */
	double t_s, band_rad;	       /* the period; the integrals' error clip */
	/* state (RT) */
	double z[2];		       /* the tracked angles' error integrals (integral action) */
	double uff_prev_V[2];          /* the feed-forward of the last tick */
	double xref[MODEL_X_MAX];      /* this tick's reference state */
	double uff_V[2];               /* and feed-forward */
};

/*
 * lqr_init - the LQR of @c on the design model @dm, whose Kalman filter
 * is @k, checked on the observer model @om (lqg_ctl_design).  The output
 * limits are the tightest of control.joints[j].limit_V, the DAC range and
 * safety.dac_limit_V.  Context: init.  Return: 0, or -errno with @err
 * (-EDOM: refused as unstable or too close to the unit circle).
 */
int lqr_init(struct lqr *s, const struct lqg_est *k, const struct model *dm,
	     const struct model *om, const struct cfg *c, char *err, size_t errlen);

/* lqr_reset - forget the history (start of an experiment).  Context: RT. */
void lqr_reset(struct lqr *s);

/*
 * lqr_step - the volts for this tick from the estimate @xhat (x(k|k)), the
 * volts held over the last period @u_prev_V and each joint's setpoint
 * @sp[j] = (angle, rate, acceleration, jerk) of the hub, or of the tip
 * with control.feedback tip:
 *   u = uff - Kx (xhat - xref) - Ki z - Ku (u_prev - uff_prev),
 * clipped to the limits; 0 V if anything is not finite.  With integral
 * action z then takes this tick's error of the tracked angle (hub or tip),
 * clipped to +/-control.lqr.integral_band_rad, unless an output is at its
 * limit (anti-windup: the integrals hold while the command saturates).
 * Context: RT.
 */
void lqr_step(struct lqr *s, const double *xhat, const double u_prev_V[2], const double sp[2][4],
	      double out_V[2]);

#endif
