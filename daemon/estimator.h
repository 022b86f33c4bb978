/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * estimator.h - the Kalman filter in the tick: the predict step with the
 * volts held over the last period, the update with both encoder angles
 * and both gauge deflections, the tip angles of the estimate, the
 * innovation and its normalised square, and the divergence watch the
 * supervisor trips on.  The gains come from model/lqgdesign.c at init;
 * a step only multiplies: no allocation, no I/O (docs/closed-loop.md).
 */
#ifndef FLEXRIG_ESTIMATOR_H
#define FLEXRIG_ESTIMATOR_H

#include <stdbool.h>
#include <stdint.h>

#include "config/cfg.h"
#include "model/lqgdesign.h"

struct estimator {
	struct lqg_est k;          /* the design (init) */
	double enc_offset_rad[2];  /* estimator.encoder_offset_counts, as an angle per joint */
	int diverge_ticks;         /* estimator.divergence_s in ticks; 0 = never */
	double diverge_sigma;
	/* state (RT) */
	bool primed;
	double xp[MODEL_X_MAX];    /* x(k|k-1) */
	double x[MODEL_X_MAX];     /* x(k|k) */
	double innov[LQG_NY];      /* y - C x(k|k-1): rad, rad, m, m */
	double nis;                /* innov' S^-1 innov; expected LQG_NY */
	double tip_rad[2];         /* tip angles of x(k|k) */
	int over_ticks;            /* ticks in a row with an innovation beyond the bound */
	int worst;                 /* the measurement furthest beyond it (0..3) */
	double worst_sigma;
};

/*
 * estimator_init - design the filter for experiment config @c on model
 * @m (the design model, lqg_design_model_init).  Context: init.
 * Return: 0 or -errno with @err set.
 */
int estimator_init(struct estimator *s, const struct model *m, const struct cfg *c,
		   double period_s, char *err, size_t errlen);

/*
 * estimator_step - one tick: x(k|k-1) from the last estimate and the volts
 * @u_prev_V held since (the first tick starts at rest at the measured
 * hub angles instead), then the update with @y (theta1, theta2, defl1,
 * defl2; the angles moved by estimator.encoder_offset_counts).  Non-finite measurements leave the estimate where it was
 * predicted (the supervisor trips on them).  Context: RT.
 */
void estimator_step(struct estimator *s, const double y[LQG_NY], const double u_prev_V[2]);

/* estimator_reset - forget the estimate (start of an experiment).  Context: RT. */
void estimator_reset(struct estimator *s);

/*
 * estimator_diverged - true once some innovation has been beyond
 * estimator.divergence_sigma of its own sigma on every tick for
 * estimator.divergence_s.  Context: RT.
 */
bool estimator_diverged(const struct estimator *s);

/* estimator_signal_name - "encoder 1", ..., "gauge 2" for measurement @i.  Context: any. */
const char *estimator_signal_name(int i);

#endif
