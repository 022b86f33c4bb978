/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_safe.c - `flexrig safe [FILE] [--set KEY=VALUE]... [--socket PATH]`:
 * put the rig's motor outputs at 0 V.  A running flexrigd is asked first
 * (it cuts the outputs and ends its experiment); when none answers, the
 * device is opened from the file's backend section and written directly.
 * Meant also for after a crash (systemd runs it when flexrigd has died):
 * a DAQ card holds its last output after the process that wrote it is
 * gone.  Touches nothing but the outputs.
 */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/client.h"
#include "cli/cmd.h"
#include "config/cfg.h"
#include "config/cmdline.h"
#include "config/errmsg.h"

#define SAFE_DEFAULT_FILE "/etc/flexrig/rig.yaml"
#define OVERRIDES_MAX 16

/* Backends this build may lack: weak, NULL when absent. */
extern int comedi_zero_outputs(const struct cfg *c, FILE *out, char *err, size_t errlen)
	__attribute__((weak));
extern int can_zero_outputs(const struct cfg *c, FILE *out, char *err, size_t errlen)
	__attribute__((weak));

static const char usage[] =
    "flexrig safe [FILE] [--set KEY=VALUE]... [--socket PATH]\n"
    "  asks a running flexrigd for 0 V; without one, writes 0 V to both motor\n"
    "  outputs of FILE's backend (default " SAFE_DEFAULT_FILE ")";

/*
 * cmd_safe - the `safe` subcommand.  Context: init.
 * Return: 0 outputs at 0 V (or nothing to do), 1 it failed, 64 usage,
 * 78 bad config.
 */
/*
 * The outputs of @c's backend to 0 V without the daemon.  Return: 0, 1 when
 * the backend drives no hardware (said on stdout), or -errno with @err set.
 */
static int zero_backend(const struct cfg *c, const char *file, char *err, size_t errlen)
{
	switch (c->backend.type) {
	case CFG_BACKEND_SIM:
	case CFG_BACKEND_REPLAY:
		printf("flexrig safe: %s: backend %s drives no hardware; nothing to do\n", file,
		       cfg_backend_name(c->backend.type));
		return 1;
	case CFG_BACKEND_COMEDI:
		if (!comedi_zero_outputs) {
			errmsg(err, errlen, "this build has no Comedi support");
			return -ENOTSUP;
		}
		return comedi_zero_outputs(c, stdout, err, errlen);
	case CFG_BACKEND_CAN:
		if (!can_zero_outputs) {
			errmsg(err, errlen, "this build has no CAN support");
			return -ENOTSUP;
		}
		return can_zero_outputs(c, stdout, err, errlen);
	default:
		errmsg(err, errlen, "unknown backend");
		return -EINVAL;
	}
}

int cmd_safe(int argc, char **argv)
{
	static const struct option opts[] = {
		{"set", required_argument, NULL, 's'},
		{"socket", required_argument, NULL, 'S'},
		{"help", no_argument, NULL, 'h'},
		{0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "s:S:h",
			     .longopts = opts,
			     .min_args = 0,
			     .max_args = 1};
	struct cfg_override over[OVERRIDES_MAX];
	int n_over = 0, opt, ret;
	const char *file = SAFE_DEFAULT_FILE, *sock = NULL;
	char err[CFG_ERR_MAX];
	static struct cfg c;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'S':
			sock = optarg;
			break;
		case 's':
			if (n_over == OVERRIDES_MAX || cfg_override_parse(optarg, &over[n_over])) {
				fprintf(stderr, "flexrig safe: --set wants KEY=VALUE, got '%s'\n",
					optarg);
				return EXIT_USAGE;
			}
			n_over++;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	if (optind < argc)
		file = argv[optind];
	/* a live daemon owns the device: ask it; one that refuses keeps it */
	ret = client_safe(sock, err, sizeof(err));
	if (ret == 0) {
		printf("flexrig safe: flexrigd on %s cut the outputs to 0 V\n",
		       client_socket_path(sock));
		return 0;
	}
	if (ret == -EPERM || ret == -EACCES) {
		fprintf(stderr, "flexrig safe: %s\n", err);
		return EXIT_FAILURE;
	}
	ret = cfg_load(file, over, n_over, &c, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig safe: %s\n", err);
		return EXIT_CONFIG;
	}
	ret = zero_backend(&c, file, err, sizeof(err));
	if (ret == 1)
		return 0;
	if (ret == -ENOTSUP) {
		fprintf(stderr, "flexrig safe: %s\n", err);
		return EXIT_FAILURE;
	}
	if (ret) {
		fprintf(stderr, "flexrig safe: %s\n", err);
		return ret == -EINVAL ? EXIT_CONFIG : EXIT_FAILURE;
	}
	printf("flexrig safe: outputs at 0 V\n");
	return 0;
}
