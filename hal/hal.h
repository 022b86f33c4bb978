/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * hal.h - the hardware-abstraction layer: one const ops table per backend
 * (sim, comedi, can, replay), chosen at run time from the config's
 * `backend:` section.  Backends deliver raw counts and volts; hal.c turns
 * them into angles and deflections with the config's calibration, and
 * clamps every DAC write to the configured limits.
 */
#ifndef FLEXRIG_HAL_H
#define FLEXRIG_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "config/cfg.h"

#define HAL_JOINTS CFG_JOINTS
#define HAL_ERR_MAX 256

/* Fault flags of a read or write (bits of hal_in.faults). */
enum {
	HAL_FAULT_ENCODER = 1u << 0,  /* implausible encoder jump or counter error */
	HAL_FAULT_ADC_SAT = 1u << 1,  /* a bridge reading at the ADC's rail */
	HAL_FAULT_STALE = 1u << 2,    /* a sensor stopped updating */
	HAL_FAULT_TIMEOUT = 1u << 3,  /* the read did not complete in time */
	HAL_FAULT_DAC = 1u << 4,      /* a DAC write failed */
	HAL_FAULT_IO = 1u << 5,       /* any other device error */
	HAL_FAULT_END = 1u << 6,      /* the source has no more data (replay) */
};

/* One tick's inputs. */
struct hal_in {
	int64_t t_ns;                      /* CLOCK_MONOTONIC (or virtual) time of the read */
	int64_t enc_counts[HAL_JOINTS];    /* unwrapped quadrature counts */
	double bridge_V[HAL_JOINTS];       /* strain-gauge bridge volts (after amplifier) */
	double theta_rad[HAL_JOINTS];      /* hub angles, from counts (hal.c) */
	double defl_m[HAL_JOINTS];         /* deflection at the gauges, from volts (hal.c) */
	uint32_t faults;                   /* HAL_FAULT_* */
	bool converted;                    /* the backend filled theta_rad, defl_m itself */
	bool have_cmd;                     /* a recording supplies the commanded volts */
	double cmd_V[HAL_JOINTS];          /* ... and these are they */
	bool have_truth;                   /* a simulated rig knows its true state: */
	double true_theta_rad[HAL_JOINTS]; /* ... hub angles (theta2 relative to link 1) */
	double true_tip_rad[HAL_JOINTS];   /* ... tip angles, theta + w(l) / l of its own plant */
};

/* One tick's outputs. */
struct hal_out {
	double dac_V[HAL_JOINTS];
};

/*
 * The backend contract.  open/close: init only (may allocate, open,
 * print).  read/write/safe: RT (no allocation, no printing, no blocking
 * beyond the device's own transfer).  safe must work in any state after
 * open, may be called more than once, and drives every output to 0 V.
 * read/write return 0 or -errno and set fault flags.
 * @virt_ns is the tick's time for backends with no clock of their own.
 * reset (RT, optional: NULL for hardware) is told that the loop leaves
 * the tripped state (`flexrig reset`), with the rig's config: a
 * simulated rig does there what an operator's hands do at a real one.
 */
struct hal_ops {
	const char *name;
	int (*open)(const struct cfg *cfg, void **priv, char *err, size_t errlen); /* init */
	int (*read)(void *priv, int64_t now_ns, struct hal_in *in);              /* RT */
	int (*write)(void *priv, const struct hal_out *out);                      /* RT */
	void (*safe)(void *priv);                                                 /* RT */
	void (*close)(void *priv);                                                /* init */
	void (*reset)(void *priv, const struct cfg *rig);                         /* RT */
};

/* An open HAL: the backend, its state, and the calibration it uses. */
struct hal {
	const struct hal_ops *ops;
	void *priv;
	const struct cfg_backend_cfg *bcfg;
	struct hal_out last; /* the last values written, after clamping */
};

extern const struct hal_ops hal_sim_ops;
extern const struct hal_ops hal_replay_ops;

/*
 * hal_ops_for - the ops table of a backend, or NULL when this build
 * lacks it.  Context: any.
 */
const struct hal_ops *hal_ops_for(enum cfg_backend b);

/*
 * hal_open - open the configured backend, with every DAC at 0 V.
 * Context: init.  Return: 0 or -errno, with a reason in @err.
 */
int hal_open(struct hal *h, const struct cfg *cfg, char *err, size_t errlen);

/*
 * hal_read - read and convert: counts -> rad, bridge volts -> m.
 * Context: RT.  Return: 0 or -errno (faults set in @in either way).
 */
int hal_read(struct hal *h, int64_t now_ns, struct hal_in *in);

/*
 * hal_write - clamp to the configured DAC limits and write.  The clamped
 * values are kept in h->last.  Context: RT.  Return: 0 or -errno.
 */
int hal_write(struct hal *h, const struct hal_out *out);

/* hal_safe - every output to 0 V.  Context: RT, and every exit path. */
void hal_safe(struct hal *h);

/* hal_reset - the loop leaves the tripped state: the backend's reset op, if any.  Context: RT. */
void hal_reset(struct hal *h, const struct cfg *rig);

/* hal_close - safe, then release.  Safe to call on a zeroed struct.  Context: init. */
void hal_close(struct hal *h);

/* Conversions used by hal_read, exposed for tests and `flexrig probe`.  Context: any. */
double hal_counts_to_rad(const struct cfg_encoder *e, int64_t counts);
double hal_volts_to_defl(const struct cfg_bridge *b, double volts);

#endif
