/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * controller.h - flexrig's controller plugin ABI: a control law in a
 * shared object that flexrigd (control.type plugin) loads at init and
 * calls once a tick in place of its own PID or LQR (docs/controllers.md).
 *
 * A plugin exports one object, named FLEXRIG_CONTROLLER_SYMBOL:
 *
 *     FLEXRIG_CONTROLLER_EXPORT const struct flexrig_controller flexrig_controller = {
 *         .abi_version = FLEXRIG_CONTROLLER_ABI, .name = "pd", .version = "1.0",
 *         .init = my_init, .reset = my_reset, .step = my_step, .fini = my_fini,
 *     };
 *
 * init runs off the real-time thread and may allocate, read files and
 * print; step runs inside the tick and must not allocate, block, sleep or
 * print (the daemon times it and trips the rig on a slow one).  Everything
 * here is plain C: no flexrig header, no library beyond libc.  Units are
 * SI, named by each field's suffix (_s, _rad, _m, _V, ...).  Joint 1 is
 * index 0; joint 2's angle is relative to link 1.
 *
 * Build: cc -shared -fPIC -O2 -I/usr/include/flexrig -o my.so my.c
 */
#ifndef FLEXRIG_CONTROLLER_H
#define FLEXRIG_CONTROLLER_H

#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The ABI this header describes; a plugin built for another is refused. */
#define FLEXRIG_CONTROLLER_ABI 1
/* The descriptor's symbol name, as dlsym looks it up. */
#define FLEXRIG_CONTROLLER_SYMBOL "flexrig_controller"
/* Exported whatever -fvisibility the plugin is built with. */
#define FLEXRIG_CONTROLLER_EXPORT __attribute__((visibility("default")))

#define FLEXRIG_CTL_JOINTS 2 /* joints, and DAC outputs */
#define FLEXRIG_CTL_NY	   4 /* measurements: hub angle 1, 2 (rad), gauge deflection 1, 2 (m) */

/*
 * One entry of control.plugin.params: the YAML mapping's key and its
 * scalar value as written.  init sets @taken to 1 for each it uses (the
 * helpers below do); an entry left untaken is a config error, so that a
 * misspelt parameter never goes unnoticed.
 */
struct flexrig_ctl_param {
	const char *key;
	const char *value;
	int taken;
};

/*
 * What init is given; every pointer stays valid until fini.  Matrices are
 * row-major doubles.  The state x of the model (nx = 2 N) is the
 * positions then their rates: theta1, theta2 (rad), then link 1's modal
 * coordinates, then link 2's (m), then the same again per second.
 */
struct flexrig_ctl_setup {
	uint32_t abi_version;	 /* FLEXRIG_CONTROLLER_ABI of the daemon */
	uint32_t size;		 /* sizeof(struct flexrig_ctl_setup) in the daemon */
	const char *path;	 /* the plugin's file, as loaded */
	const char *experiment;	 /* the experiment's name */
	const char *config_yaml; /* the whole resolved config as `flexrig check` prints it, YAML */
	int dry_run;		 /* 1: `flexrig check` (init, then fini, no step) */

	double period_s;			    /* loop period */
	double duration_s;			    /* experiment length */
	double out_lo_V[FLEXRIG_CTL_JOINTS];	    /* output limits: the tightest of
						       control.joints[].limit_V, */
	double out_hi_V[FLEXRIG_CTL_JOINTS];	    /* the DAC range and safety.dac_limit_V */
	double theta_limit_rad[FLEXRIG_CTL_JOINTS]; /* safety.theta_limit_rad */
	double link_length_m[FLEXRIG_CTL_JOINTS];
	double gauge_position_m[FLEXRIG_CTL_JOINTS]; /* gauge's distance from its hub */
	int feedback_tip; /* control.feedback tip: the setpoints are tip angles */

	/* the observer model linearised at rest, held over one period: x+ = phi x + gam u, y = c x
	 */
	int nx;		   /* state size, 2 N */
	int nu;		   /* inputs, 2 (V) */
	int ny;		   /* outputs, FLEXRIG_CTL_NY */
	const double *phi; /* nx x nx */
	const double *gam; /* nx x nu, per V */
	const double *c;   /* ny x nx: theta1, theta2 (rad), gauge deflection 1, 2 (m) */
	const double *tip; /* 2 x nx: tip angle j (rad) = tip[j] . x */

	/* the Kalman filter (estimator.type kalman), else 0 / NULL */
	int have_estimator;
	const double *kalman_m; /* nx x ny: x(k|k) = x(k|k-1) + m (y - c x(k|k-1)) */

