/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * check.c - validation: keys present only where their profile type allows
 * and wherever they are required, every value within its key's bounds, and
 * the checks across keys (a gauge inside its link, profiles inside the DAC
 * range, open or closed loop matching the profile type, the shaper's
 * fields, ...).  Errors are reported at the key's place in the file.
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/internal.h"

/* ---------------------------------------------------------------------- */
/* Points                                                                 */
/* ---------------------------------------------------------------------- */

/*
 * Check a profile's points: at least 2, at most CFG_SEGMENTS_MAX, finite,
 * times in range and strictly increasing.  Return: the index of the bad
 * point (or -1 when it is about the count) and a message, or -2 if fine.
 */
int cfg_points_problem(const struct key *k, const struct cfg_profile *p, char *msg, size_t len)
{
	char a[32], b[32], c[32];

	if (p->n_points < 2 || p->n_points > CFG_SEGMENTS_MAX) {
		errmsg(msg, len, "expected 2..%d points [t_s, V], got %d", CFG_SEGMENTS_MAX,
		       p->n_points);
		return -1;
	}
	for (int i = 0; i < p->n_points; i++) {
		double t = p->points[i].t_s, v = p->points[i].volts;

		if (!isfinite(t) || !isfinite(v)) {
			errmsg(msg, len, "must be finite numbers");
			return i;
		}
		if (t < k->lo || t > k->hi) {
			errmsg(msg, len, "t_s must be in [%s, %s] s, got %s",
			       cfg_fmt_num(k->lo, a, sizeof(a)), cfg_fmt_num(k->hi, b, sizeof(b)),
			       cfg_fmt_num(t, c, sizeof(c)));
			return i;
		}
		if (i && !(t > p->points[i - 1].t_s)) {
			errmsg(msg, len,
			       "t_s must be greater than the previous point's (%s s), got %s",
			       cfg_fmt_num(p->points[i - 1].t_s, a, sizeof(a)),
			       cfg_fmt_num(t, b, sizeof(b)));
			return i;
		}
	}
	return -2;
}

/* ---------------------------------------------------------------------- */
/* Presence checks: keys of the wrong profile type, missing required keys */
/* ---------------------------------------------------------------------- */

int cfg_check_presence(struct ctx *x)
{
	int type_k = cfg_key_find("profile.joints[].type");
	char kinds[64];

	for (int k = 0; k < cfg_n_keys; k++) {
		const struct key *kk = &cfg_keys[k];

		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			if (!x->org[k][i].seen || applies(x->c, kk, i))
				continue;
			if (x->org[type_k][i].over >= 0 && x->org[k][i].over < 0) {
				/* `--set ...type=` replaces the file's profile: drop its keys */
				cfg_set_default(x->c, kk, i);
				x->org[k][i].seen = false;
				continue;
			}
			cfg_kinds_str(kk->kinds, kinds, sizeof(kinds));
			return cfg_report_key(x, &x->org[k][i], k, i, NULL,
					      "not valid for type '%s' (only for %s)",
					      cfg_kind_names[x->c->profile[i].kind], kinds);
		}
	}
	for (int k = 0; k < cfg_n_keys; k++) {
		const struct key *kk = &cfg_keys[k];

		if (!(kk->flags & KF_REQ))
			continue;
		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			int pidx, pk = cfg_parent_key(k, i, &pidx);
			const struct origin *po = pk < 0 ? &x->root : &x->org[pk][pidx];

			/*
			 * A file's sequence always has both entries; a --set may
			 * bring in just one joint, the other keeps its defaults.
			 */
			if (x->org[k][i].seen || (kk->type == K_SEQ && x->org[k][1].seen) ||
			    !applies(x->c, kk, i))
				continue;
			if (pk >= 0 && !po->seen)
				continue; /* the parent is absent: checked as a key itself */
			if (kk->kinds && x->org[type_k][i].over >= 0)
				po = &x->org[type_k][i]; /* the --set that chose the type */
			if (kk->kinds)
				return cfg_report_key(x, po, k, i, NULL,
						      "missing required key (for type '%s')",
						      cfg_kind_names[x->c->profile[i].kind]);
			return cfg_report_key(x, po, k, i, NULL, "missing required key");
		}
	}
	return 0;
}

