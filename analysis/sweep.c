/*
 * sweep.c - `flexrig sweep FILE --payload L [--param KEY=L]`: the
 * experiment once per value (the product, if both are given), each run a
 * `flexrig run` child process on the simulated rig and the virtual clock,
 * as many at a time as there are online CPUs; then each run's
 * metrics.json and one combined page, DIR/report.html, with the paper's
 * Tables 2-4 over the sweep and the measures plotted against the value.
 *
 * --payload M sets the rig's payload: rig.payload.mass_kg = M and
 * rig.payload.inertia_kgm2 = 5e-3 M (Table 1's maximum, 0.5e-3 kg m^2 at
 * 0.1 kg, scaled with the mass as in the presets).  The simulated plant
 * follows the rig unless the file pins backend.sim.payload_*.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "analysis/sweep.h"
#include "config/cmdline.h"
#include "config/exitcode.h"
#include "config/outfile.h"
#include "analysis/page.h"
#include "analysis/plot.h"
#include "analysis/report.h"
#include "analysis/tables.h"
#include "hal/clock.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

#define SWEEP_VALUES_MAX	     256
#define SWEEP_RUNS_MAX		     256
#define SWEEP_SETS_MAX		     32
#define SWEEP_VALUE_LEN		     64
#define SWEEP_PAYLOAD_INERTIA_PER_KG 5e-3 /* kg m^2 per kg: Table 1's 0.5e-3 at 0.1 kg */

extern char **environ;

/* One axis of the sweep: a key and its values, as typed. */
struct axis {
	char key[128];
	int n;
	char val[SWEEP_VALUES_MAX][SWEEP_VALUE_LEN];
	double num[SWEEP_VALUES_MAX]; /* NAN when not a number */
	bool numeric;
};

struct run {
	int pi, qi; /* indices into the payload and param axes (-1: none) */
	char label[TABLE_CELL_MAX];
	char dir[CFG_PATH_MAX];
	pid_t pid;
	int status; /* exit code, or -1 not run, 128+sig killed */
	double wall_s;
	struct report_run *rep; /* loaded after the run; NULL if it failed */
};

struct sweep {
	const char *file;
	char out[CFG_PATH_MAX];
	struct axis pay, par;
	bool has_pay, has_par;
	struct cfg_override sets[SWEEP_SETS_MAX];
	int n_sets;
	int jobs;
	bool quiet, tty, keep_figures;
	struct run runs[SWEEP_RUNS_MAX];
	int n_runs;
	double wall_s;
	struct cfg base; /* FILE with the user's --set, for the page's facts */
};

static const char usage[] =
    "flexrig sweep FILE [--payload M1,M2,...] [--param KEY=V1,V2,...]\n"
    "                    [--out DIR] [--jobs N] [--set KEY=VALUE]... [--figures] [--quiet]\n"
    "  runs FILE once per value (both axes: every pair) on the simulated rig and the\n"
    "  virtual clock, N at a time (default: online CPUs), and writes DIR/report.html,\n"
    "  DIR/sweep.json, DIR/tables.md and each run's directory with its metrics.json.\n"
    "  --payload M sets rig.payload.mass_kg = M and rig.payload.inertia_kgm2 = 5e-3 M.\n"
    "  --figures also writes each figure as DIR/figure-NAME.svg.";

/* "a,b,c" into @ax.  Return: 0 or -EINVAL with a message on stderr. */
static int parse_list(struct axis *ax, const char *key, const char *list)
{
	const char *p = list;

	snprintf(ax->key, sizeof(ax->key), "%s", key);
	ax->n = 0;
	ax->numeric = true;
	while (*p) {
		const char *comma = strchr(p, ',');
		size_t len = comma ? (size_t)(comma - p) : strlen(p);
		char *end;

		if (ax->n == SWEEP_VALUES_MAX || len == 0 || len >= SWEEP_VALUE_LEN) {
			fprintf(stderr,
				"flexrig: sweep: %s: bad value list '%s' (at most %d values, "
				"none empty)\n",
				key, list, SWEEP_VALUES_MAX);
			return -EINVAL;
		}
		memcpy(ax->val[ax->n], p, len);
		ax->val[ax->n][len] = '\0';
		ax->num[ax->n] = strtod(ax->val[ax->n], &end);
		if (*end || end == ax->val[ax->n] || !isfinite(ax->num[ax->n])) {
			ax->num[ax->n] = NAN;
			ax->numeric = false;
		}
		ax->n++;
		p = comma ? comma + 1 : p + len;
	}
	if (ax->n == 0) {
		fprintf(stderr, "flexrig: sweep: %s: no values\n", key);
		return -EINVAL;
	}
	return 0;
}

