/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * calibrate.c - fits what the paper leaves open (the two drive gains and
 * the bang-bang switching times) to its zero-payload results, on the
 * observer model alone, exactly as the loop would run it (the same
 * profile module, the same tick times).  Run by `make reproduce`; the
 * method and its result are in docs/reproduction.md.
 *
 * Usage: calibrate [--literal] [FILE]   (FILE: default config/paper.yaml)
 *   prints, as Markdown, the calibration and a scan of other switching
 *   times; with --literal, the frequencies Table 1 gives read literally.
 *   Exit 2: FILE is not at the calibration it prints.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/cfg.h"
#include "analysis/paper.h"
#include "daemon/profile.h"
#include "model/metrics.h"
#include "model/model.h"

#define TICKS_MAX 100000

/* One candidate: gains, and per joint the switch and stop times. */
struct trial {
	double k[2];	     /* N m/V */
	double sw[2], st[2]; /* s */
};

struct outcome {
	double ss[2], ts[2], os[2]; /* rad, s, % */
	double rate[2];		    /* mean hub rate over the last second, rad/s */
	double maxd_mm[2];
	bool settled[2];
};

static double t_s[TICKS_MAX], theta[2][TICKS_MAX], defl[2][TICKS_MAX];

/* The model run of @c with @tr's gains and times.  Return: 0 or -1. */
static int simulate(const struct cfg *base, const struct trial *tr, struct outcome *o)
{
	static struct cfg c;
	static struct model m;
	struct profile prof[2];
	char err[CFG_ERR_MAX];
	int64_t period_ns;
	long n;

	c = *base;
	for (int j = 0; j < 2; j++) {
		c.rig.drive[j].gain_Nm_per_V = tr->k[j];
		c.profile[j].start_s = 0;
		c.profile[j].switch_s = tr->sw[j];
		c.profile[j].stop_s = tr->st[j];
	}
	if (cfg_validate(&c, err, sizeof(err)))
		return -1;
	period_ns = llround(c.loop.period_ms * 1e6);
	n = lround(c.loop.duration_s * 1e9 / (double)period_ns);
	if (n < 200 || n > TICKS_MAX)
		return -1;
	if (model_init(&m, &c.rig, &c.model, (double)period_ns * 1e-9, err, sizeof(err)))
		return -1;
	model_reset(&m, 0);
	for (int j = 0; j < 2; j++)
		if (profile_init(&prof[j], &c, j, err, sizeof(err)))
			return -1;
	/* as daemon/loop.c: outputs at the tick, then the tick's volts for one period */
	for (long k = 0; k < n; k++) {
		struct model_out mo;
		double v[2], tk = (double)k * (double)period_ns * 1e-9;

		model_outputs(&m, m.x, &mo);
		t_s[k] = tk;
		for (int j = 0; j < 2; j++) {
			theta[j][k] = mo.theta_rad[j];
			defl[j][k] = mo.gauge_defl_m[j];
			v[j] = profile_volts(&prof[j], tk);
		}
		if (model_step(&m, v))
			return -1;
	}
	for (int j = 0; j < 2; j++) {
		struct step_metrics s;
		long k1 = n - lround(1.0 / ((double)period_ns * 1e-9));

		profile_free(&prof[j]);
		metrics_step(t_s, theta[j], (size_t)n, &s);
		o->ss[j] = s.steady_state;
		o->ts[j] = s.settling_time_s;
		o->os[j] = s.overshoot_pct;
		o->settled[j] = s.settled;
		o->rate[j] = (theta[j][n - 1] - theta[j][k1]) / (t_s[n - 1] - t_s[k1]);
		o->maxd_mm[j] = 1e3 * metrics_max_abs(defl[j], (size_t)n);
	}
	return 0;
}

/*
 * Newton on (k1, k2) so that the model's steady states are @ss, at
 * @tr's times; the Jacobian by forward differences (the coupling makes
 * each gain move both hubs).  Return: 0, or -1 if it does not converge.
 */
static int solve_gains(const struct cfg *c, struct trial *tr, const double ss[2], struct outcome *o)
{
	for (int it = 0; it < 40; it++) {
		double f[2], jac[2][2], det, d0, d1;
		struct outcome p;

		if (simulate(c, tr, o))
			return -1;
		f[0] = o->ss[0] - ss[0];
		f[1] = o->ss[1] - ss[1];
		if (fabs(f[0]) < 1e-7 && fabs(f[1]) < 1e-7)
			return 0;
		for (int i = 0; i < 2; i++) {
			struct trial t2 = *tr;
			double h = 1e-5 * tr->k[i];

			t2.k[i] += h;
			if (simulate(c, &t2, &p))
				return -1;
			jac[0][i] = (p.ss[0] - o->ss[0]) / h;
			jac[1][i] = (p.ss[1] - o->ss[1]) / h;
		}
		det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
		if (!isfinite(det) || det == 0)
			return -1;
		d0 = -(jac[1][1] * f[0] - jac[0][1] * f[1]) / det;
		d1 = -(-jac[1][0] * f[0] + jac[0][0] * f[1]) / det;
		/* damped: a full step can land on another branch of the coupled motion */
		d0 = fmax(-0.3 * tr->k[0], fmin(0.3 * tr->k[0], d0));
		d1 = fmax(-0.3 * tr->k[1], fmin(0.3 * tr->k[1], d1));
		tr->k[0] += d0;
		tr->k[1] += d1;
		if (tr->k[0] <= 0 || tr->k[1] <= 0)
			return -1;
	}
	return -1;
}

