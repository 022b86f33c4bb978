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
#include "config/jnum.h"
#include "config/outfile.h"

/* {"ours", "paper", "diff_pct"} */
static json_t *cmp_json(double ours, double paper)
{
	json_t *o = json_object();

	json_object_set_new(o, "ours", jnum(ours));
	json_object_set_new(o, "paper", jnum(paper));
	json_object_set_new(o, "diff_pct", jnum(paper_diff_pct(ours, paper)));
	return o;
}

/* flexrig's @side against the paper's @which (0 sim, 1 exp), per link. */
static json_t *paper_side_json(const struct report_run *r, int side, int which)
{
	const struct paper_case *p = r->paper;
	json_t *links = json_array();

	for (int j = 0; j < 2; j++) {
		const struct runmetrics_link *lk = &r->m.link[side][j];
		json_t *o = json_object(), *res = json_array();

		json_object_set_new(o, "steady_state_rad",
				    cmp_json(lk->step.steady_state, p->steady_state_rad[j][which]));
		json_object_set_new(
		    o, "settling_time_s",
		    cmp_json(lk->step.settling_time_s, p->settling_time_s[j][which]));
		json_object_set_new(o, "overshoot_pct",
				    cmp_json(lk->step.overshoot_pct, p->overshoot_pct[j][which]));
		json_object_set_new(
		    o, "max_deflection_mm",
		    cmp_json(lk->max_deflection_mm, p->max_deflection_mm[j][which]));
		for (int k = 0; k < 2; k++)
			json_array_append_new(
			    res, cmp_json(lk->resonance_hz[k], p->mode_hz[j][k][which]));
		json_object_set_new(o, "resonance_hz", res);
		json_array_append_new(links, o);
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
static json_t *residual_json(const struct report_run *r)
{
	json_t *o = json_object(), *ratio;

	json_object_set_new(o, "definition",
			    json_string("rig gauge deflection from the move's end (both commands "
					"at their final values) to the record's end: RMS about "
					"the mean, and RMS in each coupled mode's band (docs/shaping.md)"));
	json_object_set_new(o, "shaper", shaping_json(&r->shaping));
	json_object_set_new(o, "target_mode", json_integer(r->target_mode));
	json_object_set_new(o, "run", runmetrics_residual_json(&r->res));
	if (!r->have_base || !r->res.ok || !r->base_res.ok)
		return o;
	json_object_set_new(o, "baseline_dir", json_string(r->base_dir));
	json_object_set_new(o, "baseline_shaper", shaping_json(&r->base_shaping));
	json_object_set_new(o, "baseline", runmetrics_residual_json(&r->base_res));
	ratio = json_array();
	for (int j = 0; j < 2; j++) {
		json_t *g = json_object(), *mr = json_array();
		int t = r->target_mode - 1;

		for (int k = 0; k < r->res.n_modes; k++)
			json_array_append_new(mr, jratio(r->base_res.mode_rms_m[j][k],
							 r->res.mode_rms_m[j][k]));
		json_object_set_new(g, "rms", jratio(r->base_res.rms_m[j], r->res.rms_m[j]));
		json_object_set_new(g, "mode_rms", mr);
		json_object_set_new(g, "target_mode_rms",
				    t >= 0 && t < r->res.n_modes
					? jratio(r->base_res.mode_rms_m[j][t], r->res.mode_rms_m[j][t])
					: json_null());
		json_array_append_new(ratio, g);
	}
	json_object_set_new(o, "reduction", ratio);
	return o;
}

/* [a, b] of two signals, scaled */
static json_t *jpair(const double *v, double scale)
{
	json_t *a = json_array();

	json_array_append_new(a, jnum(v[0] * scale));
	json_array_append_new(a, jnum(v[1] * scale));
	return a;
}

/* "kinematics": the observer with and without foreshortening against the rig. */
static json_t *kinematics_json(const struct report_kinematics *k)
{
	json_t *o = json_object(), *d = json_object();

	json_object_set_new(o, "definition",
			    json_string("the observer replayed over the record with the run's "
					"commands, as it ran and with model.foreshortening the "
					"other way: rig - model RMS of each, and their largest "
					"difference (docs/model.md)"));
	json_object_set_new(o, "observer_foreshortening", json_boolean(k->obs_fs));
	json_object_set_new(o, "plant_foreshortening",
			    k->plant_fs < 0 ? json_null() : json_boolean(k->plant_fs));
	json_object_set_new(o, "replay_matches_observer", json_boolean(k->replay_ok));
	json_object_set_new(o, "move_end_s", jnum(k->move_end_s));
	for (int w = 0; w < 2; w++) {
		/* rms[0] is the run's own kinematics */
		const double *e = k->rms[(w == 0) == k->obs_fs ? 0 : 1];
		json_t *x = json_object();

		json_object_set_new(x, "rms_angle_error_rad", jpair(e, 1));
		json_object_set_new(x, "rms_deflection_error_mm", jpair(e + 2, 1e3));
		json_object_set_new(o, w == 0 ? "foreshortening" : "first_order", x);
	}
	json_object_set_new(d, "max_angle_rad_move", jpair(k->diff_move, 1));
	json_object_set_new(d, "max_deflection_mm_move", jpair(k->diff_move + 2, 1e3));
	json_object_set_new(d, "max_angle_rad", jpair(k->diff_all, 1));
	json_object_set_new(d, "max_deflection_mm", jpair(k->diff_all + 2, 1e3));
	json_object_set_new(o, "difference", d);
	return o;
}

json_t *report_json(const struct report_run *r)
{
	json_t *o = runmetrics_json(&r->m), *run;
	char hash[32];

	if (!o)
		return NULL;
	run = json_object();
	snprintf(hash, sizeof(hash), "%016" PRIx64, r->csv.config_hash);
	json_object_set_new(run, "dir", json_string(r->dir));
	json_object_set_new(run, "name", json_string(r->csv.name));
	json_object_set_new(run, "config_hash", json_string(hash));
	json_object_set_new(run, "start_time", json_string(r->csv.start_time));
	json_object_set_new(run, "rows", json_integer((json_int_t)r->m.rows));
	json_object_set_new(run, "dt_s", jnum(r->m.dt_s));
	json_object_set_new(run, "config",
			    r->cfg_ok ? json_string("config.yaml") : json_string(r->cfg_err));
	if (r->cfg_ok) {
		json_object_set_new(run, "backend",
				    json_string(cfg_backend_name(r->cfg.backend.type)));
		json_object_set_new(run, "payload_kg", jnum(r->cfg.rig.payload_mass_kg));
		json_object_set_new(run, "payload_inertia_kgm2",
				    jnum(r->cfg.rig.payload_inertia_kgm2));
	}
	json_object_set_new(o, "run", run);
	json_object_set_new(o, "record", runrec_json(&r->rec));
	if (r->trk.ok)
		json_object_set_new(o, "tracking", tracking_json(&r->trk));
	if (r->est.have_estimate || r->est.have_truth) {
		const struct metrics_estimation *e = &r->est;
		json_t *x = json_object();

		if (e->have_estimate)
			json_object_update_new(
			    x, json_pack("{s:[o, o], s:[o, o], s:o, s:i}", "innovation_rms_theta_rad",
					 jnum(e->innov_rms[0]), jnum(e->innov_rms[1]),
					 "innovation_rms_defl_m", jnum(e->innov_rms[2]),
					 jnum(e->innov_rms[3]), "nis_mean", jnum(e->nis_mean),
					 "nis_expected", 4));
		if (e->have_truth)
			json_object_update_new(
			    x, json_pack("{s:[o, o], s:[o, o], s:[o, o]}", "tip_error_rms_rad",
					 jnum(e->tip_rms_rad[0]), jnum(e->tip_rms_rad[1]),
					 "observer_tip_error_rms_rad", jnum(e->obs_tip_rms_rad[0]),
					 jnum(e->obs_tip_rms_rad[1]), "observer_model_tip_error_rms_rad",
					 jnum(e->own_tip_rms_rad[0]), jnum(e->own_tip_rms_rad[1])));
		json_object_set_new(o, "estimator", x);
	}
	json_object_set_new(o, "residual", residual_json(r));
	if (r->kin.ok)
		json_object_set_new(o, "kinematics", kinematics_json(&r->kin));
	if (r->paper) {
		json_t *p = json_object();

		json_object_set_new(p, "payload_kg", json_real(r->paper->payload_kg));
		json_object_set_new(p, "source",
				    json_string("Khairudin et al. 2013, Tables 2-4 and §4.1-§4.2"));
		json_object_set_new(p, "diff", json_string("(ours - paper) / |paper| * 100"));
		json_object_set_new(p, "model_vs_simulation", paper_side_json(r, RM_MODEL, 0));
		json_object_set_new(p, "rig_vs_experiment", paper_side_json(r, RM_RIG, 1));
		json_object_set_new(o, "paper", p);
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
