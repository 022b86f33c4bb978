/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commission.c - the plan of `flexrig commission`: the file with its
 * --set, the excitation experiments and their amplitudes, chosen on the
 * file's own model so that each stays within half of every safety limit,
 * and each experiment's excite.yaml and csv profiles.  docs/commission.md.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/commission.h"
#include "config/exitcode.h"
#include "config/outfile.h"
#include "model/model.h"

/* pulse widths of the excitation, s: edges for the modes, long pulses for the rigid motion */
static const double widths_s[] = {0.03, 0.05, 0.08, 0.12, 0.18, 0.25};
#define N_WIDTHS    (sizeof(widths_s) / sizeof(widths_s[0]))
/* joint 2 turns a fifth of joint 1's inertia: shorter pulses, more volts, for the same angles */
#define EXC_J2_WIDTH 1.0
#define EXC_START_S 0.2	 /* at rest before the first pulse */
#define EXC_GAP_S   0.35 /* 0 V between blocks: the modes ring down freely */
#define EXC_REST_S  1.0	 /* 0 V at the end: the record ends at rest */
/* the hub excursion the design allows at most, whatever the safety limits, rad */
#define EXC_MAX_RAD 1.5
/* an excited hub must move by this many encoder counts at least */
#define EXC_MIN_COUNTS 25
/* the amplitude the model is first predicted at, V: small enough to be linear */
#define EXC_PROBE_V 0.02

static unsigned lcg(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return (*s >> 16) & 0x7fff;
}

/*
 * Blocks of four pulses, +A -A -A +A of one width each: the first pair
 * moves the hub and stops it, the second brings it back, so (friction
 * aside) every block ends at rest where it started.  Widths drawn from
 * widths_s by the experiment's seed, one stream per joint.
 */
double comm_excitation(const struct comm_exp *e, int j, double amp_V, double t_s)
{
	unsigned s = e->seed * 2654435761u + (unsigned)j * 977u + 1u;
	double t = EXC_START_S, end = e->duration_s - EXC_REST_S;

	if (!e->drive[j] || t_s < t)
		return 0;
	for (;;) {
		double w = widths_s[lcg(&s) % N_WIDTHS] * (j ? EXC_J2_WIDTH : 1);

		if (t + 4 * w > end)
			return 0;
		if (t_s < t + 4 * w) {
			int k = (int)((t_s - t) / w);
			return k == 0 || k == 3 ? amp_V : -amp_V;
		}
		t += 4 * w + EXC_GAP_S;
		if (t_s < t)
			return 0;
	}
}

/* The experiments: each joint alone, both together, both again (held back). */
static void plan_experiments(struct commission *c)
{
	static const struct {
		const char *name;
		bool d1, d2, held;
		double dur;
	} plan[COMM_EXPS_MAX] = {
	    {"excite-joint1", true, false, false, 8},
	    {"excite-joint2", false, true, false, 8},
	    {"excite-both", true, true, false, 8},
	    {"validate", true, true, true, 6},
	};

	c->n_exp = COMM_EXPS_MAX;
	for (int i = 0; i < c->n_exp; i++) {
		struct comm_exp *e = &c->exp[i];

		memset(e, 0, sizeof(*e));
		snprintf(e->name, sizeof(e->name), "%s", plan[i].name);
		snprintf(e->dir, sizeof(e->dir), "%.*s/%s", (int)(sizeof(e->dir) - 40), c->out,
			 e->name);
		e->drive[0] = plan[i].d1;
		e->drive[1] = plan[i].d2;
		e->held_back = plan[i].held;
		e->duration_s = plan[i].dur;
		e->seed = (unsigned)i + 1;
		e->status = -1;
	}
}

/*
 * Experiment @e on the file's model at amplitudes @amp: the peaks of
 * |hub angle|, |hub rate| and |gauge deflection|.  Return: 0 or -errno.
 */