/* ---------------------------------------------------------------------- */
/* Bounds, per key                                                        */
/* ---------------------------------------------------------------------- */

/* Where point @i of joint @j's `points` came from, if the file said so; else NULL. */
static const struct origin *point_origin(const struct ctx *x, int k, int j, int i,
					 struct origin *buf)
{
	const struct origin *o = &x->org[k][j];

	if (!o->seen || o->over >= 0 || i < 0 || i >= CFG_SEGMENTS_MAX || !o->line)
		return NULL;
	*buf = mark_origin(x->pt[j][i], k, j);
	return buf;
}

static int validate_key(struct ctx *x, const struct cfg *c, int k, int idx)
{
	const struct key *kk = &cfg_keys[k];
	const void *p = cfield(c, kk, idx);
	char msg[192], sub[16];
	double v;

	switch (kk->type) {
	case K_NUM:
	case K_INT:
		v = kk->type == K_NUM ? *(const double *)p : *(const int *)p;
		if (!cfg_in_range(kk, v)) {
			cfg_range_msg(kk, &v, NULL, msg, sizeof(msg));
			return cfg_report_key(x, NULL, k, idx, NULL, "%s", msg);
		}
		return 0;
	case K_PAIR:
		for (int j = 0; j < CFG_JOINTS; j++) {
			v = ((const double *)p)[j];
			if (!cfg_in_range(kk, v)) {
				cfg_range_msg(kk, &v, NULL, msg, sizeof(msg));
				snprintf(sub, sizeof(sub), "[%d]", j);
				return cfg_report_key(x, NULL, k, idx, sub, "%s", msg);
			}
		}
		return 0;
	case K_ENUM: {
		int e = *(const int *)p;

		if (e < 0 || e >= n_names(kk->names))
			return cfg_report_key(x, NULL, k, idx, NULL, "invalid value %d", e);
		return 0;
	}
	case K_STR:
	case K_PATH: {
		const char *s = p;
		size_t n = strnlen(s, kk->size);

		if (n == kk->size)
			return cfg_report_key(x, NULL, k, idx, NULL, "not terminated");
		if ((kk->flags & KF_NONEMPTY) && !n)
			return cfg_report_key(x, NULL, k, idx, NULL, "must not be empty");
		for (size_t i = 0; i < n; i++)
			if ((unsigned char)s[i] < 0x20)
				return cfg_report_key(x, NULL, k, idx, NULL,
						      "must not contain control characters");
		return 0;
	}
	case K_POINTS: {
		int bad = cfg_points_problem(kk, &c->profile[idx], msg, sizeof(msg));

		if (bad == -1)
			return cfg_report_key(x, NULL, k, idx, NULL, "%s", msg);
		if (bad >= 0) {
			struct origin po;

			snprintf(sub, sizeof(sub), "[%d]", bad);
			return cfg_report_key(x, point_origin(x, k, idx, bad, &po), k, idx, sub,
					      "%s", msg);
		}
		return 0;
	}
	default:
		return 0;
	}
}

/* ---------------------------------------------------------------------- */
/* Across keys                                                            */
/* ---------------------------------------------------------------------- */

__attribute__((format(printf, 5, 6))) static int vfail(struct ctx *x, const char *pattern, int idx,
						       const char *sub, const char *fmt, ...)
{
	int k = cfg_key_find(pattern);
	char msg[CFG_ERR_MAX];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	return cfg_report_key(x, NULL, k, idx, sub, "%s", msg);
}