	/*
	 * The LQR the config's control.lqr weights design on the estimator's
	 * model (as control.type lqr would), when the estimator runs and the
	 * design is accepted; else 0 / NULL.
	 *   u = uff - kx (xhat - xref) - ku (u_prev - uff_prev) - ki z
	 *   q_flex ref = fq acc (and fq jerk for its rate), uff = fu acc + fv rate_ref
	 * With integral action (control.lqr.integral_rad_s, lqr_ni = 2), after a
	 * tick whose outputs were all finite and none clipped:
	 *   z[j] += period_s * clip(ang[j] . xhat - xref[j], +/- lqr_integral_band_rad)
	 */
	int have_lqr;
	int lqr_tip;		 /* the angle weighted is the tip's */
	const double *lqr_kx;	 /* nu x nx: V per state unit */
	const double *lqr_ku;	 /* nu x nu: V per V */
	const double *lqr_fq;	 /* (nx / 2) x nu: m per rad/s^2 (theta rows 0) */
	const double *lqr_fu;	 /* nu x nu: V per rad/s^2 */
	const double *lqr_fv;	 /* nu: V per rad/s */
	const double *lqr_tip_q; /* 2 x (nx / 2): tip angle - hub angle per coordinate, rad/m */
	int lqr_ni;		 /* integrals: 0, or 2 (one per joint) */
	const double *lqr_ki;	 /* nu x lqr_ni: V per rad s */
	const double *lqr_ang;	 /* lqr_ni x nx: the integrated angle j = lqr_ang[j] . xhat, rad */
	double lqr_integral_band_rad; /* the error integrated is clipped to +/- this, rad */

	/* control.plugin.params, in the file's order */
	struct flexrig_ctl_param *params;
	int n_params;
};

/* What step is given, every tick. */
struct flexrig_ctl_input {
	double t_s;    /* experiment time of this tick */
	uint64_t tick; /* 0 at the experiment's first tick */
	/* the setpoint of each joint, from its profile (hub angle, or tip with feedback_tip) */
	double sp_rad[FLEXRIG_CTL_JOINTS];
	double sp_rate_rad_per_s[FLEXRIG_CTL_JOINTS];
	double
	    sp_acc_rad_per_s2[FLEXRIG_CTL_JOINTS]; /* planned moves (trapezoid, min-jerk); else 0 */
	double sp_jerk_rad_per_s3[FLEXRIG_CTL_JOINTS]; /* idem */
	/* this tick's readings */
	double hub_rad[FLEXRIG_CTL_JOINTS]; /* encoders */
	double defl_m[FLEXRIG_CTL_JOINTS];  /* link deflection at each gauge */
	double tip_rad[FLEXRIG_CTL_JOINTS]; /* hub angle + the observer's tip deflection / length */
	/* the Kalman estimate after this tick's update (have_estimate), else NULL / NaN */
	int have_estimate;
	const double *xhat; /* nx: x(k|k) */
	double est_tip_rad[FLEXRIG_CTL_JOINTS];
	double prev_V[FLEXRIG_CTL_JOINTS]; /* the command held over the last period */
};

/* The descriptor a plugin exports as FLEXRIG_CONTROLLER_SYMBOL. */
struct flexrig_controller {
	uint32_t abi_version; /* FLEXRIG_CONTROLLER_ABI the plugin was built against */
	const char *name;     /* short, e.g. "pd-strain" */
	const char *version;  /* the plugin's own, e.g. "1.0" */
	/*
	 * init - once, off the real-time thread: check @s (take its params),
	 * allocate what step needs, and set *@state (passed back to the
	 * other calls).  Return 0, or nonzero with a reason in @err (a config
	 * error: the experiment is refused, exit 78).
	 */
	int (*init)(const struct flexrig_ctl_setup *s, void **state, char *err, size_t errlen);
	/* reset - at the experiment's first tick, before its step: forget history (may be NULL). */
	void (*reset)(void *state);
	/*
	 * step - once a tick: both DAC volts into @out_V.  An output that is
	 * not finite or outside [out_lo_V, out_hi_V] is clamped (NaN: 0 V)
	 * and counted; control.plugin.max_bad_outputs in a row trip the rig.
	 * Must not allocate, block, sleep, print or take long: a step longer
	 * than control.plugin.max_step_share of the period trips it.
	 */
	void (*step)(void *state, const struct flexrig_ctl_input *in,
		     double out_V[FLEXRIG_CTL_JOINTS]);
	/* fini - once, off the real-time thread: free what init made (may be NULL). */
	void (*fini)(void *state);
};

/*
 * flexrig_param_double - parameter @key of @s as a double into *@out, or
 * @def when absent; marks it taken.  Return 0, or -EINVAL with @err set
 * when its value is not a finite number.  Init only.
 */
static inline int flexrig_param_double(const struct flexrig_ctl_setup *s, const char *key,
				       double def, double *out, char *err, size_t errlen)
{
	*out = def;
	for (int i = 0; i < s->n_params; i++) {
		char *end;
		double v;

		if (strcmp(s->params[i].key, key))
			continue;
		s->params[i].taken = 1;
		errno = 0;
		v = strtod(s->params[i].value, &end);
		if (end == s->params[i].value || *end || errno == ERANGE || v != v || v - v != 0) {
			snprintf(err, errlen, "params.%s: expected a finite number, got '%s'", key,
				 s->params[i].value);
			return -EINVAL;
		}
		*out = v;
	}
	return 0;
}

/* flexrig_param_string - parameter @key's text, or @def when absent; marks it taken.  Init only. */
static inline const char *flexrig_param_string(const struct flexrig_ctl_setup *s, const char *key,
					       const char *def)
{
	for (int i = 0; i < s->n_params; i++) {
		if (!strcmp(s->params[i].key, key)) {
			s->params[i].taken = 1;
			return s->params[i].value;
		}
	}
	return def;
}

#ifdef __cplusplus
}
#endif

#endif
