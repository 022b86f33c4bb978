/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmdline.c - see cmdline.h.  getopt_long's own messages ("stop:
 * unrecognized option '--x'") stay; the usage follows them.
 */
#include <stdio.h>

#include "config/cmdline.h"
#include "config/exitcode.h"

int cmdline_usage_error(const struct cmdline *c)
{
	fprintf(stderr, "usage: %s\n", c->usage);
	return EXIT_USAGE;
}

int cmdline_next(struct cmdline *c, int argc, char **argv)
{
	int opt, n;

	if (!c->begun) {
		optind = 1;
		c->begun = true;
	}
	opt = getopt_long(argc, argv, c->shortopts, c->longopts, NULL);
	if (opt == 'h') {
		printf("usage: %s\n", c->usage);
		c->code = 0;
		return -1;
	}
	if (opt == '?' || opt == ':') {
		c->code = cmdline_usage_error(c);
		return -1;
	}
	if (opt != -1)
		return opt;
	n = argc - optind;
	if (n < c->min_args || n > c->max_args) {
		if (n < c->min_args && c->missing)
			fprintf(stderr, "%s\n", c->missing);
		c->code = cmdline_usage_error(c);
		return -1;
	}
	c->code = -1;
	return -1;
}
