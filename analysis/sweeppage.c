/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sweeppage.c - a sweep's page, DIR/report.html: the facts, the paper's
 * Tables 2-4 over the runs (also as DIR/tables.md), the measures plotted
 * against the swept value by gnuplot (with --figures also as
 * DIR/figure-NAME.svg) and the table of runs.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "analysis/page.h"
#include "analysis/plot.h"
#include "analysis/report.h"
#include "analysis/sweep.h"
#include "analysis/sweep_internal.h"
#include "analysis/tables.h"
#include "config/errmsg.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

/* The x of run @r on the plots: the first axis's value (or its index when not numeric). */
static double run_x(const struct sweep *s, const struct sweep_run *r)
{
	const struct sweep_axis *ax = s->has_pay ? &s->pay : &s->par;
	int i = s->has_pay ? r->pi : r->qi;

	return ax->numeric ? ax->num[i] : (double)i;
}

static void gp_num(FILE *gp, double v)
{
	if (isfinite(v))
		fprintf(gp, " %.9g", v);
	else
		fputs(" NaN", gp);
}

/* Column of (link j, side s, quantity q) in a series datablock: 1 is x. */
enum { Q_SS, Q_TS, Q_OS, Q_MAXD, Q_F1, Q_F2, Q_N };
static int qcol(int j, int side, int q)
{
	return 2 + j * (2 * Q_N) + side * Q_N + q;
}

static double qval(const struct runmetrics_link *lk, int q)
{
	switch (q) {
	case Q_SS:
		return lk->step.steady_state;
	case Q_TS:
		return lk->step.settling_time_s;
	case Q_OS:
		return lk->step.overshoot_pct;
	case Q_MAXD:
		return lk->max_deflection_mm;
	case Q_F1:
		return lk->resonance_hz[0];
	default:
		return lk->resonance_hz[1];
	}
}

static double pval(const struct paper_case *p, int j, int which, int q)
{
	switch (q) {
	case Q_SS:
		return p->steady_state_rad[j][which];
	case Q_TS:
		return p->settling_time_s[j][which];
	case Q_OS:
		return p->overshoot_pct[j][which];
	case Q_MAXD:
		return p->max_deflection_mm[j][which];
	case Q_F1:
		return p->mode_hz[j][0][which];
	default:
		return p->mode_hz[j][1][which];
	}
}

/* pairs: rig, model of the same series and quantity */
static const char *const series_colors[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd",
					    "#17becf", "#ff7f0e", "#8c564b", "#e377c2"};

/* $sK: one block per value of the second axis (or one block). $paper: the paper's points. */
static bool sweep_data(FILE *gp, const struct sweep *s)
{
	int nser = s->has_pay && s->has_par ? s->par.n : 1;
	bool any_paper = false;

	for (int k = 0; k < nser; k++) {
		fprintf(gp, "$s%d << EOD\n", k);
		for (int i = 0; i < s->n_runs; i++) {
			const struct sweep_run *r = &s->runs[i];

			if (nser > 1 && r->qi != k)
				continue;
			gp_num(gp, run_x(s, r));
			for (int j = 0; j < 2; j++)
				for (int side = 0; side < 2; side++)
					for (int q = 0; q < Q_N; q++)
						gp_num(gp,
						       r->rep
							   ? qval(&r->rep->m
								       .link[side == 0 ? RM_MODEL
										       : RM_RIG][j],
								  q)
							   : NAN);
			fputc('\n', gp);
		}
		fputs("EOD\n", gp);
	}
	fputs("$paper << EOD\n", gp);
	for (int i = 0; i < s->n_runs; i++) {
		const struct sweep_run *r = &s->runs[i];
		const struct paper_case *p = r->rep ? r->rep->paper : NULL;

		if (!p || !s->has_pay || (s->has_par && r->qi != 0))
			continue;
		any_paper = true;
		gp_num(gp, run_x(s, r));
		for (int j = 0; j < 2; j++)
			for (int which = 0; which < 2; which++)
				for (int q = 0; q < Q_N; q++)
					gp_num(gp, pval(p, j, which, q));
		fputc('\n', gp);
	}
	fputs("EOD\n", gp);
	return any_paper;
}

