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

/*
 * The reference model each setpoint passes through first
 * (control.lqr.prefilter_s): a critically damped third-order lag.
 */
struct lqr_ref {
	bool on;
	double w;		/* its triple pole, rad/s */
	double phi[9], gam[3];	/* discrete: r+ = phi r + gam setpoint */
	bool primed;		/* (RT) r has been set */
	double r[2][3];		/* (RT) per joint: angle, rate, acceleration */
};

struct lqr {
	struct lqg_ctl g;              /* the design (init) */
	struct lqr_ref ref;	       /* the setpoints' reference model (init; state RT) */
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
 * lqr_shape - with control.lqr.prefilter_s, each joint's setpoint @sp[j]
 * = (angle, rate, acceleration, jerk) replaced, in place, by the reference
 * model's for the setpoint angle: the step a profile asks for becomes a
 * motion whose acceleration starts from 0 and which enters the 2 % band
 * of the step at prefilter_s without overshoot, and the feed-forward and
 * the planned bending follow it.  Without, @sp as it is.  Context: RT.
 */
void lqr_shape(struct lqr *s, double sp[2][4]);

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
