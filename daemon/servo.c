/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * servo.c - the per-joint PID of the closed loop (servo.h).
 */
#include <math.h>
#include <string.h>

#include "daemon/servo.h"

static double clamp(double v, double lo, double hi)
{
	return v < lo ? lo : v > hi ? hi : v;
}

void servo_init(struct servo *s, const struct cfg *c, int j, double dt_s)
{
	const struct cfg_servo *k = &c->control.joints[j];
	double lim = fmin(k->limit_V, c->safety.dac_limit_V[j]);

	memset(s, 0, sizeof(*s));
	s->kp = k->kp_V_per_rad;
	s->ki = k->ki_V_per_rad_s;
	s->kd = k->kd_V_s_per_rad;
	s->ks = k->strain_gain_V_per_m;
	s->dt_s = dt_s;
	s->alpha = dt_s / (k->derivative_filter_s + dt_s);
	s->lo_V = fmax(-lim, c->backend.dac[j].min_V);
	s->hi_V = fmin(lim, c->backend.dac[j].max_V);
}

void servo_reset(struct servo *s)
{
	s->primed = false;
	s->prev_hub = 0;
	s->rate = 0;
	s->integ_V = 0;
}

double servo_step(struct servo *s, double setpoint_rad, double setpoint_rate_rad_s, double fb_rad,
		  double hub_rad, double defl_m)
{
	double e = setpoint_rad - fb_rad, base, u, di;

	if (!isfinite(e) || !isfinite(defl_m) || !isfinite(setpoint_rate_rad_s) ||
	    !isfinite(hub_rad))
		return 0.0; /* the supervisor trips on what made it so; keep the state */

	if (s->primed)
		s->rate += s->alpha * ((hub_rad - s->prev_hub) / s->dt_s - s->rate);
	s->primed = true;
	s->prev_hub = hub_rad;

	base = s->kp * e + s->kd * (setpoint_rate_rad_s - s->rate) + s->ks * defl_m;
	u = base + s->integ_V;
	/* conditional integration: not while the error would drive a clipped output deeper */
	di = s->ki * e * s->dt_s;
	if (!((u >= s->hi_V && di > 0) || (u <= s->lo_V && di < 0))) {
		s->integ_V = clamp(s->integ_V + di, s->lo_V, s->hi_V);
		u = base + s->integ_V;
	}
	return clamp(u, s->lo_V, s->hi_V);
}