static void series_title(const struct sweep *s, int k, const char *what, char *out, size_t len)
{
	if (s->has_pay && s->has_par)
		snprintf(out, len, "%s, %s = %s", what, s->par.key, s->par.val[k]);
	else
		snprintf(out, len, "%s", what);
}

/* One two-panel figure of quantities @q[0..nq-1] against the swept value. */
static void sweep_figure(struct plot *p, const struct sweep *s, bool paper, const char *name,
			 const char *ylabel, const int *q, int nq, const char *const *qname)
{
	const struct sweep_axis *ax = s->has_pay ? &s->pay : &s->par;
	int nser = s->has_pay && s->has_par ? s->par.n : 1;
	FILE *gp = p->gp;
	char xl[200];

	plot_figure(p, name, 1100, 420);
	if (s->has_pay)
		snprintf(xl, sizeof(xl), "payload (kg)");
	else
		snprintf(xl, sizeof(xl), "%s", ax->key);
	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel '%s' noenhanced\nset ylabel '%s'\n"
		"set key outside right center vertical\nset offsets graph 0.05, "
		"graph 0.05, graph 0.1, graph 0.1\n",
		xl, ylabel);
	if (!ax->numeric) {
		fputs("set xtics (", gp);
		for (int i = 0; i < ax->n; i++)
			fprintf(gp, "%s'%s' %d", i ? ", " : "", ax->val[i], i);
		fputs(")\n", gp);
	}
	for (int j = 0; j < 2; j++) {
		const char *sep = "";

		fprintf(gp, "set title '(%c) link %d'\nplot ", 'a' + j, j + 1);
		for (int k = 0; k < nser; k++) {
			for (int i = 0; i < nq; i++) {
				const char *rcol = series_colors[(2 * (k * nq + i)) % 8];
				const char *mcol = series_colors[(2 * (k * nq + i) + 1) % 8];
				char t[256], what[96];

				snprintf(what, sizeof(what), "model%s%s", nq > 1 ? " " : "",
					 nq > 1 ? qname[i] : "");
				series_title(s, k, what, t, sizeof(t));
				fprintf(gp,
					"%s$s%d u 1:%d w lp lc rgb '%s' dt 2 pt 9 ps 1.2 lw 1.6 "
					"t '%s'",
					sep, k, qcol(j, 0, q[i]), mcol, t);
				sep = ", ";
				snprintf(what, sizeof(what), "rig%s%s", nq > 1 ? " " : "",
					 nq > 1 ? qname[i] : "");
				series_title(s, k, what, t, sizeof(t));
				fprintf(gp,
					", $s%d u 1:%d w lp lc rgb '%s' dt 1 pt 7 ps 1.0 lw 1.6 "
					"t '%s'",
					k, qcol(j, 1, q[i]), rcol, t);
			}
		}
		if (paper) {
			for (int i = 0; i < nq; i++) {
				fprintf(gp, ", $paper u 1:%d w p lt 3 t 'paper sim%s%s'",
					qcol(j, 0, q[i]), nq > 1 ? " " : "",
					nq > 1 ? qname[i] : "");
				fprintf(gp, ", $paper u 1:%d w p lt 4 t 'paper exp%s%s'",
					qcol(j, 1, q[i]), nq > 1 ? " " : "",
					nq > 1 ? qname[i] : "");
			}
		}
		fputc('\n', gp);
	}
	fputs("unset multiplot\n", gp);
}

static int n_ok(const struct sweep *s)
{
	int n = 0;

	for (int i = 0; i < s->n_runs; i++)
		n += s->runs[i].rep != NULL;
	return n;
}

/* Entries for the comparison tables: the runs that produced metrics. */
static int entries(const struct sweep *s, struct tables_entry *e)
{
	int n = 0;

	for (int i = 0; i < s->n_runs; i++) {
		const struct sweep_run *r = &s->runs[i];

		if (!r->rep)
			continue;
		snprintf(e[n].label, sizeof(e[n].label), "%s", r->label);
		e[n].m = &r->rep->m;
		e[n].paper = r->rep->paper;
		n++;
	}
	return n;
}

