/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tracking.c - setpoint tracking of a closed-loop run (tracking.h).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "analysis/tracking.h"
#include "config/jbuild.h"
#include "model/metrics.h"

/* Overshoot, settling and final error of column @kth against target @o->target_rad. */
static void step(const struct runcsv *c, int kt, int kth, double start,
		 const struct tracking_joint *o, double *overshoot, double *settling, double *final,
		 bool *settled)
{
	size_t n = c->rows;
	double span = o->target_rad - start, band = METRICS_SETTLING_BAND * fabs(span), peak = 0;

	*final = o->target_rad - runcsv_get(c, n - 1, kth);
	*overshoot = *settling = NAN;
	*settled = false;
	if (!o->moved)
		return;
	*settled = fabs(*final) <= band;
	*settling = runcsv_get(c, n - 1, kt) - o->move_t_s;
	for (size_t i = n; i-- > 0;) {
		if (fabs(o->target_rad - runcsv_get(c, i, kth)) > band) {
			if (i + 1 < n)
				*settling = runcsv_get(c, i + 1, kt) - o->move_t_s;
			break;
		}
		if (i == 0)
			*settling = 0;
	}
	for (size_t i = 0; i < n; i++)
		peak = fmax(peak, (runcsv_get(c, i, kth) - o->target_rad) / span);
	*overshoot = 100.0 * peak;
}

/* The column @name's index if it holds numbers (the truth, the estimate), else -1. */
static int finite_col(const struct runcsv *c, const char *name)
{
	int k = runcsv_col(c, name);

	return k >= 0 && isfinite(runcsv_get(c, 0, k)) ? k : -1;
}

static void joint(const struct runcsv *c, int j, int kt, int ksp, int kth, int ktip,
		  struct tracking_joint *o)
{
	size_t n = c->rows;
	double sp0 = runcsv_get(c, 0, ksp), span;
	double sh = 0, st = 0;
	char name[32];
	int kcmd, ktt, ktth;

	memset(o, 0, sizeof(*o));
	o->start_rad = runcsv_get(c, 0, kth);
	o->target_rad = runcsv_get(c, n - 1, ksp);
	o->move_t_s = NAN;
	snprintf(name, sizeof(name), "cmd%d_V", j + 1);
	kcmd = runcsv_col(c, name);
	for (size_t i = 0; i < n; i++) {
		double sp = runcsv_get(c, i, ksp);
		double eh = sp - runcsv_get(c, i, kth), et = sp - runcsv_get(c, i, ktip);

		if (isnan(o->move_t_s) && sp != sp0)
			o->move_t_s = runcsv_get(c, i, kt);
		sh += eh * eh;
		st += et * et;
		o->hub_max_rad = fmax(o->hub_max_rad, fabs(eh));
		o->tip_max_rad = fmax(o->tip_max_rad, fabs(et));
		if (kcmd >= 0)
			o->peak_cmd_V = fmax(o->peak_cmd_V, fabs(runcsv_get(c, i, kcmd)));
	}
	o->hub_rms_rad = sqrt(sh / (double)n);
	o->tip_rms_rad = sqrt(st / (double)n);
	span = o->target_rad - o->start_rad;
	o->moved = !isnan(o->move_t_s) && fabs(span) > 1e-12;
	step(c, kt, kth, o->start_rad, o, &o->overshoot_pct, &o->settling_time_s,
	     &o->final_error_rad, &o->settled);
	/* the rig's own hub angle, where it is known (the sim) */
	snprintf(name, sizeof(name), "true_theta%d_rad", j + 1);
	ktth = finite_col(c, name);
	snprintf(name, sizeof(name), "true_tip%d_rad", j + 1);
	ktt = finite_col(c, name);
	o->truth = ktth >= 0 && ktt >= 0;
	o->true_overshoot_pct = o->true_settling_time_s = o->true_final_error_rad = NAN;
	if (o->truth) {
		double mean = 0;
		size_t from = n - (n + 9) / 10;

		step(c, kt, ktth, runcsv_get(c, 0, ktth), o, &o->true_overshoot_pct,
		     &o->true_settling_time_s, &o->true_final_error_rad, &o->true_settled);
		/* the true angle dithers with the links' vibration: its mean over the last 10 % */
		for (size_t i = from; i < n; i++)
			mean += runcsv_get(c, i, ktth);
		o->true_final_error_rad = o->target_rad - mean / (double)(n - from);
	}
}

/*
 * The bending left once the arm has settled, from the later of the two
 * joints' settling (a link goes on bending while the other joint still
 * moves): tip - hub angle, the truth's or else the Kalman estimate's.
 */
