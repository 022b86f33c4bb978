/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * model_ref.c - the observer model of an experiment file as a state
 * derivative for SciPy (solve_ivp.py loads it with ctypes): the same
 * model_init and model_deriv as flexrig's loop, and the same input, the
 * joints' profiles held over each loop period as the loop holds them; and
 * at any volts, for tests/python/test_model_np.py.  A shared object for
 * make bench and make check only; not part of flexrig.
 */
#include <math.h>
#include <stdio.h>

#include "config/cfg.h"
#include "daemon/profile.h"
#include "model/model.h"

int ref_init(const char *file);
int ref_state(double *x0, int n);
int ref_deriv(double t_s, const double *x, double *xdot);
int ref_deriv_volts(const double *x, const double *volts, double *xdot);
double ref_period_s(void);
double ref_duration_s(void);

/* One model per process: ctypes calls plain functions. */
static struct {
	struct cfg cfg;
	struct model m;
	struct profile prof[2];
	double period_s;
} ref;

/*
 * ref_init - load @file (an experiment file) and build its observer model
 * and profiles.  Context: init.  Return: the state's length, or -1.
 */
int ref_init(const char *file)
{
	char err[CFG_ERR_MAX];

	if (cfg_load(file, NULL, 0, &ref.cfg, err, sizeof(err)))
		goto fail;
	ref.period_s = ref.cfg.loop.period_ms * 1e-3;
	if (model_init(&ref.m, &ref.cfg.rig, &ref.cfg.model, ref.period_s, err, sizeof(err)))
		goto fail;
	for (int j = 0; j < 2; j++)
		if (profile_init(&ref.prof[j], &ref.cfg, j, err, sizeof(err)))
			goto fail;
	return 2 * ref.m.n;
fail:
	fprintf(stderr, "model_ref: %s\n", err);
	return -1;
}

/* ref_state - the model's initial state (at rest) into @x0[@n].  Return: 0 or -1. */
int ref_state(double *x0, int n)
{
	if (n != 2 * ref.m.n)
		return -1;
	for (int i = 0; i < n; i++)
		x0[i] = ref.m.x[i];
	return 0;
}

/* ref_deriv - dx/dt at @t_s: volts held from the period's start.  Return: 0 or -EDOM. */
int ref_deriv(double t_s, const double *x, double *xdot)
{
	double t_tick = ref.period_s * floor(t_s / ref.period_s + 1e-9);
	double volts[2] = {profile_volts(&ref.prof[0], t_tick),
			   profile_volts(&ref.prof[1], t_tick)};

	return model_deriv(&ref.m, x, volts, xdot);
}

/* ref_deriv_volts - dx/dt at @volts[2].  Context: any.  Return: 0 or -EDOM. */
int ref_deriv_volts(const double *x, const double *volts, double *xdot)
{
	return model_deriv(&ref.m, x, volts, xdot);
}

double ref_period_s(void)
{
	return ref.period_s;
}

double ref_duration_s(void)
{
	return ref.cfg.loop.duration_s;
}
