/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * reportjson.c - a characterised run as metrics.json: the run metrics,
 * the record, tracking, the estimator, the residual vibration, the
 * kinematics and the paper's values beside ours, from what report.c
 * computed.
 */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "analysis/page.h"
#include "analysis/report.h"
#include "config/jbuild.h"
#include "config/jnum.h"
#include "config/outfile.h"

/* {"ours", "paper", "diff_pct"} */
static json_t *cmp_json(struct jb *b, double ours, double paper)
{
	json_t *o = json_object();

	jb_set(b, o, "ours", jnum(ours));
	jb_set(b, o, "paper", jnum(paper));
	jb_set(b, o, "diff_pct", jnum(paper_diff_pct(ours, paper)));
	return o;
}

/* flexrig's @side against the paper's @which (0 sim, 1 exp), per link. */
static json_t *paper_side_json(struct jb *b, const struct report_run *r, int side, int which)
{
	const struct paper_case *p = r->paper;
	json_t *links = json_array();

	for (int j = 0; j < 2; j++) {
		const struct runmetrics_link *lk = &r->m.link[side][j];
		json_t *o = json_object(), *res = json_array();

		jb_set(b, o, "steady_state_rad",
		       cmp_json(b, lk->step.steady_state, p->steady_state_rad[j][which]));
		jb_set(b, o, "settling_time_s",
		       cmp_json(b, lk->step.settling_time_s, p->settling_time_s[j][which]));
		jb_set(b, o, "overshoot_pct",
		       cmp_json(b, lk->step.overshoot_pct, p->overshoot_pct[j][which]));
		jb_set(b, o, "max_deflection_mm",
		       cmp_json(b, lk->max_deflection_mm, p->max_deflection_mm[j][which]));
		for (int k = 0; k < 2; k++)
			jb_push(b, res, cmp_json(b, lk->resonance_hz[k], p->mode_hz[j][k][which]));
		jb_set(b, o, "resonance_hz", res);
		jb_push(b, links, o);
	}
	return links;
}

/* a / b, or null */
static json_t *jratio(double a, double b)
{
	return jnum(b > 0 ? a / b : NAN);
}

/*
 * "residual": the run's, its shaper and target, and with a baseline the
 * baseline's over the same window and baseline / run per gauge.
 */
static json_t *residual_json(struct jb *b, const struct report_run *r)
{
	json_t *o = json_object(), *ratio;

	jb_set(b, o, "definition",
	       json_string("rig gauge deflection from the move's end (both commands "
			   "at their final values) to the record's end: RMS about "
			   "the mean, and RMS in each coupled mode's band (docs/shaping.md)"));
	jb_set(b, o, "shaper", shaping_json(&r->shaping));
	jb_set(b, o, "target_mode", json_integer(r->target_mode));
	jb_set(b, o, "run", runmetrics_residual_json(&r->res));
	if (!r->have_base || !r->res.ok || !r->base_res.ok)
		return o;
	jb_set_str(b, o, "baseline_dir", r->base_dir);
	jb_set(b, o, "baseline_shaper", shaping_json(&r->base_shaping));
	jb_set(b, o, "baseline", runmetrics_residual_json(&r->base_res));
	ratio = json_array();
	for (int j = 0; j < 2; j++) {
		json_t *g = json_object(), *mr = json_array();
		int t = r->target_mode - 1;

		for (int k = 0; k < r->res.n_modes; k++)
			jb_push(b, mr,
				jratio(r->base_res.mode_rms_m[j][k], r->res.mode_rms_m[j][k]));
		jb_set(b, g, "rms", jratio(r->base_res.rms_m[j], r->res.rms_m[j]));
		jb_set(b, g, "mode_rms", mr);
		jb_set(b, g, "target_mode_rms",
		       t >= 0 && t < r->res.n_modes
			   ? jratio(r->base_res.mode_rms_m[j][t], r->res.mode_rms_m[j][t])
			   : json_null());
		jb_push(b, ratio, g);
	}
	jb_set(b, o, "reduction", ratio);
	return o;
}

/* "kinematics": the observer with and without foreshortening against the rig. */
static json_t *kinematics_json(struct jb *b, const struct report_kinematics *k)
{
	json_t *o = json_object(), *d = json_object();

	jb_set(b, o, "definition",
	       json_string("the observer replayed over the record with the run's "
			   "commands, as it ran and with model.foreshortening the "
			   "other way: rig - model RMS of each, and their largest "
			   "difference (docs/model.md)"));
	jb_set(b, o, "observer_foreshortening", json_boolean(k->obs_fs));
	jb_set(b, o, "plant_foreshortening",
	       k->plant_fs < 0 ? json_null() : json_boolean(k->plant_fs));
	jb_set(b, o, "replay_matches_observer", json_boolean(k->replay_ok));
	jb_set(b, o, "move_end_s", jnum(k->move_end_s));
	for (int w = 0; w < 2; w++) {
		/* rms[0] is the run's own kinematics */
		const double *e = k->rms[(w == 0) == k->obs_fs ? 0 : 1];
		json_t *x = json_object();

		jb_set(b, x, "rms_angle_error_rad", jb_vec(b, e, 2, 1));
		jb_set(b, x, "rms_deflection_error_mm", jb_vec(b, e + 2, 2, 1e3));
		jb_set(b, o, w == 0 ? "foreshortening" : "first_order", x);
	}
	jb_set(b, d, "max_angle_rad_move", jb_vec(b, k->diff_move, 2, 1));
	jb_set(b, d, "max_deflection_mm_move", jb_vec(b, k->diff_move + 2, 2, 1e3));
	jb_set(b, d, "max_angle_rad", jb_vec(b, k->diff_all, 2, 1));
	jb_set(b, d, "max_deflection_mm", jb_vec(b, k->diff_all + 2, 2, 1e3));
	jb_set(b, o, "difference", d);
	return o;
}