/* Volts a joint's profile commands must fit in its DAC range. */
static int check_volts(struct ctx *x, const struct cfg *c, int j)
{
	const struct cfg_profile *p = &c->profile[j];
	const struct cfg_dac *d = &c->backend.dac[j];
	char a[32], b[32], v[32];

	if (p->kind == CFG_PROFILE_BANGBANG) {
		double amp = fabs(p->amplitude_V);

		if (-amp < d->min_V || amp > d->max_V)
			return vfail(x, "profile.joints[].amplitude_V", j, NULL,
				     "+/-%s V must lie within backend.dac[%d] [min_V, max_V] = "
				     "[%s, %s] V",
				     cfg_fmt_num(amp, v, sizeof(v)), j,
				     cfg_fmt_num(d->min_V, a, sizeof(a)),
				     cfg_fmt_num(d->max_V, b, sizeof(b)));
	}
	if (p->kind == CFG_PROFILE_SEGMENTS) {
		for (int i = 0; i < p->n_points; i++) {
			double volts = p->points[i].volts;
			char sub[16];

			snprintf(sub, sizeof(sub), "[%d]", i);
			if (volts < d->min_V || volts > d->max_V) {
				int k = cfg_key_find("profile.joints[].points");
				struct origin po;

				return cfg_report_key(
				    x, point_origin(x, k, j, i, &po), k, j, sub,
				    "%s V is outside backend.dac[%d] [min_V, max_V] = "
				    "[%s, %s] V",
				    cfg_fmt_num(volts, v, sizeof(v)), j,
				    cfg_fmt_num(d->min_V, a, sizeof(a)),
				    cfg_fmt_num(d->max_V, b, sizeof(b)));
			}
		}
	}
	return 0;
}

static bool is_setpoint_kind(enum cfg_profile_kind k)
{
	return k == CFG_PROFILE_STEP || k == CFG_PROFILE_TRAPEZOID || k == CFG_PROFILE_MINJERK;
}

/* Open loop a profile is volts, closed loop a setpoint: the two must agree. */
static int check_control(struct ctx *x, const struct cfg *c, int j)
{
	const struct cfg_profile *p = &c->profile[j];
	const struct cfg_servo *sv = &c->control.joints[j];
	char a[32], b[32];

	if (c->control.type == CFG_CONTROL_OPEN) {
		if (is_setpoint_kind(p->kind))
			return vfail(
			    x, "profile.joints[].type", j, NULL,
			    "%s is a hub-angle setpoint: it needs control.type pid, lqr or plugin "
			    "(open loop takes bang-bang, segments or csv volts)",
			    cfg_kind_names[p->kind]);
		return 0;
	}
	if (p->kind != CFG_PROFILE_ZERO && !is_setpoint_kind(p->kind))
		return vfail(x, "profile.joints[].type", j, NULL,
			     "%s commands volts, but with control.type %s a profile is the "
			     "hub-angle setpoint: use step, trapezoid, min-jerk or zero (hold)",
			     cfg_kind_names[p->kind], cfg_control_type_name(c->control.type));
	if (c->control.type == CFG_CONTROL_LQR && c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return vfail(x, "control.type", 0, NULL,
			     "lqr feeds back the Kalman estimate: it needs estimator.type kalman");
	if (c->control.type == CFG_CONTROL_LQR &&
	    c->control.design_modes > 2 * c->model.modes_per_link)
		return vfail(x, "control.design_modes", 0, NULL,
			     "the model has %d coupled flexible modes (2 * model.modes_per_link), "
			     "got %d",
			     2 * c->model.modes_per_link, c->control.design_modes);
	if (c->control.type == CFG_CONTROL_PLUGIN && !c->control.plugin.path[0])
		return vfail(x, "control.plugin.path", 0, NULL,
			     "control.type plugin needs the plugin's file (a .so) or name");
	if (c->control.type == CFG_CONTROL_PID && !(sv->kp_V_per_rad > 0))
		return vfail(x, "control.joints[].kp_V_per_rad", j, NULL,
			     "must be greater than 0 with control.type pid, got %s",
			     cfg_fmt_num(sv->kp_V_per_rad, a, sizeof(a)));
	if (is_setpoint_kind(p->kind) && !(fabs(p->target_rad) < c->safety.theta_limit_rad[j]))
		return vfail(x, "profile.joints[].target_rad", j, NULL,
			     "%s rad is not inside safety.theta_limit_rad[%d] = +/-%s rad",
			     cfg_fmt_num(p->target_rad, a, sizeof(a)), j,
			     cfg_fmt_num(c->safety.theta_limit_rad[j], b, sizeof(b)));
	return 0;
}

/*
 * loop.other_cpus is a CPU list without loop.cpu.  Whether the CPUs exist
 * and the process may use them is the daemon's check, at start: a file
 * checked on one machine runs on another.
 */
static int check_cpus(struct ctx *x, const struct cfg *c)
{
	cpu_set_t set;

	if (cfg_cpu_list_parse(c->loop.other_cpus, &set))
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "must be a CPU list such as 0-2,5 (CPUs below %d), got '%s'",
			     CPU_SETSIZE, c->loop.other_cpus);
	if (c->loop.other_cpus[0] && c->loop.cpu < 0)
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "takes effect with loop.cpu only: set loop.cpu too, or leave "
			     "this empty");
	if (c->loop.other_cpus[0] && CPU_COUNT(&set) == 0)
		return vfail(x, "loop.other_cpus", 0, NULL, "names no CPU");
	if (c->loop.cpu >= 0 && CPU_ISSET(c->loop.cpu, &set))
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "must not contain loop.cpu (%d): that CPU is the RT thread's alone, "
			     "got '%s'",
			     c->loop.cpu, c->loop.other_cpus);
	return 0;
}

