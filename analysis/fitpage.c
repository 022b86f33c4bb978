/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fitpage.c - what `flexrig fit` writes: fit.json (everything, machine
 * readable), fit.yaml (the fitted values in the config's own nesting, to
 * merge into a config) and fit.html (rig against the model before and
 * after, gnuplot figures embedded, the tables).  No fitting here (fit.c).
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/fit.h"
#include "analysis/page.h"
#include "analysis/plot.h"
#include "config/errmsg.h"
#include "config/jbuild.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

static const char *const signal_label[FIT_SIGNALS] = {"hub angle 1", "hub angle 2", "deflection 1",
						      "deflection 2"};
static const char *const signal_unit[FIT_SIGNALS] = {"rad", "rad", "m", "m"};

static bool fitted(const struct fit *f)
{
	return !strcmp(f->status, "converged");
}

/* One fitted parameter: its key, bounds, start, value and how well it is known. */
static json_t *param_json(struct jb *b, const struct fit_param *p)
{
	json_t *q = json_object();

	jb_set_str(b, q, "key", p->key.path);
	jb_set_str(b, q, "given", p->given);
	jb_set_str(b, q, "unit", p->key.unit);
	jb_set(b, q, "lo", jnum(p->lo));
	jb_set(b, q, "hi", jnum(p->hi));
	jb_set(b, q, "initial", jnum(p->x0));
	jb_set(b, q, "start", jnum(p->start));
	jb_set(b, q, "value", jnum(p->x));
	jb_set(b, q, "sigma", jnum(p->sigma));
	jb_set(b, q, "sensitivity", jnum(p->col_norm));
	jb_set(b, q, "at_bound", json_boolean(p->at_bound));
	if (p->zero_ok) /* a friction that may be absent: was one resolved? */
		jb_set(b, q, "none_resolved", json_boolean(fit_param_vanished(p)));
	return q;
}

/* The replay of the run with its own config: does it reproduce run.csv? */
static json_t *replay_json(struct jb *b, const struct fit *f)
{
	json_t *r = json_object();

	jb_set(b, r, "max_abs_diff", jb_vec(b, f->replay_diff, FIT_SIGNALS, 1));
	jb_set(b, r, "reproduces_run", json_boolean(f->replay_ok));
	return r;
}

static json_t *method_json(struct jb *b, const struct fit *f)
{
	json_t *m = json_object();

	jb_set(b, m, "solver",
	       json_string("GSL multifit_nlinear, trust region "
			   "Levenberg-Marquardt, Levenberg scaling, QR"));
	jb_set(b, m, "bounds", json_string("x = lo + (hi - lo) / (1 + exp(-z))"));
	jb_set(b, m, "residual",
	       json_string("(model - rig) / scale, per signal "
			   "and tick; cost = mean square"));
	jb_set(b, m, "substeps", json_integer(f->base.model.substeps));
	return m;
}

