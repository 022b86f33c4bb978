/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * thread.h - how the daemon starts a thread that is not the RT thread:
 * always SCHED_OTHER (never the RT thread's policy, which a thread created
 * after loop_rt_setup would otherwise inherit), a small stack (mlockall
 * locks and faults in all of a stack, and glibc's default is 8 MiB), every
 * signal blocked (they belong to the main thread), a name for ps/top, and
 * the CPUs it may run on: with loop.cpu set, never the RT thread's
 * (loop_other_cpus), so that none of its system calls can hold that CPU
 * when the RT thread is due on a kernel that does not preempt them.
 */
#ifndef FLEXRIG_THREAD_H
#define FLEXRIG_THREAD_H

#include <pthread.h>
#include <sched.h>
#include <stddef.h>

#define THREAD_STACK_SMALL (256 * 1024)  /* writer, progress: flat call chains */
#define THREAD_STACK_LARGE (512 * 1024) /* control: loads configs, writes summaries */

/*
 * thread_start - start @fn(@arg) as a non-RT thread named @name (at most
 * 15 characters) with a stack of @stack_bytes, on the CPUs @cpus (NULL:
 * those of the calling thread, which it would otherwise inherit).
 * Context: init (non-RT).  Return: 0 or -errno.
 */
int thread_start(pthread_t *t, const char *name, size_t stack_bytes, const cpu_set_t *cpus,
		 void *(*fn)(void *), void *arg);

#endif