/* The overrides of run @r: the user's, then the axes, then sim + virtual clock. */
static int run_overrides(const struct sweep *s, const struct run *r, char kv[][2][160])
{
	int n = 0;

	for (int i = 0; i < s->n_sets; i++) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "%s", s->sets[i].key);
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->sets[i].value);
		n++;
	}
	if (r->pi >= 0) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "rig.payload.mass_kg");
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->pay.val[r->pi]);
		n++;
		snprintf(kv[n][0], sizeof(kv[n][0]), "rig.payload.inertia_kgm2");
		snprintf(kv[n][1], sizeof(kv[n][1]), "%.17g",
			 SWEEP_PAYLOAD_INERTIA_PER_KG * s->pay.num[r->pi]);
		n++;
	}
	if (r->qi >= 0) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "%s", s->par.key);
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->par.val[r->qi]);
		n++;
	}
	/* a sweep never drives hardware, and never waits for the wall clock */
	snprintf(kv[n][0], sizeof(kv[n][0]), "backend.type");
	snprintf(kv[n][1], sizeof(kv[n][1]), "sim");
	n++;
	snprintf(kv[n][0], sizeof(kv[n][0]), "loop.clock");
	snprintf(kv[n][1], sizeof(kv[n][1]), "virtual");
	n++;
	return n;
}

/* Every run's config must load before anything runs.  Return: 0 or EXIT_CONFIG. */
static int check_configs(struct sweep *s)
{
	static struct cfg c;
	char kv[SWEEP_SETS_MAX + 5][2][160], err[CFG_ERR_MAX];

	for (int i = 0; i < s->n_runs; i++) {
		struct cfg_override ov[SWEEP_SETS_MAX + 5];
		int n = run_overrides(s, &s->runs[i], kv);

		for (int k = 0; k < n; k++) {
			ov[k].key = kv[k][0];
			ov[k].value = kv[k][1];
		}
		if (cfg_load(s->file, ov, n, &c, err, sizeof(err))) {
			fprintf(stderr, "flexrig: sweep %s: %s\n", s->runs[i].label, err);
			return EXIT_CONFIG;
		}
		if (i == 0 && s->has_pay && c.backend.sim.payload_mass_kg >= 0)
			fprintf(
			    stderr,
			    "flexrig: sweep: note: %s pins backend.sim.payload_mass_kg = %g kg; "
			    "the simulated plant keeps that payload while the rig's (the model's) "
			    "is swept\n",
			    s->file, c.backend.sim.payload_mass_kg);
	}
	return 0;
}

/* posix_spawn `/proc/self/exe run FILE --out DIR --quiet --set ...` with output in DIR/run.log. */
static int spawn_run(struct sweep *s, struct run *r)
{
	char kv[SWEEP_SETS_MAX + 5][2][160], sets[SWEEP_SETS_MAX + 5][330], log[CFG_PATH_MAX + 16];
	char *argv[8 + 2 * (SWEEP_SETS_MAX + 5)];
	posix_spawn_file_actions_t fa;
	int n = run_overrides(s, r, kv), a = 0, ret;

	argv[a++] = "flexrig";
	argv[a++] = "run";
	argv[a++] = (char *)s->file;
	argv[a++] = "--out";
	argv[a++] = r->dir;
	argv[a++] = "--quiet";
	for (int k = 0; k < n; k++) {
		snprintf(sets[k], sizeof(sets[k]), "%.159s=%.159s", kv[k][0], kv[k][1]);
		argv[a++] = "--set";
		argv[a++] = sets[k];
	}
	argv[a] = NULL;
	ret = outfile_mkdir_p(r->dir, NULL, 0);
	if (ret)
		return ret;
	snprintf(log, sizeof(log), "%s/run.log", r->dir);
	/* each action allocates: one not added would send the run's messages to ours */
	ret = -posix_spawn_file_actions_init(&fa);
	if (!ret)
		ret = -posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
	if (!ret)
		ret = -posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log,
							 O_WRONLY | O_CREAT | O_TRUNC, 0644);
	if (!ret)
		ret = -posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
	if (!ret)
		ret = -posix_spawn(&r->pid, "/proc/self/exe", &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	return ret;
}