static int predict(const struct commission *c, struct comm_exp *e)
{
	double period = c->base.loop.period_ms * 1e-3;
	struct model *m = malloc(sizeof(*m));
	char err[CFG_ERR_MAX];
	struct model_out o;
	long n = lround(e->duration_s / period);
	int ret =
	    m ? model_init(m, &c->base.rig, &c->base.model, period, err, sizeof(err)) : -ENOMEM;

	if (ret) {
		fprintf(stderr, "flexrig: commission: %s: the model: %s\n", c->file,
			m ? err : "out of memory");
		free(m);
		return ret;
	}
	for (int j = 0; j < CFG_JOINTS; j++)
		e->peak_rad[j] = e->peak_rate[j] = e->peak_defl_m[j] = 0;
	for (long k = 0; k < n && !ret; k++) {
		double v[2];

		model_outputs(m, m->x, &o);
		for (int j = 0; j < CFG_JOINTS; j++) {
			e->peak_rad[j] = fmax(e->peak_rad[j], fabs(o.theta_rad[j]));
			e->peak_rate[j] = fmax(e->peak_rate[j], fabs(o.omega_rad_s[j]));
			e->peak_defl_m[j] = fmax(e->peak_defl_m[j], fabs(o.gauge_defl_m[j]));
			v[j] = comm_excitation(e, j, e->amp_V[j], (double)k * period);
		}
		ret = model_step(m, v);
	}
	free(m);
	if (ret)
		fprintf(stderr,
			"flexrig: commission: %s: the model diverged under the excitation\n",
			c->file);
	return ret ? -EDOM : 0;
}

/* The factor by which @e's peaks may grow to reach half of each limit; the limit it meets in @why.
 */
static double room(const struct commission *c, const struct comm_exp *e, const char **why, int *jw)
{
	const struct cfg_safety *s = &c->base.safety;
	double f = INFINITY;

	for (int j = 0; j < CFG_JOINTS; j++) {
		double lim[3] = {fmin(0.5 * s->theta_limit_rad[j], EXC_MAX_RAD),
				 0.5 * s->rate_limit_rad_per_s[j], 0.5 * s->deflection_limit_m[j]};
		double peak[3] = {e->peak_rad[j], e->peak_rate[j], e->peak_defl_m[j]};
		static const char *const names[3] = {"safety.theta_limit_rad",
						     "safety.rate_limit_rad_per_s",
						     "safety.deflection_limit_m"};

		for (int q = 0; q < 3; q++)
			if (peak[q] > 0 && lim[q] / peak[q] < f) {
				f = lim[q] / peak[q];
				*why = q == 0 && lim[0] == EXC_MAX_RAD ? "the design's 1.5 rad"
								       : names[q];
				*jw = j;
			}
	}
	return f;
}

/*
 * The amplitudes: each joint's from its own experiment (1 V predicted,
 * scaled to the room left), then both scaled together until every
 * experiment keeps within half of every limit.  Return: 0 or an exit code.
 */
static int choose_amplitudes(struct commission *c)
{
	const char *why = "", *why_j[CFG_JOINTS] = {"--max-volts", "--max-volts"};
	int jw = 0;

	for (int j = 0; j < CFG_JOINTS; j++) {
		struct comm_exp *e = &c->exp[j]; /* excite-joint1, excite-joint2 */
		double vmax = fmin(c->max_volts, 0.5 * c->base.safety.dac_limit_V[j]), f;

		/* the model is not linear (foreshortening, the coupling): the
		 * amplitude is found by predicting and rescaling, a few passes */
		e->amp_V[j] = EXC_PROBE_V;
		for (int pass = 0; pass < 12; pass++) {
			if (predict(c, e))
				return EXIT_CONFIG;
			f = 0.98 * e->amp_V[j] * fmin(room(c, e, &why, &jw), 2);
			why_j[j] = f < vmax		 ? why
				   : vmax < c->max_volts ? "safety.dac_limit_V"
							 : "--max-volts";
			f = fmin(f, vmax);
			if (fabs(f - e->amp_V[j]) <= 0.01 * e->amp_V[j])
				break;
			e->amp_V[j] = f;
		}
		c->amp_V[j] = e->amp_V[j];
	}
	/*
	 * Every experiment at the joints' amplitudes, predicted and scaled
	 * down (both its joints together) until it keeps within the limits:
	 * the model is not linear (foreshortening, friction), a few passes.
	 */
	for (int i = 0; i < c->n_exp; i++) {
		struct comm_exp *e = &c->exp[i];

		for (int j = 0; j < CFG_JOINTS; j++)
			e->amp_V[j] = e->drive[j] ? c->amp_V[j] : 0;
		for (int pass = 0; pass < 8; pass++) {
			double f;

			if (predict(c, e))
				return EXIT_CONFIG;
			f = room(c, e, &why, &jw);
			if (f >= 1)
				break;
			for (int j = 0; j < CFG_JOINTS; j++)
				e->amp_V[j] *= 0.98 * f;
			if (i < CFG_JOINTS)
				why_j[i] = why;
		}
		if (predict(c, e))
			return EXIT_CONFIG;
	}
	for (int j = 0; j < CFG_JOINTS; j++) {
		double count = 2 * M_PI / c->base.backend.encoders[j].counts_per_rev;
		const struct comm_exp *e = &c->exp[j];

		c->amp_V[j] = e->amp_V[j];
		if (!(e->peak_rad[j] >= EXC_MIN_COUNTS * count)) {
			fprintf(
			    stderr,
			    "flexrig: commission: %s: no room for excitation: within half of "
			    "%s the excitation of joint %d is %.3g V, which moves its hub by %.3g "
			    "rad, %.1f encoder counts (at least %d are needed to identify it); "
			    "widen the limit or give the rig a safety: section that lets it move\n",
			    c->file, why_j[j], j + 1, e->amp_V[j], e->peak_rad[j],
			    e->peak_rad[j] / count, EXC_MIN_COUNTS);
			return EXIT_CONFIG;
		}
	}
	return 0;
}

