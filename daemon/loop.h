/*
 * loop.h - the fixed-rate control loop of one experiment: every period it
 * reads the HAL, evaluates the profiles, writes the DACs, steps the
 * observer with the same volts, compares, and pushes a record.  The same
 * code runs on the real clock (absolute deadlines) and on a virtual one.
 */
#ifndef FLEXRIG_LOOP_H
#define FLEXRIG_LOOP_H

#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "config/cfg.h"
#include "daemon/hist.h"
#include "daemon/profile.h"
#include "daemon/record.h"
#include "daemon/ring.h"
#include "daemon/runlog.h"
#include "hal/hal.h"
#include "model/model.h"

enum loop_state {
	LOOP_IDLE = 0,
	LOOP_RUNNING = 1,
	LOOP_DONE = 2,    /* the experiment ran to its end */
	LOOP_STOPPED = 3, /* stopped on request */
	LOOP_FAULT = 4,   /* a HAL or model fault ended it, outputs safe */
};

/* Running observer error per signal: theta1, theta2, defl1, defl2. */
struct loop_err {
	double sum_sq[4];
	double max_abs[4];
	uint64_t n;
};

struct loop {
	const struct cfg *cfg;
	struct hal hal;
	struct model obs;          /* the observer: the AMM model in lockstep */
	struct profile prof[2];
	struct ring ring;
	int64_t period_ns;
	uint64_t n_ticks;          /* planned: duration / period */
	bool virtual_clock;
	/* kept by the RT thread */
	uint64_t tick;
	uint64_t overruns;
	uint64_t ring_waits;       /* virtual clock: ticks that waited for the writer */
	struct hist lat, comp;
	struct loop_err err;
	int fault_code;            /* -errno of what ended the run, 0 if none */
	uint32_t fault_flags;      /* HAL_FAULT_* */
	const char *fault_where;   /* static string: "read", "write", "observer" */
	/* published for other threads */
	_Atomic uint64_t pub_tick;
	_Atomic int pub_state;
	int64_t wall_start_ns, wall_end_ns;
};

/*
 * loop_init - open the HAL (DACs at 0 V), the observer, the profiles and
 * the record ring, all from @c, which must outlive the loop.
 * Context: init.  Return: 0 or -errno with @err set; on error nothing is
 * left open.
 */
int loop_init(struct loop *l, const struct cfg *c, char *err, size_t errlen);

/*
 * loop_rt_setup - mlockall, prefault the stack, SCHED_FIFO at the
 * configured priority (real clock only).  What cannot be had is a
 * warning on @warn, not a failure.  Context: init, on the RT thread.
 */
void loop_rt_setup(struct loop *l, FILE *warn);

/*
 * loop_run - run the experiment to its end, to a fault, or until *@stop.
 * Outputs are at 0 V when it returns.  Context: RT thread.
 * Return: the final enum loop_state.
 */
int loop_run(struct loop *l, const volatile sig_atomic_t *stop);

/* loop_stats - what summary.json needs; @reason gets the end reason.  Context: init. */
void loop_stats(const struct loop *l, struct run_stats *st, char *reason, size_t reasonlen);

/* loop_fini - outputs safe, then release everything.  Safe after a failed init.  Context: init. */
void loop_fini(struct loop *l);

/* Monotonic time in ns.  Context: any. */
int64_t loop_now_ns(void);

#endif