int cfg_cpu_list_parse(const char *s, cpu_set_t *set)
{
	CPU_ZERO(set);
	while (*s) {
		char *end;
		long lo, hi;

		while (*s == ' ')
			s++;
		if (*s < '0' || *s > '9')
			return -EINVAL;
		lo = hi = strtol(s, &end, 10);
		if (*end == '-') {
			s = end + 1;
			if (*s < '0' || *s > '9')
				return -EINVAL;
			hi = strtol(s, &end, 10);
		}
		if (lo > hi || hi >= CPU_SETSIZE)
			return -EINVAL;
		for (long cpu = lo; cpu <= hi; cpu++)
			CPU_SET((int)cpu, set);
		s = end;
		if (*s == ',' && s[1])
			s++;
		else if (*s)
			return -EINVAL;
	}
	return 0;
}

/* The shaper's fields that need no model (model/shaping.c checks the rest). */
static int check_shaper(struct ctx *x, const struct cfg *c)
{
	const struct cfg_shaper *sh = &c->shaper;
	char a[32];

	if (sh->type == CFG_SHAPER_NONE)
		return 0;
	if (sh->mode > 2 * c->model.modes_per_link)
		return vfail(x, "profile.shaper.mode", 0, NULL,
			     "the model has %d coupled flexible modes (2 * model.modes_per_link = "
			     "%d), got mode %d",
			     2 * c->model.modes_per_link, c->model.modes_per_link, sh->mode);
	if (sh->damping_ratio < 0 && sh->damping_ratio != -1)
		return vfail(x, "profile.shaper.damping_ratio", 0, NULL,
			     "must be in [0, 1), or -1 = the model's, got %s",
			     cfg_fmt_num(sh->damping_ratio, a, sizeof(a)));
	if (sh->frequency_hz > 0 && !(sh->frequency_hz * 2 * c->loop.period_ms * 1e-3 < 1))
		return vfail(x, "profile.shaper.frequency_hz", 0, NULL,
			     "must be below the loop's Nyquist frequency (%s Hz), got %s",
			     cfg_fmt_num(500 / c->loop.period_ms, a, sizeof(a)),
			     cfg_fmt_num(sh->frequency_hz, a, sizeof(a)));
	return 0;
}

/*
 * A payload is plausible: at most CFG_PAYLOAD_ARM_RATIO times the arm's
 * own mass (both links and hub 2).  Grams written as kilograms (50 for a
 * 50 g payload) would pass the key's range and run a model of a rig that
 * is not there.
 */
#define CFG_PAYLOAD_ARM_RATIO 10

static int check_payload(struct ctx *x, const struct cfg *c)
{
	double arm = c->rig.links[0].mass_kg + c->rig.links[1].mass_kg + c->rig.hub2_mass_kg;
	double m = c->rig.payload_mass_kg;

	if (m <= CFG_PAYLOAD_ARM_RATIO * arm)
		return 0;
	return vfail(x, "rig.payload.mass_kg", 0, NULL,
		     "%.4g kg is more than %d times the arm's own mass (%.3g kg: both links "
		     "and hub 2): implausible; the unit is kg (%.4g g is %.4g kg)",
		     m, CFG_PAYLOAD_ARM_RATIO, arm, m, m * 1e-3);
}