static void residual(const struct runcsv *c, int kt, struct tracking *t)
{
	double from = -INFINITY;
	size_t n = c->rows;

	for (int j = 0; j < 2; j++) {
		const struct tracking_joint *o = &t->j[j];
		double ts =
		    o->truth && o->true_settled ? o->true_settling_time_s : o->settling_time_s;

		t->j[j].residual_bend_rms_rad = NAN;
		if (!o->moved)
			continue;
		if (!o->settled)
			return;
		from = fmax(from, o->move_t_s + ts);
	}
	for (int j = 0; j < 2; j++) {
		struct tracking_joint *o = &t->j[j];
		char name[32];
		int ktip, khub;
		double sb = 0;
		size_t nb = 0;

		snprintf(name, sizeof(name), "true_tip%d_rad", j + 1);
		ktip = o->truth ? finite_col(c, name) : -1;
		snprintf(name, sizeof(name), o->truth ? "true_theta%d_rad" : "theta%d_rad", j + 1);
		khub = runcsv_col(c, name);
		if (!o->truth) {
			snprintf(name, sizeof(name), "est_tip%d_rad", j + 1);
			ktip = finite_col(c, name);
		}
		if (ktip < 0 || khub < 0 || !isfinite(from))
			continue;
		for (size_t i = 0; i < n; i++) {
			double b;
			if (runcsv_get(c, i, kt) < from)
				continue;
			b = runcsv_get(c, i, ktip) - runcsv_get(c, i, khub);
			sb += b * b, nb++;
		}
		if (nb)
			o->residual_bend_rms_rad = sqrt(sb / (double)nb);
	}
}

int tracking_compute(const struct runcsv *csv, struct tracking *t)
{
	static const char *const sp[2] = {"setpoint1_rad", "setpoint2_rad"};
	static const char *const th[2] = {"theta1_rad", "theta2_rad"};
	static const char *const tip[2] = {"tip1_rad", "tip2_rad"};
	int kt = runcsv_col(csv, "t_s");

	memset(t, 0, sizeof(*t));
	if (kt < 0 || csv->rows < 2)
		return -EINVAL;
	for (int j = 0; j < 2; j++) {
		int ksp = runcsv_col(csv, sp[j]), kth = runcsv_col(csv, th[j]);
		int ktip = runcsv_col(csv, tip[j]);

		if (ksp < 0 || kth < 0 || ktip < 0)
			return -EINVAL;
		joint(csv, j, kt, ksp, kth, ktip, &t->j[j]);
	}
	residual(csv, kt, t);
	t->ok = true;
	return 0;
}

/* One joint: its move's step measures and errors, then its peak command and the truth's. */
static json_t *joint_json(struct jb *b, const struct tracking_joint *q)
{
	json_t *o = json_object();

	jb_set(b, o, "moved", json_boolean(q->moved));
	jb_set(b, o, "start_rad", jnum(q->start_rad));
	jb_set(b, o, "target_rad", jnum(q->target_rad));
	jb_set(b, o, "move_t_s", jnum(q->move_t_s));
	jb_set(b, o, "overshoot_pct", jnum(q->overshoot_pct));
	jb_set(b, o, "settling_time_s", jnum(q->settling_time_s));
	jb_set(b, o, "settled", json_boolean(q->settled));
	jb_set(b, o, "final_error_rad", jnum(q->final_error_rad));
	jb_set(b, o, "hub_error_rms_rad", jnum(q->hub_rms_rad));
	jb_set(b, o, "hub_error_max_rad", jnum(q->hub_max_rad));
	jb_set(b, o, "tip_error_rms_rad", jnum(q->tip_rms_rad));
	jb_set(b, o, "tip_error_max_rad", jnum(q->tip_max_rad));
	jb_set(b, o, "peak_cmd_V", jnum(q->peak_cmd_V));
	jb_set(b, o, "truth", json_boolean(q->truth));
	jb_set(b, o, "true_overshoot_pct", jnum(q->true_overshoot_pct));
	jb_set(b, o, "true_settling_time_s", jnum(q->true_settling_time_s));
	jb_set(b, o, "true_final_error_rad", jnum(q->true_final_error_rad));
	jb_set(b, o, "true_settled", json_boolean(q->true_settled));
	jb_set(b, o, "residual_bend_rms_rad", jnum(q->residual_bend_rms_rad));
	return o;
}

json_t *tracking_json(const struct tracking *t)
{
	struct jb b;
	json_t *o, *a;

	jb_begin(&b);
	o = json_object();
	a = json_array();
	for (int j = 0; j < 2; j++)
		jb_push(&b, a, joint_json(&b, &t->j[j]));
	jb_set(&b, o, "joints", a);
	jb_set(&b, o, "band", json_real(METRICS_SETTLING_BAND));
	jb_set(&b, o, "error", json_string("setpoint - measured (hub) or - estimate (tip)"));
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}