static void write_tables(const struct sweep *s, FILE *html, FILE *md)
{
	static struct tables_entry e[SWEEP_RUNS_MAX];
	void (*fn[4])(struct table *, const struct tables_entry *, int,
		      const char *) = {tables_steady, tables_table2, tables_table3, tables_table4};
	char head[160];
	int n = entries(s, e);

	if (s->has_pay && s->has_par)
		snprintf(head, sizeof(head), "payload (kg), %s", s->par.key);
	else
		snprintf(head, sizeof(head), "%s", s->has_pay ? "payload (kg)" : s->par.key);
	for (int k = 0; k < 4; k++) {
		struct table t;

		fn[k](&t, e, n, head);
		if (html)
			table_html(&t, html);
		if (md)
			table_md(&t, md);
		table_free(&t);
	}
}

static void runs_table(const struct sweep *s, FILE *f)
{
	static const char *const heads[] = {"value", "directory", "exit", "wall (s)"};
	struct table t;

	table_init(&t, "Runs", 4);
	table_heads(&t, heads);
	for (int i = 0; i < s->n_runs; i++) {
		const struct sweep_run *r = &s->runs[i];
		int row = table_row(&t);
		const char *base = strrchr(r->dir, '/');

		table_set(&t, row, 0, "%s", r->label);
		table_set(&t, row, 1, "%s", base ? base + 1 : r->dir);
		table_set(&t, row, 2, "%d", r->status);
		table_set(&t, row, 3, "%.2f", r->wall_s);
	}
	snprintf(t.note, sizeof(t.note),
		 "Each directory holds run.csv, summary.json, config.yaml, metrics.json and "
		 "run.log; `flexrig report DIR` draws one run's own page.");
	table_html(&t, f);
	table_free(&t);
}

/* The figures by gnuplot, into @p.  Return: plot_begin's, plot_run's or plot_keep's. */
static int draw_figures(struct plot *p, const struct sweep *s, char *plot_err, size_t len)
{
	static const int q_res[] = {Q_F1, Q_F2}, q_ts[] = {Q_TS}, q_os[] = {Q_OS}, q_d[] = {Q_MAXD},
			 q_ss[] = {Q_SS};
	static const char *const res_names[] = {"mode 1", "mode 2"};
	bool paper;
	int ret = plot_begin(p, plot_err, len);

	if (ret)
		return ret;
	paper = sweep_data(p->gp, s);
	sweep_figure(p, s, paper, "resonances", "resonance frequency (Hz)", q_res, 2, res_names);
	sweep_figure(p, s, paper, "settling", "settling time, 2 % band (s)", q_ts, 1, NULL);
	sweep_figure(p, s, paper, "overshoot", "overshoot (%)", q_os, 1, NULL);
	sweep_figure(p, s, paper, "deflection", "maximum gauge deflection (mm)", q_d, 1, NULL);
	sweep_figure(p, s, paper, "steady", "steady-state hub angle (rad)", q_ss, 1, NULL);
	ret = plot_run(p, plot_err, len);
	if (!ret && s->keep_figures)
		ret = plot_keep(p, s->out, plot_err, len);
	return ret;
}

