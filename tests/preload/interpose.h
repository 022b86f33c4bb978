/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * interpose.h - what tests/preload/libinterpose.so exports to programs it
 * is preloaded into (interpose.c says what it does).  Declared weak: a
 * program run without the library sees NULL and says so.
 */
#ifndef FLEXRIG_INTERPOSE_H
#define FLEXRIG_INTERPOSE_H

#include <stdint.h>

enum interpose_class { INTERPOSE_ALLOC = 0, INTERPOSE_OPEN = 1, INTERPOSE_READ = 2 };

/* Allocator calls made by one thread while armed. */
struct interpose_counts {
	uint64_t malloc, calloc, realloc, free, aligned;
};

/* Start counting this thread's allocator calls (from zero).  Context: any. */
void interpose_count_arm(void) __attribute__((weak));
/* Stop counting on this thread and return what it counted.  Context: any. */
struct interpose_counts interpose_count_read(void) __attribute__((weak));

/* The @nth call of class @cls (from now, any thread) fails, once; @cls -1 = none. */
void interpose_fault_set(int cls, long nth) __attribute__((weak));
/* Calls of the class since interpose_fault_set, and failures injected. */
long interpose_fault_calls(void) __attribute__((weak));
long interpose_fault_hits(void) __attribute__((weak));

#endif
