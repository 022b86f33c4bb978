/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_commission.c - `flexrig commission FILE --out DIR`: excitation
 * experiments, the identification over them, commissioned.yaml and a
 * confirming closed-loop step (analysis/commission*.c).  docs/commission.md.
 */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/commission.h"
#include "cli/cmd.h"
#include "config/cmdline.h"
#include "config/outfile.h"
#include "hal/clock.h"

static const char usage[] =
    "flexrig commission FILE --out DIR [--set KEY=VALUE]... [--params KEY[=LO:HI],...]\n"
    "                   [--max-volts V] [--max-correlation R] [--max-rel-sigma F]\n"
    "                   [--max-residual K] [--modes N] [--quiet]\n"
    "  runs excitation experiments on FILE's rig (each joint alone, both, and one\n"
    "  held back), each a run directory under DIR, within half of FILE's safety\n"
    "  limits; identifies the drive gains, the payload's mass and inertia and each\n"
    "  link's EI (or --params) over them by least squares; checks the result on\n"
    "  the held-back experiment; writes DIR/commissioned.yaml (FILE with the\n"
    "  identified values, each with its sigma), runs its controller's step to\n"
    "  confirm it, and writes DIR/commission.json and DIR/commission.html.\n"
    "  Exit: 0 commissioned, 1 a run or the confirming step failed, 64 usage,\n"
    "  65 refused (a parameter the experiments do not determine, an arm that does\n"
    "  not move), 74 an output could not be written, 78 a bad file or no room for\n"
    "  excitation, 128+N interrupted by signal N.  docs/commission.md.";

static int parse_num(const char *s, double lo, double hi, double *v)
{
	char *end;

	*v = strtod(s, &end);
	return *s && !*end && *v >= lo && *v <= hi ? 0 : -EINVAL;
}

static int option(struct commission *c, int opt, const char **out)
{
	double v;

	switch (opt) {
	case 'o':
		*out = optarg;
		return 0;
	case 's':
		if (c->n_sets == COMM_SETS_MAX || cfg_override_parse(optarg, &c->sets[c->n_sets])) {
			fprintf(stderr, "flexrig: commission: --set takes KEY=VALUE\n");
			return EXIT_USAGE;
		}
		c->n_sets++;
		return 0;
	case 'p':
		c->params_arg = optarg;
		return 0;
	case 'v':
		if (parse_num(optarg, 1e-3, 10, &c->max_volts)) {
			fprintf(stderr, "flexrig: commission: --max-volts takes 0.001..10\n");
			return EXIT_USAGE;
		}
		return 0;
	case 'c':
		if (parse_num(optarg, 0, 1, &c->max_corr)) {
			fprintf(stderr, "flexrig: commission: --max-correlation takes 0..1\n");
			return EXIT_USAGE;
		}
		return 0;
	case 'r':
		if (parse_num(optarg, 0, 1e9, &c->max_rel_sigma)) {
			fprintf(stderr,
				"flexrig: commission: --max-rel-sigma takes a number >= 0\n");
			return EXIT_USAGE;
		}
		return 0;
	case 'n':
		if (parse_num(optarg, 0, 1e9, &c->max_residual)) {
			fprintf(stderr,
				"flexrig: commission: --max-residual takes a number >= 0\n");
			return EXIT_USAGE;
		}
		return 0;
	case 'm':
		if (parse_num(optarg, 1, 8, &v) || v != floor(v)) {
			fprintf(stderr, "flexrig: commission: --modes takes 1..8\n");
			return EXIT_USAGE;
		}
		c->id_modes = (int)v;
		return 0;
	case 'q':
		c->quiet = true;
		return 0;
	}
	return 0;
}

