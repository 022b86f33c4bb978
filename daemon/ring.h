/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * ring.h - a preallocated lock-free single-producer/single-consumer ring
 * of tick records, from the RT thread to the log writer.  Push never
 * blocks: when the ring is full it counts a drop and returns false.
 */
#ifndef FLEXRIG_RING_H
#define FLEXRIG_RING_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "daemon/record.h"

struct ring {
	struct tick_record *slots;
	size_t mask;                              /* capacity - 1, capacity a power of two */
	_Alignas(64) _Atomic uint64_t head;       /* written by the producer */
	_Alignas(64) _Atomic uint64_t tail;       /* written by the consumer */
	_Alignas(64) _Atomic uint64_t dropped;    /* pushes refused because full */
};

/* ring_init - room for at least @capacity records (rounded up to a power of two).
 * Context: init.  Return: 0 or -ENOMEM. */
int ring_init(struct ring *r, size_t capacity);
void ring_free(struct ring *r); /* Context: init */

/* ring_push - copy @rec in.  Context: RT (producer only).  Return: false if full (counted). */
bool ring_push(struct ring *r, const struct tick_record *rec);

/* ring_pop - copy the oldest record out.  Context: consumer only.  Return: false if empty. */
bool ring_pop(struct ring *r, struct tick_record *rec);

/* Records waiting, and free slots.  Context: any. */
size_t ring_used(const struct ring *r);
size_t ring_free_slots(const struct ring *r);

#endif
