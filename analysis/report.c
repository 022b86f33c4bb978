/*
 * report.c - a run directory characterised: metrics.json, and
 * report.html with the paper's figures redrawn from run.csv by gnuplot
 * (hub angles, gauge deflections, their spectra, model - rig error).
 * Reads only what the run wrote; runs after the experiment, never in it.
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "analysis/fit.h"
#include "config/jnum.h"
#include "analysis/page.h"
#include "analysis/plot.h"
#include "analysis/report.h"
#include "analysis/tables.h"
#include "config/outfile.h"
#include "model/model.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

static int residual(struct report_run *r, double t0_s);
static int kinematics(struct report_run *r);

/*
 * The estimator's and the truth's statistics from run.csv's columns (none:
 * have_* false).  Return: 0 or -ENOMEM.
 */
static int estimation(struct report_run *r)
{
	const double *cols[METRICS_EST_COLS];
	double *buf[METRICS_EST_COLS] = {0};
	int ret = 0;

	for (int i = 0; i < METRICS_EST_COLS; i++) {
		int k = runcsv_col(&r->csv, metrics_estimation_columns[i]);

		if (k >= 0 && r->csv.rows) {
			buf[i] = malloc(r->csv.rows * sizeof(double));
			if (!buf[i]) {
				ret = -ENOMEM;
				goto out;
			}
			for (size_t j = 0; j < r->csv.rows; j++)
				buf[i][j] = runcsv_get(&r->csv, j, k);
		}
		cols[i] = buf[i];
	}
	metrics_estimation(cols, r->csv.rows, &r->est);
out:
	for (int i = 0; i < METRICS_EST_COLS; i++)
		free(buf[i]);
	return ret;
}

