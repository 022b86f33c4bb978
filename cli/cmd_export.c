/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_export.c - `flexrig export RUNDIR [--format hdf5] [--out FILE]`:
 * the run directory as one HDF5 file (analysis/export.c) for MATLAB and
 * Python.  Built only where libhdf5 is (the Makefile leaves it out
 * otherwise, and flexrig says the command is not in the build).
 */
#include <getopt.h>
#include <inttypes.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "analysis/export.h"
#include "config/cfg.h"
#include "config/cmdline.h"
#include "cli/cmd.h"

static const char usage[] =
    "flexrig export RUNDIR [--format hdf5] [--out FILE] [--quiet]\n"
    "  writes RUNDIR/run.h5 (or FILE): every run.csv column as a dataset with\n"
    "  its unit and description, the resolved config, summary.json and\n"
    "  metrics.json (docs/hdf5.md).  Whole runs only: a torn run.csv is refused.\n"
    "  Exit: 0 written, 1 the file could not be written, 64 usage, 65 a torn\n"
    "  or cut run.csv, or a config.yaml or JSON file that does not parse, 66 no\n"
    "  such run directory, or its run.csv or config.yaml cannot be read.";

static int exit_code(enum export_fail why)
{
	switch (why) {
	case EXPORT_OK:
		return 0;
	case EXPORT_NO_RUN:
		return EXIT_NOINPUT;
	case EXPORT_BAD_RUN:
		return EXIT_DATAERR;
	case EXPORT_WRITE:
		break;
	}
	return 1;
}

/* Size of @path in KiB, for the one-line report; 0 if it cannot be read. */
static double kib(const char *path)
{
	struct stat sb;

	return stat(path, &sb) ? 0 : (double)sb.st_size / 1024.0;
}

/* The one line that says what was written. */
static void report(const struct export_info *info, const char *dir)
{
	char csv[1100];

	snprintf(csv, sizeof(csv), "%s/run.csv", dir);
	printf("%s: %zu rows x %zu columns, config%s%s; %.1f KiB (run.csv %.1f KiB)\n", info->path,
	       info->rows, info->cols, info->summary ? ", summary" : "",
	       info->metrics ? ", metrics" : "", kib(info->path), kib(csv));
}

int export_after_run(const char *prog, const char *dir, bool quiet)
{
	char err[CFG_ERR_MAX + 512];
	struct export_info info;
	enum export_fail why;

	if (export_run_h5(dir, NULL, &info, &why, err, sizeof(err))) {
		fprintf(stderr, "%s: output.hdf5: %s\n", prog, err);
		return exit_code(why);
	}
	if (!quiet)
		report(&info, dir);
	return 0;
}

int cmd_export(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"format", required_argument, NULL, 'f'},
	    {"out", required_argument, NULL, 'o'},
	    {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "f:o:qh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1,
			     .missing = "flexrig export: which run? give its directory (RUNDIR)"};
	const char *out = NULL;
	char err[CFG_ERR_MAX + 512];
	struct export_info info;
	enum export_fail why;
	bool quiet = false;
	int opt;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'f':
			if (strcmp(optarg, "hdf5")) {
				fprintf(stderr,
					"flexrig export: --format is hdf5 (the only one), "
					"not '%s'\n",
					optarg);
				return EXIT_USAGE;
			}
			break;
		case 'o':
			if (!optarg[0]) {
				fprintf(stderr, "flexrig export: --out needs a file, got ''\n");
				return EXIT_USAGE;
			}
			out = optarg;
			break;
		case 'q':
			quiet = true;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	if (export_run_h5(argv[optind], out, &info, &why, err, sizeof(err))) {
		fprintf(stderr, "flexrig export: %s\n", err);
		if (why == EXPORT_WRITE)
			fprintf(stderr, "flexrig export: nothing was written (no run.h5, no "
					"temporary file)\n");
		return exit_code(why);
	}
	if (!info.summary)
		fprintf(stderr,
			"flexrig export: warning: %s has no summary.json (the run did "
			"not finish?): run.h5 has no /summary\n",
			argv[optind]);
	if (info.yaml_hash)
		fprintf(stderr,
			"flexrig export: warning: %s: config.yaml is of another run (its config "
			"hash %016" PRIx64 ", run.csv's %016" PRIx64 "): run.h5's /config is not "
			"the config that ran\n",
			argv[optind], info.yaml_hash, info.run_hash);
	if (!quiet)
		report(&info, argv[optind]);
	return 0;
}
