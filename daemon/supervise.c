/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * supervise.c - the safety supervisor: the checks that trip the rig from
 * inside the tick (hub angle, rate, gauge and estimated tip deflection
 * and command against their limits, an encoder's jump, frozen sensors, a
 * diverged estimate, a sustained oscillation)
 * and, after each tick, the overrun rule.  Its memory, struct supervisor,
 * is the RT thread's and no other file of the loop touches it.  What
 * trips and why: docs/safety.md.
 */
#include <math.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>

#include "daemon/loop.h"
#include "daemon/loop_internal.h"

/* safety.stale_s in ticks of @period_ns; 0 = never. */
static int stale_ticks(const struct cfg *c, int64_t period_ns)
{
	return (int)ceil(c->safety.stale_s * 1e9 / (double)period_ns);
}

/* safety.oscillation_s in ticks of @period_ns, at least one; 0 = never. */
static int osc_ticks(const struct cfg *c, int64_t period_ns)
{
	int t = (int)ceil(c->safety.oscillation_s * 1e9 / (double)period_ns - 1e-9);

	return c->safety.oscillation_s > 0 && t < 1 ? 1 : t;
}

/*
 * Context: RT.  The supervisor's trip: the message from @fmt into
 * l->trip_msg, then loop_trip().  Return: true, so a check can `return sv_trip(...)`.
 */
static bool __attribute__((format(printf, 3, 4)))
sv_trip(struct loop *l, uint32_t flags, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(l->trip_msg, sizeof(l->trip_msg), fmt, ap);
	va_end(ap);
	loop_trip(l, "supervisor", 0, flags, l->trip_msg);
	return true;
}

/* Joint @j's hub angle, gauge deflection and command against their limits.  Context: RT. */
static bool sv_limits(struct loop *l, int j, const struct hal_in *in, const double *cmd_V)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	double th = in->theta_rad[j], d = in->defl_m[j];

	if (fabs(th) > sf->theta_limit_rad[j])
		return sv_trip(l, 0, "hub %d at %.4g rad, beyond the limit of +/-%.4g rad", j + 1,
			       th, sf->theta_limit_rad[j]);
	if (fabs(d) > sf->deflection_limit_m[j])
		return sv_trip(l, 0, "link %d deflects %.4g mm at its gauge, beyond +/-%.4g mm",
			       j + 1, d * 1e3, sf->deflection_limit_m[j] * 1e3);
	if (cmd_V && fabs(cmd_V[j]) > sf->dac_limit_V[j])
		return sv_trip(l, 0, "joint %d commanded %.4g V, beyond the limit of +/-%.4g V",
			       j + 1, cmd_V[j], sf->dac_limit_V[j]);
	return false;
}

/*
 * Joint @j's encoder: a jump in one tick, and the hub rate over the last
 * SV_HIST ticks.  Context: RT.
 */
static bool sv_motion(struct loop *l, int j, double th)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	const struct supervisor *sv = &l->sv;

	if (sv->n > 0) {
		double step = th - sv->theta[(sv->n - 1) % SV_HIST][j];
		if (fabs(step) > sf->encoder_jump_rad)
			return sv_trip(l, HAL_FAULT_ENCODER,
				       "encoder %d jumped %.4g rad in one tick (more than %.4g): "
				       "implausible",
				       j + 1, step, sf->encoder_jump_rad);
	}
	if (sv->n >= SV_HIST) {
		double rate = (th - sv->theta[sv->n % SV_HIST][j]) /
			      ((double)SV_HIST * (double)l->period_ns * 1e-9);
		if (fabs(rate) > sf->rate_limit_rad_per_s[j])
			return sv_trip(l, 0,
				       "hub %d turns at %.4g rad/s, beyond the limit of %.4g rad/s",
				       j + 1, rate, sf->rate_limit_rad_per_s[j]);
	}
	return false;
}