static void progress(const struct sweep *s, int done, int running, int failed, double t0,
		     const char *last)
{
	if (s->quiet)
		return;
	if (s->tty) {
		fprintf(stderr, "\r  sweep: %d/%d done, %d running, %d failed, %.1f s  ", done,
			s->n_runs, running, failed, mono_s() - t0);
		if (done == s->n_runs)
			fputc('\n', stderr);
	} else if (last) {
		fprintf(stderr, "sweep: %d/%d done (%s), %d running, %d failed, %.2f s\n", done,
			s->n_runs, last, running, failed, mono_s() - t0);
	}
}

/*
 * Read run @r back and write its metrics.json.  Return: 0, or 1 (a
 * failure, said on stderr).
 */
static int load_run(struct run *r)
{
	char err[CFG_ERR_MAX + 256];

	r->rep = malloc(sizeof(*r->rep));
	if (!r->rep || report_load(r->rep, r->dir, err, sizeof(err)) ||
	    report_write_metrics(r->rep, err, sizeof(err))) {
		fprintf(stderr, "flexrig: sweep %s: %s\n", r->label, r->rep ? err : "no memory");
		if (r->rep)
			report_free(r->rep);
		free(r->rep);
		r->rep = NULL;
		return 1;
	}
	runrec_warn(stderr, r->dir, &r->rep->rec); /* a partial record says so */
	return 0;
}

/* Where run_all is: runs started, running, ended; when each started. */
struct jobs {
	int next, running, done, failed;
	double t0, started[SWEEP_RUNS_MAX];
};

/* Start runs until s->jobs run at once or none is left. */
static void fill_slots(struct sweep *s, struct jobs *j)
{
	while (j->running < s->jobs && j->next < s->n_runs) {
		struct run *r = &s->runs[j->next];
		int ret = spawn_run(s, r);

		j->started[j->next++] = mono_s();
		if (ret) {
			fprintf(stderr, "\nflexrig: sweep %s: cannot start: %s\n", r->label,
				strerror(-ret));
			r->status = -1;
			j->done++;
			j->failed++;
			continue;
		}
		j->running++;
	}
}

/*
 * Run everything, s->jobs at a time, and read each run back as it ends
 * while its successor runs: the cores stay busy, and no pass over all the
 * runs is left for after the last one.  Return: the number of runs that
 * failed or could not be read back.
 */
static int run_all(struct sweep *s)
{
	struct jobs j = {.t0 = mono_s()};
	int unread = 0;

	progress(s, 0, 0, 0, j.t0, NULL);
	fill_slots(s, &j);
	while (j.done < s->n_runs) {
		struct run *r = NULL;
		int status, i;
		pid_t pid;

		if (!j.running) {
			fill_slots(s, &j);
			continue;
		}
		pid = waitpid(-1, &status, 0);
		if (pid < 0) {
			if (errno == EINTR)
				continue;
			break;
		}
		for (i = 0; i < s->n_runs && !r; i++)
			if (s->runs[i].pid == pid)
				r = &s->runs[i];
		if (!r)
			continue;
		r->pid = 0;
		r->wall_s = mono_s() - j.started[r - s->runs];
		r->status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
		j.running--;
		j.done++;
		if (r->status) {
			j.failed++;
			fprintf(stderr, "%sflexrig: sweep %s: exit %d; see %s/run.log\n",
				s->tty && !s->quiet ? "\n" : "", r->label, r->status, r->dir);
		}
		progress(s, j.done, j.running, j.failed, j.t0, r->label);
		fill_slots(s, &j); /* its successor first, then read it back meanwhile */
		if (!r->status)
			unread += load_run(r);
	}
	s->wall_s = mono_s() - j.t0;
	return j.failed + unread;
}

