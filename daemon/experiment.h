/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * experiment.h - run one experiment file to completion (shared by
 * `flexrig run` and `flexrigd --once`).
 */
#ifndef FLEXRIG_EXPERIMENT_H
#define FLEXRIG_EXPERIMENT_H

#include <stdbool.h>

/*
 * experiment_main - parse FILE [--out DIR] [--set K=V]... [--clock C]
 * [--quiet] from @argv (argv[0] is the command name), run, summarise.
 * Context: init (a whole program).  Return: the process exit code:
 * 0 completed or stopped by a signal, 1 fault, 64 usage, 78 bad config.
 */
int experiment_main(const char *prog, int argc, char **argv);

struct cfg;

/*
 * experiment_main_then - experiment_main, then, when the config sets
 * output.hdf5 and the run's files are written, @after(@prog, config, run
 * directory, --quiet given): `flexrig run` writes run.h5 there (the
 * daemon's side never links HDF5; with @after NULL, as in flexrigd
 * --once, a note says where run.h5 comes from).  A nonzero return of
 * @after becomes the exit code if the run's was 0.
 * Context: init (a whole program).  Return: as experiment_main.
 */
int experiment_main_then(const char *prog, int argc, char **argv,
			 int (*after)(const char *prog, const struct cfg *c, const char *dir,
				      bool quiet));

/*
 * experiment_print_summary - the one-screen summary of the run in @dir,
 * read from its summary.json so it says what the file says.  Context: init.
 * Return: 0, or -1 when summary.json cannot be read (said on @f).
 */
#include <stdio.h>
int experiment_print_summary(const char *dir, FILE *f);

#endif
