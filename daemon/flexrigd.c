/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * flexrigd.c - the daemon.  `flexrigd -c RIG.yaml` serves the control
 * socket (daemon/service.c); `flexrigd --once FILE [--out DIR]` runs one
 * experiment and exits (daemon/experiment.c); `flexrigd --version`.
 */
#include <stdio.h>
#include <string.h>

#include "config/exitcode.h"
#include "daemon/experiment.h"
#include "daemon/service.h"
#include "version.h"

int main(int argc, char **argv)
{
	if (argc == 2 && !strcmp(argv[1], "--version")) {
		printf("flexrigd %s\n", FLEXRIG_VERSION);
		return 0;
	}
	if (argc >= 2 && !strcmp(argv[1], "--once"))
		return experiment_main("flexrigd", argc - 1, argv + 1);
	return service_main(argc, argv);
}
