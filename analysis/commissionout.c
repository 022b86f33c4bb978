/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commissionout.c - what `flexrig commission` leaves in DIR:
 * commissioned.yaml (the file with its --set and the identified values in
 * place), the confirming closed-loop step run on it, commission.json and
 * commission.html (analysis/page.c's page, gnuplot figures).
 * docs/commission.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/commission.h"
#include "analysis/page.h"
#include "analysis/plot.h"
#include "analysis/report.h"
#include "analysis/runrec.h"
#include "config/exitcode.h"
#include "config/jbuild.h"

#include "version.h" /* FLEXRIG_VERSION */

/* the closed-loop targets the confirming step must meet (docs/commission.md) */
#define TARGET_OVERSHOOT_PCT 5.0
#define TARGET_SETTLING_S    2.0
#define TARGET_FINAL_RAD     1e-3
/* the confirming step runs the file's duration, and at least this: the
 * last 1-2 mrad of the final error are the integral action's, which a
 * 1.6 s reference model and a slow integral (config/paper-lqr.yaml) have
 * not removed in its 4 s (docs/commission.md) */
#define CONFIRM_MIN_S 10.0

static bool identified(const struct commission *c)
{
	return c->fit && !c->fit_code && !strcmp(c->fit->status, "converged");
}

/*
 * The sim's hidden knobs are relative to the rig's values (hal/sim.c,
 * sim_truth): with the identified values in rig:, they are re-expressed
 * so that the plant stays the one commissioned, joint by joint and link
 * by link.
 */
static void keep_sim_truth(struct commission *c, struct cfg *y)
{
	const struct cfg *b = &c->base;
	struct cfg_sim *ys = &y->backend.sim;
	const struct cfg_sim *bs = &b->backend.sim;
	double rg[CFG_JOINTS], re[CFG_JOINTS];

	if (b->backend.type != CFG_BACKEND_SIM)
		return;
	if (bs->payload_mass_kg < 0)
		ys->payload_mass_kg = b->rig.payload_mass_kg;
	if (bs->payload_inertia_kgm2 < 0)
		ys->payload_inertia_kgm2 = b->rig.payload_inertia_kgm2;
	for (int j = 0; j < CFG_JOINTS; j++) {
		rg[j] = b->rig.drive[j].gain_Nm_per_V / y->rig.drive[j].gain_Nm_per_V;
		re[j] =
		    b->rig.links[j].flexural_rigidity_Nm2 / y->rig.links[j].flexural_rigidity_Nm2;
		ys->hub_viscous_Nms_per_rad[j] =
		    fmax(0, b->rig.drive[j].viscous_Nms_per_rad + bs->hub_viscous_Nms_per_rad[j] -
				y->rig.drive[j].viscous_Nms_per_rad);
		ys->hub_coulomb_Nm[j] = fmax(0, b->rig.drive[j].coulomb_Nm + bs->hub_coulomb_Nm[j] -
						    y->rig.drive[j].coulomb_Nm);
	}
	for (int j = 0; j < CFG_JOINTS; j++) {
		ys->drive_gain_scale[j] = bs->drive_gain_scale[j] * rg[j];
		ys->ei_scale[j] = bs->ei_scale[j] * re[j];
	}
}

int comm_write_yaml(struct commission *c)
{
	const struct fit *f = c->fit;
	struct cfg *y = malloc(sizeof(*y));
	char notes[FIT_PARAMS_MAX][192], path[CFG_PATH_MAX + 32], err[CFG_PATH_MAX + 256];
	const char *np[FIT_PARAMS_MAX];
	struct cfg_param keys[FIT_PARAMS_MAX];
	char *buf = NULL;
	size_t len = 0;
	FILE *o;
	int ret;

	if (!y)
		return 1;
	*y = c->base;
	for (int j = 0; j < f->np; j++) {
		*cfg_param_ptr(y, &f->p[j].key) = f->p[j].x;
		keys[j] = f->p[j].key;
		snprintf(notes[j], sizeof(notes[j]),
			 "identified: %.6g +- %.2g %s (1 sigma)%s; the file said %.6g", f->p[j].x,
			 f->p[j].sigma, f->p[j].key.unit,
			 fit_param_vanished(&f->p[j]) ? ", none resolved" : "", f->p[j].x0);
		np[j] = notes[j];
	}
	keep_sim_truth(c, y);
	/* the controller the confirming step runs, designed as its init will,
	 * and its margins checked against the file's minimums */
	if (lqg_design_margins(y, &c->margins, c->design_err, sizeof(c->design_err)) == -ENOMEM) {
		free(y);
		fprintf(stderr, "flexrig: commission: out of memory for the design\n");
		return 1;
	}
	o = page_stream(&buf, &len);
	if (!o) {
		free(y);
		return 1;
	}
	fprintf(o, "# commissioned.yaml - %s", c->file);
	for (int i = 0; i < c->n_sets; i++)
		fprintf(o, " --set %s=%s", c->sets[i].key, c->sets[i].value);
	fprintf(o,
		"\n# with the values identified by flexrig commission " FLEXRIG_VERSION
		" over %d excitation experiments\n# (commission.json); run it: flexrig run "
		"%s/commissioned.yaml\n",
		f->rec.nseg, c->out);
	if (c->base.backend.type == CFG_BACKEND_SIM)
		fprintf(o, "# backend.sim's hidden knobs are re-expressed against the identified "
			   "values so that\n# the plant stays the one commissioned\n");
	cfg_print_noted(y, keys, np, f->np, o);
	snprintf(path, sizeof(path), "%s/commissioned.yaml", c->out);
	ret = page_write_stream(o, &buf, &len, path, err, sizeof(err));
	free(y);
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		return exit_for_output(ret);
	}
	return 0;
}

