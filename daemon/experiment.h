/*
 * experiment.h - run one experiment file to completion (shared by
 * `flexrig run` and `flexrigd --once`).
 */
#ifndef FLEXRIG_EXPERIMENT_H
#define FLEXRIG_EXPERIMENT_H

/*
 * experiment_main - parse FILE [--out DIR] [--set K=V]... [--clock C]
 * [--quiet] from @argv (argv[0] is the command name), run, summarise.
 * Context: init (a whole program).  Return: the process exit code:
 * 0 completed or stopped by a signal, 1 fault, 64 usage, 78 bad config.
 */
int experiment_main(const char *prog, int argc, char **argv);

/*
 * experiment_print_summary - the one-screen summary of the run in @dir,
 * read from its summary.json so it says what the file says.  Context: init.
 */
#include <stdio.h>
void experiment_print_summary(const char *dir, FILE *f);

#endif