static void row(double T, const struct trial *tr, const struct outcome *o)
{
	printf("| %.2f | %.3f | %.3f | %s%.2f | %s%.2f | %.1f | %.1f | %.2f | %.2f | %+.4f |\n", T,
	       tr->k[0], tr->k[1], o->settled[0] ? "" : ">", o->ts[0], o->settled[1] ? "" : ">",
	       o->ts[1], o->os[0], o->os[1], o->maxd_mm[0], o->maxd_mm[1], o->rate[1]);
}

static void trial_at(const struct cfg *c, double T, struct trial *tr)
{
	for (int j = 0; j < 2; j++) {
		tr->k[j] = c->rig.drive[j].gain_Nm_per_V;
		tr->sw[j] = T;
		tr->st[j] = 2 * T;
	}
	/* the rigid arm's angle goes as k T^2: start the gains from there */
	for (int j = 0; j < 2; j++)
		tr->k[j] *= pow(c->profile[j].switch_s / T, 2);
}

/* Coupled (hubs free, theta2 = 0) and clamped (eq. 23) frequencies of @rig. */
static void modes_row(const char *what, const struct cfg *c, const struct cfg_rig *rig,
		      enum cfg_stiffness k)
{
	static struct model m;
	struct cfg_model mc = c->model;
	double hz[2 * MODEL_MODES_MAX];
	char err[CFG_ERR_MAX];
	int n;

	mc.stiffness = k;
	mc.substeps = 0; /* the frequencies do not depend on it; a stiff link needs many */
	if (model_init(&m, rig, &mc, c->loop.period_ms * 1e-3, err, sizeof(err))) {
		printf("| %s | (model_init: %s) | | | |\n", what, err);
		return;
	}
	n = model_coupled_hz(&m, 0, hz);
	printf("| %s | %s | %.2f, %.2f | %.2f, %.2f | ", what,
	       k == CFG_STIFFNESS_PAPER ? "paper (29)" : "consistent", m.link[0].clamped_hz[0],
	       m.link[0].clamped_hz[1], m.link[1].clamped_hz[0], m.link[1].clamped_hz[1]);
	for (int i = 0; i < n; i++)
		printf("%s%.2f", i ? ", " : "", hz[i]);
	printf(" |\n");
}

/* What Table 1 gives read literally: EI as printed, rho as a mass per length. */
static void literal_modes(const struct cfg *c)
{
	static const double ei_t1[2] = {1768.80, 597.87}, rho_t1[2] = {2666.67, 2684.56};
	struct cfg_rig rig[4];

	for (int v = 0; v < 4; v++) {
		rig[v] = c->rig;
		for (int j = 0; j < 2; j++) {
			if (v & 1)
				rig[v].links[j].flexural_rigidity_Nm2 = ei_t1[j];
			if (v & 2) /* a link of rho * l kg: the config's bounds would refuse it */
				rig[v].links[j].mass_kg = rho_t1[j] * rig[v].links[j].length_m;
		}
	}
	printf(
	    "| parameters | stiffness | link 1 clamped | link 2 clamped | coupled, hubs free |\n");
	printf("|---|---|--:|--:|--:|\n");
	modes_row("flexrig: EI = E w t^3 / 12, rho = m / l", c, &rig[0], CFG_STIFFNESS_CONSISTENT);
	modes_row("flexrig: EI = E w t^3 / 12, rho = m / l", c, &rig[0], CFG_STIFFNESS_PAPER);
	modes_row("Table 1's EI (1768.80, 597.87 N m^2)", c, &rig[1], CFG_STIFFNESS_CONSISTENT);
	modes_row("Table 1's EI (1768.80, 597.87 N m^2)", c, &rig[1], CFG_STIFFNESS_PAPER);
	modes_row("Table 1's rho as kg/m (links of 1333 and 1342 kg)", c, &rig[2],
		  CFG_STIFFNESS_CONSISTENT);
	modes_row("Table 1's EI and rho", c, &rig[3], CFG_STIFFNESS_CONSISTENT);
	modes_row("Table 1's EI and rho", c, &rig[3], CFG_STIFFNESS_PAPER);
	printf("\n");
}