static int options(struct commission *c, int argc, char **argv)
{
	static const struct option opts[] = {
	    {"out", required_argument, NULL, 'o'},
	    {"set", required_argument, NULL, 's'},
	    {"params", required_argument, NULL, 'p'},
	    {"max-volts", required_argument, NULL, 'v'},
	    {"max-correlation", required_argument, NULL, 'c'},
	    {"max-rel-sigma", required_argument, NULL, 'r'},
	    {"max-residual", required_argument, NULL, 'n'},
	    {"modes", required_argument, NULL, 'm'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "o:s:p:qh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	const char *out = NULL;
	char err[CFG_PATH_MAX + 256], real[PATH_MAX];
	int opt, ret;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1)
		if (option(c, opt, &out))
			return EXIT_USAGE;
	if (cl.code >= 0)
		return cl.code;
	if (!out) {
		fprintf(stderr, "flexrig: commission: --out DIR is required\n");
		return cmdline_usage_error(&cl);
	}
	c->file = argv[optind];
	ret = outfile_mkdir_p(out, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		return exit_for_output(ret);
	}
	/* absolute: the experiments' files name their csv profiles by it */
	if (!realpath(out, real) || strlen(real) >= sizeof(c->out) - 64) {
		fprintf(stderr, "flexrig: commission: %s: %s\n", out,
			errno ? strerror(errno) : "path too long");
		return EXIT_IOERR;
	}
	snprintf(c->out, sizeof(c->out), "%s", real);
	return -1;
}

static void summary(const struct commission *c)
{
	const struct fit *f = c->fit;

	printf("%s: commissioned in %.1f s (%.0f s of rig time; identification %.1f s, %d "
	       "iterations)\n\n",
	       c->file, c->wall_s,
	       c->exp[0].duration_s + c->exp[1].duration_s + c->exp[2].duration_s +
		   c->exp[3].duration_s,
	       c->fit_wall_s, f->iterations);
	printf("  %-38s %12s %12s %10s %8s\n", "parameter", "file's", "identified", "1 sigma",
	       "sigma %");
	for (int j = 0; j < f->np; j++)
		if (fit_param_vanished(&f->p[j])) /* a friction the experiments do not see */
			printf("  %-38s %12.6g %12.6g %10.2g %8s\n", f->p[j].key.path, f->p[j].x0,
			       f->p[j].x, f->p[j].sigma, "none");
		else
			printf("  %-38s %12.6g %12.6g %10.2g %8.3f\n", f->p[j].key.path, f->p[j].x0,
			       f->p[j].x, f->p[j].sigma, 100 * f->p[j].sigma / fabs(f->p[j].x));
	for (int i = 0; i < c->n_exp; i++)
		if (c->exp[i].held_back && c->v_n)
			printf("\n  held-back %s, model - rig RMS: hub angles %.3g, %.3g mrad "
			       "(the file's model %.3g, %.3g)\n",
			       c->exp[i].name, 1e3 * c->exp[i].rms_valid[0],
			       1e3 * c->exp[i].rms_valid[1], 1e3 * c->exp[i].rms_file[0],
			       1e3 * c->exp[i].rms_file[1]);
	if (c->margins.valid) {
		printf(
		    "  the LQG designed on the identified model, margins at the plant inputs:\n");
		for (int j = 0; j < LQG_NU; j++) {
			const struct lqg_margin *m = &c->margins.in[j];

			printf("    joint %d: gain up to x%.3g, phase %.1f deg, disk %.3f\n", j + 1,
			       m->gm_up, m->pm_deg, m->disk_alpha);
		}
	}
	if (c->confirm_ran && c->trk.ok)
		for (int j = 0; j < CFG_JOINTS; j++) {
			const struct tracking_joint *q = &c->trk.j[j];

			if (q->moved)
				printf(
				    "  confirming step, joint %d: overshoot %.2f %%, settling %.2f "
				    "s, final error %.3f mrad\n",
				    j + 1, q->truth ? q->true_overshoot_pct : q->overshoot_pct,
				    q->truth ? q->true_settling_time_s : q->settling_time_s,
				    1e3 *
					(q->truth ? q->true_final_error_rad : q->final_error_rad));
		}
	printf("  %s\n\n%s/commissioned.yaml\n%s/commission.json\n%s/commission.html\n",
	       c->confirm_note, c->out, c->out, c->out);
}

/* The stages in turn; each ends the command on its failure.  Return: the exit code. */
static int stages(struct commission *c)
{
	int code = comm_plan(c);

	if (code)
		return code;
	code = comm_run_all(c);
	if (code)
		return code;
	code = comm_identify(c);
	if (code)
		return code;
	code = comm_write_yaml(c);
	if (code)
		return code;
	return comm_confirm(c);
}

int cmd_commission(int argc, char **argv)
{
	struct commission *c = calloc(1, sizeof(*c));
	double t0 = mono_s();
	int code, wcode;

	if (!c) {
		fprintf(stderr, "flexrig: out of memory\n");
		return 1;
	}
	c->max_volts = 0.3;
	c->max_corr = 0.99;
	c->max_rel_sigma = 0.1;
	c->max_residual = 20;
	c->id_modes = 2;
	code = options(c, argc, argv);
	if (code >= 0) {
		free(c);
		return code;
	}
	c->tty = isatty(STDERR_FILENO);
	code = stages(c);
	c->wall_s = mono_s() - t0;
	/* commission.json says how it ended, whatever the end, once experiments were planned */
	wcode = c->n_exp ? comm_write_report(c, code) : 0;
	if (!code)
		code = wcode;
	if (!code && !c->quiet)
		summary(c);
	comm_free(c);
	free(c);
	return code;
}
