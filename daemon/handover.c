/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * handover.c - what crosses between the RT thread and the others, both
 * sides: a command word (stop, safe, reset, shutdown), a prepared
 * experiment, a reloaded rig config, and back an experiment that ended.
 * The other threads only store or exchange atomics here; the RT thread
 * takes what they left at the start of a tick (loop_take_command, from
 * the lifecycle stage) and never waits for them.
 */
#include <errno.h>
#include <math.h>
#include <stdatomic.h>

#include "daemon/loop.h"
#include "daemon/loop_internal.h"

/* ---- the other threads' side (loop.h) ---- */

void loop_command(struct loop *l, enum loop_cmd cmd)
{
	atomic_store_explicit(&l->cmd, cmd, memory_order_release);
}

int loop_submit(struct loop *l, struct exp *e)
{
	struct exp *none = NULL;
	int stop = LOOP_CMD_STOP, safe = LOOP_CMD_SAFE;

	if (atomic_load(&l->state) == LOOP_TRIPPED)
		return -EPERM;
	if (atomic_load(&l->finished))
		return -EBUSY;
	if (atomic_load(&l->state) != LOOP_IDLE)
		return -EBUSY;
	/* a stop or safe not yet taken was for what ran before (nothing: the
	 * loop is idle, at 0 V): it must not cancel this experiment */
	atomic_compare_exchange_strong(&l->cmd, &stop, LOOP_CMD_NONE);
	atomic_compare_exchange_strong(&l->cmd, &safe, LOOP_CMD_NONE);
	if (!atomic_compare_exchange_strong(&l->pending, &none, e))
		return -EBUSY;
	return 0;
}

int loop_reload(struct loop *l, const struct cfg *c)
{
	const struct cfg *none = NULL;

	int st = atomic_load(&l->state);

	if ((st != LOOP_IDLE && st != LOOP_TRIPPED) || atomic_load(&l->pending))
		return -EBUSY;
	if (!atomic_compare_exchange_strong(&l->cfg_next, &none, c))
		return -EBUSY;
	return 0;
}

struct exp *loop_collect(struct loop *l)
{
	return atomic_exchange(&l->finished, NULL);
}

/* ---- the RT thread's side ---- */

/* Context: RT.  The stop command: ramp the outputs down, or cut them now without a ramp. */
static void stop_exp(struct loop *l)
{
	struct exp *e = l->cur;

	e->ramp_ticks = (uint64_t)llround(l->stop_ramp_s * 1e9 / (double)l->period_ns);
	if (!e->ramp_ticks) {
		hal_safe(&l->hal);
		loop_end_exp(l, EXP_STOPPED);
		atomic_store(&l->state, LOOP_IDLE);
		return;
	}
	e->ramp_left = e->ramp_ticks;
	e->ramp_from_V[0] = l->hal.last.dac_V[0];
	e->ramp_from_V[1] = l->hal.last.dac_V[1];
	atomic_store(&l->state, LOOP_STOPPING);
}

/*
 * Context: RT.  An experiment handed over but not yet started ends as
 * @end without a tick: a stop or safe that reaches the loop before the
 * experiment it follows is for that experiment (loop_submit has dropped
 * any that came before it).
 */
void loop_cancel_pending(struct loop *l, int end)
{
	struct exp *e = atomic_exchange_explicit(&l->pending, NULL, memory_order_acquire);

	if (!e)
		return;
	l->cur = e;
	e->wall_start_ns = loop_now_ns();
	loop_end_exp(l, end);
}

void loop_take_command(struct loop *l)
{
	int cmd = atomic_exchange_explicit(&l->cmd, LOOP_CMD_NONE, memory_order_acquire);
	int state = atomic_load_explicit(&l->state, memory_order_relaxed);

	switch (cmd) {
	case LOOP_CMD_STOP:
		if (l->cur && state == LOOP_RUNNING)
			stop_exp(l);
		else if (!l->cur)
			loop_cancel_pending(l, EXP_STOPPED);
		break;
	case LOOP_CMD_SAFE:
		hal_safe(&l->hal);
		if (l->cur) {
			loop_end_exp(l, EXP_SAFE);
			atomic_store(&l->state, LOOP_IDLE);
		} else {
			loop_cancel_pending(l, EXP_SAFE);
		}
		break;
	case LOOP_CMD_SHUTDOWN:
		l->quit = true; /* loop_run leaves after this tick */
		break;
	case LOOP_CMD_RESET:
		if (state == LOOP_TRIPPED) {
			hal_reset(&l->hal, l->cfg); /* the sim's stand-in for the hands */
			sv_reset(l); /* fresh history: the rig may have been moved by hand */
			l->trip_code = 0;
			l->trip_flags = 0;
			l->trip_where = NULL;
			atomic_store(&l->state, LOOP_IDLE);
		}
		break;
	default:
		break;
	}
}