/*
 * Joint @j's sensors frozen: a bridge repeating its exact reading, or an
 * encoder not moving while its joint is driven.  Context: RT.
 */
static bool sv_stale(struct loop *l, int j, const struct hal_in *in, const double *cmd_V)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	struct supervisor *sv = &l->sv;
	bool driven = cmd_V && fabs(cmd_V[j]) >= sf->stale_min_V;

	sv->bridge_same[j] =
	    sv->n && in->bridge_V[j] == sv->last_bridge[j] ? sv->bridge_same[j] + 1 : 0;
	sv->last_bridge[j] = in->bridge_V[j];
	sv->enc_same[j] =
	    driven && sv->n && in->enc_counts[j] == sv->last_counts[j] ? sv->enc_same[j] + 1 : 0;
	sv->last_counts[j] = in->enc_counts[j];
	if (!sv->stale_ticks ||
	    (sv->bridge_same[j] < sv->stale_ticks && sv->enc_same[j] < sv->stale_ticks))
		return false;
	return sv_trip(l, HAL_FAULT_STALE, "%s %d has not changed for %.3g s: frozen",
		       sv->bridge_same[j] >= sv->stale_ticks ? "bridge" : "encoder", j + 1,
		       sf->stale_s);
}

/*
 * Link @j's tip deflection as the Kalman filter estimates it (its tip
 * angle less its hub angle, over the link's length) against the same
 * limit as the gauge's: a link can swing wide at its tip while its gauge,
 * near the hub, reads a few millimetres.  Context: RT.
 */
static bool sv_tip(struct loop *l, const struct exp *e, int j)
{
	double d = (e->est.tip_rad[j] - e->est.x[j]) / e->inv_len_per_m[j];
	double lim = l->cfg->safety.deflection_limit_m[j];

	if (!(fabs(d) > lim))
		return false;
	return sv_trip(l, 0,
		       "link %d deflects %.4g mm at its tip by the estimate, beyond +/-%.4g mm",
		       j + 1, d * 1e3, lim * 1e3);
}

/*
 * Swing @w of a signal at @v, in a band of +/-@band: a swing is a move
 * from beyond one side to beyond the other.  Return: true when the
 * latest safety.oscillation_reversals of them fell within
 * safety.oscillation_s.  Context: RT.
 */
static bool sv_swung(const struct supervisor *sv, struct sv_swing *w, double v, double band,
		     int need)
{
	int side = v >= band ? 1 : v <= -band ? -1 : 0;

	if (!side || side == w->side)
		return false;
	if (w->side) {
		w->at[w->n % CFG_OSC_REVERSALS_MAX] = sv->n;
		w->n++;
	}
	w->side = side;
	return w->n >= need &&
	       sv->n - w->at[(w->n - need) % CFG_OSC_REVERSALS_MAX] < (uint64_t)sv->osc_ticks;
}

/*
 * A closed loop's sustained oscillation: its command swinging from near
 * one limit to near the other (a limit cycle at the clip, or a command
 * chattering from tick to tick), or the Kalman filter's tip deflection
 * swinging wide, safety.oscillation_reversals times within
 * safety.oscillation_s.  One mechanism for both; an open-loop profile's
 * volts are the experimenter's, never taken for one.  Context: RT.
 */
