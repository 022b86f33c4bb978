/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * record.h - one tick of an experiment as the RT thread publishes it:
 * what was commanded, what the rig measured, what the observer predicted,
 * and how the loop kept time.  Plain data; copied by value into the ring.
 */
#ifndef FLEXRIG_RECORD_H
#define FLEXRIG_RECORD_H

#include <stdint.h>

struct tick_record {
	uint64_t tick;               /* 0, 1, 2, ... from the start of the experiment */
	uint64_t loop_tick;          /* 0, 1, 2, ... from the start of the loop */
	int64_t t_ns;                /* experiment time of the read */
	double cmd_V[2];             /* DAC volts written this tick (after clamping) */
	int64_t enc_counts[2];       /* raw encoder counts */
	double bridge_V[2];          /* raw bridge volts */
	double theta_rad[2];         /* measured hub angles */
	double defl_m[2];            /* measured deflection at the gauges */
	double model_theta_rad[2];   /* observer's hub angles, same instant */
	double model_defl_m[2];      /* observer's gauge deflections */
	double err_theta_rad[2];     /* rig - model */
	double err_defl_m[2];        /* rig - model */
	double setpoint_rad[2];      /* closed loop: the hub-angle setpoint; 0 open loop */
	double tip_rad[2];           /* tip estimate: hub angle + observer tip deflection / length */
	double est_tip_rad[2];       /* the Kalman estimate's tip angles; NaN without one */
	double innov[4];             /* its innovation y - C x(k|k-1): rad, rad, m, m; NaN without */
	double nis;                  /* innov' S^-1 innov (expected 4); NaN without */
	double true_theta_rad[2];    /* a simulated rig's true hub angles; NaN elsewhere */
	double true_tip_rad[2];      /* ... and tip angles */
	int64_t latency_ns;          /* wake-up latency (real clock; 0 on virtual) */
	int64_t compute_ns;          /* work of the tick */
	uint32_t faults;             /* HAL_FAULT_* of the read and write */
	uint32_t state;              /* loop state during the tick */
};

#endif
