/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sim.h - the simulated rig's extras beyond the HAL ops: fault switches
 * for tests, and read-only views of what the DACs hold and of the plant.
 */
#ifndef FLEXRIG_SIM_H
#define FLEXRIG_SIM_H

#include <stdint.h>

#include "model/model.h"

enum {
	SIM_FAULT_ENCODER_GLITCH = 1u << 0, /* encoder 1 jumps a quarter turn */
	SIM_FAULT_FROZEN_BRIDGE = 1u << 1,  /* bridges repeat their last reading */
	SIM_FAULT_ADC_SAT = 1u << 2,        /* bridge inputs at the ADC rail */
	SIM_FAULT_DAC_ERROR = 1u << 3,      /* DAC writes fail */
	SIM_FAULT_READ_TIMEOUT = 1u << 4,   /* reads time out */
	SIM_FAULT_STALL = 1u << 5,          /* reads block until switched off: a stuck loop */
	SIM_FAULT_OVERRUN = 1u << 6,        /* the next read takes 1.5 periods, once */
};

/*
 * Switch faults on (a mask of SIM_FAULT_*; 0 = none).  This replaces the
 * faults on now and any the config (backend.sim.fault_stall_after_s,
 * backend.sim.fault / fault_after_s) has still to switch on.  Context: any.
 */
void sim_set_faults(void *priv, uint32_t faults);

/* The volts the simulated DACs hold now.  Context: any. */
void sim_dac_volts(const void *priv, double volts[2]);

#endif
