/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * flexrig.c - the command-line tool: one binary, one subcommand per job.
 * Each subcommand is a small program of its own (cli/cmd_*.c).
 */
#include <stdio.h>
#include <string.h>

#include "cli/cmd.h"
#include "daemon/experiment.h"
#include "hal/runcols.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

/* output.hdf5: the run's run.h5, by this process once the run has ended. */
static int run_then_export(const char *prog, const struct cfg *c, const char *dir, bool quiet)
{
	if (!export_after_run) {
		fprintf(stderr, "%s: output.hdf5: this flexrig was built without libhdf5, so no "
				"run.h5 (see README.md, Building)\n",
			prog);
		return 1;
	}
	return export_after_run(prog, dir, quiet);
}

static int cmd_run(int argc, char **argv)
{
	return experiment_main_then("flexrig run", argc, argv, run_then_export);
}

static const struct {
	const char *name;
	int (*fn)(int argc, char **argv);
	const char *help;
} cmds[] = {
    {"check", cmd_check, "FILE             validate an experiment file, print resolved values"},
    {"modes", cmd_modes, "FILE [--json]    model eigenfrequencies and assumed-mode roots"},
    {"run", cmd_run, "FILE [--out DIR] run one experiment (same as flexrigd --once)"},
    {"report", cmd_report, "RUNDIR           metrics.json and report.html of a run"},
    {"export", cmd_export, "RUNDIR           the run as one HDF5 file, run.h5 (MATLAB, Python)"},
    {"sweep", cmd_sweep, "FILE --payload L runs in parallel over values, one combined page"},
    {"fit", cmd_fit, "RUNDIR --params K fit model parameters to a recorded run"},
    {"commission", cmd_commission,
     "FILE --out DIR   identify the rig, write a calibrated file, confirm it"},
    {"safe", cmd_safe, "[FILE]           motor outputs to 0 V without the daemon (after a crash)"},
    {"probe", cmd_probe, "[DEVICE]         list a Comedi card, print a starting backend: section"},
    {"can-rig", cmd_canrig, "FILE             serve the simulated rig over CAN (backend.can)"},
    {"status", cmd_status, "                 the running daemon's state, on one screen"},
    {"watch", cmd_watch, "                 a live view of the daemon (q quits)"},
    {"start", cmd_start, "FILE [--wait]    start an experiment on the running daemon"},
    {"stop", cmd_stop, "                 stop the experiment (outputs to 0 V)"},
    {"reset", cmd_reset, "                 leave the tripped state"},
    {"tail", cmd_tail, "[--decimation N] the tick records as CSV lines"},
    {"shutdown", cmd_shutdown, "                 shut the daemon down (outputs at 0 V)"},
    {"web", cmd_web, "[--listen H:P]   live traces in a browser, read-only by default"},
};

static void usage(FILE *f)
{
	fprintf(f, "usage: flexrig COMMAND [ARGS]\n\ncommands:\n");
	for (size_t i = 0; i < sizeof(cmds) / sizeof(cmds[0]); i++)
		fprintf(f, "  %-8s %s\n", cmds[i].name, cmds[i].help);
	fprintf(f, "\n'flexrig COMMAND --help' for a command's options; man flexrig(1).\n");
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return EXIT_USAGE;
	}
	if (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help") || !strcmp(argv[1], "help")) {
		usage(stdout);
		return 0;
	}
	if (!strcmp(argv[1], "--version")) {
		printf("flexrig %s\n", FLEXRIG_VERSION);
		return 0;
	}
	/* for tools/gen-columns.sh, not in the usage: run.csv's column table */
	if (!strcmp(argv[1], "--columns") && argc == 3 &&
	    (!strcmp(argv[2], "python") || !strcmp(argv[2], "markdown"))) {
		runcols_print(stdout, argv[2][0] == 'p' ? RUNCOLS_PYTHON : RUNCOLS_MARKDOWN);
		return 0;
	}
	for (size_t i = 0; i < sizeof(cmds) / sizeof(cmds[0]); i++)
		if (!strcmp(argv[1], cmds[i].name)) {
			if (!cmds[i].fn) { /* a weak command this build left out */
				fprintf(stderr, "flexrig: '%s' is not in this build (see README.md, "
						"Building)\n",
					argv[1]);
				return 1;
			}
			return cmds[i].fn(argc - 1, argv + 1);
		}
	fprintf(stderr, "flexrig: unknown command '%s'\n", argv[1]);
	usage(stderr);
	return EXIT_USAGE;
}