int main(int argc, char **argv)
{
	bool literal = argc > 1 && !strcmp(argv[1], "--literal");
	const char *file = argc > 1 + literal ? argv[1 + literal] : "config/paper.yaml";
	const struct paper_case *p0 = &paper_cases[0];
	static struct cfg c;
	char err[CFG_ERR_MAX];
	double ss[2], ts[2], T, dt;
	struct trial tr;
	struct outcome o;
	int ret = 0;

	if (cfg_load(file, NULL, 0, &c, err, sizeof(err))) {
		fprintf(stderr, "calibrate: %s\n", err);
		return 78;
	}
	if (c.rig.payload_mass_kg != 0 || c.profile[0].kind != CFG_PROFILE_BANGBANG ||
	    c.profile[1].kind != CFG_PROFILE_BANGBANG) {
		fprintf(stderr, "calibrate: %s: wants the zero-payload rig with bang-bang inputs\n",
			file);
		return 64;
	}
	if (literal) {
		literal_modes(&c);
		return 0;
	}
	dt = c.loop.period_ms * 1e-3;
	for (int j = 0; j < 2; j++) {
		ss[j] = p0->steady_state_rad[j][1];
		ts[j] = p0->settling_time_s[j][1];
	}
	/*
	 * The switching time.  A rigid arm driven rest to rest by +A for T
	 * and -A for T enters a band of +/-2 % about its final angle at
	 * (2 - sqrt(0.04)) T = 1.8 T.  The paper's experiment settles at
	 * 0.88 s and 0.63 s; "the same form of signal" drives both joints, so
	 * one T, from their mean, on the loop's tick grid.
	 */
	T = dt * round(0.5 * (ts[0] + ts[1]) / 1.8 / dt);
	printf("Targets, the paper's zero-payload experiment: steady states %.2f and %+.2f rad "
	       "(§4.1), settling times %.2f and %.2f s (Table 2).\n\n",
	       ss[0], ss[1], ts[0], ts[1]);
	printf("Switching time: T = mean(%.2f, %.2f) / 1.8 = %.3f s, on the %g ms tick grid "
	       "**%.2f s** (switch at T, stop at 2 T, both joints).\n\n",
	       ts[0], ts[1], 0.5 * (ts[0] + ts[1]) / 1.8, dt * 1e3, T);
	trial_at(&c, T, &tr);
	if (solve_gains(&c, &tr, ss, &o)) {
		fprintf(stderr, "calibrate: the gains did not converge at T = %.2f s\n", T);
		return 1;
	}
	printf("Gains (Newton on the model's steady states): **%.3f** and **%.3f** N m/V.\n\n",
	       tr.k[0], tr.k[1]);
	printf("The model then gives: steady states %.4f and %+.4f rad, settling %.2f and %.2f s, "
	       "overshoot %.1f and %.1f %%, maximum deflection %.2f and %.2f mm.\n\n",
	       o.ss[0], o.ss[1], o.ts[0], o.ts[1], o.os[0], o.os[1], o.maxd_mm[0], o.maxd_mm[1]);
	if (fabs(c.profile[0].switch_s - T) > 1e-9 || fabs(c.profile[1].switch_s - T) > 1e-9 ||
	    fabs(c.rig.drive[0].gain_Nm_per_V - tr.k[0]) > 5e-4 ||
	    fabs(c.rig.drive[1].gain_Nm_per_V - tr.k[1]) > 5e-4) {
		printf(
		    "**%s is not at this calibration** (it has switch %.2f / %.2f s, gains %.4g / "
		    "%.4g N m/V).\n\n",
		    file, c.profile[0].switch_s, c.profile[1].switch_s,
		    c.rig.drive[0].gain_Nm_per_V, c.rig.drive[1].gain_Nm_per_V);
		ret = 2;
	} else {
		printf("%s is at this calibration (gains to 3 decimals).\n\n", file);
	}

	printf("Other switching times, each with its own gains fitted to the same steady states "
	       "(\">\" = not settled within the record; the last column is hub 2's mean rate "
	       "over the last second):\n\n");
	printf("| T (s) | k1 (N m/V) | k2 (N m/V) | settling 1 (s) | settling 2 (s) | overshoot 1 "
	       "(%%) | overshoot 2 (%%) | max defl. 1 (mm) | max defl. 2 (mm) | hub 2 rate "
	       "(rad/s) |\n");
	printf("|--:|--:|--:|--:|--:|--:|--:|--:|--:|--:|\n");
	for (int i = 0; i <= 8; i++) {
		double Ti = 0.20 + 0.05 * i;
		struct trial ti;
		struct outcome oi;

		trial_at(&c, Ti, &ti);
		if (solve_gains(&c, &ti, ss, &oi))
			printf("| %.2f | (no convergence) | | | | | | | | |\n", Ti);
		else
			row(Ti, &ti, &oi);
	}
	printf("\n");
	return ret;
}
