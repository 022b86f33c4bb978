/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * reload.c - SIGHUP: the rig's config read again from its file and handed
 * to the loop, when no experiment runs.  What a running loop can take is
 * swapped in at its next idle tick (the rig section, safety limits, output
 * directory); a change of backend or period needs a restart and is refused
 * with a message.  A SIGHUP during an experiment is logged at once and
 * applied when it ends, before any other start.
 */
#include <stdio.h>
#include <string.h>

#include "daemon/socket_internal.h"

/* Nothing runs, nothing is on its way in or out, nothing is being prepared. */
static bool nothing_runs(struct sock *c)
{
	int st = atomic_load(&c->loop->state);

	return (st == LOOP_IDLE || st == LOOP_TRIPPED) && !atomic_load(&c->loop->pending) &&
	       !atomic_load(&c->loop->finished) && !atomic_load(&c->loop->cfg_next) &&
	       atomic_load(&c->prep.state) == PREP_IDLE;
}

/* What only a restart can change: the backend, the period, the CPUs. */
static bool needs_restart(const struct cfg *n, const struct cfg *rig)
{
	return memcmp(&n->backend, &rig->backend, sizeof(n->backend)) ||
	       n->loop.period_ms != rig->loop.period_ms || n->loop.cpu != rig->loop.cpu ||
	       strcmp(n->loop.other_cpus, rig->loop.other_cpus);
}

void sock_reload(struct sock *c)
{
	struct cfg *n = c->spare[c->spare_next];
	char err[CFG_ERR_MAX];

	if (!nothing_runs(c)) {
		if (!c->hup_waiting)
			fprintf(stderr,
				"flexrigd: SIGHUP during an experiment: %s is reloaded "
				"when it ends\n",
				c->cfg_file);
		c->hup_waiting = true;
		return; /* keep *hup set: try again when no experiment runs */
	}
	*c->hup = 0;
	if (cfg_load(c->cfg_file, c->over, c->n_over, n, err, sizeof(err)) ||
	    exp_absolute_output_dir(n, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: reload refused, keeping the running config: %s\n", err);
		c->hup_waiting = false;
		return;
	}
	n->loop.clock = CFG_CLOCK_REAL;
	if (needs_restart(n, c->rig)) {
		fprintf(stderr,
			"flexrigd: reload refused: %s changes the backend or the period, or "
			"loop.cpu or loop.other_cpus, which needs a restart (systemctl restart "
			"flexrigd)\n",
			c->cfg_file);
		c->hup_waiting = false;
		return;
	}
	if (loop_reload(c->loop, n)) {
		*c->hup = 1; /* an experiment started meanwhile */
		return;
	}
	c->rig = n;
	c->spare_next ^= 1;
	fprintf(stderr, "flexrigd: reloaded %s (rig, safety limits, output directory)%s\n",
		c->cfg_file, c->hup_waiting ? ", after the experiment that ran at the SIGHUP" : "");
	c->hup_waiting = false;
}
