/*
 * flexrigd.c - the daemon.  `flexrigd --once FILE [--out DIR]` runs one
 * experiment and exits; the rest of its options are those of
 * experiment_main (daemon/experiment.c).
 */
#include <stdio.h>
#include <string.h>

#include "daemon/cmd.h"
#include "daemon/experiment.h"

static void usage(FILE *f)
{
	fprintf(f, "usage: flexrigd --once FILE [--out DIR] [--set KEY=VALUE]... "
		   "[--clock virtual|real] [--quiet]\n");
}

int main(int argc, char **argv)
{
	if (argc >= 2 && (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help"))) {
		usage(stdout);
		return 0;
	}
	if (argc < 3 || strcmp(argv[1], "--once")) {
		usage(stderr);
		return EXIT_USAGE;
	}
	return experiment_main("flexrigd", argc - 1, argv + 1);
}