json_t *fit_json(const struct fit *f)
{
	struct jb b;
	json_t *o, *ps, *corr, *sig;

	jb_begin(&b);
	o = json_object();
	ps = json_array();
	corr = json_array();
	sig = json_array();
	jb_set_str(&b, o, "run", f->dir);
	jb_set_str(&b, o, "name", f->name);
	jb_set_str(&b, o, "status", f->status);
	jb_set_str(&b, o, "reason", f->reason);
	jb_set(&b, o, "record", runrec_json(&f->recinfo));
	for (int j = 0; j < f->np; j++) {
		jb_push(&b, ps, param_json(&b, &f->p[j]));
		jb_push(&b, corr, jb_vec(&b, f->corr[j], f->np, 1));
	}
	jb_set(&b, o, "params", ps);
	jb_set(&b, o, "correlation", corr);
	for (int s = 0; s < FIT_SIGNALS; s++)
		jb_push(&b, sig, json_string(fit_signal_names[s]));
	jb_set(&b, o, "signals", sig);
	jb_set(&b, o, "scale", jb_vec(&b, f->scale, FIT_SIGNALS, 1));
	jb_set(&b, o, "rms_before", jb_vec(&b, f->rms_before, FIT_SIGNALS, 1));
	jb_set(&b, o, "rms_after", jb_vec(&b, f->rms_after, FIT_SIGNALS, 1));
	jb_set(&b, o, "cost_before", jnum(f->cost_before));
	jb_set(&b, o, "cost_after", jnum(f->cost_after));
	jb_set(&b, o, "ticks", json_integer((json_int_t)f->rec.n));
	jb_set(&b, o, "iterations", json_integer(f->iterations));
	jb_set(&b, o, "passes", json_integer(f->passes));
	jb_set(&b, o, "evaluations", json_integer(f->evaluations));
	jb_set(&b, o, "wall_s", jnum(f->wall_s));
	jb_set(&b, o, "replay", replay_json(&b, f));
	jb_set(&b, o, "method", method_json(&b, f));
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

/* DIR/NAME into @path.  Return: @path. */
static const char *out_path(char *path, size_t len, const char *dir, const char *name)
{
	snprintf(path, len, "%s/%s", dir, name);
	return path;
}

static int write_json(const struct fit *f, const char *dir, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32];
	unsigned long mark = page_mark();
	json_t *o = fit_json(f);
	int ret = page_write_json(out_path(path, sizeof(path), dir, "fit.json"), o, 17, mark, err,
				  errlen);

	json_decref(o);
	return ret;
}

/* The shortest "%g" that reads back as exactly @v. */
static void shortest(double v, char *buf, size_t len)
{
	for (int prec = 15; prec <= 17; prec++) {
		snprintf(buf, len, "%.*g", prec, v);
		if (strtod(buf, NULL) == v)
			return;
	}
}

/* ---------------------------------------------------------------------- */
/* fit.yaml                                                               */
/* ---------------------------------------------------------------------- */

static int write_yaml(const struct fit *f, const char *dir, char *err, size_t errlen)
{
	struct cfg_param keys[FIT_PARAMS_MAX];
	char notes[FIT_PARAMS_MAX][256], path[CFG_PATH_MAX + 32];
	const char *np[FIT_PARAMS_MAX];
	struct cfg *c = malloc(sizeof(*c));
	char *text = NULL;
	size_t len = 0;
	FILE *out = c ? page_stream(&text, &len) : NULL;
	int ret;

	if (!out) {
		free(c);
		errmsg(err, errlen, "%s: out of memory",
		       out_path(path, sizeof(path), dir, "fit.yaml"));
		return -ENOMEM;
	}
	*c = f->base;
	for (int j = 0; j < f->np; j++) {
		const struct fit_param *p = &f->p[j];

		*cfg_param_ptr(c, &p->key) = p->x;
		keys[j] = p->key;
		if (p->at_bound)
			snprintf(notes[j], sizeof(notes[j]),
				 "fitted: %.6g %s, on its bound (no sigma); was %.6g", p->x,
				 p->key.unit, p->x0);
		else
			snprintf(notes[j], sizeof(notes[j]),
				 "fitted: %.6g +- %.2g %s (1 sigma); was %.6g", p->x, p->sigma,
				 p->key.unit, p->x0);
		np[j] = notes[j];
	}
	fprintf(out, "# flexrig fit of %s ('%s', %zu ticks): %d parameter%s\n", f->dir, f->name,
		f->rec.n, f->np, f->np == 1 ? "" : "s");
	fprintf(out, "# RMS model - rig, before -> after:\n");
	for (int s = 0; s < FIT_SIGNALS; s++)
		fprintf(out, "#   %-12s %.4g -> %.4g %s\n", signal_label[s], f->rms_before[s],
			f->rms_after[s], signal_unit[s]);
	fprintf(out, "# weighted cost (mean square) %.4g -> %.4g\n", f->cost_before, f->cost_after);
	fprintf(out, "# Merge into the config: a sequence below (both joints) replaces the "
		     "config's,\n# a mapping's keys replace its keys.  The same as:\n#  ");
	for (int j = 0; j < f->np; j++) {
		char key[sizeof(f->p[j].key.path)], v[32];
		size_t n = 0;

		/* rig.drive[1].gain_Nm_per_V -> rig.drive.1.gain_Nm_per_V: no shell quoting */
		for (const char *q = f->p[j].key.path; *q && n + 1 < sizeof(key); q++)
			if (*q != ']')
				key[n++] = *q == '[' ? '.' : *q;
		key[n] = '\0';
		shortest(f->p[j].x, v, sizeof(v));
		fprintf(out, " --set %s=%s", key, v);
	}
	fputc('\n', out);
	cfg_print_params(c, keys, np, f->np, out);
	free(c);
	ret = page_write_stream(out, &text, &len, out_path(path, sizeof(path), dir, "fit.yaml"),
				err, errlen);
	if (ret == -ENOMEM)
		errmsg(err, errlen, "%s: out of memory", path);
	return ret;
}

