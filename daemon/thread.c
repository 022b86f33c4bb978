/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * thread.c - non-RT threads with a bounded, explicit footprint and policy
 * (thread.h says why).
 */
#include <errno.h>
#include <sched.h>
#include <signal.h>

#include "daemon/thread.h"

int thread_start(pthread_t *t, const char *name, size_t stack_bytes, const cpu_set_t *cpus,
		 void *(*fn)(void *), void *arg)
{
	struct sched_param sp = {.sched_priority = 0};
	pthread_attr_t attr;
	sigset_t all, old;
	int ret;

	ret = pthread_attr_init(&attr);
	if (ret)
		return -ret;
	pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
	pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
	pthread_attr_setschedparam(&attr, &sp);
	ret = pthread_attr_setstacksize(&attr, stack_bytes);
	if (!ret && cpus)
		ret = pthread_attr_setaffinity_np(&attr, sizeof(*cpus), cpus);
	if (!ret) {
		sigfillset(&all);
		pthread_sigmask(SIG_SETMASK, &all, &old);
		ret = pthread_create(t, &attr, fn, arg);
		pthread_sigmask(SIG_SETMASK, &old, NULL);
	}
	pthread_attr_destroy(&attr);
	if (ret)
		return -ret;
	pthread_setname_np(*t, name);
	return 0;
}
