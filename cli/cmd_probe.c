/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_probe.c - `flexrig probe [DEVICE]`: what a Comedi card offers
 * (board, subdevices, channels, ranges, calibration) and a starting
 * `backend:` section for the experiment file.  Reads only; writes nothing
 * to the card.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cmd.h"

extern int comedi_probe(const char *device, FILE *out, char *err, size_t errlen)
	__attribute__((weak));

/*
 * cmd_probe - the `probe` subcommand.  Context: init.
 * Return: 0, 1 if the device cannot be opened, 64 usage.
 */
int cmd_probe(int argc, char **argv)
{
	const char *dev = "/dev/comedi0";
	char err[512];

	if (argc > 1 && (!strcmp(argv[1], "-h") || !strcmp(argv[1], "--help"))) {
		printf("usage: flexrig probe [DEVICE]   (default /dev/comedi0)\n");
		return 0;
	}
	if (argc > 2 || (argc == 2 && argv[1][0] == '-')) {
		fprintf(stderr, "usage: flexrig probe [DEVICE]\n");
		return EXIT_USAGE;
	}
	if (argc == 2)
		dev = argv[1];
	if (!comedi_probe) {
		fprintf(stderr, "flexrig probe: this build has no Comedi support\n");
		return EXIT_FAILURE;
	}
	if (comedi_probe(dev, stdout, err, sizeof(err))) {
		fprintf(stderr, "flexrig probe: %s\n", err);
		return EXIT_FAILURE;
	}
	return 0;
}