/* ---------------------------------------------------------------------- */
/* fit.html                                                               */
/* ---------------------------------------------------------------------- */

static void gp_num(FILE *gp, double v)
{
	if (isfinite(v))
		fprintf(gp, " %.9g", v);
	else
		fputs(" NaN", gp);
}

/* The fitted values, for fit_rig_gains. */
static void fitted_x(const struct fit *f, double x[FIT_PARAMS_MAX])
{
	for (int j = 0; j < f->np; j++)
		x[j] = f->p[j].x;
}

/*
 * $fit: t, then per signal rig, before, after, and the rig as the fitted
 * bridge scale reads it (the same as rig where none is fitted; angles
 * rad, deflections mm).
 */
static void data_fit(FILE *gp, const struct fit *f)
{
	double x[FIT_PARAMS_MAX], g[FIT_SIGNALS];

	fitted_x(f, x);
	fit_rig_gains(f, x, g);
	fputs("$fit << EOD\n", gp);
	for (size_t k = 0; k < f->rec.n; k++) {
		gp_num(gp, (double)k * f->rec.period_s);
		for (int s = 0; s < FIT_SIGNALS; s++) {
			double u = s < 2 ? 1 : 1e3;
			size_t i = k * FIT_SIGNALS + (size_t)s;

			gp_num(gp, u * f->rec.meas[i]);
			gp_num(gp, u * f->out_before[i]);
			gp_num(gp, u * f->out_after[i]);
			gp_num(gp, u * g[s] * f->rec.meas[i]);
		}
		fputc('\n', gp);
	}
	fputs("EOD\n", gp);
}

enum { FIG_ANGLES, FIG_DEFL, FIG_ERR, FIG_N };

/* $fit's first column of signal @s */
#define FIT_COL(s) (2 + 4 * (s))

/* The misfits before (against the record) and fitted (against the record as fitted). */
static void error_plot(FILE *gp, int s0, double u)
{
	static const int lt[2][2] = {{7, 1}, {8, 6}};

	fputs("plot", gp);
	for (int j = 0; j < 2; j++) {
		int c = FIT_COL(s0 + j);

		fprintf(gp,
			"%s $fit u 1:(%g*($%d-$%d)) w l lt %d dt 2 t 'link %d before', "
			"$fit u 1:(%g*($%d-$%d)) w l lt %d t 'link %d fitted'",
			j ? "," : "", u, c + 1, c, lt[j][0], j + 1, u, c + 2, c + 3, lt[j][1],
			j + 1);
	}
	fputc('\n', gp);
}

