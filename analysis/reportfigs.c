/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * reportfigs.c - the gnuplot script of a report's figures: run.csv's
 * columns and the spectra as datablocks, then the commands, hub angles,
 * deflections, spectra, rig - model error and, for a closed loop, the
 * setpoint tracking (the paper's Figs. 5-16 redrawn).  plot.c runs it;
 * reportpage.c embeds the figures.
 */
#include <math.h>
#include <stdio.h>

#include "analysis/report_internal.h"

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

/*
 * $run: t, cmd1, cmd2, rig and model angles, deflections (mm), rig - model
 * (mrad, mm): the observer error with the sign of run.csv's err_ columns
 * and the report's tables.
 */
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
		gp_num(gp, 1e3 * (v[3] - v[5]));
		gp_num(gp, 1e3 * (v[4] - v[6]));
		gp_num(gp, 1e3 * (v[7] - v[9]));
		gp_num(gp, 1e3 * (v[8] - v[10]));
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

/* The datablocks every figure plots from: $run, the spectra $sr1..$sm2, the peaks $pr1..$pm2. */
static void data_blocks(FILE *gp, const struct report_run *r)
{
	const struct runmetrics *m = &r->m;

	data_run(gp, &r->csv);
	data_spectrum(gp, "sr1", &m->link[RM_RIG][0].spec);
	data_spectrum(gp, "sm1", &m->link[RM_MODEL][0].spec);
	data_spectrum(gp, "sr2", &m->link[RM_RIG][1].spec);
	data_spectrum(gp, "sm2", &m->link[RM_MODEL][1].spec);
	data_peaks(gp, "pr1", &m->link[RM_RIG][0]);
	data_peaks(gp, "pm1", &m->link[RM_MODEL][0]);
	data_peaks(gp, "pr2", &m->link[RM_RIG][1]);
	data_peaks(gp, "pm2", &m->link[RM_MODEL][1]);
}

/* The motor commands over the record (up to @tmax s). */
static int figure_input(struct plot *p, double tmax)
{
	int fig = plot_figure(p, "input", 1000, 260);

	fprintf(p->gp,
		"set xlabel 'time (s)'\nset ylabel 'command (V)'\nset xrange [0:%g]\n"
		"set key top right\nset title 'Motor commands'\n"
		"plot $run u 1:2 w steps lt 1 t 'joint 1', $run u 1:3 w steps lt 6 t 'joint 2'\n",
		tmax);
	return fig;
}

/* Hub angles, rig and model per link, with the rig's ±2 % settling band. */
static int figure_angles(struct plot *p, const struct runmetrics *m, const char *rig)
{
	FILE *gp = p->gp;
	int fig = plot_figure(p, "angles", 1000, 400);

	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\nset ylabel 'hub angle (rad)'\n"
		"set xrange [0:%g]\n",
		m->t_s[1]);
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
	return fig;
}

/* Gauge deflections, rig and model per link. */
static int figure_deflections(struct plot *p, double tmax, const char *rig)
{
	FILE *gp = p->gp;
	int fig = plot_figure(p, "deflections", 1000, 400);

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
	return fig;
}

/* Link @j's spectra, rig and model, and their resonances marked and labelled. */
static void plot_spectrum(FILE *gp, const struct runmetrics *m, int j, const char *rig)
{
	double top = spec_top_mm(m, j);

	fprintf(gp, "set title '(%c) link %d'\n", 'a' + j, j + 1);
	if (top > 0)
		fprintf(gp, "set yrange [%g:%g]\n", top * 1e-4, top * 3);
	fprintf(gp, "plot $sr%d u 1:2 w l lt 1 t '%s', $sm%d u 1:2 w l lt 2 t 'model'", j + 1, rig,
		j + 1);
	if (m->link[RM_RIG][j].n_res)
		fprintf(gp,
			", $pr%d u 1:2 w p lt 1 pt 7 ps 1.2 notitle, "
			"$pr%d u 1:2:3 w labels left offset 1,0.7 tc rgb '" PLOT_RIG_COLOR
			"' notitle",
			j + 1, j + 1);
	if (m->link[RM_MODEL][j].n_res)
		fprintf(gp,
			", $pm%d u 1:2 w p lt 2 pt 9 ps 1.3 notitle, "
			"$pm%d u 1:2:3 w labels left offset 1,-0.7 tc rgb '" PLOT_MODEL_COLOR
			"' notitle",
			j + 1, j + 1);
	fputc('\n', gp);
}

/* The gauge deflections' amplitude spectra, on a log scale up to Nyquist. */
static int figure_spectra(struct plot *p, const struct runmetrics *m, const char *rig)
{
	FILE *gp = p->gp;
	int fig = plot_figure(p, "spectra", 1000, 400);

	fprintf(gp,
		"set multiplot layout 1,2\nset xlabel 'frequency (Hz)'\n"
		"set ylabel 'amplitude (mm)'\nset logscale y\nset format y '10^{%%L}'\n"
		"set xrange [0:%g]\nset key top right\n",
		0.5 / m->dt_s);
	for (int j = 0; j < 2; j++)
		plot_spectrum(gp, m, j, rig);
	fputs("unset multiplot\n", gp);
	return fig;
}

/* Rig minus model (the observer error): hub angles, then gauge deflections. */
static int figure_error(struct plot *p, double tmax)
{
	int fig = plot_figure(p, "error", 1000, 400);

	fprintf(p->gp,
		"set multiplot layout 1,2\nset xlabel 'time (s)'\nset xrange [0:%g]\n"
		"set key top right\n"
		"set title '(a) hub angles'\nset ylabel 'rig - model (mrad)'\n"
		"plot $run u 1:12 w l lt 1 t 'link 1', $run u 1:13 w l lt 6 t 'link 2'\n"
		"set title '(b) gauge deflections'\nset ylabel 'rig - model (mm)'\n"
		"plot $run u 1:14 w l lt 1 t 'link 1', $run u 1:15 w l lt 6 t 'link 2'\n"
		"unset multiplot\n",
		tmax);
	return fig;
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

void report_figures(struct plot *p, const struct report_run *r, int idx[FIG_N])
{
	const struct runmetrics *m = &r->m;
	const char *rig = report_rig_label(r);

	data_blocks(p->gp, r);
	idx[FIG_INPUT] = figure_input(p, m->t_s[1]);
	idx[FIG_ANGLES] = figure_angles(p, m, rig);
	idx[FIG_DEFL] = figure_deflections(p, m->t_s[1], rig);
	idx[FIG_SPECTRA] = figure_spectra(p, m, rig);
	idx[FIG_ERROR] = figure_error(p, m->t_s[1]);
	if (r->trk.ok)
		idx[FIG_TRACK] = figure_tracking(p, r);
}
