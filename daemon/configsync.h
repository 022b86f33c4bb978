/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * configsync.h - a run directory's config.yaml: the resolved config
 * (cfg_print) written whole to its temporary file when the run log
 * opens, so that a full disk refuses the experiment before it starts,
 * then synced and renamed into place by a thread of its own
 * ("flexrig-sync") while the experiment starts; the run log waits for it
 * at its close and reports its error.
 */
#ifndef FLEXRIG_CONFIGSYNC_H
#define FLEXRIG_CONFIGSYNC_H

#include <pthread.h>
#include <sched.h>
#include <stdbool.h>
#include <stddef.h>

#include "config/cfg.h"
#include "config/outfile.h"

/* config.yaml between its write and its rename. */
struct configsync {
	struct outfile out;
	pthread_t thread;
	bool thread_started;
	int error; /* the sync's result: 0 or -errno, with msg */
	char msg[CFG_ERR_MAX];
};

/*
 * configsync_begin - DIR/config.yaml's first half (outfile_begin): @c
 * formatted and written to its temporary file.  Context: init.
 * Return: 0, or -errno with @err set and nothing left behind.
 */
int configsync_begin(struct configsync *s, const char *dir, const struct cfg *c, char *err,
		     size_t errlen);

/*
 * configsync_start - the second half (fsync, rename into place, the
 * directory's fsync) on a thread of its own on the CPUs @cpus (NULL:
 * the caller's); without a thread, done here.  Context: init.
 */
void configsync_start(struct configsync *s, const cpu_set_t *cpus);

/*
 * configsync_wait - wait for config.yaml to be in place.  Context: init.
 * Return: its error (0 or -errno, with @s->msg).
 */
int configsync_wait(struct configsync *s);

#endif
