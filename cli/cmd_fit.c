/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_fit.c - `flexrig fit RUNDIR --params KEY,...`: fits config keys of
 * the model to a recorded run (analysis/fit.c) and writes fit.json,
 * fit.yaml and fit.html into RUNDIR or --out DIR.  docs/fit.md.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "analysis/fit.h"
#include "analysis/page.h"
#include "cli/cmd.h"
#include "config/cmdline.h"
#include "config/outfile.h"

#define FIT_SETS_MAX 64

static const char usage[] =
    "flexrig fit RUNDIR --params KEY[=LO:HI][,KEY...] [--out DIR]\n"
    "                   [--set KEY=VALUE]... [--max-iter N] [--max-correlation R]\n"
    "                   [--max-rel-sigma F] [--quiet]\n"
    "  fits the model's KEYs (config keys under rig. and model., and the bridges'\n"
    "  scales backend.bridges.N.m_per_V, spelled as for --set, e.g.\n"
    "  rig.drive.0.gain_Nm_per_V) to RUNDIR's run.csv by least squares\n"
    "  over every tick, within the key's own range or LO:HI; writes fit.json,\n"
    "  fit.yaml (the values in the config's nesting, with their 1-sigma) and\n"
    "  fit.html into RUNDIR or DIR.  --set changes the run's config first.\n"
    "  A parameter the record does not determine is refused: its 1 sigma above\n"
    "  F of its value (default 0.1), or its estimate correlated with another's\n"
    "  above R (default 0.99).  Exit: 0 fitted, 1 the fit failed, 64 usage,\n"
    "  65 the record cannot determine the parameters (or is empty or not finite),\n"
    "  66 no such run, 74 an output file could not be written, 78 a bad key or\n"
    "  config.  docs/fit.md.";

struct progress {
	bool on;
	int last;
};

static void show_progress(void *arg, int iter, double cost)
{
	struct progress *p = arg;

	if (!p->on)
		return;
	fprintf(stderr, "\rfit: iteration %d, cost %.6g   ", iter, cost);
	p->last = iter;
}