static bool sv_oscillation(struct loop *l, const struct exp *e, const double *cmd_V)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	struct supervisor *sv = &l->sv;
	int need = sf->oscillation_reversals;

	if (!sv->osc_ticks || !e || !e->closed)
		return false;
	if (e->tick == 0) /* a new experiment: nothing has swung yet */
		memset(sv->swing, 0, sizeof(sv->swing));
	for (int j = 0; cmd_V && j < 2; j++) {
		double lim = fmin(e->cfg.control.joints[j].limit_V, sf->dac_limit_V[j]);
		double band = sf->oscillation_command_fraction * lim;

		if (sv_swung(sv, &sv->swing[j], cmd_V[j], band, need))
			return sv_trip(l, 0,
				       "oscillation: joint %d's command swung between +/-%.3g V "
				       "(its limit %.3g V) %d times within %.3g s",
				       j + 1, band, lim, need, sf->oscillation_s);
	}
	for (int j = 0; e->kalman && j < 2; j++) {
		double d = (e->est.tip_rad[j] - e->est.x[j]) / e->inv_len_per_m[j];

		if (sv_swung(sv, &sv->swing[2 + j], d, sf->oscillation_tip_m[j], need))
			return sv_trip(
			    l, 0,
			    "oscillation: link %d's estimated tip swung beyond +/-%.3g mm "
			    "%d times within %.3g s",
			    j + 1, sf->oscillation_tip_m[j] * 1e3, need, sf->oscillation_s);
	}
	return false;
}

/*
 * The Kalman estimate lost: an innovation beyond estimator.divergence_sigma
 * of its own sigma on every tick for estimator.divergence_s.  Context: RT.
 */
static bool sv_estimate(struct loop *l, const struct estimator *est)
{
	if (!estimator_diverged(est))
		return false;
	return sv_trip(l, 0,
		       "the estimate diverged: %s's innovation beyond %.3g sigma for %d ticks "
		       "(%.3g sigma at worst)",
		       estimator_signal_name(est->worst), est->diverge_sigma, est->over_ticks,
		       est->worst_sigma);
}

/*
 * Stage 5, supervise: the configured limits on what the rig reads (@in)
 * and what it is about to be told (@cmd_V, NULL when no experiment drives
 * it), and the estimate of experiment @e.  Context: RT.  Return: true if
 * it tripped the rig.
 */
bool supervise(struct loop *l, const struct exp *e, const struct hal_in *in, const double *cmd_V)
{
	struct supervisor *sv = &l->sv;

	if (!sv->enabled)
		return false;
	if (e && e->kalman && sv_estimate(l, &e->est))
		return true;
	for (int j = 0; j < 2; j++) {
		if (sv_limits(l, j, in, cmd_V) || (e && e->kalman && sv_tip(l, e, j)) ||
		    sv_motion(l, j, in->theta_rad[j]) || sv_stale(l, j, in, cmd_V))
			return true;
		sv->theta[sv->n % SV_HIST][j] = in->theta_rad[j];
	}
	if (sv_oscillation(l, e, cmd_V))
		return true;
	sv->n++;
	return false;
}

void sv_init(struct loop *l)
{
	/* a recording cannot be harmed: only a rig is supervised */
	l->sv.enabled = l->cfg->backend.type != CFG_BACKEND_REPLAY;
	l->sv.stale_ticks = stale_ticks(l->cfg, l->period_ns);
	l->sv.osc_ticks = osc_ticks(l->cfg, l->period_ns);
}

void sv_reload(struct loop *l)
{
	l->sv.stale_ticks = stale_ticks(l->cfg, l->period_ns);
	l->sv.osc_ticks = osc_ticks(l->cfg, l->period_ns);
}

void sv_reset(struct loop *l)
{
	l->sv.n = 0;
}

void sv_overrun(struct loop *l, bool late)
{
	if (!late) {
		l->sv.overruns_in_a_row = 0;
		return;
	}
	l->overruns++;
	if (l->cur) {
		l->cur->overruns++;
	} else {
		l->idle_overruns++; /* counted; the socket thread logs them */
		l->sv.overruns_in_a_row = 0;
	}
	int lim = l->cfg->safety.max_consecutive_overruns;
	/* late ticks endanger a driven arm only: an idle loop holds 0 V */
	if (l->cur && ++l->sv.overruns_in_a_row > lim && lim > 0 && l->sv.enabled &&
	    atomic_load(&l->state) != LOOP_TRIPPED) {
		sv_trip(l, 0, "%d ticks in a row overran the %.3g ms period",
			l->sv.overruns_in_a_row, (double)l->period_ns * 1e-6);
	}
}
