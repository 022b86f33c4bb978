/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmdline.h - the option loop the flexrig commands share: -h/--help, an
 * unknown option or one without its argument, and the wrong number of
 * operands are answered the same way by every command (usage, exit 64).
 * In config/ beside the exit codes, because both mains use it: flexrig's
 * commands in cli/, and in daemon/ flexrigd's service mode (service.c)
 * and the one-shot run of `flexrig run` and `flexrigd --once`
 * (experiment.c); daemon/ may not include cli/.
 */
#ifndef FLEXRIG_CMDLINE_H
#define FLEXRIG_CMDLINE_H

#include <getopt.h>
#include <stdbool.h>

/* One command's options: up to @missing the command's, the last two cmdline_next's. */
struct cmdline {
	const char *usage;	       /* printed after "usage: ", then a newline */
	const char *shortopts;	       /* getopt_long's, 'h' among them */
	const struct option *longopts; /* "help" -> 'h' among them */
	int min_args, max_args;	       /* operands wanted after the options */
	const char *missing;	       /* NULL, or said (with a newline) before the usage when
					* fewer than min_args operands are given */
	bool begun;
	int code; /* after cmdline_next returned -1: -1 go on, else the exit code */
};

/*
 * cmdline_next - the next of @c's options that is the command's own, as
 * getopt_long(3) returns it (optarg set; optind reset on the first call).
 * -h/--help prints the usage on stdout and ends the loop with code 0; an
 * unknown option or a missing argument (getopt_long has said which)
 * prints it on stderr and ends it with EXIT_USAGE.  After the last option,
 * the operands are counted: outside [min_args, max_args] is @c->missing
 * (if there are too few) and the usage on stderr, EXIT_USAGE; else code -1
 * and the operands are argv[optind] to argv[argc - 1].
 * Context: init.  Return: an option character, or -1 with @c->code set.
 */
int cmdline_next(struct cmdline *c, int argc, char **argv);

/*
 * cmdline_usage_error - the usage on stderr, for a command's own check
 * of its options that fails.  Context: init.  Return: EXIT_USAGE.
 */
int cmdline_usage_error(const struct cmdline *c);

#endif
