/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_modes.c - `flexrig modes FILE [--json]`: the model's eigenfrequencies
 * linearised about the configured pose with the hubs free, and per link
 * the clamped-hub roots and frequencies of eqs. (22)-(23).
 */
#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <string.h>

#include "cli/cmd.h"
#include "config/cmdline.h"
#include "model/model.h"

int cmd_modes(int argc, char **argv)
{
	static const struct option opts[] = {
		{"json", no_argument, NULL, 'j'},
		{"help", no_argument, NULL, 'h'},
		{0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = "flexrig modes FILE [--json]",
			     .shortopts = "jh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	static struct cfg cfg;
	static struct model m;
	char err[CFG_ERR_MAX];
	double hz[2 * MODEL_MODES_MAX];
	bool json = false;
	int k;

	while (cmdline_next(&cl, argc, argv) != -1) /* 'j' */
		json = true;
	if (cl.code >= 0)
		return cl.code;
	if (cfg_load(argv[optind], NULL, 0, &cfg, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		return EXIT_CONFIG;
	}
	if (model_init(&m, &cfg.rig, &cfg.model, cfg.loop.period_ms * 1e-3, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		return EXIT_CONFIG;
	}
	k = model_coupled_hz(&m, cfg.model.pose_theta2_rad, hz);
	if (k < 0) {
		fprintf(stderr, "flexrig: eigenvalue problem failed: %s\n", strerror(-k));
		return 1;
	}
	if (json) {
		json_t *o = json_object(), *c = json_array(), *links = json_array();
		for (int i = 0; i < k; i++)
			json_array_append_new(c, json_real(hz[i]));
		for (int j = 0; j < 2; j++) {
			json_t *l = json_object(), *b = json_array(), *f = json_array();
			for (int i = 0; i < m.n_modes; i++) {
				json_array_append_new(b, json_real(m.link[j].beta_per_m[i]));
				json_array_append_new(f, json_real(m.link[j].clamped_hz[i]));
			}
			json_object_set_new(l, "beta_per_m", b);
			json_object_set_new(l, "clamped_hz", f);
			json_array_append_new(links, l);
		}
		json_object_set_new(o, "coupled_hz", c);
		json_object_set_new(o, "links", links);
		json_object_set_new(o, "pose_theta2_rad", json_real(cfg.model.pose_theta2_rad));
		json_object_set_new(o, "modes_per_link", json_integer(m.n_modes));
		json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(10));
		fputc('\n', stdout);
		json_decref(o);
		return 0;
	}
	printf("%s: %d assumed modes per link, linearised at theta2 = %.3f rad\n\n", cfg.name,
	       m.n_modes, cfg.model.pose_theta2_rad);
	printf("coupled modes, hubs free (Hz):");
	for (int i = 0; i < k; i++)
		printf(" %.2f", hz[i]);
	printf("\n\n");
	for (int j = 0; j < 2; j++) {
		printf("link %d clamped at its hub, tip mass %.4f kg, tip inertia %.3e kg m^2 "
		       "(eqs. 22-25)\n",
		       j + 1, m.link[j].tip_mass_kg, m.link[j].tip_inertia_kgm2);
		printf("  mode   beta (1/m)   beta*l     f (Hz)\n");
		for (int i = 0; i < m.n_modes; i++)
			printf("  %4d  %10.4f  %8.4f  %9.3f\n", i + 1, m.link[j].beta_per_m[i],
			       m.link[j].beta_per_m[i] * m.link[j].l_m, m.link[j].clamped_hz[i]);
	}
	return 0;
}
