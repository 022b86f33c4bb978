/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqgdesign.h - the estimator and the state feedback designed on the AMM
 * model: the model linearised at rest and discretised exactly at the loop
 * period, the steady-state Kalman filter that measures both encoders and
 * both gauges, and the LQR on the lowest coupled modes with its reference
 * feed-forward and the closed loop's pole radii.  Init-time maths: the
 * tick only multiplies by what these leave (daemon/estimator.c, lqr.c).
 */
#ifndef FLEXRIG_LQGDESIGN_H
#define FLEXRIG_LQGDESIGN_H

#include <stdio.h>

#include <jansson.h>

#include "config/cfg.h"
#include "model/lqg.h"
#include "model/model.h"

/* A model linearised at rest and held over one period: x+ = phi x + gam V, y = c x. */
struct lqg_plant {
	int n;                                /* state: 2 * model.n */
	double period_s;
	double phi[MODEL_X_MAX * MODEL_X_MAX];
	double gam[MODEL_X_MAX * LQG_NU];
	double c[LQG_NY * MODEL_X_MAX];       /* theta1, theta2, gauge deflection 1, 2 */
	double tip[2][MODEL_X_MAX];           /* tip angle theta_j + w_j(l_j) / l_j = tip[j] . x */
};

/* The steady-state Kalman filter (docs/closed-loop.md, "Estimator"). */
struct lqg_est {
	struct lqg_plant p;
	double v_sd[LQG_NY];                  /* measurement noise, 1 sigma (rad, rad, m, m) */
	double w_sd[4];                       /* torque (N m) and tip force (N) noise, 1 sigma */
	double w[MODEL_X_MAX * MODEL_X_MAX];  /* process noise covariance per period */
	double p_prior[MODEL_X_MAX * MODEL_X_MAX]; /* steady-state covariance of x(k|k-1) */
	double m[MODEL_X_MAX * LQG_NY];       /* x(k|k) = x(k|k-1) + m (y - c x(k|k-1)) */
	double s[LQG_NY * LQG_NY];            /* innovation covariance */
	double s_inv[LQG_NY * LQG_NY];
	double s_sd[LQG_NY];                  /* sqrt(diag s) */
	double tip_sd_rad[2];                 /* the tip angles' a-posteriori sigma */
	double radii[MODEL_X_MAX];            /* of (I - m c) phi, largest first */
};

/*
 * A loop's stability margins at a plant input (docs/closed-loop.md,
 * "Margins"): the loop broken at that input, the other closed.  Gains
 * are factors on the input: the loop is stable for gm_down < k < gm_up.
 * The disk margin alpha is the symmetric one (Blight, Dailey and Gangsaas;
 * Seiler, Packard and Gahinet): stable for any simultaneous gain in
 * [disk_gain_lo, disk_gain_hi] and phase within +/-disk_phase_deg.
 */
struct lqg_margin {
	double gm_up, gm_down; /* INFINITY, 0: none found within a factor of 1000 */
	double pm_deg, pm_hz;  /* the smallest phase margin, at its crossover */
	double delay_ticks;    /* the smallest delay, in periods, that turns a crossover's
				  phase by its margin */
	double disk_alpha, disk_gain_lo, disk_gain_hi, disk_phase_deg;
};

struct lqg_margins {
	bool valid;
	struct lqg_margin in[LQG_NU]; /* at joint 1's and joint 2's input */
	struct lqg_margin all;	      /* disk margin of both inputs at once (a bound: any complex
					 perturbation, not only one per input) */
};

/*
 * lqg_margins_of - the margins of closed loop @cl (n x n, the plant's @no
 * states first, the previous volts, u(k-1), last: their update is the
 * command), whose plant has input matrix @gam_o (no x 2), at @period_s.
 * Context: init.  Return: 0, -EINVAL, -ENOMEM, -EDOM.
 */
int lqg_margins_of(struct lqg_margins *mg, const double *cl, int n, int no, double period_s,
		   const double *gam_o);

