/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * loop_internal.h - what the loop's files share, and nothing outside them
 * includes: the tick and loop_run (loop.c), the setup (setup.c), the CPU
 * placement (cpus.c), the hand-over between threads (handover.c) and the
 * supervisor (supervise.c).  Functions with external linkage here are
 * still private to those files.
 */
#ifndef FLEXRIG_LOOP_INTERNAL_H
#define FLEXRIG_LOOP_INTERNAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "daemon/loop.h"

/* ---- the tick (loop.c) ---- */

/* loop_end_exp - the running experiment, if any, ends as @end and leaves the RT thread. */
void loop_end_exp(struct loop *l, int end);

/*
 * loop_trip - outputs to 0 V and the tripped state; a running experiment
 * ends as a fault.  @msg says why, in a person's words: a static string,
 * or l->trip_msg filled by the caller (NULL: said from @flags or @code).
 * Context: RT.
 */
void loop_trip(struct loop *l, const char *where, int code, uint32_t flags, const char *msg);

/* ---- CPU placement (cpus.c) ---- */

/*
 * cpus_place - loop.cpu on the real clock: that CPU and loop.other_cpus
 * (or every other CPU of the process) must be ones this process may run
 * on, and the calling thread moves to the others now, so that every
 * thread started from here on (by libraries too) stays off the RT
 * thread's CPU.  Nothing without loop.cpu or on the virtual clock.
 * Context: init.  Return: 0 or -errno with @err set (-EINVAL: CPUs this
 * process may not use).
 */
int cpus_place(struct loop *l, const struct cfg *c, char *err, size_t errlen);

/*
 * cpus_pin_rt - the calling thread (the RT thread) to loop.cpu, when
 * cpus_place placed the loop; a failure is a warning on @warn.
 * Context: init, on the RT thread.
 */
void cpus_pin_rt(struct loop *l, FILE *warn);

/* ---- the hand-over between threads (handover.c) ---- */

/* loop_take_command - the command another thread left, if any, carried out.  Context: RT. */
void loop_take_command(struct loop *l);

/*
 * loop_cancel_pending - an experiment handed over but not yet started
 * ends as @end without a tick.  Context: RT.
 */
void loop_cancel_pending(struct loop *l, int end);

/* ---- the supervisor (supervise.c) ---- */

/* sv_init - the supervisor of a loop on l->cfg: on for a rig, off for a recording.  Context: init.
 */
void sv_init(struct loop *l);

/* sv_reload - the limits of a reloaded l->cfg taken.  Context: RT. */
void sv_reload(struct loop *l);

/* sv_reset - a fresh history after a reset: the rig may have been moved by hand.  Context: RT. */
void sv_reset(struct loop *l);

/*
 * supervise - stage 5 of the tick: the configured limits on what the rig
 * reads (@in) and what it is about to be told (@cmd_V, NULL when no
 * experiment drives it), and the estimate of experiment @e.
 * Context: RT.  Return: true if it tripped the rig.
 */
bool supervise(struct loop *l, const struct exp *e, const struct hal_in *in, const double *cmd_V);

/*
 * sv_overrun - the overrun rule, after every tick: @late, the tick's work
 * ended past the next deadline.  Overruns are counted (idle ones apart,
 * for the socket thread to log); too many in a row while an experiment
 * runs trip the rig.  Context: RT.
 */
void sv_overrun(struct loop *l, bool late);

#endif
