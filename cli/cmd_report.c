/*
 * cmd_report.c - `flexrig report RUNDIR`: reads the run's run.csv and
 * config.yaml and writes RUNDIR/metrics.json and RUNDIR/report.html
 * (analysis/report.c).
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

int cmd_report(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"figures", no_argument, NULL, 'f'},
	    {"baseline", required_argument, NULL, 'b'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "fqhb:",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	char err[CFG_ERR_MAX + 256], page_err[CFG_ERR_MAX + 256];
	struct report_run *r, *b = NULL;
	const char *base_dir = NULL;
	bool quiet = false, figures = false;
	char *metrics = NULL, *html = NULL;
	size_t metrics_len, html_len;
	int opt, ret, page_ret, code = 0;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		if (opt == 'b')
			base_dir = optarg;
		else if (opt == 'q')
			quiet = true;
		else /* 'f' */
			figures = true;
	}
	if (cl.code >= 0)
		return cl.code;
	r = malloc(sizeof(*r)); /* a struct cfg is large */
	if (!r) {
		fprintf(stderr, "flexrig: out of memory\n");
		return 1;
	}
	if (report_load(r, argv[optind], err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		free(r);
		return 1;
	}
	runrec_warn(stderr, r->dir, &r->rec);
	if (!r->cfg_ok) /* cfg_err names the file already */
		fprintf(stderr, "flexrig: %s; the report has no config facts\n", r->cfg_err);
	if (base_dir) {
		int bret = -ENOMEM;

		b = malloc(sizeof(*b));
		if (b)
			bret = report_load(b, base_dir, err, sizeof(err));
		if (!bret) {
			runrec_warn(stderr, b->dir, &b->rec);
			bret = report_set_baseline(r, b, err, sizeof(err));
			if (bret)
				report_free(b);
		}
		if (bret) {
			fprintf(stderr, "flexrig: --baseline: %s\n", b ? err : "out of memory");
			free(b);
			report_free(r);
			free(r);
			return 1;
		}
	}
	/* both made before either is written: out of memory writes neither */
	ret = report_metrics_text(r, &metrics, &metrics_len, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = exit_for_output(ret);
		goto out;
	}
	page_ret = report_page_text(r, figures, &html, &html_len, page_err, sizeof(page_err));
	if (!html) {
		fprintf(stderr, "flexrig: report.html: %s\n", page_err);
		code = exit_for_output(page_ret);
		goto out;
	}
	ret = report_write_metrics_text(r, metrics, metrics_len, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = exit_for_output(ret);
	}
	ret = report_write_page_text(r, html, html_len, err, sizeof(err));
	if (ret || page_ret) {
		fprintf(stderr, "flexrig: report.html: %s\n", ret ? err : page_err);
		if (!code)
			code = !ret && page_ret == PAGE_NO_FIGURES
				   ? 1
				   : exit_for_output(ret ? ret : page_ret);
	}
	if (!quiet && code == 0)
		printf("%s/report.html\n%s/metrics.json\n", r->dir, r->dir);
	if (!quiet && b)
		print_reduction(r);
out:
	free(metrics);
	free(html);
	if (b)
		report_free(b);
	free(b);
	report_free(r);
	free(r);
	return code;
}