/* The LQR and its feed-forward (docs/closed-loop.md, "LQR"). */
struct lqg_ctl {
	int n;                                /* the estimate's state, 2 N */
	int modes;                            /* coupled flexible modes designed on */
	int nr;                               /* design state: 2 (2 + modes) */
	double kept_hz[2 * MODEL_MODES_MAX];  /* their frequencies */
	double dropped_hz[2 * MODEL_MODES_MAX];
	int n_dropped;
	/* u = uff - kx (xhat - xref) - ki z - ku (u(k-1) - uff(k-1)) */
	double kx[LQG_NU][MODEL_X_MAX];
	double ku[LQG_NU][LQG_NU];
	int ni;				      /* integrals: 0, or 2 (control.lqr.integral_rad_s) */
	double ki[LQG_NU][LQG_NU];	      /* on z, z+ = z + T clip(hub angle - its target) */
	double ang[LQG_NU][MODEL_X_MAX];      /* the integrated angle, the hub's = ang[j] . xhat */
	double kz[LQG_NU][LQG_N_MAX];         /* the gain on the design's own state */
	/* the reference: q_flex = fq hub_acc, uff = fu hub_acc + fv hub_rate */
	double fq[MODEL_N_MAX][LQG_NU];       /* m per rad/s^2 (rows of theta: 0) */
	double fu[LQG_NU][LQG_NU];            /* V per rad/s^2 */
	double fv[LQG_NU];                    /* V per rad/s */
	double tip_q[2][MODEL_N_MAX];         /* tip angle - hub angle, per q (rad/m) */
	bool tip;                             /* the angle weighted (and set) is the tip's */
	double design_radii[LQG_N_MAX];       /* state feedback on the design model */
	int n_design_radii;
	double obs_radii[LQG_CL_MAX];         /* estimator + feedback on the observer model */
	int n_obs_radii;
	double dare_residual;
	double design_payload_kg;
	struct lqg_margins margins; /* the whole LQG at the plant inputs, observer model */
};

/*
 * lqg_plant_make - @m linearised at rest at @c's model.pose_theta2_rad
 * (model_linearise) and discretised exactly with a zero-order hold over
 * @m's period (lqg_c2d).  Context: init.  Return: 0 or -errno with @err.
 */
int lqg_plant_make(struct lqg_plant *p, const struct model *m, const struct cfg *c, char *err,
		   size_t errlen);

/*
 * lqg_noise_defaults - the measurement noise @c asks for, 1 sigma: each
 * encoder's resolution / sqrt(12) and each gauge's bridge noise (backend.sim
 * noise_V and ADC step) through backend.bridges[].m_per_V, unless
 * estimator.encoder_noise_rad / gauge_noise_m set them.  @v_sd gets
 * (theta1, theta2, defl1, defl2).  Context: any.
 */
void lqg_noise_defaults(const struct cfg *c, double v_sd[LQG_NY]);

/*
 * lqg_est_design - the Kalman filter of model @m for config @c
 * (estimator.*), its steady-state gain from the filter's DARE.
 * Context: init.  Return: 0 or -errno with @err.
 */
int lqg_est_design(struct lqg_est *k, const struct model *m, const struct cfg *c, char *err,
		   size_t errlen);

/*
 * lqg_ctl_design - the LQR of @c (control.lqr, control.design_modes,
 * control.feedback) on model @dm, whose Kalman filter is @k, by modal
 * truncation to the rigid motion and the lowest design_modes coupled
 * modes; the closed loop's pole radii on the design model and, with
 * estimator @k and the same gains, on the observer model @om.  A loop
 * that is unstable or has a pole beyond control.lqr.max_pole_radius on
 * the observer model is refused (-EDOM, @err says which).
 * Context: init.  Return: 0 or -errno with @err.
 */
int lqg_ctl_design(struct lqg_ctl *g, const struct lqg_est *k, const struct model *dm,
		   const struct model *om, const struct cfg *c, char *err, size_t errlen);

/*
 * lqg_design_model_init - the model the estimator and the LQR are designed
 * on: @c's observer model with the payload's mass and inertia times
 * (1 - control.lqr.payload_margin), at loop period @period_s.
 * Context: init.  Return: as model_init.
 */
int lqg_design_model_init(struct model *m, const struct cfg *c, double period_s, char *err,
			  size_t errlen);

/*
 * lqg_design_margins - @c's whole design (the Kalman filter and the LQR,
 * as a run makes them) and its margins into @mg; mg->valid false, and 0,
 * when @c has no LQR.  For what reads a run back (summary.json, the
 * report): the design is a function of the config.  Context: init
 * (allocates).  Return: 0 or -errno with @err.
 */
int lqg_design_margins(const struct cfg *c, struct lqg_margins *mg, char *err, size_t errlen);

/*
 * lqg_margins_json - {"inputs": [{"gain_down", "gain_up", "gain_down_dB", "gain_up_dB",
 * "phase_deg", "phase_hz", "delay_ticks", "disk", "disk_gain", "disk_phase_deg"}, ...],
 * "both": {"disk", ...}}, or null when not valid; none found = null.  Context: init.
 */
json_t *lqg_margins_json(const struct lqg_margins *mg);

/* lqg_margins_print - @mg as '#' comment lines.  Context: init. */
void lqg_margins_print(const struct lqg_margins *mg, FILE *f);

/* lqg_est_print, lqg_ctl_print - the design as '#' comment lines.  Context: init. */
void lqg_est_print(const struct lqg_est *k, FILE *f);
void lqg_ctl_print(const struct lqg_ctl *g, FILE *f);

#endif
