/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_check.c - `flexrig check FILE [--set KEY=VALUE]...`: load and validate
 * an experiment file, print "FILE: ok" and the resolved values with units,
 * or the first error as "flexrig: FILE:LINE:COL: KEY: message"; with a
 * profile.shaper, the designed shaper's impulses as comments after them, and
 * with an estimator (and an LQR) their designs: gains, noise, closed-loop
 * pole radii on the design and on the observer model.  It never
 * touches hardware.  A CSV profile is read as `run` reads it (profile_init),
 * so a file that check passes is one that run takes.  `--schema` prints
 * the key tables of docs/config.md.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cmd.h"
#include "config/cfg.h"
#include "daemon/loop.h"
#include "daemon/profile.h"
#include "model/shaping.h"

/* The designed shaper as '#' comment lines. */
static void shaping_print(const struct shaping *sh, FILE *f)
{
	if (sh->type == CFG_SHAPER_NONE) {
		fprintf(f, "# shaper: none\n");
		return;
	}
	fprintf(f,
		"# shaper: %s on mode %d: %.4f Hz, damping ratio %.4f (model: %.4f Hz, %.4f), "
		"duration %.4f s\n",
		cfg_shaper_type_name(sh->type), sh->mode, sh->hz, sh->zeta, sh->model_hz,
		sh->model_zeta, shaper_duration_s(&sh->disc));
	fprintf(f, "#   continuous:");
	for (int i = 0; i < sh->cont.n; i++)
		fprintf(f, " %.5f@%.5fs", sh->cont.amp[i], sh->cont.t_s[i]);
	fprintf(f, "\n#   on the %.4g ms period:", sh->period_s * 1e3);
	for (int i = 0; i < sh->disc.n; i++)
		fprintf(f, " %.5f@%.5fs", sh->disc.amp[i], sh->disc.t_s[i]);
	fprintf(f,
		"\n#   residual vibration V at the design frequency %.4f, at -/+10 %% %.4f/%.4f\n",
		shaper_vibration(&sh->disc, sh->hz, sh->zeta),
		shaper_vibration(&sh->disc, sh->hz * 0.9, sh->zeta),
		shaper_vibration(&sh->disc, sh->hz * 1.1, sh->zeta));
}

static void usage(FILE *out)
{
	fprintf(out, "usage: flexrig check FILE [--set KEY=VALUE]...\n"
		     "       flexrig check --schema\n");
}

/*
 * cmd_check - the `check` subcommand; argv[0] is "check".
 * Context: init.  Return: 0, EXIT_CONFIG (78) if the file is bad,
 * EXIT_USAGE (64) for bad arguments, EXIT_FAILURE if out of memory.
 */
/*
 * check's command line: FILE and its --set overrides into @over, their
 * strings into @bufs (freed by the caller).  Return: -1 to go on, or the
 * exit code (0 after --help or --schema).
 */
static int check_options(int argc, char **argv, const char **file, struct cfg_override *over,
			 char **bufs, int *n_over)
{
	for (int i = 1; i < argc; i++) {
		const char *arg = argv[i], *kv = NULL;

		if (!strcmp(arg, "-h") || !strcmp(arg, "--help")) {
			usage(stdout);
			return 0;
		} else if (!strcmp(arg, "--schema")) {
			cfg_schema_print(stdout);
			return 0;
		} else if (!strcmp(arg, "--set")) {
			if (i + 1 >= argc) {
				fprintf(stderr, "flexrig: --set needs KEY=VALUE\n");
				usage(stderr);
				return EXIT_USAGE;
			}
			kv = argv[++i];
		} else if (!strncmp(arg, "--set=", 6)) {
			kv = arg + 6;
		} else if (arg[0] == '-' && arg[1]) {
			fprintf(stderr, "flexrig: check: unknown option '%s'\n", arg);
			usage(stderr);
			return EXIT_USAGE;
		} else if (*file) {
			fprintf(stderr, "flexrig: check: one FILE only, got '%s' and '%s'\n", *file,
				arg);
			usage(stderr);
			return EXIT_USAGE;
		} else {
			*file = arg;
			continue;
		}
		bufs[*n_over] = strdup(kv);
		if (!bufs[*n_over]) {
			fprintf(stderr, "flexrig: out of memory\n");
			return EXIT_FAILURE;
		}
		if (cfg_override_parse(bufs[*n_over], &over[*n_over])) {
			fprintf(stderr, "flexrig: --set %s: expected KEY=VALUE\n", kv);
			usage(stderr);
			free(bufs[*n_over]);
			bufs[*n_over] = NULL;
			return EXIT_USAGE;
		}
		(*n_over)++;
	}
	if (!*file) {
		fprintf(stderr, "flexrig: check: no FILE given\n");
		usage(stderr);
		return EXIT_USAGE;
	}
	return -1;
}