/* --params A,B=LO:HI,C: each into the fit.  Return: 0 or -EINVAL with @err set. */
static int add_params(struct fit *f, char *list, char *err, size_t errlen)
{
	char *save, *tok;

	for (tok = strtok_r(list, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
		int ret = fit_add_param(f, tok, err, errlen);

		if (ret)
			return ret;
	}
	return 0;
}

static void summary(const struct fit *f, const char *outdir)
{
	static const char *const names[FIT_SIGNALS] = {"hub angle 1 (rad)", "hub angle 2 (rad)",
						       "deflection 1 (m)", "deflection 2 (m)"};

	printf("%s: %d parameter%s fitted to %zu ticks: %s in %d iterations, %d model replays, "
	       "%.2f s\n\n",
	       f->dir, f->np, f->np == 1 ? "" : "s", f->rec.n, f->status, f->iterations,
	       f->evaluations, f->wall_s);
	printf("  %-40s %13s %13s %10s %8s\n", "parameter", "run's value", "fitted", "1 sigma",
	       "sigma %");
	for (int j = 0; j < f->np; j++) {
		const struct fit_param *p = &f->p[j];
		char name[64];

		snprintf(name, sizeof(name), "%s%s%s%s", p->key.path, p->key.unit[0] ? " (" : "",
			 p->key.unit, p->key.unit[0] ? ")" : "");
		if (p->at_bound)
			printf("  %-40s %13.6g %13.6g %10s %8s  on its bound\n", name, p->x0, p->x,
			       "-", "-");
		else
			printf("  %-40s %13.6g %13.6g %10.2g %8.3f\n", name, p->x0, p->x, p->sigma,
			       100 * p->sigma / fabs(p->x));
	}
	printf("\n  %-40s %13s %13s\n", "model - rig, RMS", "before", "fitted");
	for (int s = 0; s < FIT_SIGNALS; s++)
		printf("  %-40s %13.4g %13.4g\n", names[s], f->rms_before[s], f->rms_after[s]);
	printf("  %-40s %13.4g %13.4g\n", "weighted cost", f->cost_before, f->cost_after);
	if (f->np > 1) {
		double worst = -1;
		int wi = 0, wj = 1;

		for (int i = 0; i < f->np; i++)
			for (int j = i + 1; j < f->np; j++)
				if (fabs(f->corr[i][j]) > worst) {
					worst = fabs(f->corr[i][j]);
					wi = i;
					wj = j;
				}
		if (worst >= 0)
			printf("\n  largest correlation: %.4f, %s and %s\n", f->corr[wi][wj],
			       f->p[wi].key.path, f->p[wj].key.path);
	}
	if (!f->replay_ok)
		printf("\n  note: the replay at the run's values differs from run.csv's model "
		       "columns (by %.2g rad, %.2g m): the config is not the run's observer\n",
		       fmax(f->replay_diff[0], f->replay_diff[1]),
		       fmax(f->replay_diff[2], f->replay_diff[3]));
	printf("\n%s/fit.yaml\n%s/fit.json\n%s/fit.html\n", outdir, outdir, outdir);
}

static int parse_double_arg(const char *s, double lo, double hi, double *v)
{
	char *end;

	*v = strtod(s, &end);
	return *s && !*end && *v >= lo && *v <= hi ? 0 : -EINVAL;
}

/* The command line of `flexrig fit`. */
struct fit_args {
	struct fit_opts fo;
	struct cfg_override over[FIT_SETS_MAX];
	char *params[FIT_PARAMS_MAX];
	int n_params, n_over;
	const char *rundir, *outdir;
	bool quiet;
};

/* One option @opt into @a.  Return: 0 or EXIT_USAGE. */
static int fit_option(struct fit_args *a, int opt)
{
	double v;

	switch (opt) {
	case 'p':
		if (a->n_params == FIT_PARAMS_MAX) {
			fprintf(stderr, "flexrig: fit: too many --params\n");
			return EXIT_USAGE;
		}
		if (strspn(optarg, ",") == strlen(optarg)) {
			fprintf(stderr, "flexrig: fit: --params needs KEY[,KEY...], got '%s'\n",
				optarg);
			return EXIT_USAGE;
		}
		a->params[a->n_params++] = optarg;
		break;
	case 'o':
		if (!optarg[0]) {
			fprintf(stderr, "flexrig: fit: --out needs a directory, got ''\n");
			return EXIT_USAGE;
		}
		a->outdir = optarg;
		break;
	case 's':
		if (a->n_over == FIT_SETS_MAX || cfg_override_parse(optarg, &a->over[a->n_over])) {
			fprintf(stderr, "flexrig: fit: --set takes KEY=VALUE\n");
			return EXIT_USAGE;
		}
		a->n_over++;
		break;
	case 'i':
		if (parse_double_arg(optarg, 1, 100000, &v) || v != floor(v)) {
			fprintf(stderr, "flexrig: fit: --max-iter takes 1..100000\n");
			return EXIT_USAGE;
		}
		a->fo.max_iter = (int)v;
		break;
	case 'c':
		if (parse_double_arg(optarg, 0, 1, &a->fo.max_corr)) {
			fprintf(stderr, "flexrig: fit: --max-correlation takes 0..1\n");
			return EXIT_USAGE;
		}
		break;
	case 'r':
		if (parse_double_arg(optarg, 0, 1e9, &a->fo.max_rel_sigma)) {
			fprintf(stderr, "flexrig: fit: --max-rel-sigma takes a number >= 0\n");
			return EXIT_USAGE;
		}
		break;
	case 'q':
		a->quiet = true;
		break;
	}
	return 0;
}

/* The command line into @a; the output directory is RUNDIR's unless --out.  Return: -1 or an exit
 * code. */
static int fit_options(struct fit_args *a, int argc, char **argv)
{
	static const struct option opts[] = {
	    {"params", required_argument, NULL, 'p'},
	    {"out", required_argument, NULL, 'o'},
	    {"set", required_argument, NULL, 's'},
	    {"max-iter", required_argument, NULL, 'i'},
	    {"max-correlation", required_argument, NULL, 'c'},
	    {"max-rel-sigma", required_argument, NULL, 'r'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "p:o:s:qh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	int opt;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1)
		if (fit_option(a, opt))
			return EXIT_USAGE;
	if (cl.code >= 0)
		return cl.code;
	if (!a->n_params) {
		fprintf(stderr, "flexrig: fit: --params is required\n");
		return cmdline_usage_error(&cl);
	}
	a->rundir = argv[optind];
	if (!a->outdir)
		a->outdir = a->rundir;
	return -1;
}

/*
 * The run into @f, its parameters added, the output directory made.
 * Return: 0, or an exit code with nothing of @f left to fit_free.
 */
static int fit_prepare(struct fit *f, const struct fit_args *a)
{
	char err[CFG_ERR_MAX + 1024];
	int ret = fit_load(f, a->rundir, a->over, a->n_over, err, sizeof(err));

	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		return ret == -ENODATA	? EXIT_DATAERR
		       : ret == -EINVAL ? EXIT_CONFIG
		       : ret == -ENOMEM ? EXIT_FAILURE
					: EXIT_NOINPUT;
	}
	runrec_warn(stderr, f->dir, &f->recinfo);
	for (int i = 0; i < a->n_params; i++) {
		ret = add_params(f, a->params[i], err, sizeof(err));
		if (ret) {
			fprintf(stderr, "flexrig: %s\n", err);
			fit_free(f);
			return EXIT_CONFIG;
		}
	}
	ret = outfile_mkdir_p(a->outdir, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		fit_free(f);
		return exit_for_output(ret);
	}
	return 0;
}

/* The fit, its files (whatever its end) and the summary.  Return: the exit code. */
static int fit_and_write(struct fit *f, struct fit_args *a)
{
	struct progress prog = {0};
	char err[CFG_ERR_MAX + 1024];
	int ret, code;

	prog.on = !a->quiet && isatty(STDERR_FILENO);
	a->fo.progress = show_progress;
	a->fo.arg = &prog;
	ret = fit_run(f, &a->fo, err, sizeof(err));
	if (prog.on)
		fputc('\n', stderr);
	if (ret == FIT_NOT_IDENTIFIABLE || ret == -ENODATA) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = EXIT_DATAERR;
	} else if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = 1;
	} else {
		code = 0;
	}
	/* fit.json says how it ended, whatever the end */
	ret = f->evaluations ? fit_write(f, a->outdir, err, sizeof(err)) : 0;
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = code ? code : ret == PAGE_NO_FIGURES ? 1 : exit_for_output(ret);
	}
	if (!code && !a->quiet)
		summary(f, a->outdir);
	return code;
}

int cmd_fit(int argc, char **argv)
{
	struct fit_args a = {.fo = {.max_iter = 100, .max_corr = 0.99, .max_rel_sigma = 0.1}};
	int code = fit_options(&a, argc, argv);
	struct fit *f;

	if (code >= 0)
		return code;
	f = malloc(sizeof(*f)); /* two struct cfg */
	if (!f) {
		fprintf(stderr, "flexrig: out of memory\n");
		return 1;
	}
	code = fit_prepare(f, &a);
	if (!code) {
		code = fit_and_write(f, &a);
		fit_free(f);
	}
	free(f);
	return code;
}
