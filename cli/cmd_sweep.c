/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_sweep.c - `flexrig sweep FILE --payload L [--param KEY=L]`: the
 * experiment once per value (the product, if both are given), each run a
 * `flexrig run` child process on the simulated rig and the virtual clock,
 * as many at a time as there are online CPUs; then each run's
 * metrics.json and one combined page, DIR/report.html, with the paper's
 * Tables 2-4 over the sweep and the measures plotted against the value
 * (analysis/sweep.c, sweeprun.c, sweeppage.c).
 */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "analysis/sweep.h"
#include "cli/cmd.h"
#include "config/cmdline.h"
#include "config/outfile.h"

static const char usage[] =
    "flexrig sweep FILE [--payload M1,M2,...] [--param KEY=V1,V2,...]\n"
    "                    [--out DIR] [--jobs N] [--set KEY=VALUE]... [--figures] [--quiet]\n"
    "  runs FILE once per value (both axes: every pair) on the simulated rig and the\n"
    "  virtual clock, N at a time (default: online CPUs), and writes DIR/report.html,\n"
    "  DIR/sweep.json, DIR/tables.md and each run's directory with its metrics.json.\n"
    "  --payload M sets rig.payload.mass_kg = M and rig.payload.inertia_kgm2 = 5e-3 M.\n"
    "  --figures also writes each figure as DIR/figure-NAME.svg.";

/* One option @opt of the command line into @s (or @out).  Return: 0 or EXIT_USAGE. */
static int take_option(struct sweep *s, int opt, const char **out)
{
	switch (opt) {
	case 'p':
		if (s->has_pay || sweep_set_payload(s, optarg))
			return EXIT_USAGE;
		break;
	case 'P': {
		char *eq = strchr(optarg, '=');

		if (s->has_par || !eq || eq == optarg) {
			fprintf(stderr, "flexrig: sweep: one --param KEY=V1,V2,... at most\n");
			return EXIT_USAGE;
		}
		*eq = '\0';
		if (sweep_set_param(s, optarg, eq + 1))
			return EXIT_USAGE;
		break;
	}
	case 'o':
		if (!optarg[0]) {
			fprintf(stderr, "flexrig: sweep: --out needs a directory, got ''\n");
			return EXIT_USAGE;
		}
		*out = optarg;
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
	return 0;
}

/* The command line into @s, FILE into s->file.  Return: -1 go on, else the exit code. */
static int parse_options(struct sweep *s, int argc, char **argv, const char **out)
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
	int opt;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1)
		if (take_option(s, opt, out))
			return EXIT_USAGE;
	if (cl.code >= 0)
		return cl.code;
	if (!s->has_pay && !s->has_par)
		return cmdline_usage_error(&cl);
	s->file = argv[optind];
	return -1;
}

/* FILE with the user's --set, and the number of runs at a time.  Return: 0 or EXIT_CONFIG. */
static int load_base(struct sweep *s)
{
	char err[CFG_ERR_MAX + 256];

	if (cfg_load(s->file, s->sets, s->n_sets, &s->base, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		return EXIT_CONFIG;
	}
	if (!s->jobs) {
		long n = sysconf(_SC_NPROCESSORS_ONLN);

		s->jobs = n > 0 ? (int)n : 1;
	}
	return 0;
}

/*
 * s->out: @out as given (made later, once the plan holds), or a new
 * directory of its own under output.dir, even for sweeps started in the
 * same second.  Return: 0 or an exit code.
 */
static int name_out(struct sweep *s, const char *out)
{
	time_t now;
	struct tm tm;
	char stamp[32], base[CFG_NAME_MAX + 48], err[CFG_ERR_MAX + 256];
	int ret;

	if (out) {
		snprintf(s->out, sizeof(s->out), "%s", out);
		return 0;
	}
	now = time(NULL);
	gmtime_r(&now, &tm);
	strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
	snprintf(base, sizeof(base), "%.127s-sweep-%s", s->base.name, stamp);
	ret = outfile_mkdir_new(s->base.output.dir[0] ? s->base.output.dir : "runs", base, s->out,
				sizeof(s->out), err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: sweep: %s\n", err);
		return exit_for_output(ret);
	}
	return 0;
}

/* The grid of runs, every run's config checked, DIR made.  Return: 0 or an exit code. */
static int plan_runs(struct sweep *s, const char *out)
{
	char err[CFG_ERR_MAX + 256];
	int ret = sweep_plan(s);

	if (!ret)
		ret = sweep_check_configs(s);
	if (ret) {
		if (!out)
			rmdir(s->out); /* made by name_out, still empty */
		return ret;
	}
	ret = out ? outfile_mkdir_p(s->out, err, sizeof(err)) : 0;
	if (ret) {
		fprintf(stderr, "flexrig: sweep: %s\n", err);
		return exit_for_output(ret);
	}
	return 0;
}

/* sweep.json, tables.md and report.html.  Return: 0 or the exit code of the first failure. */
static int write_outputs(const struct sweep *s)
{
	char err[CFG_ERR_MAX + 256];
	int code = 0, ret = sweep_write_json(s);

	if (!ret)
		ret = sweep_write_tables_md(s);
	if (ret) {
		fprintf(stderr, "flexrig: sweep: cannot write %s/sweep.json or tables.md%s\n",
			s->out, ret == -ENOMEM ? ": out of memory" : "");
		code = exit_for_output(ret);
	}
	if (sweep_write_page(s, err, sizeof(err))) {
		fprintf(stderr, "flexrig: sweep: report.html: %s\n", err);
		code = 1;
	}
	return code;
}

int cmd_sweep(int argc, char **argv)
{
	static struct sweep sw;
	struct sweep *s = &sw;
	const char *out = NULL;
	int failed, code;

	memset(s, 0, sizeof(*s));
	code = parse_options(s, argc, argv, &out);
	if (code >= 0)
		return code;
	code = load_base(s);
	if (!code)
		code = name_out(s, out);
	if (!code)
		code = plan_runs(s, out);
	if (code)
		return code;
	s->tty = isatty(STDERR_FILENO);

	failed = sweep_run_all(s); /* each run is read back (metrics.json) as it ends */
	code = write_outputs(s);
	if (failed)
		code = 1; /* a run failed: that comes first */
	if (!s->quiet)
		printf("%s/report.html (%d runs, %d failed, %.2f s)\n", s->out, s->n_runs, failed,
		       s->wall_s);
	sweep_free(s);
	return code;
}
