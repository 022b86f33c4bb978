/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * configsync.c - a run directory's config.yaml, written at open and
 * synced and renamed into place on a thread of its own (see configsync.h).
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "config/errmsg.h"
#include "daemon/configsync.h"
#include "daemon/thread.h"

/*
 * config.yaml's first half (outfile_begin): formatted and written to its
 * temporary file, so that a full disk refuses the experiment before it
 * starts; configsync_start does the rest.
 */
int configsync_begin(struct configsync *s, const char *dir, const struct cfg *c, char *err,
		     size_t errlen)
{
	char path[CFG_PATH_MAX + 16], *text = NULL;
	size_t len = 0;
	FILE *f;
	int ret;

	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	f = open_memstream(&text, &len);
	if (!f) {
		errmsg(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	cfg_print(c, f);
	ret = ferror(f);
	if (fclose(f) || ret) {
		free(text);
		errmsg(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	ret = outfile_begin(&s->out, path, text, len, err, errlen);
	free(text);
	return ret;
}

/* config.yaml's second half: fsync, rename into place, the directory's fsync. */
static void config_sync(struct configsync *s)
{
	s->error = outfile_commit(&s->out, s->msg, sizeof(s->msg));
}

static void *config_sync_main(void *arg)
{
	config_sync(arg);
	return NULL;
}

void configsync_start(struct configsync *s, const cpu_set_t *cpus)
{
	/* its sync overlaps what follows, and the start of the experiment;
	 * without a thread it is done here */
	if (thread_start(&s->thread, "flexrig-sync", THREAD_STACK_SMALL, cpus, config_sync_main,
			 s) == 0)
		s->thread_started = true;
	else
		config_sync(s);
}

int configsync_wait(struct configsync *s)
{
	if (s->thread_started) {
		pthread_join(s->thread, NULL);
		s->thread_started = false;
	}
	return s->error;
}
