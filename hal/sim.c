/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sim.c - the simulated rig: a real backend that drives no hardware.
 *
 * Its plant is a model instance of its own (more modes, a finer step and,
 * through the `backend.sim` knobs, other parameters than the observer's),
 * behind the sensor and actuator chain of the real rig: 16-bit DACs,
 * amplifier saturation, hub friction, quadrature encoders and
 * strain-gauge bridges with an amplifier, seeded noise and a 16-bit ADC.
 * Deterministic for a given seed.  Fault switches let tests break it.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/errmsg.h"
#include "hal/hal.h"
#include "hal/sim.h"
#include "model/model.h"

#define SIM_AUTO_WH 2.0 /* omega_max h of the automatic step */
#define SIM_REST_RAD_S 1e-3 /* a hub slower than this may stick (backend.sim.stiction_Nm) */

struct sim {
	struct model plant;
	struct cfg_sim cs;
	struct cfg_backend_cfg bcfg;
	double dac_V[HAL_JOINTS];	/* what the DACs hold, quantised */
	double strain_to_V[HAL_JOINTS]; /* bridge and amplifier gain, V per strain */
	uint64_t rng[4];		/* xoshiro256** state */
	uint32_t faults;		/* SIM_FAULT_* switched on */
	int64_t frozen_counts[HAL_JOINTS];
	double frozen_V[HAL_JOINTS];
	bool frozen_valid;
	uint64_t reads;
	uint64_t stall_at_read; /* SIM_FAULT_STALL from this read on; 0 = never */
	uint64_t fault_at_read; /* fault_at_mask from this read on; 0 = never */
	uint32_t fault_at_mask; /* backend.sim.fault as SIM_FAULT_* */
	int64_t period_ns;
	int plant_error;
	/* backend.sim.dac_delay_ticks: the commands on their way to the plant */
	double delay_V[CFG_SIM_DELAY_MAX][HAL_JOINTS];
	int delay_at;
	/* backend.sim.stiction_Nm: a hub held by its bearing, where, and its last rate */
	bool stuck[HAL_JOINTS];
	double stuck_rad[HAL_JOINTS];
	double last_rate[HAL_JOINTS];
};

static uint64_t rotl(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

/* xoshiro256** (Blackman & Vigna): small, fast, good enough for noise */
static uint64_t rng_next(uint64_t *s)
{
	uint64_t r = rotl(s[1] * 5, 7) * 9, t = s[1] << 17;

	s[2] ^= s[0];
	s[3] ^= s[1];
	s[1] ^= s[2];
	s[0] ^= s[3];
	s[2] ^= t;
	s[3] = rotl(s[3], 45);
	return r;
}

static void rng_seed(uint64_t *s, uint64_t seed)
{
	for (int i = 0; i < 4; i++) { /* splitmix64 */
		uint64_t z = (seed += 0x9e3779b97f4a7c15ULL);
		z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
		z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
		s[i] = z ^ (z >> 31);
	}
}

/* standard normal, Box-Muller */
static double rng_gauss(uint64_t *s)
{
	double u1 = ((double)(rng_next(s) >> 11) + 0.5) / 9007199254740992.0;
	double u2 = (double)(rng_next(s) >> 11) / 9007199254740992.0;
	return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

/*
 * Round to the nearest of 2^bits codes lo + k (hi - lo) / 2^bits, as a
 * bipolar converter does: 0 V is a code when lo = -hi, hi is not.
 */
static double quantise(double v, double lo, double hi, double bits)
{
	double codes = exp2(bits) - 1, lsb = (hi - lo) / exp2(bits);
	double c = nearbyint((v - lo) / lsb);

	c = c < 0 ? 0 : c > codes ? codes : c;
	return lo + c * lsb;
}

/* The rig as it really is: the config's rig with the sim's mismatch knobs applied. */
static void sim_truth(struct sim *s, const struct cfg *cfg, struct cfg_rig *truth)
{
	const struct cfg_sim *cs = &cfg->backend.sim;

	*truth = cfg->rig;
	if (cs->payload_mass_kg >= 0)
		truth->payload_mass_kg = cs->payload_mass_kg;
	if (cs->payload_inertia_kgm2 >= 0)
		truth->payload_inertia_kgm2 = cs->payload_inertia_kgm2;
	for (int j = 0; j < HAL_JOINTS; j++) {
		truth->links[j].flexural_rigidity_Nm2 *= cs->ei_scale[j];
		truth->drive[j].gain_Nm_per_V *= cs->drive_gain_scale[j];
		truth->drive[j].viscous_Nms_per_rad += cs->hub_viscous_Nms_per_rad[j];
		truth->drive[j].coulomb_Nm += cs->hub_coulomb_Nm[j];
		/* quarter bridge: V = Vexc GF strain / 4, then the amplifier */
		s->strain_to_V[j] = cs->excitation_V * cs->gauge_factor / 4 * cs->amp_gain *
				    cs->bridge_gain_scale[j];
	}
}

/*
 * Automatic step: omega_max h <= SIM_AUTO_WH for the plant's fastest
 * coupled mode (RK4 is stable to 2.78), and at most half the
 * observer's step, so the rig is never integrated more coarsely than
 * the model that watches it.  The plant's fastest modes are its
 * highest assumed modes, which no gauge resolves; on the paper run
 * (10 steps) the encoders differ from 80 steps' by one count at 3 of
 * 1000 readings and the gauges by 9.5 um at most, inside the bridge
 * noise's +/-3 sigma of 13 um (docs/hal.md).
 */
static int sim_auto_step(struct sim *s, const struct cfg *cfg, char *err, size_t errlen)
{
	double hz[2 * MODEL_MODES_MAX], period_s = cfg->loop.period_ms * 1e-3;
	int k = model_coupled_hz(&s->plant, 0.0, hz);
	int want, obs = cfg->model.substeps;

	if (k <= 0) {
		errmsg(err, errlen, "sim: the plant's eigenfrequencies: %s",
		       k ? strerror(-k) : "none");
		return k ? k : -EDOM;
	}
	want = (int)ceil(2 * M_PI * hz[k - 1] * period_s / SIM_AUTO_WH);
	if (obs == 0) { /* the observer chooses too: ask the model what it takes */
		struct model *o = malloc(sizeof(*o));
		char oerr[64];
		if (!o || model_init(o, &cfg->rig, &cfg->model, period_s, oerr, sizeof(oerr))) {
			free(o);
			errmsg(err, errlen,
			       "sim: out of memory, or the observer's step "
			       "cannot be found");
			return -ENOMEM;
		}
		obs = o->substeps;
		free(o);
	}
	if (want < 2 * obs)
		want = 2 * obs;
	/* the plant's constants do not depend on its step: only set it */
	if (want != s->plant.substeps)
		return model_set_substeps(&s->plant, want, err, errlen);
	return 0;
}

/* The injected fault (backend.sim.fault) and the stall, as read counts. */
static void sim_faults(struct sim *s, const struct cfg *cfg)
{
	const struct cfg_sim *cs = &cfg->backend.sim;

	if (cs->fault_stall_after_s > 0)
		s->stall_at_read =
		    (uint64_t)llround(cs->fault_stall_after_s * 1e3 / cfg->loop.period_ms);
	if (cs->fault != CFG_SIM_FAULT_NONE) {
		static const uint32_t bit[] = {
		    [CFG_SIM_FAULT_ENCODER_GLITCH] = SIM_FAULT_ENCODER_GLITCH,
		    [CFG_SIM_FAULT_FROZEN_BRIDGE] = SIM_FAULT_FROZEN_BRIDGE,
		    [CFG_SIM_FAULT_ADC_SATURATION] = SIM_FAULT_ADC_SAT,
		    [CFG_SIM_FAULT_DAC_ERROR] = SIM_FAULT_DAC_ERROR,
		    [CFG_SIM_FAULT_READ_TIMEOUT] = SIM_FAULT_READ_TIMEOUT,
		    [CFG_SIM_FAULT_OVERRUN] = SIM_FAULT_OVERRUN,
		};
		s->fault_at_mask = bit[cs->fault];
		/* read k happens at k periods: "after T" is the read at T, at least the first */
		s->fault_at_read =
		    1 + (uint64_t)llround(cs->fault_after_s * 1e3 / cfg->loop.period_ms);
	}
}

static int sim_open(const struct cfg *cfg, void **priv, char *err, size_t errlen)
{
	const struct cfg_sim *cs = &cfg->backend.sim;
	struct cfg_model mc = cfg->model;
	struct cfg_rig truth;
	struct sim *s;
	int ret;

	s = calloc(1, sizeof(*s));
	if (!s) {
		errmsg(err, errlen, "sim: out of memory");
		return -ENOMEM;
	}
	s->cs = *cs;
	s->bcfg = cfg->backend;
	sim_truth(s, cfg, &truth);
	mc.modes_per_link = cs->modes_per_link;
	mc.substeps = cs->substeps;
	mc.stiffness = CFG_STIFFNESS_CONSISTENT;
	mc.foreshortening = cs->foreshortening;
	if (cs->damping_ratio >= 0) { /* the rig's own damping, modal */
		mc.damping = CFG_DAMPING_MODAL;
		mc.damping_ratio = cs->damping_ratio;
	}
	ret = model_init(&s->plant, &truth, &mc, cfg->loop.period_ms * 1e-3, err, errlen);
	if (!ret && cs->substeps == 0)
		ret = sim_auto_step(s, cfg, err, errlen);
	if (ret) {
		free(s);
		return ret;
	}
	rng_seed(s->rng, cs->seed);
	sim_faults(s, cfg);
	s->period_ns = llround(cfg->loop.period_ms * 1e6);
	*priv = s;
	return 0;
}

static int sim_read(void *priv, int64_t now_ns, struct hal_in *in)
{
	struct sim *s = priv;
	struct model_out o;
	double rail = s->cs.adc_range_V;
	int ret = 0;

	/* scheduled faults, once each; sim_set_faults may cancel them meanwhile */
	uint64_t at = __atomic_load_n(&s->stall_at_read, __ATOMIC_ACQUIRE);
	if (at && s->reads >= at &&
	    __atomic_compare_exchange_n(&s->stall_at_read, &at, 0, false, __ATOMIC_ACQ_REL,
					__ATOMIC_ACQUIRE)) /* once: switching it off un-sticks it */
		__atomic_or_fetch(&s->faults, SIM_FAULT_STALL, __ATOMIC_RELEASE);
	at = __atomic_load_n(&s->fault_at_read, __ATOMIC_ACQUIRE);
	if (at && s->reads + 1 >= at &&
	    __atomic_compare_exchange_n(&s->fault_at_read, &at, 0, false, __ATOMIC_ACQ_REL,
					__ATOMIC_ACQUIRE))
		__atomic_or_fetch(&s->faults, s->fault_at_mask, __ATOMIC_RELEASE);
	/* a tick that overruns: this read alone takes 1.5 periods of CPU */
	if (__atomic_fetch_and(&s->faults, ~SIM_FAULT_OVERRUN, __ATOMIC_ACQ_REL) &
	    SIM_FAULT_OVERRUN) {
		struct timespec t0, t;
		clock_gettime(CLOCK_MONOTONIC, &t0);
		do
			clock_gettime(CLOCK_MONOTONIC, &t);
		while ((t.tv_sec - t0.tv_sec) * 1000000000LL + (t.tv_nsec - t0.tv_nsec) <
		       s->period_ns * 3 / 2);
	}
	/* a deliberate hang, for watchdog tests: nothing else in a read sleeps */
	while (__atomic_load_n(&s->faults, __ATOMIC_ACQUIRE) & SIM_FAULT_STALL) {
		struct timespec ts = {.tv_sec = 0, .tv_nsec = 1000000};
		nanosleep(&ts, NULL);
	}
	model_outputs(&s->plant, s->plant.x, &o);
	in->t_ns = now_ns;
	in->faults = 0;
	/* what no sensor sees: the plant's own angles, for estimate-versus-truth */
	in->have_truth = true;
	for (int j = 0; j < HAL_JOINTS; j++) {
		in->true_theta_rad[j] = o.theta_rad[j];
		in->true_tip_rad[j] = o.theta_rad[j] + o.tip_defl_m[j] / s->plant.link[j].l_m;
	}
	for (int j = 0; j < HAL_JOINTS; j++) {
		const struct cfg_encoder *e = &s->bcfg.encoders[j];
		/* the encoder counts whole quadrature edges */
		in->enc_counts[j] =
		    (int64_t)floor(e->direction * o.theta_rad[j] * e->counts_per_rev / (2 * M_PI));
		double v = o.gauge_strain[j] * s->strain_to_V[j] + s->bcfg.bridges[j].offset_V +
			   s->cs.noise_V * rng_gauss(s->rng);
		if (s->faults & SIM_FAULT_ADC_SAT)
			v = rail * 2;
		if (v >= rail || v <= -rail)
			in->faults |= HAL_FAULT_ADC_SAT;
		in->bridge_V[j] = quantise(v, -rail, rail, s->cs.adc_bits);
	}
	if (s->faults & SIM_FAULT_ENCODER_GLITCH)
		in->enc_counts[0] += (int64_t)(s->bcfg.encoders[0].counts_per_rev / 4);
	if (s->faults & SIM_FAULT_FROZEN_BRIDGE) {
		if (!s->frozen_valid) {
			memcpy(s->frozen_V, in->bridge_V, sizeof(s->frozen_V));
			s->frozen_valid = true;
		}
		memcpy(in->bridge_V, s->frozen_V, sizeof(s->frozen_V));
	} else {
		s->frozen_valid = false;
	}
	if (s->faults & SIM_FAULT_READ_TIMEOUT) {
		in->faults |= HAL_FAULT_TIMEOUT;
		ret = -ETIMEDOUT;
	}
	if (s->plant_error) {
		in->faults |= HAL_FAULT_IO;
		ret = s->plant_error;
	}
	s->reads++;
	return ret;
}

/*
 * The hubs' stick (backend.sim.stiction_Nm): a hub at rest, or whose rate
 * just changed sign, stays where it is while the torque that holds it
 * there is at most its breakaway torque.  That torque is the one that
 * zeroes the hub's acceleration under @volts, everything else of the arm
 * (its links' bending, the other joint, the drive) as it is: the plant is
 * linear in a hub's torque at a given state, so two derivatives give it.
 * A held hub gets it as extra volts for the period (the bearing's force)
 * and is put back at its angle, at rest, after the step.  Context: RT.
 */
static void sim_stick(struct sim *s, double volts[HAL_JOINTS])
{
	struct model *m = &s->plant;
	const int n = m->n;

	for (int j = 0; j < HAL_JOINTS; j++) {
		double w = m->x[n + j], a0[MODEL_X_MAX], a1[MODEL_X_MAX], v1[HAL_JOINTS];
		bool was = s->stuck[j];

		s->stuck[j] = false;
		if (!(s->cs.stiction_Nm[j] > 0) ||
		    !(was || fabs(w) < SIM_REST_RAD_S || w * s->last_rate[j] < 0))
			continue;
		double held = m->x[n + j];
		m->x[n + j] = 0;
		v1[0] = volts[0];
		v1[1] = volts[1];
		v1[j] += 1;
		if (model_deriv(m, m->x, volts, a0) || model_deriv(m, m->x, v1, a1) ||
		    !(a1[n + j] != a0[n + j])) {
			m->x[n + j] = held;
			continue;
		}
		double hold_V = -a0[n + j] / (a1[n + j] - a0[n + j]);
		if (fabs(hold_V * m->drive[j].gain_Nm_per_V) > s->cs.stiction_Nm[j]) {
			m->x[n + j] = held; /* it breaks away, or keeps going */
			continue;
		}
		if (!was)
			s->stuck_rad[j] = m->x[j];
		s->stuck[j] = true;
		volts[j] += hold_V;
	}
}

/* The DACs hold @out for one period: the plant moves under it. */
static int sim_write(void *priv, const struct hal_out *out)
{
	struct sim *s = priv;
	double applied[HAL_JOINTS];
	int d = s->cs.dac_delay_ticks;

	if (s->faults & SIM_FAULT_DAC_ERROR)
		return -EIO;
	for (int j = 0; j < HAL_JOINTS; j++) {
		double lim = s->cs.amp_limit_V[j];

		s->dac_V[j] = quantise(out->dac_V[j], s->bcfg.dac[j].min_V, s->bcfg.dac[j].max_V,
				       s->cs.dac_bits);
		applied[j] = s->dac_V[j] > lim ? lim : s->dac_V[j] < -lim ? -lim : s->dac_V[j];
	}
	if (d > 0) { /* the plant gets what was written d periods ago */
		for (int j = 0; j < HAL_JOINTS; j++) {
			double v = s->delay_V[s->delay_at][j];
			s->delay_V[s->delay_at][j] = applied[j];
			applied[j] = v;
		}
		s->delay_at = (s->delay_at + 1) % d;
	}
	sim_stick(s, applied);
	if (model_step(&s->plant, applied))
		s->plant_error = -EDOM;
	for (int j = 0; j < HAL_JOINTS; j++) {
		if (s->stuck[j]) {
			s->plant.x[j] = s->stuck_rad[j];
			s->plant.x[s->plant.n + j] = 0;
		}
		s->last_rate[j] = s->plant.x[s->plant.n + j];
	}
	return 0;
}

static void sim_safe(void *priv)
{
	struct sim *s = priv;

	s->dac_V[0] = s->dac_V[1] = 0;
}

static void sim_close(void *priv)
{
	free(priv);
}

/*
 * A reset (the loop leaves the tripped state).  At a real rig a person
 * first moves an arm that has gone beyond its angle limit back by hand;
 * nobody can at this one, so that state (or a plant that failed) would
 * last until a restart.  Here a hub beyond @rig's safety.theta_limit_rad,
 * or a failed plant, puts the arm back at rest at home (0, 0), links
 * straight, as the plant starts at open.  Anything else is left as it is:
 * a link still ringing beyond a limit trips again, as at a real rig.
 */
static void sim_reset(void *priv, const struct cfg *rig)
{
	struct sim *s = priv;
	struct model_out o;
	bool home = s->plant_error != 0;

	model_outputs(&s->plant, s->plant.x, &o);
	for (int j = 0; j < HAL_JOINTS; j++)
		if (!(fabs(o.theta_rad[j]) <= rig->safety.theta_limit_rad[j]))
			home = true;
	if (!home)
		return;
	model_reset(&s->plant, 0.0);
	s->plant_error = 0;
	memset(s->stuck, 0, sizeof(s->stuck));
}

const struct hal_ops hal_sim_ops = {
    .name = "sim",
    .open = sim_open,
    .read = sim_read,
    .write = sim_write,
    .safe = sim_safe,
    .close = sim_close,
    .reset = sim_reset,
};

void sim_set_faults(void *priv, uint32_t faults)
{
	struct sim *s = priv;

	__atomic_store_n(&s->stall_at_read, 0, __ATOMIC_RELEASE);
	__atomic_store_n(&s->fault_at_read, 0, __ATOMIC_RELEASE);
	__atomic_store_n(&s->faults, faults, __ATOMIC_RELEASE);
}

void sim_dac_volts(const void *priv, double volts[2])
{
	const struct sim *s = priv;

	volts[0] = s->dac_V[0];
	volts[1] = s->dac_V[1];
}