/* ---------------------------------------------------------------------- */
/* The combined page                                                      */
/* ---------------------------------------------------------------------- */

/* The x of run @r on the plots: the first axis's value (or its index when not numeric). */
static double run_x(const struct sweep *s, const struct run *r)
{
	const struct axis *ax = s->has_pay ? &s->pay : &s->par;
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
			const struct run *r = &s->runs[i];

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
		const struct run *r = &s->runs[i];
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
	const struct axis *ax = s->has_pay ? &s->pay : &s->par;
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
		const struct run *r = &s->runs[i];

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
		const struct run *r = &s->runs[i];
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

static int write_page(const struct sweep *s, char *err, size_t errlen)
{
	static const int q_res[] = {Q_F1, Q_F2}, q_ts[] = {Q_TS}, q_os[] = {Q_OS}, q_d[] = {Q_MAXD},
			 q_ss[] = {Q_SS};
	static const char *const res_names[] = {"mode 1", "mode 2"};
	char path[CFG_PATH_MAX + 32], plot_err[1024] = "";
	struct plot p;
	bool paper = false;
	int plot_ret, ret;
	char *html = NULL;
	size_t len = 0;
	FILE *f;

	plot_ret = plot_begin(&p, plot_err, sizeof(plot_err));
	if (!plot_ret) {
		paper = sweep_data(p.gp, s);
		sweep_figure(&p, s, paper, "resonances", "resonance frequency (Hz)", q_res, 2,
			     res_names);
		sweep_figure(&p, s, paper, "settling", "settling time, 2 % band (s)", q_ts, 1,
			     NULL);
		sweep_figure(&p, s, paper, "overshoot", "overshoot (%)", q_os, 1, NULL);
		sweep_figure(&p, s, paper, "deflection", "maximum gauge deflection (mm)", q_d, 1,
			     NULL);
		sweep_figure(&p, s, paper, "steady", "steady-state hub angle (rad)", q_ss, 1, NULL);
		plot_ret = plot_run(&p, plot_err, sizeof(plot_err));
		if (!plot_ret && s->keep_figures)
			plot_ret = plot_keep(&p, s->out, plot_err, sizeof(plot_err));
	}
	if (plot_ret == -ENOMEM) { /* not "no figures": no page */
		plot_end(&p);
		snprintf(err, errlen, "out of memory");
		return -ENOMEM;
	}
	f = page_open(&html, &len, err, errlen, "flexrig sweep: %s over %s%s%s", s->base.name,
		      s->has_pay ? "payload" : s->par.key, s->has_pay && s->has_par ? " and " : "",
		      s->has_pay && s->has_par ? s->par.key : "");
	if (!f) {
		plot_end(&p);
		return -ENOMEM;
	}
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
	fputs("<h2>Tables</h2>\n", f);
	write_tables(s, f, NULL);
	fputs("<h2>Figures</h2>\n", f);
	if (plot_ret) {
		page_no_figures(f, plot_err);
	} else {
		page_figure(
		    f, p.path[0], "resonance frequencies",
		    "Resonance frequencies of the gauge deflections against the swept value "
		    "(the paper's Table 3).");
		page_figure(f, p.path[1], "settling time",
			    "Settling time of the hub angles, 2 % band (the paper's Table 2).");
		page_figure(f, p.path[2], "overshoot",
			    "Overshoot of the hub angles (the paper's Table 2).");
		page_figure(f, p.path[3], "maximum deflection",
			    "Maximum deflection at the strain gauges (the paper's Table 4).");
		page_figure(f, p.path[4], "steady state",
			    "Steady-state hub angles (the paper's §4.1-§4.2).");
	}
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
		snprintf(err, errlen, "%s", plot_err);
		return plot_ret;
	}
	return 0;
}

static int write_tables_md(const struct sweep *s)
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