/* The page's facts: the experiment, what was swept, the runs, the backend. */
static void write_facts(const struct sweep *s, FILE *f)
{
	fputs("<dl class=\"facts\">\n<dt>experiment</dt><dd>", f);
	page_text(f, s->file);
	fputs("</dd>\n<dt>swept</dt><dd>", f);
	if (s->has_pay) {
		page_printf(f, "payload (kg): ");
		for (int i = 0; i < s->pay.n; i++)
			page_printf(f, "%s%s", i ? ", " : "", s->pay.val[i]);
		page_printf(f, " (rig.payload.mass_kg = M, rig.payload.inertia_kgm2 = %g M)",
			    SWEEP_PAYLOAD_INERTIA_PER_KG);
	}
	if (s->has_par) {
		page_printf(f, "%s%s: ", s->has_pay ? "; " : "", s->par.key);
		for (int i = 0; i < s->par.n; i++)
			page_printf(f, "%s%s", i ? ", " : "", s->par.val[i]);
	}
	fputs("</dd>\n", f);
	fprintf(f, "<dt>runs</dt><dd>%d (%d with metrics), %d at a time, %.2f s wall</dd>\n",
		s->n_runs, n_ok(s), s->jobs, s->wall_s);
	fputs(
	    "<dt>backend</dt><dd>sim, virtual clock (a sweep never drives hardware)</dd>\n</dl>\n",
	    f);
}

/* The figures drawn (plot_ret 0), or why there are none. */
static void write_figures(FILE *f, const struct plot *p, int plot_ret, const char *plot_err)
{
	if (plot_ret) {
		page_no_figures(f, plot_err);
		return;
	}
	page_figure(f, p->path[0], "resonance frequencies",
		    "Resonance frequencies of the gauge deflections against the swept value "
		    "(the paper's Table 3).");
	page_figure(f, p->path[1], "settling time",
		    "Settling time of the hub angles, 2 % band (the paper's Table 2).");
	page_figure(f, p->path[2], "overshoot",
		    "Overshoot of the hub angles (the paper's Table 2).");
	page_figure(f, p->path[3], "maximum deflection",
		    "Maximum deflection at the strain gauges (the paper's Table 4).");
	page_figure(f, p->path[4], "steady state",
		    "Steady-state hub angles (the paper's §4.1-§4.2).");
}

int sweep_write_page(const struct sweep *s, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 32], plot_err[1024] = "";
	struct plot p;
	int plot_ret, ret;
	char *html = NULL;
	size_t len = 0;
	FILE *f;

	plot_ret = draw_figures(&p, s, plot_err, sizeof(plot_err));
	if (plot_ret == -ENOMEM) { /* not "no figures": no page */
		plot_end(&p);
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	f = page_open(&html, &len, err, errlen, "flexrig sweep: %s over %s%s%s", s->base.name,
		      s->has_pay ? "payload" : s->par.key, s->has_pay && s->has_par ? " and " : "",
		      s->has_pay && s->has_par ? s->par.key : "");
	if (!f) {
		plot_end(&p);
		return -ENOMEM;
	}
	write_facts(s, f);
	fputs("<h2>Tables</h2>\n", f);
	write_tables(s, f, NULL);
	fputs("<h2>Figures</h2>\n", f);
	write_figures(f, &p, plot_ret, plot_err);
	fputs("<h2>Runs</h2>\n", f);
	runs_table(s, f);
	fputs("<p class=\"note\">Metrics as in <code>flexrig report</code>: steady state = mean of "
	      "the last 10 % of the record; settling = last entry into ±2 % of |steady state|; "
	      "resonances = the first two peaks of the gauge deflection's spectrum over the free "
	      "decay after the input (rectangular window, zero-padded x8, Gaussian "
	      "interpolation); each run's metrics.json states its segment, grid and "
	      "resolution.</p>\n",
	      f);
	plot_end(&p);
	snprintf(path, sizeof(path), "%s/report.html", s->out);
	ret = page_close(f, &html, &len, "Written by flexrig sweep " FLEXRIG_VERSION ".", path, err,
			 errlen);
	if (ret)
		return ret;
	if (plot_ret) {
		errmsg(err, errlen, "%s", plot_err);
		return plot_ret;
	}
	return 0;
}

int sweep_write_tables_md(const struct sweep *s)
{
	char path[CFG_PATH_MAX + 32], *text = NULL;
	size_t len = 0;
	FILE *f = page_stream(&text, &len);

	if (!f)
		return -ENOMEM;
	write_tables(s, NULL, f);
	snprintf(path, sizeof(path), "%s/tables.md", s->out);
	return page_write_stream(f, &text, &len, path, NULL, 0);
}