static void figures(struct plot *p, const struct fit *f, const char *rig, int idx[FIG_N])
{
	FILE *gp = p->gp;
	double tmax = (double)(f->rec.n - 1) * f->rec.period_s, x[FIT_PARAMS_MAX], g[FIT_SIGNALS];

	fitted_x(f, x);
	fit_rig_gains(f, x, g);
	data_fit(gp, f);
	for (int fig = 0; fig < 2; fig++) {
		idx[fig] = plot_figure(p, fig ? "fit-deflections" : "fit-angles", 1000, 400);
		fprintf(gp,
			"set multiplot layout 1,2\nset xlabel 'time (s)'\nset ylabel '%s'\n"
			"set xrange [0:%g]\nset key top right\n",
			fig ? "deflection at the gauge (mm)" : "hub angle (rad)", tmax);
		for (int j = 0; j < 2; j++) {
			int s = 2 * fig + j, c = FIT_COL(s);

			fprintf(gp,
				"set title '(%c) link %d'\n"
				"plot $fit u 1:%d w l lt 1 t '%s', $fit u 1:%d w l lt 7 dt 2 t "
				"'model before', $fit u 1:%d w l lt 2 t 'model fitted'",
				'a' + j, j + 1, c, rig, c + 1, c + 2);
			if (g[s] != 1)
				fprintf(gp, ", $fit u 1:%d w l lt 4 t '%s, fitted m_per_V'", c + 3,
					rig);
			fputc('\n', gp);
		}
		fputs("unset multiplot\n", gp);
	}
	idx[FIG_ERR] = plot_figure(p, "fit-error", 1000, 400);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\nset xrange [0:%g]\n"
		"set key top right\n",
		tmax);
	fputs("set title '(a) hub angles'\nset ylabel 'model - rig (mrad)'\n", gp);
	error_plot(gp, 0, 1e3);
	fputs("set title '(b) gauge deflections'\nset ylabel 'model - rig (mm)'\n", gp);
	error_plot(gp, 2, 1);
	fputs("unset multiplot\n", gp);
}

static void tables(FILE *h, const struct fit *f)
{
	static const char *const param_heads[] = {
	    "key", "unit", "bounds", "run's value", "fitted", "1 sigma", "sigma / value"};
	static const char *const rms_heads[] = {"signal", "unit", "before", "fitted",
						"weight scale"};
	struct table t;

	table_init(&t, "Fitted parameters", 7);
	table_heads(&t, param_heads);
	for (int j = 0; j < f->np; j++) {
		const struct fit_param *p = &f->p[j];
		int r = table_row(&t);

		table_set(&t, r, 0, "%s", p->key.path);
		table_set(&t, r, 1, "%s", p->key.unit[0] ? p->key.unit : "-");
		table_set(&t, r, 2, "%g .. %g", p->lo, p->hi);
		table_set(&t, r, 3, "%.6g", p->x0);
		table_set(&t, r, 4, "%.6g%s", p->x, p->at_bound ? " (at bound)" : "");
		if (isfinite(p->sigma)) {
			table_set(&t, r, 5, "%.2g", p->sigma);
			table_set(&t, r, 6, "%.2g %%", 100 * p->sigma / fabs(p->x));
		} else {
			table_set(&t, r, 5, "-");
			table_set(&t, r, 6, "-");
		}
	}
	snprintf(t.note, sizeof(t.note),
		 "1 sigma from the Jacobian at the solution, scaled by the residual variance "
		 "(docs/fit.md: the residuals are correlated in time, so it is a lower bound).");
	table_html(&t, h);
	table_free(&t);

	table_init(&t, "Model - rig, RMS over the record", 5);
	table_heads(&t, rms_heads);
	for (int s = 0; s < FIT_SIGNALS; s++) {
		int r = table_row(&t);

		table_set(&t, r, 0, "%s", signal_label[s]);
		table_set(&t, r, 1, "%s", signal_unit[s]);
		table_set(&t, r, 2, "%.4g", f->rms_before[s]);
		table_set(&t, r, 3, "%.4g", f->rms_after[s]);
		table_set(&t, r, 4, "%.4g", f->scale[s]);
	}
	{
		int r = table_row(&t);

		table_set(&t, r, 0, "weighted cost");
		table_set(&t, r, 1, "-");
		table_set(&t, r, 2, "%.4g", f->cost_before);
		table_set(&t, r, 3, "%.4g", f->cost_after);
	}
	snprintf(t.note, sizeof(t.note),
		 "Each signal's residual is divided by its weight scale, the RMS of its own "
		 "misfit at the fit (at least one encoder count or 1 um; docs/fit.md); the cost "
		 "is their mean square, before and after with the same weights.");
	table_html(&t, h);
	table_free(&t);

	fit_corr_table(f, "Correlation of the estimates", 4, h);
}