/* Each CSV profile of @c read as run reads it.  Return: 0, or the exit code. */
static int check_profiles(const struct cfg *c, const char *file)
{
	char err[CFG_ERR_MAX];

	for (int j = 0; j < CFG_JOINTS; j++) {
		struct profile p;
		int pr;

		if (c->profile[j].kind != CFG_PROFILE_CSV)
			continue;
		pr = profile_init(&p, c, j, err, sizeof(err));
		if (pr) {
			fprintf(stderr, "flexrig: %s: profile.joints[%d].file: %s\n", file, j, err);
			return pr == -ENOMEM ? EXIT_FAILURE : EXIT_CONFIG;
		}
		profile_free(&p);
	}
	return 0;
}

int cmd_check(int argc, char **argv)
{
	struct cfg_override *over;
	char **bufs;
	const char *file = NULL;
	char err[CFG_ERR_MAX];
	struct shaping sh;
	struct cfg *c;
	char *plugin_out = NULL;
	size_t plugin_len = 0;
	FILE *plugin_f;
	int n_over = 0, ret;

	over = calloc((size_t)argc + 1, sizeof(*over));
	bufs = calloc((size_t)argc + 1, sizeof(*bufs));
	c = malloc(sizeof(*c));
	if (!over || !bufs || !c) {
		fprintf(stderr, "flexrig: out of memory\n");
		ret = EXIT_FAILURE;
		goto out;
	}
	ret = check_options(argc, argv, &file, over, bufs, &n_over);
	if (ret >= 0)
		goto out;
	if (cfg_load_checked(file, over, n_over, exp_check, c, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		ret = EXIT_CONFIG;
		goto out;
	}
	ret = check_profiles(c, file);
	if (ret)
		goto out;
	/* the plugin loaded and its init run before anything is said to be ok */
	plugin_f = open_memstream(&plugin_out, &plugin_len);
	if (!plugin_f) {
		fprintf(stderr, "flexrig: out of memory\n");
		ret = EXIT_FAILURE;
		goto out;
	}
	ret = exp_check_plugin(c, plugin_f, err, sizeof(err));
	if (fclose(plugin_f) && !ret)
		ret = -ENOMEM;
	if (ret) {
		fprintf(stderr, "flexrig: %s: %s\n", file, err);
		ret = ret == -ENOMEM ? EXIT_FAILURE : EXIT_CONFIG;
		goto out;
	}
	printf("%s: ok\n", file);
	cfg_print(c, stdout);
	if (c->shaper.type != CFG_SHAPER_NONE && !shaping_design(&sh, c, NULL, err, sizeof(err)))
		shaping_print(&sh, stdout);
	exp_print_design(c, stdout);
	fputs(plugin_out ? plugin_out : "", stdout);
	ret = fflush(stdout) ? EXIT_FAILURE : 0;
out:
	for (int i = 0; bufs && i < n_over; i++)
		free(bufs[i]);
	free(bufs);
	free(over);
	free(c);
	free(plugin_out);
	return ret;
}
