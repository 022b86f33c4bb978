/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cpus.c - the loop's CPU placement: loop.cpu checked against the CPUs
 * this process may run on, every other thread kept off that CPU
 * (loop.other_cpus, or all the others), and the RT thread pinned to it.
 * Nothing here on the virtual clock, which has no deadline to keep.
 * Context: init.
 */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>

#include "config/errmsg.h"
#include "daemon/loop.h"
#include "daemon/loop_internal.h"

/* @set as a CPU list, "0-2,5", into @s. */
static void cpu_list(const cpu_set_t *set, char *s, size_t size)
{
	size_t n = 0;

	s[0] = '\0';
	for (int cpu = 0; cpu < CPU_SETSIZE && n < size; cpu++) {
		int last = cpu;

		if (!CPU_ISSET(cpu, set))
			continue;
		while (last + 1 < CPU_SETSIZE && CPU_ISSET(last + 1, set))
			last++;
		n += (size_t)snprintf(s + n, size - n, last > cpu ? "%s%d-%d" : "%s%d",
				      n ? "," : "", cpu, last);
		cpu = last;
	}
	if (!s[0])
		snprintf(s, size, "none");
}

int cpus_place(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	cpu_set_t allowed;
	char have[256];
	int cpu = c->loop.cpu, ret;

	if (cpu < 0 || c->loop.clock != CFG_CLOCK_REAL)
		return 0;
	if (sched_getaffinity(0, sizeof(allowed), &allowed)) {
		ret = -errno;
		errmsg(err, errlen, "loop.cpu: sched_getaffinity: %s", strerror(-ret));
		return ret;
	}
	cpu_list(&allowed, have, sizeof(have));
	if (!CPU_ISSET(cpu, &allowed)) {
		errmsg(err, errlen,
		       "loop.cpu = %d: this process may not run on CPU %d (its CPUs: %s); an "
		       "isolated CPU must be in its affinity (taskset, the unit's CPUAffinity=)",
		       cpu, cpu, have);
		return -EINVAL;
	}
	if (c->loop.other_cpus[0]) {
		if (cfg_cpu_list_parse(c->loop.other_cpus, &l->other_cpus))
			return -EINVAL; /* cfg_load has checked it */
		for (int k = 0; k < CPU_SETSIZE; k++) {
			if (CPU_ISSET(k, &l->other_cpus) && !CPU_ISSET(k, &allowed)) {
				errmsg(err, errlen,
				       "loop.other_cpus = '%s': this process may not run on CPU "
				       "%d (its CPUs: %s)",
				       c->loop.other_cpus, k, have);
				return -EINVAL;
			}
		}
	} else {
		l->other_cpus = allowed;
		CPU_CLR(cpu, &l->other_cpus);
		if (CPU_COUNT(&l->other_cpus) == 0) {
			errmsg(err, errlen,
			       "loop.cpu = %d leaves no CPU for flexrigd's other threads (this "
			       "process may run on CPU %s only): give it more CPUs, or set "
			       "loop.cpu to -1",
			       cpu, have);
			return -EINVAL;
		}
	}
	ret = pthread_setaffinity_np(pthread_self(), sizeof(l->other_cpus), &l->other_cpus);
	if (ret) {
		errmsg(err, errlen, "loop.other_cpus: pthread_setaffinity_np: %s", strerror(ret));
		return -ret;
	}
	l->pinned = true;
	return 0;
}

const cpu_set_t *loop_other_cpus(const struct loop *l)
{
	return l->pinned ? &l->other_cpus : NULL;
}

void cpus_pin_rt(struct loop *l, FILE *warn)
{
	cpu_set_t one;
	int ret;

	if (!l->pinned)
		return;
	CPU_ZERO(&one);
	CPU_SET(l->cfg->loop.cpu, &one);
	ret = pthread_setaffinity_np(pthread_self(), sizeof(one), &one);
	if (ret)
		fprintf(warn,
			"flexrig: warning: loop.cpu %d: %s; the RT thread runs on the "
			"other threads' CPUs\n",
			l->cfg->loop.cpu, strerror(ret));
}
