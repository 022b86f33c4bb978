/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sweep.h - a sweep: an experiment file run once per value of one or two
 * swept keys.  Its axes, its grid of runs and sweep.json (sweep.c); the
 * runs as `flexrig run` children, N at a time (sweeprun.c); its page with
 * the figures, and tables.md (sweeppage.c).  The command that drives them
 * is cli/cmd_sweep.c.
 *
 * --payload M sets the rig's payload: rig.payload.mass_kg = M and
 * rig.payload.inertia_kgm2 = 5e-3 M (Table 1's maximum, 0.5e-3 kg m^2 at
 * 0.1 kg, scaled with the mass as in the presets).  The simulated plant
 * follows the rig unless the file pins backend.sim.payload_*.
 */
#ifndef FLEXRIG_SWEEP_H
#define FLEXRIG_SWEEP_H

#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#include "analysis/page.h" /* TABLE_CELL_MAX */
#include "config/cfg.h"

#define SWEEP_VALUES_MAX 256
#define SWEEP_RUNS_MAX	 256
#define SWEEP_SETS_MAX	 32
#define SWEEP_VALUE_LEN	 64

struct report_run;

/* One axis of the sweep: a key and its values, as typed. */
struct sweep_axis {
	char key[128];
	int n;
	char val[SWEEP_VALUES_MAX][SWEEP_VALUE_LEN];
	double num[SWEEP_VALUES_MAX]; /* NAN when not a number */
	bool numeric;
};

struct sweep_run {
	int pi, qi; /* indices into the payload and param axes (-1: none) */
	char label[TABLE_CELL_MAX];
	char dir[CFG_PATH_MAX];
	pid_t pid;
	int status; /* exit code, or -1 not run, 128+sig killed */
	double wall_s;
	struct report_run *rep; /* loaded after the run; NULL if it failed */
};

/* The one context of a sweep: what the command line asked, then the runs. */
struct sweep {
	const char *file;
	char out[CFG_PATH_MAX];
	struct sweep_axis pay, par;
	bool has_pay, has_par;
	struct cfg_override sets[SWEEP_SETS_MAX];
	int n_sets;
	int jobs;
	bool quiet, tty, keep_figures;
	struct sweep_run runs[SWEEP_RUNS_MAX];
	int n_runs;
	double wall_s;
	struct cfg base; /* FILE with the user's --set, for the page's facts */
};

/*
 * sweep_set_payload - the payload axis from "M1,M2,...", each a mass in
 * kg (>= 0).  Context: init.  Return: 0, or -EINVAL with the reason on
 * stderr.
 */
int sweep_set_payload(struct sweep *s, const char *list);

/*
 * sweep_set_param - the param axis: config key @key over "V1,V2,...".
 * Context: init.  Return: 0, or -EINVAL with the reason on stderr.
 */
int sweep_set_param(struct sweep *s, const char *key, const char *list);

/*
 * sweep_plan - label and directory (under @s->out) of every run, the
 * payload axis outermost.  Context: init.  Return: 0, or EXIT_USAGE
 * (too many runs, a directory name too long) said on stderr.
 */
int sweep_plan(struct sweep *s);

/*
 * sweep_check_configs - every run's config must load before anything
 * runs.  Context: init.  Return: 0, or EXIT_CONFIG said on stderr.
 */
int sweep_check_configs(struct sweep *s);

/*
 * sweep_run_all - run everything, @s->jobs at a time, and read each run
 * back (its metrics.json written) as it ends.  Progress on stderr unless
 * @s->quiet.  Context: init.  Return: the number of runs that failed or
 * could not be read back.
 */
int sweep_run_all(struct sweep *s);

/*
 * sweep_write_json - DIR/sweep.json: the runs, their values, exit codes
 * and metrics.  Context: init.  Return: 0 or -errno (-ENOMEM: a value
 * was lost on the way, no file).
 */
int sweep_write_json(const struct sweep *s);

/*
 * sweep_write_tables_md - DIR/tables.md: the page's tables in Markdown.
 * Context: init.  Return: 0 or -errno.
 */
int sweep_write_tables_md(const struct sweep *s);

/*
 * sweep_write_page - DIR/report.html, its figures by gnuplot (also as
 * DIR/figure-NAME.svg with @s->keep_figures).  A page without figures is
 * still written, and its reason returned.  Context: init.  Return: 0, or
 * nonzero with @err set.
 */
int sweep_write_page(const struct sweep *s, char *err, size_t errlen);

/* sweep_free - the runs' loaded reports.  Context: init. */
void sweep_free(struct sweep *s);

#endif