static int write_sweep_json(const struct sweep *s)
{
	unsigned long mark = page_mark();
	json_t *o = json_object(), *runs = json_array();
	char path[CFG_PATH_MAX + 32], *text;
	int ret;

	json_object_set_new(o, "file", json_string(s->file));
	json_object_set_new(o, "payload_inertia_kgm2_per_kg",
			    json_real(SWEEP_PAYLOAD_INERTIA_PER_KG));
	json_object_set_new(o, "jobs", json_integer(s->jobs));
	json_object_set_new(o, "wall_s", json_real(s->wall_s));
	for (int i = 0; i < s->n_runs; i++) {
		const struct run *r = &s->runs[i];
		json_t *ro = json_object();

		json_object_set_new(ro, "label", json_string(r->label));
		json_object_set_new(ro, "dir", json_string(r->dir));
		if (r->pi >= 0)
			json_object_set_new(ro, "payload_kg", json_real(s->pay.num[r->pi]));
		if (r->qi >= 0) {
			json_t *pv = json_object();

			json_object_set_new(pv, s->par.key, json_string(s->par.val[r->qi]));
			json_object_set_new(ro, "param", pv);
		}
		json_object_set_new(ro, "exit", json_integer(r->status));
		json_object_set_new(ro, "wall_s", json_real(r->wall_s));
		json_object_set_new(ro, "metrics", r->rep ? report_json(r->rep) : json_null());
		json_array_append_new(runs, ro);
	}
	json_object_set_new(o, "runs", runs);
	text = json_dumps(o, JSON_INDENT(2) | JSON_REAL_PRECISION(12));
	json_decref(o);
	if (!text || page_lost_since(mark)) { /* a value lost on the way: no file */
		free(text);
		return -ENOMEM;
	}
	snprintf(path, sizeof(path), "%s/sweep.json", s->out);
	ret = page_write_file(path, text, strlen(text));
	free(text);
	return ret;
}

/* Label and directory of every run; the payload axis outermost. */
static int plan(struct sweep *s)
{
	int np = s->has_pay ? s->pay.n : 1, nq = s->has_par ? s->par.n : 1;

	if (np * nq > SWEEP_RUNS_MAX) {
		fprintf(stderr, "flexrig: sweep: %d runs, at most %d\n", np * nq, SWEEP_RUNS_MAX);
		return EXIT_USAGE;
	}
	for (int i = 0; i < np; i++) {
		for (int k = 0; k < nq; k++) {
			struct run *r = &s->runs[s->n_runs];
			char tag[2 * SWEEP_VALUE_LEN + 8];

			r->pi = s->has_pay ? i : -1;
			r->qi = s->has_par ? k : -1;
			r->status = -1;
			if (s->has_pay && s->has_par)
				snprintf(r->label, sizeof(r->label), "%s, %s", s->pay.val[i],
					 s->par.val[k]);
			else
				snprintf(r->label, sizeof(r->label), "%s",
					 s->has_pay ? s->pay.val[i] : s->par.val[k]);
			snprintf(tag, sizeof(tag), "%s%s%s", s->has_pay ? s->pay.val[i] : "",
				 s->has_pay && s->has_par ? "-" : "",
				 s->has_par ? s->par.val[k] : "");
			for (char *c = tag; *c; c++)
				if (*c == '/' || *c == ' ' || *c == ',')
					*c = '_';
			if (snprintf(r->dir, sizeof(r->dir), "%s/%02d-%s", s->out, s->n_runs,
				     tag) >= (int)sizeof(r->dir)) {
				fprintf(stderr, "flexrig: sweep: directory name too long\n");
				return EXIT_USAGE;
			}
			s->n_runs++;
		}
	}
	return 0;
}