/* The step's verdict per joint: the targets met.  @why says which is missed. */
static bool step_ok(const struct tracking *t, char *why, size_t len)
{
	for (int j = 0; j < CFG_JOINTS; j++) {
		const struct tracking_joint *q = &t->j[j];
		double os = q->truth ? q->true_overshoot_pct : q->overshoot_pct;
		double ts = q->truth ? q->true_settling_time_s : q->settling_time_s;
		double fe = q->truth ? q->true_final_error_rad : q->final_error_rad;
		bool settled = q->truth ? q->true_settled : q->settled;

		if (!q->moved)
			continue;
		if (!(os <= TARGET_OVERSHOOT_PCT) || !settled || !(ts <= TARGET_SETTLING_S) ||
		    !(fabs(fe) <= TARGET_FINAL_RAD)) {
			snprintf(
			    why, len,
			    "joint %d: overshoot %.2f %% (at most %g), 2 %% settling %.2f s (at "
			    "most %g)%s, final error %.3g mrad (at most %g)",
			    j + 1, os, TARGET_OVERSHOOT_PCT, ts, TARGET_SETTLING_S,
			    settled ? "" : ", not settled", 1e3 * fe, 1e3 * TARGET_FINAL_RAD);
			return false;
		}
	}
	return true;
}