int report_load(struct report_run *r, const char *dir, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	int ret;

	memset(r, 0, sizeof(*r));
	if (snprintf(r->dir, sizeof(r->dir), "%s", dir) >= (int)sizeof(r->dir)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	ret = runrec_load(dir, &r->csv, &r->rec, err, errlen);
	if (ret)
		return ret;
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	ret = cfg_load(path, NULL, 0, &r->cfg, r->cfg_err, sizeof(r->cfg_err));
	if (ret == -ENOMEM) { /* a config.yaml that is there, not read: no page without it */
		errmsg(err, errlen, "%s", r->cfg_err);
		runcsv_free(&r->csv);
		return ret;
	}
	r->cfg_ok = ret == 0;
	if (r->cfg_ok)
		r->paper = paper_match(&r->cfg);
	if (r->cfg_ok && r->cfg.control.type != CFG_CONTROL_OPEN)
		tracking_compute(&r->csv, &r->trk); /* a run.csv without the columns: no section */
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	if (estimation(r))
		goto err_oom;
	ret = runmetrics_compute(&r->csv, &r->m, err, errlen);
	if (ret) {
		char msg[CFG_ERR_MAX];

		snprintf(msg, sizeof(msg), "%s", err ? err : "");
		errmsg(err, errlen, "%s/run.csv: %s", dir, msg);
		runcsv_free(&r->csv);
		return ret;
	}
	/* what the model adds: out of memory there would leave a section out unsaid */
	if (residual(r, NAN) || kinematics(r)) {
		runmetrics_free(&r->m);
		goto err_oom;
	}
	return 0;

err_oom:
	errmsg(err, errlen, "%s: out of memory", path);
	runcsv_free(&r->csv);
	return -ENOMEM;
}

/*
 * r->kin: the observer replayed as it ran and with the other kinematics,
 * each against the rig.  Anything that stops a replay (no config.yaml, a
 * record fit cannot read) leaves the section out, but for running out of
 * memory.  Return: 0 or -ENOMEM.
 */
static int kinematics(struct report_run *r)
{
	struct report_kinematics *k = &r->kin;
	struct fit *f;
	double *out;
	char err[CFG_ERR_MAX];
	size_t n;
	int ret;

	memset(k, 0, sizeof(*k));
	if (!r->cfg_ok)
		return 0;
	f = malloc(sizeof(*f));
	if (!f)
		return -ENOMEM;
	ret = fit_load(f, r->dir, NULL, 0, err, sizeof(err));
	if (ret)
		goto free_fit;
	n = f->rec.n;
	out = malloc(2 * n * FIT_SIGNALS * sizeof(double));
	if (!out) {
		ret = -ENOMEM;
		goto err_fit;
	}
	k->obs_fs = f->base.model.foreshortening == CFG_TRUE;
	k->plant_fs = f->base.backend.type != CFG_BACKEND_SIM	       ? -1
		      : f->base.backend.sim.foreshortening == CFG_TRUE ? 1
								       : 0;
	ret = fit_replay(f, NULL, out);
	if (ret)
		goto err_out;
	f->base.model.foreshortening = k->obs_fs ? CFG_FALSE : CFG_TRUE;
	ret = fit_replay(f, NULL, out + n * FIT_SIGNALS);
	if (ret)
		goto err_out;
	k->move_end_s = runmetrics_move_end_s(&r->csv);
	k->replay_ok = true;
	for (int s = 0; s < FIT_SIGNALS; s++) {
		double ss[2] = {0, 0}, dev = 0, peak = 0;

		for (size_t i = 0; i < n; i++) {
			double meas = f->rec.meas[i * FIT_SIGNALS + s],
			       a = out[i * FIT_SIGNALS + s], b = out[(n + i) * FIT_SIGNALS + s],
			       obs = f->rec.model_csv[i * FIT_SIGNALS + s];

			ss[0] += (meas - a) * (meas - a);
			ss[1] += (meas - b) * (meas - b);
			k->diff_all[s] = fmax(k->diff_all[s], fabs(a - b));
			/* the row's time, as the loop ran it */
			if ((double)i * f->rec.period_s <= k->move_end_s)
				k->diff_move[s] = fmax(k->diff_move[s], fabs(a - b));
			dev = isfinite(obs) ? fmax(dev, fabs(obs - a)) : NAN;
			peak = fmax(peak, fabs(obs));
		}
		k->rms[0][s] = sqrt(ss[0] / (double)n);
		k->rms[1][s] = sqrt(ss[1] / (double)n);
		k->replay_ok &= dev <= FIT_REPLAY_REL_TOL * peak + 1e-15;
	}
	k->ok = true;
err_out:
	free(out);
err_fit:
	fit_free(f);
free_fit:
	free(f);
	return ret == -ENOMEM ? ret : 0;
}

/*
 * The coupled modes of @c's observer model at its pose (Hz, ascending), as
 * the shaper is designed from them.  Return: the count, 0 if unknown, or
 * -ENOMEM.
 */
static int model_modes_hz(const struct cfg *c, double *hz)
{
	struct model_mode md[2 * MODEL_MODES_MAX];
	struct model *m = malloc(sizeof(*m));
	char err[CFG_ERR_MAX];
	int n = 0, ret;

	if (!m)
		return -ENOMEM;
	ret = model_init(m, &c->rig, &c->model, c->loop.period_ms * 1e-3, err, sizeof(err));
	if (!ret)
		n = model_damped_modes(m, c->model.pose_theta2_rad, md);
	for (int k = 0; k < n; k++)
		hz[k] = md[k].natural_hz;
	free(m);
	if (ret == -ENOMEM || n == -ENOMEM)
		return -ENOMEM;
	return n > 0 ? n : 0;
}

/*
 * r->res from @t0_s (NAN: the run's own move end), in the bands of r's
 * modes.  Return: 0 (r->res.ok false when there is none), or -ENOMEM.
 */
static int residual(struct report_run *r, double t0_s)
{
	double hz[2 * MODEL_MODES_MAX];
	char err[CFG_ERR_MAX];
	int n = 0, ret;

	if (r->cfg_ok) {
		n = model_modes_hz(&r->cfg, hz);
		if (n < 0)
			return n;
		ret = shaping_design(&r->shaping, &r->cfg, NULL, err, sizeof(err));
		if (ret == -ENOMEM)
			return ret;
		if (ret)
			memset(&r->shaping, 0, sizeof(r->shaping));
	}
	if (!r->target_mode)
		r->target_mode = r->shaping.type != CFG_SHAPER_NONE ? r->shaping.mode : 1;
	ret = runmetrics_residual(&r->csv, hz, n, t0_s, &r->res, err, sizeof(err));
	if (ret == -ENOMEM)
		return ret;
	if (ret)
		memset(&r->res, 0, sizeof(r->res));
	return 0;
}

int report_set_baseline(struct report_run *r, const struct report_run *b, char *err,
			size_t errlen)
{
	double t0 = fmax(runmetrics_move_end_s(&r->csv), runmetrics_move_end_s(&b->csv));
	int ret;

	r->have_base = true;
	snprintf(r->base_dir, sizeof(r->base_dir), "%s", b->dir);
	r->base_shaping = b->shaping;
	if (r->shaping.type == CFG_SHAPER_NONE && b->shaping.type != CFG_SHAPER_NONE)
		r->target_mode = b->shaping.mode;
	if (residual(r, t0)) {
		errmsg(err, errlen, "%s: out of memory", r->dir);
		return -ENOMEM;
	}
	if (!r->res.ok) {
		errmsg(err, errlen, "%s: no residual vibration after the move", r->dir);
		return -EINVAL;
	}
	ret = runmetrics_residual(&b->csv, r->res.mode_hz, r->res.n_modes, r->res.t0_s,
				  &r->base_res, err, errlen);
	if (ret) {
		char msg[CFG_ERR_MAX];

		snprintf(msg, sizeof(msg), "%s", err ? err : "");
		errmsg(err, errlen, "%s: %s", b->dir, msg);
		return ret;
	}
	return 0;
}

void report_free(struct report_run *r)
{
	runmetrics_free(&r->m);
	runcsv_free(&r->csv);
}

const char *report_rig_label(const struct report_run *r)
{
	return r->cfg_ok && r->cfg.backend.type == CFG_BACKEND_SIM ? "rig (simulated)" : "rig";
}

/* ---------------------------------------------------------------------- */
/* metrics.json                                                           */
/* ---------------------------------------------------------------------- */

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

/* ---------------------------------------------------------------------- */
/* Figures                                                                */
/* ---------------------------------------------------------------------- */

enum fig { FIG_INPUT, FIG_ANGLES, FIG_DEFL, FIG_SPECTRA, FIG_ERROR, FIG_TRACK, FIG_N };

static double col(const struct runcsv *c, size_t i, int k)
{
	return k < 0 ? NAN : runcsv_get(c, i, k);
}

static void gp_num(FILE *gp, double v)
{
	if (isfinite(v))
		fprintf(gp, " %.9g", v);
	else
		fputs(" NaN", gp);
}

/* $run: t, cmd1, cmd2, rig and model angles, deflections (mm), model - rig (mrad, mm). */
static void data_run(FILE *gp, const struct runcsv *c)
{
	static const char *const names[] = {
	    "t_s",	  "cmd1_V",	      "cmd2_V",		  "theta1_rad",
	    "theta2_rad", "model_theta1_rad", "model_theta2_rad", "defl1_m",
	    "defl2_m",	  "model_defl1_m",    "model_defl2_m",
	};
	int k[11];

	for (int i = 0; i < 11; i++)
		k[i] = runcsv_col(c, names[i]);
	fputs("$run << EOD\n", gp);
	for (size_t i = 0; i < c->rows; i++) {
		double v[11];

		for (int j = 0; j < 11; j++)
			v[j] = col(c, i, k[j]);
		for (int j = 0; j < 7; j++)
			gp_num(gp, v[j]);
		for (int j = 7; j < 11; j++)
			gp_num(gp, 1e3 * v[j]);
		gp_num(gp, 1e3 * (v[5] - v[3]));
		gp_num(gp, 1e3 * (v[6] - v[4]));
		gp_num(gp, 1e3 * (v[9] - v[7]));
		gp_num(gp, 1e3 * (v[10] - v[8]));
		fputc('\n', gp);
	}
	fputs("EOD\n", gp);
}

static void data_spectrum(FILE *gp, const char *name, const struct spectrum *s)
{
	fprintf(gp, "$%s << EOD\n", name);
	for (size_t k = 1; s->amp && k < s->nbins; k++)
		fprintf(gp, "%.6g %.6g\n", (double)k * s->df_hz, 1e3 * s->amp[k]);
	fputs("EOD\n", gp);
}

static void data_peaks(FILE *gp, const char *name, const struct runmetrics_link *lk)
{
	fprintf(gp, "$%s << EOD\n", name);
	for (int k = 0; k < lk->n_res; k++)
		fprintf(gp, "%.6g %.6g \"%.2f Hz\"\n", lk->resonance_hz[k], lk->resonance_amp_mm[k],
			lk->resonance_hz[k]);
	fputs("EOD\n", gp);
}

static double spec_top_mm(const struct runmetrics *m, int j)
{
	double top = 0;

	for (int s = 0; s < RM_SIDES; s++) {
		const struct spectrum *sp = &m->link[s][j].spec;
		size_t k0 = sp->df_hz > 0 ? (size_t)(m->sopts.fmin_hz / sp->df_hz) : 0;

		for (size_t k = k0; sp->amp && k < sp->nbins; k++)
			if (sp->amp[k] > top)
				top = sp->amp[k];
	}
	return 1e3 * top;
}

/* Closed loop: setpoint, hub angle and tip estimate per joint. */
static int figure_tracking(struct plot *p, const struct report_run *r)
{
	static const char *const names[] = {"t_s",	     "setpoint1_rad", "setpoint2_rad",
					    "theta1_rad",    "theta2_rad",    "tip1_rad",
					    "tip2_rad"};
	FILE *gp = p->gp;
	int k[7], fig;

	for (int i = 0; i < 7; i++)
		k[i] = runcsv_col(&r->csv, names[i]);
	fputs("$trk << EOD\n", gp);
	for (size_t i = 0; i < r->csv.rows; i++) {
		for (int j = 0; j < 7; j++)
			gp_num(gp, col(&r->csv, i, k[j]));
		fputc('\n', gp);
	}
	fputs("EOD\n", gp);
	fig = plot_figure(p, "tracking", 1000, 400);
	fprintf(gp, "set multiplot layout 1,2\nset xlabel 'time (s)'\nset ylabel 'angle (rad)'\n"
		    "set xrange [0:%g]\nset key right center\n",
		r->m.t_s[1]);
	for (int j = 0; j < 2; j++)
		fprintf(gp,
			"set title '(%c) joint %d'\n"
			"plot $trk u 1:%d w steps lt 7 t 'setpoint', $trk u 1:%d w l lt 1 t 'hub', "
			"$trk u 1:%d w l lt 2 t 'tip estimate'\n",
			'a' + j, j + 1, 2 + j, 4 + j, 6 + j);
	fputs("unset multiplot\n", gp);
	return fig;
}

/* The closed loop's table: how each joint followed its setpoint. */
static void tracking_section(FILE *f, const struct report_run *r, const char *fig)
{
	static const char *const heads[] = {"joint", "target (rad)", "overshoot (%)",
					    "settling 2 % (s)", "final error (mrad)",
					    "hub error RMS / max (mrad)",
					    "tip error RMS / max (mrad)"};
	struct table t;

	fputs("<h2>Closed loop: setpoint tracking</h2>\n", f);
	fputs("<p>", f);
	page_printf(f,
		    "Control: %s on the %s, from control: in config.yaml. Errors are "
		    "setpoint minus the hub angle, and minus the tip estimate (hub angle plus "
		    "the observer's tip deflection over the link length). Settling: from the "
		    "start of the setpoint's move to the last exit from ±2 %% of the move "
		    "about the target.",
		    r->cfg.control.type == CFG_CONTROL_LQR ? "LQR on the Kalman estimate"
							    : "PID per joint",
		    r->cfg.control.feedback == CFG_FEEDBACK_TIP ? "tip estimate" : "hub angle");
	fputs("</p>\n", f);
	table_init(&t, "Setpoint tracking", 7);
	table_heads(&t, heads);
	for (int j = 0; j < 2; j++) {
		const struct tracking_joint *q = &r->trk.j[j];
		int row = table_row(&t);

		table_set(&t, row, 0, "%d", j + 1);
		table_set(&t, row, 1, "%+.4f", q->target_rad);
		if (q->moved) {
			table_set(&t, row, 2, "%.2f", q->overshoot_pct);
			table_set(&t, row, 3, q->settled ? "%.3f" : "not settled (%.3f)",
				  q->settling_time_s);
		} else {
			table_set(&t, row, 2, "—");
			table_set(&t, row, 3, "— (held)");
		}
		table_set(&t, row, 4, "%.2f", 1e3 * q->final_error_rad);
		table_set(&t, row, 5, "%.2f / %.2f", 1e3 * q->hub_rms_rad, 1e3 * q->hub_max_rad);
		table_set(&t, row, 6, "%.2f / %.2f", 1e3 * q->tip_rms_rad, 1e3 * q->tip_max_rad);
	}
	table_html(&t, f);
	table_free(&t);
	if (fig)
		page_figure(f, fig, "setpoint tracking",
			    "Setpoints, hub angles and tip estimates");
}

/* The Kalman filter: its innovation, and its tip angles against the sim's truth. */
static void estimator_section(FILE *f, const struct report_run *r)
{
	static const char *const heads[] = {"joint",
					    "innovation RMS, encoder (mrad)",
					    "innovation RMS, gauge (um)",
					    "tip angle error RMS: estimate (mrad)",
					    "open-loop tip estimate (mrad)",
					    "open-loop observer's own tip (mrad)"};
	const struct metrics_estimation *e = &r->est;
	struct table t;

	fputs("<h2>Estimator</h2>\n", f);
	if (e->have_estimate) {
		fputs("<p>", f);
		page_printf(f,
			    "Steady-state Kalman filter on the observer model (estimator: in "
			    "config.yaml). Its normalised innovation squared averages %.3g against "
			    "an expected 4 (the measurements): below 4 the noise it assumes is larger "
			    "than the innovations show, above it smaller.",
			    e->nis_mean);
		fputs("</p>\n", f);
	}
	if (e->have_truth) {
		fputs("<p>", f);
		page_printf(f, "Tip angles against the simulated rig's own (which no sensor "
			       "sees): the estimate's, the open-loop tip estimate's (measured hub "
			       "angle plus the observer's deflection) and the open-loop observer's "
			       "own (its hub angle plus its deflection).");
		fputs("</p>\n", f);
	}
	table_init(&t, "Estimator", 6);
	table_heads(&t, heads);
	for (int j = 0; j < 2; j++) {
		int row = table_row(&t);

		table_set(&t, row, 0, "%d", j + 1);
		table_set(&t, row, 1, e->have_estimate ? "%.3f" : "—", 1e3 * e->innov_rms[j]);
		table_set(&t, row, 2, e->have_estimate ? "%.1f" : "—", 1e6 * e->innov_rms[2 + j]);
		table_set(&t, row, 3, e->have_estimate && e->have_truth ? "%.3f" : "—",
			  1e3 * e->tip_rms_rad[j]);
		table_set(&t, row, 4, e->have_truth ? "%.3f" : "—", 1e3 * e->obs_tip_rms_rad[j]);
		table_set(&t, row, 5, e->have_truth ? "%.3f" : "—", 1e3 * e->own_tip_rms_rad[j]);
	}
	table_html(&t, f);
	table_free(&t);
}

static void figures(struct plot *p, const struct report_run *r, int idx[FIG_N])
{
	const struct runmetrics *m = &r->m;
	FILE *gp = p->gp;
	const char *rig = report_rig_label(r);
	double tmax = m->t_s[1];

	data_run(gp, &r->csv);
	data_spectrum(gp, "sr1", &m->link[RM_RIG][0].spec);
	data_spectrum(gp, "sm1", &m->link[RM_MODEL][0].spec);
	data_spectrum(gp, "sr2", &m->link[RM_RIG][1].spec);
	data_spectrum(gp, "sm2", &m->link[RM_MODEL][1].spec);
	data_peaks(gp, "pr1", &m->link[RM_RIG][0]);
	data_peaks(gp, "pm1", &m->link[RM_MODEL][0]);
	data_peaks(gp, "pr2", &m->link[RM_RIG][1]);
	data_peaks(gp, "pm2", &m->link[RM_MODEL][1]);

	idx[FIG_INPUT] = plot_figure(p, "input", 1000, 260);
	fprintf(gp,
		"set xlabel 'time (s)'\nset ylabel 'command (V)'\nset xrange [0:%g]\n"
		"set key top right\nset title 'Motor commands'\n"
		"plot $run u 1:2 w steps lt 1 t 'joint 1', $run u 1:3 w steps lt 6 t 'joint 2'\n",
		tmax);

	idx[FIG_ANGLES] = plot_figure(p, "angles", 1000, 400);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\nset ylabel 'hub angle (rad)'\n"
		"set xrange [0:%g]\n",
		tmax);
	for (int j = 0; j < 2; j++) {
		double ss = m->link[RM_RIG][j].step.steady_state;

		/* the move is over by mid-record: the right half is empty between 0 and ss */
		fprintf(gp, "set title '(%c) link %d'\nset key right center\n", 'a' + j, j + 1);
		fprintf(gp, "plot $run u 1:%d w l lt 1 t '%s', $run u 1:%d w l lt 2 t 'model'",
			4 + j, rig, 6 + j);
		if (isfinite(ss) && fabs(ss) > 1e-9)
			fprintf(gp, ", %.9g w l lt 7 t '±2 %% band (rig)', %.9g w l lt 7 notitle",
				ss * (1 + METRICS_SETTLING_BAND), ss * (1 - METRICS_SETTLING_BAND));
		fputc('\n', gp);
	}
	fputs("unset multiplot\n", gp);

	idx[FIG_DEFL] = plot_figure(p, "deflections", 1000, 400);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\n"
		"set ylabel 'deflection at the gauge (mm)'\nset xrange [0:%g]\nset key top right\n",
		tmax);
	for (int j = 0; j < 2; j++)
		fprintf(gp,
			"set title '(%c) link %d'\n"
			"plot $run u 1:%d w l lt 1 t '%s', $run u 1:%d w l lt 2 t 'model'\n",
			'a' + j, j + 1, 8 + j, rig, 10 + j);
	fputs("unset multiplot\n", gp);

	idx[FIG_SPECTRA] = plot_figure(p, "spectra", 1000, 400);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'frequency (Hz)'\n"
		"set ylabel 'amplitude (mm)'\nset logscale y\nset format y '10^{%%L}'\n"
		"set xrange [0:%g]\nset key top right\n",
		0.5 / m->dt_s);
	for (int j = 0; j < 2; j++) {
		double top = spec_top_mm(m, j);

		fprintf(gp, "set title '(%c) link %d'\n", 'a' + j, j + 1);
		if (top > 0)
			fprintf(gp, "set yrange [%g:%g]\n", top * 1e-4, top * 3);
		fprintf(gp, "plot $sr%d u 1:2 w l lt 1 t '%s', $sm%d u 1:2 w l lt 2 t 'model'",
			j + 1, rig, j + 1);
		if (m->link[RM_RIG][j].n_res)
			fprintf(gp,
				", $pr%d u 1:2 w p lt 1 pt 7 ps 1.2 notitle, "
				"$pr%d u 1:2:3 w labels left offset 1,0.7 tc rgb '" PLOT_RIG_COLOR
				"' notitle",
				j + 1, j + 1);
		if (m->link[RM_MODEL][j].n_res)
			fprintf(
			    gp,
			    ", $pm%d u 1:2 w p lt 2 pt 9 ps 1.3 notitle, "
			    "$pm%d u 1:2:3 w labels left offset 1,-0.7 tc rgb '" PLOT_MODEL_COLOR
			    "' notitle",
			    j + 1, j + 1);
		fputc('\n', gp);
	}
	fputs("unset multiplot\n", gp);

	idx[FIG_ERROR] = plot_figure(p, "error", 1000, 400);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\nset xrange [0:%g]\n"
		"set key top right\n"
		"set title '(a) hub angles'\nset ylabel 'model - rig (mrad)'\n"
		"plot $run u 1:12 w l lt 1 t 'link 1', $run u 1:13 w l lt 6 t 'link 2'\n"
		"set title '(b) gauge deflections'\nset ylabel 'model - rig (mm)'\n"
		"plot $run u 1:14 w l lt 1 t 'link 1', $run u 1:15 w l lt 6 t 'link 2'\n"
		"unset multiplot\n",
		tmax);
	if (r->trk.ok)
		idx[FIG_TRACK] = figure_tracking(p, r);
}