int cmd_sweep(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"payload", required_argument, NULL, 'p'},
	    {"param", required_argument, NULL, 'P'},
	    {"out", required_argument, NULL, 'o'},
	    {"jobs", required_argument, NULL, 'j'},
	    {"set", required_argument, NULL, 's'},
	    {"figures", no_argument, NULL, 'f'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "p:P:o:j:s:fqh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	static struct sweep sw;
	struct sweep *s = &sw;
	char err[CFG_ERR_MAX + 256];
	const char *out = NULL;
	int opt, failed, code = 0, ret;

	memset(s, 0, sizeof(*s));
	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'p':
			if (s->has_pay || parse_list(&s->pay, "payload", optarg))
				return EXIT_USAGE;
			for (int i = 0; i < s->pay.n; i++) {
				if (!isfinite(s->pay.num[i]) || s->pay.num[i] < 0) {
					fprintf(
					    stderr,
					    "flexrig: sweep: payload '%s' is not a mass in kg\n",
					    s->pay.val[i]);
					return EXIT_USAGE;
				}
			}
			s->has_pay = true;
			break;
		case 'P': {
			char *eq = strchr(optarg, '=');

			if (s->has_par || !eq || eq == optarg) {
				fprintf(stderr,
					"flexrig: sweep: one --param KEY=V1,V2,... at most\n");
				return EXIT_USAGE;
			}
			*eq = '\0';
			if (parse_list(&s->par, optarg, eq + 1))
				return EXIT_USAGE;
			s->has_par = true;
			break;
		}
		case 'o':
			out = optarg;
			break;
		case 'j':
			s->jobs = atoi(optarg);
			if (s->jobs < 1) {
				fprintf(stderr, "flexrig: sweep: --jobs wants a positive number\n");
				return EXIT_USAGE;
			}
			break;
		case 's':
			if (s->n_sets == SWEEP_SETS_MAX ||
			    cfg_override_parse(optarg, &s->sets[s->n_sets])) {
				fprintf(stderr, "flexrig: sweep: --set wants KEY=VALUE, got '%s'\n",
					optarg);
				return EXIT_USAGE;
			}
			s->n_sets++;
			break;
		case 'f':
			s->keep_figures = true;
			break;
		case 'q':
			s->quiet = true;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	if (!s->has_pay && !s->has_par)
		return cmdline_usage_error(&cl);
	s->file = argv[optind];
	if (cfg_load(s->file, s->sets, s->n_sets, &s->base, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		return EXIT_CONFIG;
	}
	if (!s->jobs) {
		long n = sysconf(_SC_NPROCESSORS_ONLN);

		s->jobs = n > 0 ? (int)n : 1;
	}
	if (out) {
		snprintf(s->out, sizeof(s->out), "%s", out);
	} else {
		/* a name of its own, even for sweeps started in the same second */
		time_t now = time(NULL);
		struct tm tm;
		char stamp[32], base[CFG_NAME_MAX + 48];

		gmtime_r(&now, &tm);
		strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
		snprintf(base, sizeof(base), "%.127s-sweep-%s", s->base.name, stamp);
		ret = outfile_mkdir_new(s->base.output.dir[0] ? s->base.output.dir : "runs", base,
					s->out, sizeof(s->out), err, sizeof(err));
		if (ret) {
			fprintf(stderr, "flexrig: sweep: %s\n", err);
			return exit_for_output(ret);
		}
	}
	ret = plan(s);
	if (!ret)
		ret = check_configs(s);
	if (ret) {
		if (!out)
			rmdir(s->out); /* made above, still empty */
		return ret;
	}
	ret = out ? outfile_mkdir_p(s->out, err, sizeof(err)) : 0;
	if (ret) {
		fprintf(stderr, "flexrig: sweep: %s\n", err);
		return exit_for_output(ret);
	}
	s->tty = isatty(STDERR_FILENO);

	failed = run_all(s); /* each run is read back (load_run) as it ends */
	ret = write_sweep_json(s);
	if (!ret)
		ret = write_tables_md(s);
	if (ret) {
		fprintf(stderr, "flexrig: sweep: cannot write %s/sweep.json or tables.md%s\n",
			s->out, ret == -ENOMEM ? ": out of memory" : "");
		code = exit_for_output(ret);
	}
	if (write_page(s, err, sizeof(err))) {
		fprintf(stderr, "flexrig: sweep: report.html: %s\n", err);
		code = 1;
	}
	if (failed)
		code = 1; /* a run failed: that comes first */
	if (!s->quiet)
		printf("%s/report.html (%d runs, %d failed, %.2f s)\n", s->out, s->n_runs, failed,
		       s->wall_s);
	for (int i = 0; i < s->n_runs; i++) {
		if (s->runs[i].rep)
			report_free(s->runs[i].rep);
		free(s->runs[i].rep);
	}
	return code;
}
