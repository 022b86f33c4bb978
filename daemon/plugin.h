/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * plugin.h - control.type plugin: a control law in a shared object
 * (include/flexrig/controller.h, docs/controllers.md).  Loaded and
 * initialised off the RT thread (plugin_open, plugin_init): the file
 * resolved once, checked (owner and mode of it and of every directory
 * above it when it must come from trusted directories), opened without
 * following a link and loaded through /proc/self/fd, so that the file
 * checked is the file loaded; its descriptor's ABI version and symbols
 * checked.  In the tick, plugin_step times the call and clamps and counts
 * what it returns.
 */
#ifndef FLEXRIG_PLUGIN_H
#define FLEXRIG_PLUGIN_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "config/cfg.h"
#include "include/flexrig/controller.h"
#include "model/lqgdesign.h"
#include "model/model.h"

struct plugin {
	void *dl;
	const struct flexrig_controller *d;
	void *state;
	bool inited;
	char path[CFG_PATH_MAX]; /* the file loaded, resolved */
	struct flexrig_ctl_setup setup;
	struct flexrig_ctl_param params[CFG_PARAMS_MAX];
	char *config_yaml;
	struct lqg_plant plant;
	double kx[LQG_NU * MODEL_X_MAX], ku[LQG_NU * LQG_NU], fq[MODEL_N_MAX * LQG_NU],
	    fu[LQG_NU * LQG_NU], fv[LQG_NU], tip_q[2 * MODEL_N_MAX], tip[2 * MODEL_X_MAX],
	    ki[LQG_NU * LQG_NU], ang[LQG_NU * MODEL_X_MAX];
	double lo_V[2], hi_V[2];
	int64_t max_step_ns; /* control.plugin.max_step_share of the period */
	int max_bad;	     /* control.plugin.max_bad_outputs */
	/* RT */
	struct flexrig_ctl_input in;
	int bad_in_a_row;
	uint64_t bad_total; /* outputs clamped, over the experiment */
	int64_t step_ns;    /* the last step's duration */
	int64_t step_max_ns;
};

enum plugin_result {
	PLUGIN_OK = 0,
	PLUGIN_BAD_OUTPUT, /* max_bad outputs in a row clamped: trip */
	PLUGIN_SLOW,	   /* the step took longer than max_step_ns: trip */
};

/*
 * plugin_open - load @c's control.plugin.path.  A bare name is looked up
 * in @dirs (':'-separated).  With @trusted_only (a daemon's client), the
 * file must be inside one of @dirs, and it and every directory from it up
 * to / owned by root and not writable by group or others.  Then the
 * descriptor: its symbol, its ABI version, its functions.
 * Context: init.  Return: 0, or -EINVAL (the config's problem, @err says
 * which plugin and why) or -ENOMEM.
 */
int plugin_open(struct plugin *p, const struct cfg *c, const char *dirs, bool trusted_only,
		char *err, size_t errlen);

/*
 * plugin_init - the plugin's init with @c (resolved), observer model @obs
 * (linearised here), Kalman gain @kalman_m (NULL without estimator.type
 * kalman) and LQR design @g (NULL without one); each parameter it leaves
 * untaken is an error.  @dry_run for flexrig check.  Context: init.
 * Return: 0 or -EINVAL / -ENOMEM with @err set.
 */
int plugin_init(struct plugin *p, const struct cfg *c, const struct model *obs,
		const double *kalman_m, const struct lqg_ctl *g, bool dry_run, char *err,
		size_t errlen);

/* plugin_reset - the plugin's reset, and the counters.  Context: RT. */
void plugin_reset(struct plugin *p);

/*
 * plugin_step - the plugin's step on p->in, timed, into @out_V, clamped
 * to the output limits (a non-finite output to 0 V) and counted.
 * Context: RT.  Return: PLUGIN_OK, or why the rig must trip, with @msg
 * (@len bytes) saying it in a person's words.
 */
enum plugin_result plugin_step(struct plugin *p, double out_V[2], char *msg, size_t len);

/* plugin_print - name, version, file and the parameters taken, as '#' lines.  Context: init. */
void plugin_print(const struct plugin *p, FILE *f);

/* plugin_close - fini, then unload.  Safe on a zeroed or half-opened one.  Context: init. */
void plugin_close(struct plugin *p);

#endif