/* ---------------------------------------------------------------------- */
/* The page                                                               */
/* ---------------------------------------------------------------------- */

static void fact(FILE *f, const char *k, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void fact(FILE *f, const char *k, const char *fmt, ...)
{
	char buf[2048];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(buf, sizeof(buf), fmt, ap);
	va_end(ap);
	fputs("<dt>", f);
	page_text(f, k);
	fputs("</dt><dd>", f);
	page_text(f, buf);
	fputs("</dd>\n", f);
}

static void profile_text(const struct cfg_profile *p, char *out, size_t len)
{
	switch (p->kind) {
	case CFG_PROFILE_ZERO:
		snprintf(out, len, "zero");
		break;
	case CFG_PROFILE_BANGBANG:
		snprintf(out, len, "bang-bang %+g V from %g s, %+g V from %g s, 0 V from %g s",
			 p->amplitude_V, p->start_s, -p->amplitude_V, p->switch_s, p->stop_s);
		break;
	case CFG_PROFILE_SEGMENTS:
		snprintf(out, len, "segments, %d points", p->n_points);
		break;
	case CFG_PROFILE_CSV:
		snprintf(out, len, "CSV %s", p->csv_path);
		break;
	case CFG_PROFILE_STEP:
		snprintf(out, len, "setpoint step to %+g rad at %g s", p->target_rad, p->start_s);
		break;
	case CFG_PROFILE_TRAPEZOID:
		snprintf(out, len, "setpoint trapezoid to %+g rad from %g s over %g s (%g accelerating)",
			 p->target_rad, p->start_s, p->move_s, p->accel_fraction);
		break;
	case CFG_PROFILE_MINJERK:
		snprintf(out, len, "setpoint minimum-jerk move to %+g rad from %g s over %g s",
			 p->target_rad, p->start_s, p->move_s);
		break;
	}
}

static void shaper_text(const struct shaping *sh, char *out, size_t len)
{
	int n;

	if (sh->type == CFG_SHAPER_NONE) {
		snprintf(out, len, "none");
		return;
	}
	n = snprintf(out, len, "%s on mode %d (%.3f Hz, damping ratio %.4f), impulses",
		     cfg_shaper_type_name(sh->type), sh->mode, sh->hz, sh->zeta);
	for (int i = 0; i < sh->disc.n && n > 0 && (size_t)n < len; i++)
		n += snprintf(out + n, len - (size_t)n, " %.4f at %.3f s", sh->disc.amp[i],
			      sh->disc.t_s[i]);
}

static void facts(FILE *f, const struct report_run *r)
{
	const struct cfg *c = &r->cfg;
	char buf[CFG_PATH_MAX + 64];

	fputs("<dl class=\"facts\">\n", f);
	fact(f, "run directory", "%s", r->dir);
	fact(f, "experiment", "%s", r->csv.name[0] ? r->csv.name : "(unnamed)");
	fact(f, "config hash", "%016" PRIx64, r->csv.config_hash);
	fact(f, "started", "%s", r->csv.start_time[0] ? r->csv.start_time : "(unknown)");
	fact(f, "record", "%zu samples every %g ms, %.2f s to %.2f s", r->m.rows, r->m.dt_s * 1e3,
	     r->m.t_s[0], r->m.t_s[1]);
	if (r->cfg_ok) {
		fact(f, "backend", "%s, %s clock", cfg_backend_name(c->backend.type),
		     c->loop.clock == CFG_CLOCK_REAL ? "real" : "virtual");
		fact(f, "payload", "%g kg, %g kg m^2", c->rig.payload_mass_kg,
		     c->rig.payload_inertia_kgm2);
		fact(f, "flexural rigidity EI", "%g, %g N m^2",
		     c->rig.links[0].flexural_rigidity_Nm2, c->rig.links[1].flexural_rigidity_Nm2);
		fact(f, "drive gain", "%g, %g N m/V (viscous %g, %g N m s/rad)",
		     c->rig.drive[0].gain_Nm_per_V, c->rig.drive[1].gain_Nm_per_V,
		     c->rig.drive[0].viscous_Nms_per_rad, c->rig.drive[1].viscous_Nms_per_rad);
		profile_text(&c->profile[0], buf, sizeof(buf));
		fact(f, "joint 1 command", "%s", buf);
		profile_text(&c->profile[1], buf, sizeof(buf));
		fact(f, "joint 2 command", "%s", buf);
		shaper_text(&r->shaping, buf, sizeof(buf));
		fact(f, "input shaper", "%s", buf);
		fact(f, "model", "%d modes per link, %s stiffness, %s damping (zeta %g), %s",
		     c->model.modes_per_link,
		     c->model.stiffness == CFG_STIFFNESS_PAPER ? "paper (29)" : "consistent",
		     c->model.damping == CFG_DAMPING_PAPER ? "paper (30)" : "modal",
		     c->model.damping_ratio,
		     c->model.foreshortening == CFG_TRUE ? "foreshortening"
							 : "first-order kinematics");
		if (c->backend.type == CFG_BACKEND_SIM)
			fact(f, "simulated plant", "%d modes per link, %s",
			     c->backend.sim.modes_per_link,
			     c->backend.sim.foreshortening == CFG_TRUE ? "foreshortening"
								       : "first-order kinematics");
	} else {
		fact(f, "config.yaml", "not read: %s", r->cfg_err);
	}
	fputs("</dl>\n", f);
}

/* One row of the residual table: @label, then total and per-mode values. */
static void residual_row(FILE *f, const char *label, double total, const double *mode, int n,
			 bool ratio, int target)
{
	double scale = ratio ? 1 : 1e6; /* ratios as they are, deflections in um */
	char buf[64];

	fputs("<tr><td>", f);
	page_text(f, label);
	fputs("</td>", f);
	snprintf(buf, sizeof(buf), ratio ? "%.1fx" : "%.2f", total * scale);
	fprintf(f, "<td>%s</td>", isfinite(total) ? buf : "-");
	for (int k = 0; k < n; k++) {
		snprintf(buf, sizeof(buf), ratio ? "%.1fx" : "%.2f", mode[k] * scale);
		fprintf(f, k + 1 == target ? "<td><b>%s</b></td>" : "<td>%s</td>",
			isfinite(mode[k]) ? buf : "-");
	}
	fputs("</tr>\n", f);
}

static void residual_section(FILE *f, const struct report_run *r)
{
	const struct runmetrics_residual *a = &r->res, *b = &r->base_res;
	bool base = r->have_base && b->ok;
	char buf[512];

	if (!a->ok)
		return;
	fputs("<h2>Residual vibration after the move</h2>\n<p class=\"note\">", f);
	shaper_text(&r->shaping, buf, sizeof(buf));
	fprintf(f, "Rig gauge deflection from %.3f s (both commands at their final values) to "
		   "%.3f s: RMS about the mean, and RMS in each coupled mode's band (Parseval "
		   "on one unwindowed FFT; mode k's band runs half way to its neighbours, at "
		   "most %.0f %% either side). Shaper: ",
		a->t0_s, a->t1_s, RUNMETRICS_BAND_REL * 100);
	page_text(f, buf);
	if (base) {
		shaper_text(&r->base_shaping, buf, sizeof(buf));
		fputs(". Baseline ", f);
		page_text(f, r->base_dir);
		fputs(", over the same window, shaper: ", f);
		page_text(f, buf);
	}
	fprintf(f, ". The targeted mode, %d, is in bold.</p>\n<table>\n<tr><th></th><th>all</th>",
		r->target_mode);
	for (int k = 0; k < a->n_modes; k++)
		fprintf(f, "<th>mode %d, %.2f Hz<br>[%.2f, %.2f) Hz</th>", k + 1, a->mode_hz[k],
			a->band_hz[k][0], a->band_hz[k][1]);
	fputs("</tr>\n", f);
	for (int j = 0; j < 2; j++) {
		char label[64];
		double ratio[RUNMETRICS_MODES_MAX];

		snprintf(label, sizeof(label), "gauge %d, this run (um)", j + 1);
		residual_row(f, label, a->rms_m[j], a->mode_rms_m[j], a->n_modes, false,
			     r->target_mode);
		if (!base)
			continue;
		snprintf(label, sizeof(label), "gauge %d, baseline (um)", j + 1);
		residual_row(f, label, b->rms_m[j], b->mode_rms_m[j], a->n_modes, false,
			     r->target_mode);
		for (int k = 0; k < a->n_modes; k++)
			ratio[k] = a->mode_rms_m[j][k] > 0 ? b->mode_rms_m[j][k] / a->mode_rms_m[j][k]
							   : NAN;
		snprintf(label, sizeof(label), "gauge %d, baseline / this run", j + 1);
		residual_row(f, label, a->rms_m[j] > 0 ? b->rms_m[j] / a->rms_m[j] : NAN, ratio,
			     a->n_modes, true, r->target_mode);
	}
	fputs("</table>\n", f);
}

static void spectrum_method(FILE *f, const struct runmetrics *m)
{
	const struct spectrum *s = &m->link[RM_RIG][0].spec;

	if (!s->amp)
		s = &m->link[RM_MODEL][0].spec;
	fputs("<h2>Spectrum: how the resonances are read</h2>\n<p class=\"note\">", f);
	if (m->free_decay)
		page_printf(
		    f,
		    "Signal: the gauge deflection over the free decay, from t = %.2f s "
		    "(the last change of either command) to the end: %zu samples at %g ms. "
		    "A bang-bang move's own harmonics would dominate a whole-record spectrum; "
		    "after the input stops the gauges ring at the system's resonances only. "
		    "Window: rectangular (the decay ends inside the record, so it needs none). ",
		    m->seg_t0_s, m->seg_n, m->dt_s * 1e3);
	else
		page_printf(f,
			    "Signal: the gauge deflection over the whole record (%zu samples at %g "
			    "ms; the input never stays constant for %.1f s, so there is no free "
			    "decay to take). Window: Hann. ",
			    m->seg_n, m->dt_s * 1e3, RUNMETRICS_FREE_MIN_S);
	page_printf(
	    f,
	    "Mean removed; zero-padded to %zu points (%d x the next power of two), a grid "
	    "of %.4f Hz. The record's true resolution is 1 / (%zu x %g ms) = %.3f Hz: the "
	    "padding interpolates, it does not resolve modes closer than that. "
	    "Peaks: local maxima of the unpadded spectrum at or above %g Hz that reach "
	    "%g %% of the largest and %g x the noise floor (the median amplitude), and stand "
	    "%g x above the valley towards higher ground; each is placed on the padded grid "
	    "by a parabola through the log amplitudes (Gaussian interpolation). The first "
	    "two, by frequency, are reported. A damped mode's spectral peak lies slightly "
	    "below its frequency (by 0.5 %% at a damping ratio of 0.1).",
	    s->nfft, m->sopts.pad_factor, s->df_hz, m->seg_n, m->dt_s * 1e3, s->resolution_hz,
	    m->sopts.fmin_hz, 100 * m->sopts.rel_threshold, m->sopts.min_snr,
	    m->sopts.min_prominence);
	fputs("</p>\n", f);
}

static void observer_tables(FILE *f, const struct runmetrics *m)
{
	struct table t;
	static const double scale[RM_ERRS] = {1e3, 1e3, 1e3, 1e3};
	static const char *const heads[] = {"",
					    "hub angle 1 (mrad)",
					    "hub angle 2 (mrad)",
					    "deflection 1 (mm)",
					    "deflection 2 (mm)"};
	static const char *const win_heads[] = {"window (s)",	      "hub angle 1 (mrad)",
						"hub angle 2 (mrad)", "deflection 1 (mm)",
						"deflection 2 (mm)"};

	fputs("<h2>Observer error</h2>\n", f);
	table_init(&t, "Observer error, rig - model, over the whole record", 5);
	table_heads(&t, heads);
	for (int row = 0; row < 2; row++) {
		int r = table_row(&t);

		table_set(&t, r, 0, row == 0 ? "RMS" : "max |error|");
		for (int k = 0; k < RM_ERRS; k++) {
			double v = scale[k] * (row == 0 ? m->err_rms[k] : m->err_max[k]);

			if (isfinite(v))
				table_set(&t, r, 1 + k, k < 2 ? "%.3f" : "%.4f", v);
			else
				table_set(&t, r, 1 + k, "—");
		}
	}
	table_html(&t, f);
	table_free(&t);

	table_init(&t, "", 5);
	snprintf(t.title, sizeof(t.title), "Observer error over time: RMS in %g s windows",
		 m->window_s);
	table_heads(&t, win_heads);
	for (int w = 0; w < m->n_windows; w++) {
		int r = table_row(&t);

		table_set(&t, r, 0, "%.1f-%.1f", m->win_t_s[w] - 0.5 * m->window_s,
			  m->win_t_s[w] + 0.5 * m->window_s);
		for (int k = 0; k < RM_ERRS; k++) {
			double v = scale[k] * m->win_rms[k][w];

			if (isfinite(v))
				table_set(&t, r, 1 + k, k < 2 ? "%.3f" : "%.4f", v);
			else
				table_set(&t, r, 1 + k, "—");
		}
	}
	table_html(&t, f);
	table_free(&t);
}

static void kinematics_section(FILE *f, const struct report_run *r)
{
	static const char *const heads[] = {"observer kinematics", "hub angle 1 (mrad)",
					    "hub angle 2 (mrad)", "deflection 1 (mm)",
					    "deflection 2 (mm)"};
	const struct report_kinematics *k = &r->kin;
	struct table t;

	if (!k->ok)
		return;
	fputs("<h2>Kinematics: axial foreshortening</h2>\n<p class=\"note\">", f);
	page_printf(f, "The observer ran with %s (model.foreshortening: %s)",
		    k->obs_fs ? "each link shortening along its axis as it bends"
			      : "first-order kinematics",
		    k->obs_fs ? "true" : "false");
	if (k->plant_fs >= 0)
		page_printf(f, ", the simulated rig's plant %s (backend.sim.foreshortening: %s)",
			    k->plant_fs ? "with it" : "without it", k->plant_fs ? "true" : "false");
	page_printf(f,
		    ". Replayed over the record with the run's commands%s, and again %s, the "
		    "two observers' hub angles differ by up to %.2f and %.2f mrad during the "
		    "move (to %.2f s) and %.2f and %.2f mrad over the record, their gauge "
		    "deflections by up to %.3f and %.3f mm during the move. Rig - model, "
		    "RMS over the record (docs/model.md):",
		    k->replay_ok ? " (the replay as run is the run's observer)"
				 : " (the replay as run differs from run.csv's observer)",
		    k->obs_fs ? "without foreshortening" : "with it", k->diff_move[0] * 1e3,
		    k->diff_move[1] * 1e3, k->move_end_s, k->diff_all[0] * 1e3,
		    k->diff_all[1] * 1e3, k->diff_move[2] * 1e3, k->diff_move[3] * 1e3);
	fputs("</p>\n", f);
	table_init(&t, "Observer error, rig - model, RMS, with either kinematics", 5);
	table_heads(&t, heads);
	for (int w = 0; w < 2; w++) { /* with foreshortening, then without */
		bool as_run = (w == 0) == k->obs_fs;
		const double *e = k->rms[as_run ? 0 : 1]; /* rms[0]: the run's own */
		int row = table_row(&t);

		table_set(&t, row, 0, "%s%s", w == 0 ? "foreshortening" : "first order",
			  as_run ? " (as run)" : "");
		for (int s = 0; s < 4; s++)
			table_set(&t, row, 1 + s, s < 2 ? "%.3f" : "%.4f", e[s] * 1e3);
	}
	table_html(&t, f);
	table_free(&t);
}

static void paper_section(FILE *f, const struct report_run *r)
{
	struct tables_entry e = {.label = "", .m = &r->m, .paper = r->paper};
	struct table t;

	fputs("<h2>Against the paper</h2>\n<p class=\"note\">", f);
	page_printf(f,
		    "This run is the paper's experiment with a %g kg payload (Khairudin et al. "
		    "2013, §4): Table 1's rig, bang-bang inputs of 0.15 V and 0.03 V, 5 s at "
		    "10 ms. The paper's values are as printed; its Table 3 frequencies sit on the "
		    "0.098 Hz grid of a 1024-point FFT of the 5 s record, whose true resolution is "
		    "0.2 Hz. docs/reproduction.md explains the differences.",
		    r->paper->payload_kg);
	fputs("</p>\n", f);
	tables_steady(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table2(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table3(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table4(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
}

/* The paper's figure numbers for this payload: angles, deflections, spectra, error. */
static const int *paper_figs(const struct paper_case *p)
{
	static const int figs[PAPER_CASES][4] = {{5, 6, 7, 14}, {8, 10, 12, 15}, {9, 11, 13, 16}};

	return p ? figs[p - paper_cases] : NULL;
}

static void caption(char *out, size_t len, const int *figs, int which, const char *text)
{
	if (figs)
		snprintf(out, len, "%s (the paper's Fig. %d).", text, figs[which]);
	else
		snprintf(out, len, "%s.", text);
}

int report_page_text(const struct report_run *r, bool keep_figures, char **html, size_t *len,
		     char *err, size_t errlen)
{
	char cap[512], plot_err[1024] = "";
	char keep_err[CFG_PATH_MAX + 128] = "";
	const int *figs = paper_figs(r->paper);
	int idx[FIG_N] = {0}, ret, plot_ret, keep_ret = 0;
	struct plot p;
	struct table t;
	FILE *f;

	*html = NULL;
	*len = 0;
	plot_ret = plot_begin(&p, plot_err, sizeof(plot_err));
	if (!plot_ret) {
		figures(&p, r, idx);
		plot_ret = plot_run(&p, plot_err, sizeof(plot_err));
		if (!plot_ret && keep_figures)
			keep_ret = plot_keep(&p, r->dir, keep_err, sizeof(keep_err));
	}
	if (plot_ret == -ENOMEM || keep_ret == -ENOMEM) { /* not "no figures": no page */
		plot_end(&p);
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}

	f = page_open(html, len, err, errlen, "flexrig report: %s",
		      r->csv.name[0] ? r->csv.name : r->dir);
	if (!f) {
		plot_end(&p);
		return -ENOMEM;
	}
	runrec_page(f, &r->rec);
	facts(f, r);
	fputs("<h2>Results</h2>\n", f);
	tables_characterisation(&t, &r->m, report_rig_label(r));
	table_html(&t, f);
	table_free(&t);
	if (r->paper)
		paper_section(f, r);
	residual_section(f, r);

	fputs("<h2>Figures</h2>\n", f);
	if (plot_ret) {
		page_no_figures(f, plot_err);
	} else {
		page_figure(f, p.path[idx[FIG_INPUT]], "motor commands",
			    "Motor commands, as run (the paper's Fig. 4 is not in its text)");
		caption(cap, sizeof(cap), figs, 0, "Hub angles, rig and model");
		page_figure(f, p.path[idx[FIG_ANGLES]], "hub angles", cap);
		caption(cap, sizeof(cap), figs, 1,
			"Deflections at the strain gauges, rig and model");
		page_figure(f, p.path[idx[FIG_DEFL]], "gauge deflections", cap);
		caption(cap, sizeof(cap), figs, 2,
			"Amplitude spectra of the gauge deflections, resonances marked");
		page_figure(f, p.path[idx[FIG_SPECTRA]], "deflection spectra", cap);
		caption(cap, sizeof(cap), figs, 3, "Model minus rig");
		page_figure(f, p.path[idx[FIG_ERROR]], "model minus rig", cap);
	}
	if (r->trk.ok)
		tracking_section(f, r, plot_ret ? NULL : p.path[idx[FIG_TRACK]]);
	if (r->est.have_estimate || r->est.have_truth)
		estimator_section(f, r);
	spectrum_method(f, &r->m);
	observer_tables(f, &r->m);
	kinematics_section(f, r);
	plot_end(&p);
	ret = page_finish(f, html, len,
			  "Written by flexrig report " FLEXRIG_VERSION
			  " from run.csv and config.yaml; the numbers are also in metrics.json.",
			  err, errlen);
	if (ret)
		return ret;
	if (keep_ret) {
		errmsg(err, errlen, "%s", keep_err);
		return keep_ret;
	}
	if (plot_ret) {
		errmsg(err, errlen, "%s", plot_err);
		return PAGE_NO_FIGURES;
	}
	return 0;
}

int report_write_page_text(const struct report_run *r, const char *html, size_t len, char *err,
			   size_t errlen)
{
	char path[CFG_PATH_MAX + 32];

	snprintf(path, sizeof(path), "%s/report.html", r->dir);
	return outfile_write(path, html, len, err, errlen);
}
