/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_report.c - `flexrig report RUNDIR`: reads the run's run.csv and
 * config.yaml and writes RUNDIR/metrics.json and RUNDIR/report.html
 * (analysis/report.c loads and computes, reportjson.c and reportpage.c
 * make the two files).
 */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli/cmd.h"
#include "analysis/page.h"
#include "analysis/report.h"
#include "config/cmdline.h"

static const char usage[] =
    "flexrig report RUNDIR [--baseline OTHER_RUNDIR] [--figures] [--quiet]\n"
    "  reads RUNDIR/run.csv and RUNDIR/config.yaml, writes RUNDIR/metrics.json\n"
    "  and RUNDIR/report.html (figures by gnuplot, embedded); --figures also\n"
    "  writes each figure as RUNDIR/figure-NAME.svg; --baseline sets the residual\n"
    "  vibration after the move beside OTHER_RUNDIR's (an unshaped run, say)";

/* One line per gauge: residual RMS, baseline against this run, total and targeted mode. */
static void print_reduction(const struct report_run *r)
{
	const struct runmetrics_residual *a = &r->res, *b = &r->base_res;
	int t = r->target_mode - 1;

	printf("residual vibration after the move, %.3f s to %.3f s, baseline / this run:\n",
	       a->t0_s, a->t1_s);
	for (int j = 0; j < 2; j++) {
		printf("  gauge %d: RMS %.3g um / %.3g um = %.1fx", j + 1, b->rms_m[j] * 1e6,
		       a->rms_m[j] * 1e6, b->rms_m[j] / a->rms_m[j]);
		for (int k = 0; k < a->n_modes; k++)
			printf(";%s mode %d (%.2f Hz) %.3g / %.3g um = %.1fx", k == t ? " target" : "",
			       k + 1, a->mode_hz[k], b->mode_rms_m[j][k] * 1e6,
			       a->mode_rms_m[j][k] * 1e6, b->mode_rms_m[j][k] / a->mode_rms_m[j][k]);
		printf("\n");
	}
}

/* What the command line asks for. */
struct report_opts {
	const char *dir, *base_dir;
	bool quiet, figures;
};

/* Return: -1 to go on with @o set, else the exit code (a bad command line, --help). */
static int parse_opts(int argc, char **argv, struct report_opts *o)
{
	static const struct option opts[] = {
	    {"figures", no_argument, NULL, 'f'},
	    {"baseline", required_argument, NULL, 'b'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {
	    .usage = usage, .shortopts = "fqhb:", .longopts = opts, .min_args = 1, .max_args = 1};
	int opt;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		if (opt == 'b')
			o->base_dir = optarg;
		else if (opt == 'q')
			o->quiet = true;
		else /* 'f' */
			o->figures = true;
	}
	if (cl.code >= 0)
		return cl.code;
	o->dir = argv[optind];
	return -1;
}

/*
 * RUNDIR loaded, its warnings said.  Return: the run, or NULL with the
 * error said and *@code its exit: 66 (EX_NOINPUT) for no such run, as
 * export and fit, else 1.
 */
static struct report_run *load_run(const char *dir, int *code)
{
	char err[CFG_ERR_MAX + 256];
	struct report_run *r = malloc(sizeof(*r)); /* a struct cfg is large */
	int ret;

	*code = EXIT_FAILURE;
	if (!r) {
		fprintf(stderr, "flexrig: out of memory\n");
		return NULL;
	}
	ret = report_load(r, dir, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		if (ret == -ENOENT || ret == -ENOTDIR)
			*code = EXIT_NOINPUT;
		free(r);
		return NULL;
	}
	runrec_warn(stderr, r->dir, &r->rec);
	if (!r->cfg_ok) /* cfg_err names the file already */
		fprintf(stderr, "flexrig: %s; the report has no config facts\n", r->cfg_err);
	return r;
}

/*
 * --baseline DIR loaded and set as @r's baseline.  Return: the baseline
 * run, or NULL with the error said.
 */
static struct report_run *load_baseline(struct report_run *r, const char *dir)
{
	char err[CFG_ERR_MAX + 256];
	struct report_run *b = malloc(sizeof(*b));
	int ret = -ENOMEM;

	if (b)
		ret = report_load(b, dir, err, sizeof(err));
	if (!ret) {
		runrec_warn(stderr, b->dir, &b->rec);
		ret = report_set_baseline(r, b, err, sizeof(err));
		if (ret)
			report_free(b);
	}
	if (ret) {
		fprintf(stderr, "flexrig: --baseline: %s\n", b ? err : "out of memory");
		free(b);
		return NULL;
	}
	return b;
}

/* metrics.json's and report.html's texts, made before either is written. */
struct report_texts {
	char *metrics, *html;
	size_t metrics_len, html_len;
	int page_ret; /* report_page_text's: the page made, with or without its figures */
	char page_err[CFG_ERR_MAX + 256];
};

/*
 * Both texts made: out of memory writes neither.  Return: 0, or the exit
 * code with the error said.
 */
static int make_texts(const struct report_run *r, bool figures, struct report_texts *t)
{
	char err[CFG_ERR_MAX + 256];
	int ret = report_metrics_text(r, &t->metrics, &t->metrics_len, err, sizeof(err));

	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		return exit_for_output(ret);
	}
	t->page_ret =
	    report_page_text(r, figures, &t->html, &t->html_len, t->page_err, sizeof(t->page_err));
	if (!t->html) {
		fprintf(stderr, "flexrig: report.html: %s\n", t->page_err);
		return exit_for_output(t->page_ret);
	}
	return 0;
}

/*
 * Both files written, each whether or not the other was.  Return: 0, or
 * the exit code of the first failure (a page without figures: 1), said.
 */
static int write_texts(const struct report_run *r, const struct report_texts *t)
{
	char err[CFG_ERR_MAX + 256];
	int ret, code = 0;

	ret = report_write_metrics_text(r, t->metrics, t->metrics_len, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = exit_for_output(ret);
	}
	ret = report_write_page_text(r, t->html, t->html_len, err, sizeof(err));
	if (ret || t->page_ret) {
		fprintf(stderr, "flexrig: report.html: %s\n", ret ? err : t->page_err);
		if (!code)
			code = !ret && t->page_ret == PAGE_NO_FIGURES
				   ? 1
				   : exit_for_output(ret ? ret : t->page_ret);
	}
	return code;
}

int cmd_report(int argc, char **argv)
{
	struct report_opts o = {0};
	struct report_texts t = {0};
	struct report_run *r, *b = NULL;
	int code = parse_opts(argc, argv, &o);

	if (code >= 0)
		return code;
	r = load_run(o.dir, &code);
	if (!r)
		return code;
	if (o.base_dir) {
		b = load_baseline(r, o.base_dir);
		if (!b) {
			report_free(r);
			free(r);
			return 1;
		}
	}
	code = make_texts(r, o.figures, &t);
	if (!code) {
		code = write_texts(r, &t);
		if (!o.quiet && code == 0)
			printf("%s/report.html\n%s/metrics.json\n", r->dir, r->dir);
		if (!o.quiet && b)
			print_reduction(r);
	}
	free(t.metrics);
	free(t.html);
	if (b)
		report_free(b);
	free(b);
	report_free(r);
	free(r);
	return code;
}
