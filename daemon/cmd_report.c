/*
 * cmd_report.c - `flexrig report RUNDIR`: reads the run's run.csv and
 * config.yaml and writes RUNDIR/metrics.json and RUNDIR/report.html
 * (daemon/report.c).
 */
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>

#include "daemon/cmd.h"
#include "daemon/report.h"

static void usage(FILE *f)
{
	fprintf(f, "usage: flexrig report RUNDIR [--figures] [--quiet]\n"
		   "  reads RUNDIR/run.csv and RUNDIR/config.yaml, writes RUNDIR/metrics.json\n"
		   "  and RUNDIR/report.html (figures by gnuplot, embedded); --figures also\n"
		   "  writes each figure as RUNDIR/figure-NAME.svg\n");
}

int cmd_report(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"figures", no_argument, NULL, 'f'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	char err[CFG_ERR_MAX + 256];
	struct report_run *r;
	bool quiet = false, figures = false;
	int opt, code = 0;

	optind = 1;
	while ((opt = getopt_long(argc, argv, "fqh", opts, NULL)) != -1) {
		if (opt == 'q') {
			quiet = true;
		} else if (opt == 'f') {
			figures = true;
		} else {
			usage(opt == 'h' ? stdout : stderr);
			return opt == 'h' ? 0 : EXIT_USAGE;
		}
	}
	if (optind != argc - 1) {
		usage(stderr);
		return EXIT_USAGE;
	}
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
	if (!r->cfg_ok)
		fprintf(stderr, "flexrig: %s/config.yaml: %s; the report has no config facts\n",
			r->dir, r->cfg_err);
	if (report_write_metrics(r, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		code = 1;
	}
	if (report_write_page(r, figures, err, sizeof(err))) {
		fprintf(stderr, "flexrig: report.html: %s\n", err);
		code = 1;
	}
	if (!quiet && code == 0)
		printf("%s/report.html\n%s/metrics.json\n", r->dir, r->dir);
	report_free(r);
	free(r);
	return code;
}
