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

#include "config/cfg.h"
#include "cli/cmd.h"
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
	fprintf(f, "\n#   residual vibration V at the design frequency %.4f, at -/+10 %% %.4f/%.4f\n",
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
int cmd_check(int argc, char **argv)
{
	struct cfg_override *over;
	char **bufs;
	const char *file = NULL;
	char err[CFG_ERR_MAX];
	struct shaping sh;
	struct cfg *c;
	int n_over = 0, ret = EXIT_USAGE;

	over = calloc((size_t)argc + 1, sizeof(*over));
	bufs = calloc((size_t)argc + 1, sizeof(*bufs));
	c = malloc(sizeof(*c));
	if (!over || !bufs || !c) {
		fprintf(stderr, "flexrig: out of memory\n");
		ret = EXIT_FAILURE;
		goto err_free;
	}
	for (int i = 1; i < argc; i++) {
		const char *arg = argv[i], *kv = NULL;

		if (!strcmp(arg, "-h") || !strcmp(arg, "--help")) {
			usage(stdout);
			ret = 0;
			goto err_free;
		} else if (!strcmp(arg, "--schema")) {
			cfg_schema_print(stdout);
			ret = 0;
			goto err_free;
		} else if (!strcmp(arg, "--set")) {
			if (i + 1 >= argc) {
				fprintf(stderr, "flexrig: --set needs KEY=VALUE\n");
				usage(stderr);
				goto err_free;
			}
			kv = argv[++i];
		} else if (!strncmp(arg, "--set=", 6)) {
			kv = arg + 6;
		} else if (arg[0] == '-' && arg[1]) {
			fprintf(stderr, "flexrig: check: unknown option '%s'\n", arg);
			usage(stderr);
			goto err_free;
		} else if (file) {
			fprintf(stderr, "flexrig: check: one FILE only, got '%s' and '%s'\n", file,
				arg);
			usage(stderr);
			goto err_free;
		} else {
			file = arg;
			continue;
		}
		bufs[n_over] = strdup(kv);
		if (!bufs[n_over]) {
			fprintf(stderr, "flexrig: out of memory\n");
			ret = EXIT_FAILURE;
			goto err_free;
		}
		if (cfg_override_parse(bufs[n_over], &over[n_over])) {
			fprintf(stderr, "flexrig: --set %s: expected KEY=VALUE\n", kv);
			usage(stderr);
			free(bufs[n_over]);
			bufs[n_over] = NULL;
			goto err_free;
		}
		n_over++;
	}
	if (!file) {
		fprintf(stderr, "flexrig: check: no FILE given\n");
		usage(stderr);
		goto err_free;
	}
	if (cfg_load_checked(file, over, n_over, exp_check, c, err, sizeof(err))) {
		fprintf(stderr, "flexrig: %s\n", err);
		ret = EXIT_CONFIG;
		goto err_free;
	}
	for (int j = 0; j < CFG_JOINTS; j++) {
		struct profile p;
		int pr;

		if (c->profile[j].kind != CFG_PROFILE_CSV)
			continue;
		pr = profile_init(&p, c, j, err, sizeof(err));
		if (pr) {
			fprintf(stderr, "flexrig: %s: profile.joints[%d].file: %s\n", file, j, err);
			ret = pr == -ENOMEM ? EXIT_FAILURE : EXIT_CONFIG;
			goto err_free;
		}
		profile_free(&p);
	}
	printf("%s: ok\n", file);
	cfg_print(c, stdout);
	if (c->shaper.type != CFG_SHAPER_NONE && !shaping_design(&sh, c, NULL, err, sizeof(err)))
		shaping_print(&sh, stdout);
	exp_print_design(c, stdout);
	ret = fflush(stdout) ? EXIT_FAILURE : 0;
err_free:
	for (int i = 0; bufs && i < n_over; i++)
		free(bufs[i]);
	free(bufs);
	free(over);
	free(c);
	return ret;
}
