/*
 * tracking.c - setpoint tracking of a closed-loop run (tracking.h).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config/jnum.h"
#include "analysis/tracking.h"
#include "model/metrics.h"

static void joint(const struct runcsv *c, int kt, int ksp, int kth, int ktip,
		  struct tracking_joint *o)
{
	size_t n = c->rows;
	double sp0 = runcsv_get(c, 0, ksp), span, band, peak = 0;
	double sh = 0, st = 0;

	memset(o, 0, sizeof(*o));
	o->start_rad = runcsv_get(c, 0, kth);
	o->target_rad = runcsv_get(c, n - 1, ksp);
	o->move_t_s = NAN;
	for (size_t i = 0; i < n; i++) {
		double sp = runcsv_get(c, i, ksp);
		double eh = sp - runcsv_get(c, i, kth), et = sp - runcsv_get(c, i, ktip);

		if (isnan(o->move_t_s) && sp != sp0)
			o->move_t_s = runcsv_get(c, i, kt);
		sh += eh * eh;
		st += et * et;
		o->hub_max_rad = fmax(o->hub_max_rad, fabs(eh));
		o->tip_max_rad = fmax(o->tip_max_rad, fabs(et));
	}
	o->hub_rms_rad = sqrt(sh / (double)n);
	o->tip_rms_rad = sqrt(st / (double)n);
	o->final_error_rad = o->target_rad - runcsv_get(c, n - 1, kth);
	span = o->target_rad - o->start_rad;
	o->moved = !isnan(o->move_t_s) && fabs(span) > 1e-12;
	o->overshoot_pct = o->settling_time_s = NAN;
	if (!o->moved)
		return;
	band = METRICS_SETTLING_BAND * fabs(span);
	o->settled = fabs(o->final_error_rad) <= band;
	o->settling_time_s = runcsv_get(c, n - 1, kt) - o->move_t_s;
	for (size_t i = n; i-- > 0;) {
		if (fabs(o->target_rad - runcsv_get(c, i, kth)) > band) {
			if (i + 1 < n)
				o->settling_time_s = runcsv_get(c, i + 1, kt) - o->move_t_s;
			break;
		}
		if (i == 0)
			o->settling_time_s = 0;
	}
	for (size_t i = 0; i < n; i++) {
		double beyond = (runcsv_get(c, i, kth) - o->target_rad) / span;
		peak = fmax(peak, beyond);
	}
	o->overshoot_pct = 100.0 * peak;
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
		joint(csv, kt, ksp, kth, ktip, &t->j[j]);
	}
	t->ok = true;
	return 0;
}

json_t *tracking_json(const struct tracking *t)
{
	json_t *o = json_object(), *a = json_array();

	for (int j = 0; j < 2; j++) {
		const struct tracking_joint *q = &t->j[j];

		json_array_append_new(
		    a, json_pack("{s:b, s:o, s:o, s:o, s:o, s:o, s:b, s:o, s:o, s:o, s:o, s:o}",
				 "moved", q->moved, "start_rad", jnum(q->start_rad), "target_rad",
				 jnum(q->target_rad), "move_t_s", jnum(q->move_t_s), "overshoot_pct",
				 jnum(q->overshoot_pct), "settling_time_s", jnum(q->settling_time_s),
				 "settled", q->settled, "final_error_rad", jnum(q->final_error_rad),
				 "hub_error_rms_rad", jnum(q->hub_rms_rad), "hub_error_max_rad",
				 jnum(q->hub_max_rad), "tip_error_rms_rad", jnum(q->tip_rms_rad),
				 "tip_error_max_rad", jnum(q->tip_max_rad)));
	}
	json_object_set_new(o, "joints", a);
	json_object_set_new(o, "band", json_real(METRICS_SETTLING_BAND));
	json_object_set_new(o, "error", json_string("setpoint - measured (hub) or - estimate (tip)"));
	return o;
}