void fit_corr_table(const struct fit *f, const char *title, int digits, FILE *h)
{
	struct table t;

	if (f->np < 2 || f->np >= TABLE_COLS_MAX)
		return;
	table_init(&t, title, f->np + 1);
	table_head(&t, 0, "");
	for (int j = 0; j < f->np; j++)
		table_head(&t, j + 1, f->p[j].key.path);
	for (int i = 0; i < f->np; i++) {
		int r = table_row(&t);

		table_set(&t, r, 0, "%s", f->p[i].key.path);
		for (int j = 0; j < f->np; j++)
			table_set(&t, r, j + 1, "%.*f", digits, f->corr[i][j]);
	}
	table_html(&t, h);
	table_free(&t);
}

static int write_page(const struct fit *f, const char *dir, char *err, size_t errlen)
{
	const char *rig = f->base.backend.type == CFG_BACKEND_SIM ? "rig (simulated)" : "rig";
	char plot_err[1024] = "", path[CFG_PATH_MAX + 32];
	int idx[FIG_N] = {0}, ret, plot_ret;
	char *html = NULL;
	size_t len = 0;
	struct plot p;
	FILE *h;

	plot_ret = plot_begin(&p, plot_err, sizeof(plot_err));
	if (!plot_ret) {
		figures(&p, f, rig, idx);
		plot_ret = plot_run(&p, plot_err, sizeof(plot_err));
	}
	out_path(path, sizeof(path), dir, "fit.html");
	h = plot_ret == -ENOMEM ? NULL /* not "no figures": no page */
				: page_open(&html, &len, err, errlen, "flexrig fit: %s", f->name);
	if (!h) {
		plot_end(&p);
		errmsg(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	runrec_page(h, &f->recinfo);
	fputs("<dl class=\"facts\">\n<dt>run directory</dt><dd>", h);
	page_text(h, f->dir);
	fputs("</dd>\n<dt>record</dt><dd>", h);
	page_printf(h, "%zu ticks every %g ms", f->rec.n, f->rec.period_s * 1e3);
	fputs("</dd>\n<dt>fit</dt><dd>", h);
	page_printf(h, "%s: %d iterations, %d model replays, %.3f s", f->status, f->iterations,
		    f->evaluations, f->wall_s);
	fputs("</dd>\n<dt>replay of the run's observer</dt><dd>", h);
	page_printf(h, "%s (largest difference %.2g rad, %.2g m)",
		    f->replay_ok ? "reproduces run.csv's model columns"
				 : "differs from run.csv's model columns",
		    fmax(f->replay_diff[0], f->replay_diff[1]),
		    fmax(f->replay_diff[2], f->replay_diff[3]));
	fputs("</dd>\n</dl>\n", h);
	tables(h, f);
	fputs("<h2>Figures</h2>\n", h);
	if (plot_ret) {
		page_no_figures(h, plot_err);
	} else {
		page_figure(h, p.path[idx[FIG_ANGLES]], "hub angles",
			    "Hub angles: rig, the model with the run's values and fitted");
		page_figure(h, p.path[idx[FIG_DEFL]], "gauge deflections",
			    "Deflections at the strain gauges: rig, the model before and fitted");
		page_figure(h, p.path[idx[FIG_ERR]], "model minus rig",
			    "Model minus rig, before and fitted");
	}
	plot_end(&p);
	ret = page_close(h, &html, &len,
			 "Written by flexrig fit " FLEXRIG_VERSION
			 " from run.csv and config.yaml; the numbers are also in fit.json.",
			 path, err, errlen);
	if (ret == -ENOMEM)
		errmsg(err, errlen, "%s: out of memory", path);
	if (!ret && plot_ret) {
		errmsg(err, errlen, "%s", plot_err);
		ret = PAGE_NO_FIGURES;
	}
	return ret;
}

int fit_write(const struct fit *f, const char *outdir, char *err, size_t errlen)
{
	int ret = write_json(f, outdir, err, errlen);

	if (ret || !fitted(f))
		return ret;
	ret = write_yaml(f, outdir, err, errlen);
	if (ret)
		return ret;
	return write_page(f, outdir, err, errlen);
}