int comm_confirm(struct commission *c)
{
	char cfgpath[CFG_PATH_MAX + 32], err[CFG_ERR_MAX + 256];
	struct runcsv csv;
	struct runrec info;
	double wall;
	int ret;

	if (c->base.control.type == CFG_CONTROL_OPEN) {
		snprintf(c->confirm_note, sizeof(c->confirm_note),
			 "no confirming step: the file has no controller (control.type open)");
		return 0;
	}
	if (c->design_err[0]) {
		snprintf(c->confirm_note, sizeof(c->confirm_note),
			 "no confirming step: the controller designed on the identified model is "
			 "refused: %s",
			 c->design_err);
		fprintf(stderr, "flexrig: commission: %s\n", c->confirm_note);
		return 1;
	}
	snprintf(cfgpath, sizeof(cfgpath), "%s/commissioned.yaml", c->out);
	snprintf(c->confirm_dir, sizeof(c->confirm_dir), "%.*s/confirm",
		 (int)sizeof(c->confirm_dir) - 16, c->out);
	if (!c->quiet)
		fprintf(stderr, "commission: the confirming step on commissioned.yaml\n");
	c->confirm_status = comm_run_child(c, cfgpath, c->confirm_dir, "confirm",
					   fmax(c->base.loop.duration_s, CONFIRM_MIN_S), &wall);
	c->confirm_ran = true;
	if (c->tty && !c->quiet)
		fputc('\n', stderr);
	if (c->interrupted)
		return 128 + c->interrupted;
	if (c->confirm_status) {
		snprintf(c->confirm_note, sizeof(c->confirm_note),
			 "the confirming run failed (exit %d): see %s/run.log", c->confirm_status,
			 c->confirm_dir);
		fprintf(stderr, "flexrig: commission: %s\n", c->confirm_note);
		return 1;
	}
	ret = runrec_load(c->confirm_dir, &csv, &info, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		return 1;
	}
	ret = tracking_compute(&csv, &c->trk);
	runcsv_free(&csv);
	if (ret) {
		snprintf(c->confirm_note, sizeof(c->confirm_note),
			 "the confirming run has no setpoints to measure");
		return 0;
	}
	if (!step_ok(&c->trk, c->confirm_note, sizeof(c->confirm_note))) {
		fprintf(stderr, "flexrig: commission: the confirming step misses the targets: %s\n",
			c->confirm_note);
		return 1;
	}
	snprintf(c->confirm_note, sizeof(c->confirm_note), "meets the targets");
	return 0;
}

static json_t *exp_json(struct jb *b, const struct commission *c, const struct comm_exp *e)
{
	json_t *o = json_object();

	jb_set_str(b, o, "name", e->name);
	jb_set_str(b, o, "dir", e->dir);
	jb_set(b, o, "held_back", json_boolean(e->held_back));
	jb_set(b, o, "duration_s", jnum(e->duration_s));
	jb_set(b, o, "amplitude_V", jb_vec(b, e->amp_V, CFG_JOINTS, 1));
	jb_set(b, o, "predicted_peak_rad", jb_vec(b, e->peak_rad, CFG_JOINTS, 1));
	jb_set(b, o, "predicted_peak_rate_rad_per_s", jb_vec(b, e->peak_rate, CFG_JOINTS, 1));
	jb_set(b, o, "predicted_peak_deflection_m", jb_vec(b, e->peak_defl_m, CFG_JOINTS, 1));
	jb_set(b, o, "exit", json_integer(e->status));
	jb_set(b, o, "wall_s", jnum(e->wall_s));
	if (e->held_back && c->v_n) {
		jb_set(b, o, "rms_identified", jb_vec(b, e->rms_valid, FIT_SIGNALS, 1));
		jb_set(b, o, "rms_file", jb_vec(b, e->rms_file, FIT_SIGNALS, 1));
	}
	return o;
}

static const char *status_of(const struct commission *c, int code)
{
	if (c->interrupted)
		return "interrupted";
	if (!c->fit || (c->fit_code && !c->fit->evaluations && !c->refusal[0]))
		return code ? "failed" : "planned";
	if (c->fit_code == EXIT_DATAERR)
		return "refused";
	if (c->fit_code)
		return "failed";
	return code ? "not confirmed" : "commissioned";
}

