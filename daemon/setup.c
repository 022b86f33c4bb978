/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * setup.c - the loop set up and taken down, off the tick: loop_init (the
 * CPU placement, the HAL with the DACs at 0 V, the supervisor, the
 * publication buffers), loop_rt_setup (the RT thread's memory, CPU and
 * priority) and loop_fini.  Context: init.
 */
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

#include "config/errmsg.h"
#include "daemon/loop.h"
#include "daemon/loop_internal.h"

#define RT_STACK_PREFAULT (256 * 1024)

/* loop_init and loop_init_unwatched: a telemetry ring if @watched. */
static int init(struct loop *l, const struct cfg *c, bool watched, char *err, size_t errlen)
{
	int ret;

	memset(l, 0, sizeof(*l));
	l->cfg = c;
	l->period_ns = (int64_t)llround(c->loop.period_ms * 1e6);
	l->virtual_clock = c->loop.clock == CFG_CLOCK_VIRTUAL;
	l->stop_ramp_s = c->loop.stop_ramp_s;
	ret = cpus_place(l, c, err, errlen);
	if (ret)
		return ret;
	hist_reset(&l->lat);
	hist_reset(&l->comp);
	if (watched && telem_init(&l->telem)) {
		errmsg(err, errlen, "out of memory for the telemetry ring");
		return -ENOMEM;
	}
	ret = hal_open(&l->hal, c, err, errlen);
	if (ret)
		goto err_telem;
	sv_init(l);
	return 0;

err_telem:
	telem_free(&l->telem);
	return ret;
}

int loop_init(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	return init(l, c, true, err, errlen);
}

int loop_init_unwatched(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	return init(l, c, false, err, errlen);
}

void loop_rt_setup(struct loop *l, FILE *warn)
{
	volatile char stack[RT_STACK_PREFAULT];

	/* a virtual clock has no deadline: locking every mapped page would
	 * only cost time (a few ms) and memory (its peak RSS tripled) */
	if (l->virtual_clock)
		return;
	if (mlockall(MCL_CURRENT | MCL_FUTURE))
		fprintf(warn, "flexrig: warning: mlockall: %s (page faults may delay ticks)\n",
			strerror(errno));
	memset((char *)stack, 0, sizeof(stack)); /* touch the stack the loop will use */
	cpus_pin_rt(l, warn);			 /* loop.cpu */
	if (l->cfg->loop.priority <= 0)
		return;
	struct sched_param sp = {.sched_priority = l->cfg->loop.priority};
	if (sched_setscheduler(0, SCHED_FIFO, &sp))
		fprintf(warn,
			"flexrig: warning: SCHED_FIFO priority %d: %s; running at normal "
			"priority (grant CAP_SYS_NICE or LimitRTPRIO= to fix)\n",
			l->cfg->loop.priority, strerror(errno));
}

void loop_fini(struct loop *l)
{
	hal_close(&l->hal);
	telem_free(&l->telem);
}