static int check_cross(struct ctx *x, const struct cfg *c)
{
	char a[32], b[32];
	int ret;

	for (int j = 0; j < CFG_JOINTS; j++) {
		const struct cfg_link *l = &c->rig.links[j];
		const struct cfg_dac *d = &c->backend.dac[j];
		const struct cfg_profile *p = &c->profile[j];

		if (!(l->gauge_position_m < l->length_m))
			return vfail(x, "rig.links[].gauge_position_m", j, NULL,
				     "must be less than length_m (%s m), got %s",
				     cfg_fmt_num(l->length_m, a, sizeof(a)),
				     cfg_fmt_num(l->gauge_position_m, b, sizeof(b)));
		if (!(d->min_V < d->max_V))
			return vfail(x, "backend.dac[].max_V", j, NULL,
				     "must be greater than min_V (%s V), got %s",
				     cfg_fmt_num(d->min_V, a, sizeof(a)),
				     cfg_fmt_num(d->max_V, b, sizeof(b)));
		if (p->kind == CFG_PROFILE_BANGBANG) {
			if (!(p->start_s < p->switch_s))
				return vfail(x, "profile.joints[].switch_s", j, NULL,
					     "must be greater than start_s (%s s), got %s",
					     cfg_fmt_num(p->start_s, a, sizeof(a)),
					     cfg_fmt_num(p->switch_s, b, sizeof(b)));
			if (!(p->switch_s < p->stop_s))
				return vfail(x, "profile.joints[].stop_s", j, NULL,
					     "must be greater than switch_s (%s s), got %s",
					     cfg_fmt_num(p->switch_s, a, sizeof(a)),
					     cfg_fmt_num(p->stop_s, b, sizeof(b)));
		}
		ret = check_volts(x, c, j);
		if (ret)
			return ret;
		ret = check_control(x, c, j);
		if (ret)
			return ret;
		if (p->kind == CFG_PROFILE_CSV && !x->no_fs) {
			struct stat st;

			if (stat(p->csv_path, &st) || access(p->csv_path, R_OK))
				return vfail(x, "profile.joints[].file", j, NULL,
					     "cannot read '%s': %s", p->csv_path, strerror(errno));
			if (!S_ISREG(st.st_mode))
				return vfail(x, "profile.joints[].file", j, NULL,
					     "'%s' is not a regular file", p->csv_path);
		}
	}
	ret = check_shaper(x, c);
	if (ret)
		return ret;
	ret = check_payload(x, c);
	if (ret)
		return ret;
	if (c->loop.duration_s * 1e3 < c->loop.period_ms)
		return vfail(x, "loop.duration_s", 0, NULL,
			     "must be at least one loop period (%s ms), got %s",
			     cfg_fmt_num(c->loop.period_ms, a, sizeof(a)),
			     cfg_fmt_num(c->loop.duration_s, b, sizeof(b)));
	if (strchr(c->name, '/'))
		return vfail(x, "name", 0, NULL, "must not contain '/', got '%s'", c->name);
	return check_cpus(x, c);
}

/* ---------------------------------------------------------------------- */
/* All of it: cfg_check, cfg_validate                                     */
/* ---------------------------------------------------------------------- */

int cfg_check(struct ctx *x, const struct cfg *c)
{
	int ret;

	for (int k = 0; k < cfg_n_keys; k++) {
		const struct key *kk = &cfg_keys[k];

		if (is_group(kk))
			continue;
		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			if (!applies(c, kk, i))
				continue;
			ret = validate_key(x, c, k, i);
			if (ret)
				return ret;
		}
	}
	return check_cross(x, c);
}

int cfg_validate(const struct cfg *c, char *err, size_t errlen)
{
	/* no places are known: messages read "SOURCE: KEY: message" */
	struct ctx *x = cfg_ctx_new((struct cfg *)c, c->source, err, errlen);
	int ret;

	if (!x)
		return -ENOMEM;
	ret = cfg_check(x, c);
	free(x);
	return ret;
}