static json_t *comm_report_json(const struct commission *c, int code)
{
	struct jb b;
	json_t *o, *ex = json_array(), *sets = json_array();
	double rig = 0;

	jb_begin(&b);
	o = json_object();
	jb_set_str(&b, o, "file", c->file);
	jb_set_str(&b, o, "out", c->out);
	jb_set_str(&b, o, "status", status_of(c, code));
	jb_set_str(&b, o, "reason", c->refusal[0] ? c->refusal : c->confirm_note);
	jb_set(&b, o, "exit", json_integer(code));
	for (int i = 0; i < c->n_sets; i++) {
		char kv[512];

		snprintf(kv, sizeof(kv), "%s=%s", c->sets[i].key, c->sets[i].value);
		jb_push(&b, sets, json_string(kv));
	}
	jb_set(&b, o, "sets", sets);
	for (int i = 0; i < c->n_exp; i++) {
		jb_push(&b, ex, exp_json(&b, c, &c->exp[i]));
		rig += c->exp[i].duration_s;
	}
	jb_set(&b, o, "experiments", ex);
	jb_set(&b, o, "rig_time_s", jnum(rig));
	if (c->fit && c->fit->evaluations)
		jb_set(&b, o, "identification", fit_json(c->fit));
	if (c->seed_evals) { /* the start from the gauges' spectra (commissionseed.c) */
		json_t *q = json_object();

		jb_set(&b, q, "distance_file", jnum(c->seed_d0));
		jb_set(&b, q, "distance_start", jnum(c->seed_d));
		jb_set(&b, q, "model_runs", json_integer(c->seed_evals));
		jb_set(&b, q, "wall_s", jnum(c->seed_wall_s));
		jb_set(&b, o, "start", q);
	}
	if (c->margins.valid)
		jb_set(&b, o, "margins", lqg_margins_json(&c->margins));
	else if (c->design_err[0])
		jb_set(&b, o, "margins", json_pack("{s:s}", "error", c->design_err));
	if (c->confirm_ran) {
		json_t *q = json_object();

		jb_set_str(&b, q, "dir", c->confirm_dir);
		jb_set(&b, q, "exit", json_integer(c->confirm_status));
		jb_set_str(&b, q, "verdict", c->confirm_note);
		if (c->trk.ok)
			jb_set(&b, q, "tracking", tracking_json(&c->trk));
		jb_set(&b, o, "confirm", q);
	} else if (c->confirm_note[0]) {
		jb_set_str(&b, o, "confirm_note", c->confirm_note);
	}
	jb_set(&b, o, "wall_s", jnum(c->wall_s));
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

/* A bridge's scale is among the identified: the measured deflections are read with it. */
static bool bridge_fitted(const struct fit *f)
{
	for (int j = 0; f && j < f->np; j++)
		if (f->p[j].gauge >= 0)
			return true;
	return false;
}

/* The held-back experiment and the confirming step, as gnuplot datablocks and figures. */
static void figures(struct plot *p, const struct commission *c, int idx[3])
{
	FILE *gp = p->gp;

	idx[0] = idx[1] = idx[2] = -1;
	if (c->v_n) {
		fputs("$v << EOD\n", gp);
		for (size_t k = 0; k < c->v_n; k++) {
			fprintf(gp, "%.4f", (double)k * c->v_period_s);
			for (int s = 0; s < FIT_SIGNALS; s++)
				fprintf(gp, " %.6g %.6g %.6g", c->v_meas[k * FIT_SIGNALS + s],
					c->v_pred[k * FIT_SIGNALS + s],
					c->v_file[k * FIT_SIGNALS + s]);
			fputc('\n', gp);
		}
		fputs("EOD\n", gp);
		for (int fig = 0; fig < 2; fig++) {
			idx[fig] = plot_figure(p, fig ? "validate-deflections" : "validate-angles",
					       1000, 400);
			fprintf(
			    gp,
			    "set multiplot layout 1,2\nset xlabel 'time (s)'\nset ylabel '%s'\n",
			    fig ? "deflection at the gauge (m)" : "hub angle (rad)");
			for (int j = 0; j < 2; j++) {
				int col = 2 + 3 * (2 * fig + j);

				fprintf(gp,
					"set title '(%c) link %d'\nplot $v u 1:%d w l lt 1 t "
					"'measured', $v u 1:%d w l lt 2 t 'identified model', $v u "
					"1:%d w l lt 7 dt 2 t 'the file''s model'\n",
					'a' + j, j + 1, col, col + 1, col + 2);
			}
			fputs("unset multiplot\n", gp);
		}
	}
	if (c->confirm_ran && !c->confirm_status) {
		struct runcsv csv;
		struct runrec info;
		char err[CFG_ERR_MAX + 256];

		if (runrec_load(c->confirm_dir, &csv, &info, err, sizeof(err)))
			return;
		int kt = runcsv_col(&csv, "t_s");
		int kh[2] = {runcsv_col(&csv, "theta1_rad"), runcsv_col(&csv, "theta2_rad")};
		int ks[2] = {runcsv_col(&csv, "setpoint1_rad"), runcsv_col(&csv, "setpoint2_rad")};
		int ktr[2] = {runcsv_col(&csv, "true_theta1_rad"),
			      runcsv_col(&csv, "true_theta2_rad")};

		if (kt >= 0 && kh[0] >= 0 && kh[1] >= 0 && ks[0] >= 0 && ks[1] >= 0) {
			fputs("$s << EOD\n", gp);
			for (size_t r = 0; r < csv.rows; r++) {
				fprintf(gp, "%.4f", runcsv_get(&csv, r, kt));
				for (int j = 0; j < 2; j++)
					fprintf(gp, " %.6g %.6g %.6g", runcsv_get(&csv, r, ks[j]),
						runcsv_get(&csv, r, kh[j]),
						ktr[j] >= 0 ? runcsv_get(&csv, r, ktr[j]) : NAN);
				fputc('\n', gp);
			}
			fputs("EOD\n", gp);
			idx[2] = plot_figure(p, "confirm", 1000, 400);
			fputs("set multiplot layout 1,2\nset xlabel 'time (s)'\n"
			      "set ylabel 'hub angle (rad)'\n",
			      gp);
			for (int j = 0; j < 2; j++)
				fprintf(
				    gp,
				    "set title '(%c) joint %d'\nplot $s u 1:%d w l lt 7 dt 2 t "
				    "'setpoint', $s u 1:%d w l lt 1 t 'encoder', $s u 1:%d w l lt "
				    "2 t 'true hub'\n",
				    'a' + j, j + 1, 2 + 3 * j, 3 + 3 * j, 4 + 3 * j);
			fputs("unset multiplot\n", gp);
		}
		runcsv_free(&csv);
	}
}

static void tables(FILE *h, const struct commission *c)
{
	static const char *const ph[] = {"key",	       "unit",	  "the file's",
					 "identified", "1 sigma", "sigma %"};
	static const char *const vh[] = {"signal", "unit", "the file's model", "identified model"};
	static const char *const sig[] = {"hub angle 1", "hub angle 2", "deflection 1",
					  "deflection 2"};
	const struct fit *f = c->fit;
	struct table t;

	table_init(&t, "Identified parameters", 6);
	table_heads(&t, ph);
	for (int j = 0; j < f->np; j++) {
		int r = table_row(&t);

		table_set(&t, r, 0, "%s", f->p[j].key.path);
		table_set(&t, r, 1, "%s", f->p[j].key.unit);
		table_set(&t, r, 2, "%.6g", f->p[j].x0);
		table_set(&t, r, 3, "%.6g", f->p[j].x);
		table_set(&t, r, 4, "%.2g", f->p[j].sigma);
		if (fit_param_vanished(&f->p[j]))
			table_set(&t, r, 5, "none resolved");
		else
			table_set(&t, r, 5, "%.3f", 100 * f->p[j].sigma / fabs(f->p[j].x));
	}
	table_html(&t, h);
	table_free(&t);
	fit_corr_table(f, "Correlations of the estimates", 3, h);
	for (int i = 0; i < c->n_exp; i++) {
		const struct comm_exp *e = &c->exp[i];

		if (!e->held_back || !c->v_n)
			continue;
		table_init(&t, "Held-back experiment: model - rig, RMS", 4);
		table_heads(&t, vh);
		for (int s = 0; s < FIT_SIGNALS; s++) {
			int r = table_row(&t);

			table_set(&t, r, 0, "%s", sig[s]);
			table_set(&t, r, 1, "%s", s < 2 ? "rad" : "m");
			table_set(&t, r, 2, "%.4g", e->rms_file[s]);
			table_set(&t, r, 3, "%.4g", e->rms_valid[s]);
		}
		table_html(&t, h);
		table_free(&t);
	}
	if (c->confirm_ran && c->trk.ok) {
		static const char *const sh[] = {"joint", "overshoot %", "2 % settling (s)",
						 "final error (mrad)"};

		table_init(&t, "The confirming step (true hub angles where the rig gives them)", 4);
		table_heads(&t, sh);
		for (int j = 0; j < CFG_JOINTS; j++) {
			const struct tracking_joint *q = &c->trk.j[j];
			int r = table_row(&t);

			table_set(&t, r, 0, "%d", j + 1);
			table_set(&t, r, 1, "%.2f",
				  q->truth ? q->true_overshoot_pct : q->overshoot_pct);
			table_set(&t, r, 2, "%.3f",
				  q->truth ? q->true_settling_time_s : q->settling_time_s);
			table_set(&t, r, 3, "%.3f",
				  1e3 * (q->truth ? q->true_final_error_rad : q->final_error_rad));
		}
		table_html(&t, h);
		table_free(&t);
	}
}

static int write_page(const struct commission *c, char *err, size_t errlen)
{
	char plot_err[1024] = "", path[CFG_PATH_MAX + 32];
	int idx[3] = {-1, -1, -1}, ret, plot_ret;
	char *html = NULL;
	size_t len = 0;
	struct plot p;
	FILE *h;

	plot_ret = plot_begin(&p, plot_err, sizeof(plot_err));
	if (!plot_ret) {
		figures(&p, c, idx);
		plot_ret = plot_run(&p, plot_err, sizeof(plot_err));
	}
	snprintf(path, sizeof(path), "%s/commission.html", c->out);
	h = plot_ret == -ENOMEM
		? NULL
		: page_open(&html, &len, err, errlen, "flexrig commission: %s", c->base.name);
	if (!h) {
		plot_end(&p);
		snprintf(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	fputs("<dl class=\"facts\">\n<dt>file</dt><dd>", h);
	page_text(h, c->file);
	fputs("</dd>\n<dt>experiments</dt><dd>", h);
	page_printf(h, "%d (one held back), at most %.3g V and %.3g V", c->n_exp, c->amp_V[0],
		    c->amp_V[1]);
	fputs("</dd>\n<dt>identification</dt><dd>", h);
	page_printf(h, "%d parameters over %zu ticks: %d iterations, %.2f s", c->fit->np,
		    c->fit->rec.n, c->fit->iterations, c->fit->wall_s);
	fputs("</dd>\n<dt>confirming step</dt><dd>", h);
	page_text(h, c->confirm_note);
	fputs("</dd>\n</dl>\n", h);
	tables(h, c);
	if (c->margins.valid) /* of the controller designed on the identified model */
		report_margins_section(h, &c->margins);
	fputs("<h2>Figures</h2>\n", h);
	if (plot_ret) {
		page_no_figures(h, plot_err);
	} else {
		if (idx[0] >= 0)
			page_figure(h, p.path[idx[0]], "held-back hub angles",
				    "The held-back experiment's hub angles: measured, predicted by "
				    "the identified model and by the file's");
		if (idx[1] >= 0)
			page_figure(h, p.path[idx[1]], "held-back deflections",
				    bridge_fitted(c->fit)
					? "The held-back experiment's gauge deflections, measured "
					  "as the identified bridge scales read them"
					: "The held-back experiment's gauge deflections");
		if (idx[2] >= 0)
			page_figure(h, p.path[idx[2]], "confirming step",
				    "The confirming step on commissioned.yaml");
	}
	plot_end(&p);
	ret = page_close(h, &html, &len,
			 "Written by flexrig commission " FLEXRIG_VERSION
			 "; the numbers are also in commission.json.",
			 path, err, errlen);
	if (!ret && plot_ret) {
		snprintf(err, errlen, "%s", plot_err);
		ret = PAGE_NO_FIGURES;
	}
	return ret;
}

int comm_write_report(struct commission *c, int code)
{
	char path[CFG_PATH_MAX + 32], err[CFG_PATH_MAX + 1024];
	unsigned long mark = page_mark();
	json_t *o = comm_report_json(c, code);
	int ret;

	snprintf(path, sizeof(path), "%s/commission.json", c->out);
	ret = page_write_json(path, o, 17, mark, err, sizeof(err));
	json_decref(o);
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		return exit_for_output(ret);
	}
	if (!identified(c))
		return 0;
	ret = write_page(c, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		return ret == PAGE_NO_FIGURES ? 1 : exit_for_output(ret);
	}
	return 0;
}