/* metrics.json's members after the run metrics, into @o. */
static void report_members(struct jb *b, json_t *o, const struct report_run *r)
{
	json_t *run = json_object();
	char hash[32];

	snprintf(hash, sizeof(hash), "%016" PRIx64, r->csv.config_hash);
	jb_set_str(b, run, "dir", r->dir);
	jb_set_str(b, run, "name", r->csv.name);
	jb_set(b, run, "config_hash", json_string(hash));
	jb_set_str(b, run, "start_time", r->csv.start_time);
	jb_set(b, run, "rows", json_integer((json_int_t)r->m.rows));
	jb_set(b, run, "dt_s", jnum(r->m.dt_s));
	jb_set_str(b, run, "config", r->cfg_ok ? "config.yaml" : r->cfg_err);
	if (r->cfg_ok) {
		jb_set(b, run, "backend", json_string(cfg_backend_name(r->cfg.backend.type)));
		jb_set(b, run, "payload_kg", jnum(r->cfg.rig.payload_mass_kg));
		jb_set(b, run, "payload_inertia_kgm2", jnum(r->cfg.rig.payload_inertia_kgm2));
	}
	jb_set(b, o, "run", run);
	jb_set(b, o, "record", runrec_json(&r->rec));
	if (r->trk.ok)
		jb_set(b, o, "tracking", tracking_json(&r->trk));
	if (r->est.have_estimate || r->est.have_truth) {
		const struct metrics_estimation *e = &r->est;
		json_t *x = json_object();

		if (e->have_estimate) {
			jb_set(b, x, "innovation_rms_theta_rad",
			       jb_pair(b, e->innov_rms[0], e->innov_rms[1]));
			jb_set(b, x, "innovation_rms_defl_m",
			       jb_pair(b, e->innov_rms[2], e->innov_rms[3]));
			jb_set(b, x, "nis_mean", jnum(e->nis_mean));
			jb_set(b, x, "nis_expected", jb_int(4));
		}
		if (e->have_truth) {
			jb_set(b, x, "tip_error_rms_rad",
			       jb_pair(b, e->tip_rms_rad[0], e->tip_rms_rad[1]));
			jb_set(b, x, "observer_tip_error_rms_rad",
			       jb_pair(b, e->obs_tip_rms_rad[0], e->obs_tip_rms_rad[1]));
			jb_set(b, x, "observer_model_tip_error_rms_rad",
			       jb_pair(b, e->own_tip_rms_rad[0], e->own_tip_rms_rad[1]));
		}
		jb_set(b, o, "estimator", x);
	}
	jb_set(b, o, "residual", residual_json(b, r));
	if (r->kin.ok)
		jb_set(b, o, "kinematics", kinematics_json(b, &r->kin));
	if (r->paper) {
		json_t *p = json_object();

		jb_set(b, p, "payload_kg", json_real(r->paper->payload_kg));
		jb_set(b, p, "source",
		       json_string("Khairudin et al. 2013, Tables 2-4 and §4.1-§4.2"));
		jb_set(b, p, "diff", json_string("(ours - paper) / |paper| * 100"));
		jb_set(b, p, "model_vs_simulation", paper_side_json(b, r, RM_MODEL, 0));
		jb_set(b, p, "rig_vs_experiment", paper_side_json(b, r, RM_RIG, 1));
		jb_set(b, o, "paper", p);
	}
}

json_t *report_json(const struct report_run *r)
{
	json_t *o = runmetrics_json(&r->m);
	struct jb b;

	if (!o)
		return NULL;
	jb_begin(&b);
	report_members(&b, o, r);
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

int report_metrics_text(const struct report_run *r, char **text, size_t *len, char *err,
			size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	unsigned long mark = page_mark();
	json_t *o = report_json(r);
	int ret;

	snprintf(path, sizeof(path), "%s/metrics.json", r->dir);
	ret = page_json_text(path, o, 12, mark, text, len, err, errlen);
	json_decref(o);
	return ret;
}

int report_write_metrics_text(const struct report_run *r, const char *text, size_t len, char *err,
			      size_t errlen)
{
	char path[CFG_PATH_MAX + 32];

	snprintf(path, sizeof(path), "%s/metrics.json", r->dir);
	return outfile_write(path, text, len, err, errlen);
}

int report_write_metrics(const struct report_run *r, char *err, size_t errlen)
{
	char *text;
	size_t len;
	int ret = report_metrics_text(r, &text, &len, err, errlen);

	if (ret)
		return ret;
	ret = report_write_metrics_text(r, text, len, err, errlen);
	free(text);
	return ret;
}