int comm_plan(struct commission *c)
{
	char err[CFG_ERR_MAX];
	int ret = cfg_load(c->file, c->sets, c->n_sets, &c->base, err, sizeof(err));

	if (ret) {
		fprintf(stderr, "flexrig: %s\n", err);
		return EXIT_CONFIG;
	}
	plan_experiments(c);
	return choose_amplitudes(c);
}

/* @path written whole from @f's text (a memstream).  Return: 0 or -errno. */
static int write_stream(const char *path, char *buf, size_t len)
{
	char err[CFG_PATH_MAX + 256];
	int ret = outfile_write(path, buf, len, err, sizeof(err));

	if (ret)
		fprintf(stderr, "flexrig: commission: %s\n", err);
	return ret;
}

/* DIR/NAME/jointJ.csv: the excitation, one `time_s,volts` line per tick. */
static int write_csv(const struct commission *c, const struct comm_exp *e, int j, char *path,
		     size_t len)
{
	double period = c->base.loop.period_ms * 1e-3;
	long n = lround(e->duration_s / period);
	char *buf = NULL;
	size_t blen = 0;
	FILE *f = open_memstream(&buf, &blen);
	int ret;

	if (!f)
		return -ENOMEM;
	for (long k = 0; k <= n; k++)
		fprintf(f, "%.6f,%.9g\n", (double)k * period,
			comm_excitation(e, j, e->amp_V[j], (double)k * period));
	if (fclose(f)) {
		free(buf);
		return -ENOMEM;
	}
	snprintf(path, len, "%s/joint%d.csv", e->dir, j + 1);
	ret = write_stream(path, buf, blen);
	free(buf);
	return ret;
}

int comm_write_experiment(const struct commission *c, const struct comm_exp *e)
{
	struct cfg *x = malloc(sizeof(*x));
	char path[CFG_PATH_MAX + 32], err[CFG_PATH_MAX + 256], *buf = NULL;
	size_t blen = 0;
	FILE *f;
	int ret;

	if (!x)
		return -ENOMEM;
	ret = outfile_mkdir_p(e->dir, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig: commission: %s\n", err);
		free(x);
		return ret;
	}
	*x = c->base;
	snprintf(x->name, sizeof(x->name), "%s", e->name);
	x->control.type = CFG_CONTROL_OPEN;
	x->estimator.type = CFG_ESTIMATOR_NONE;
	x->shaper.type = CFG_SHAPER_NONE;
	x->loop.duration_s = e->duration_s;
	x->output.hdf5 = CFG_FALSE;
	for (int j = 0; j < CFG_JOINTS && !ret; j++) {
		struct cfg_profile *p = &x->profile[j];

		memset(p, 0, sizeof(*p));
		p->kind = CFG_PROFILE_CSV;
		p->interp = CFG_INTERP_HOLD;
		ret = write_csv(c, e, j, p->csv_path, sizeof(p->csv_path));
	}
	if (!ret) {
		f = open_memstream(&buf, &blen);
		if (!f) {
			ret = -ENOMEM;
		} else {
			fprintf(f, "# %s: an excitation experiment of `flexrig commission %s`\n",
				e->name, c->file);
			cfg_print(x, f);
			ret = fclose(f) ? -ENOMEM : 0;
		}
	}
	if (!ret) {
		snprintf(path, sizeof(path), "%s/excite.yaml", e->dir);
		ret = write_stream(path, buf, blen);
	}
	free(buf);
	free(x);
	return ret;
}

void comm_free(struct commission *c)
{
	if (c->fit) {
		fit_free(c->fit);
		free(c->fit);
		c->fit = NULL;
	}
	free(c->v_meas);
	free(c->v_pred);
	free(c->v_file);
	c->v_meas = c->v_pred = c->v_file = NULL;
}
