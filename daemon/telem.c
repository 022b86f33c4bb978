/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * telem.c - broadcast ring and status seqlock.  The writer never waits:
 * it marks a slot odd, copies, marks it even.  A reader copies, then
 * checks the mark is the one it saw before: if not, the slot was
 * overwritten under it and it moves on.  (The classic seqlock: the copy
 * may race, the sequence check throws away any torn result.)
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "daemon/telem.h"

_Static_assert((TELEM_SLOTS & (TELEM_SLOTS - 1)) == 0, "TELEM_SLOTS is a power of two");

int telem_init(struct telem *t)
{
	t->slots = calloc(TELEM_SLOTS, sizeof(*t->slots));
	if (!t->slots)
		return -ENOMEM;
	memset(t->slots, 0, TELEM_SLOTS * sizeof(*t->slots)); /* prefault */
	atomic_store(&t->head, 0);
	return 0;
}

void telem_free(struct telem *t)
{
	free(t->slots);
	t->slots = NULL;
}

void telem_publish(struct telem *t, const struct tick_record *rec)
{
	uint64_t k = atomic_load_explicit(&t->head, memory_order_relaxed);
	struct telem_slot *s;

	if (!t->slots)
		return;
	s = &t->slots[k & (TELEM_SLOTS - 1)];

	atomic_store_explicit(&s->seq, 2 * k + 1, memory_order_relaxed);
	atomic_thread_fence(memory_order_release);
	memcpy(&s->rec, rec, sizeof(*rec));
	atomic_store_explicit(&s->seq, 2 * k + 2, memory_order_release);
	atomic_store_explicit(&t->head, k + 1, memory_order_release);
}

uint64_t telem_head(const struct telem *t)
{
	return atomic_load_explicit(&t->head, memory_order_acquire);
}

bool telem_read(const struct telem *t, uint64_t *cursor, struct tick_record *rec,
		uint64_t *lost)
{
	for (;;) {
		uint64_t head = atomic_load_explicit(&t->head, memory_order_acquire), k = *cursor;

		if (k >= head)
			return false;
		if (head - k > TELEM_SLOTS - 1) { /* lapped: the oldest slot may be in use */
			uint64_t oldest = head - (TELEM_SLOTS - 1);
			*lost += oldest - k;
			*cursor = k = oldest;
		}
		const struct telem_slot *s = &t->slots[k & (TELEM_SLOTS - 1)];
		uint64_t s1 = atomic_load_explicit(&s->seq, memory_order_acquire);
		if (s1 == 2 * k + 2) {
			memcpy(rec, &s->rec, sizeof(*rec));
			atomic_thread_fence(memory_order_acquire);
			if (atomic_load_explicit(&s->seq, memory_order_relaxed) == s1) {
				*cursor = k + 1;
				return true;
			}
		}
		/* overwritten while we looked: skip it and try the next */
		(*lost)++;
		*cursor = k + 1;
	}
}

struct loop_status *status_begin(struct status_pub *p)
{
	uint64_t s = atomic_load_explicit(&p->seq, memory_order_relaxed);

	atomic_store_explicit(&p->seq, s + 1, memory_order_relaxed);
	atomic_thread_fence(memory_order_release);
	return &p->s;
}

void status_end(struct status_pub *p)
{
	uint64_t s = atomic_load_explicit(&p->seq, memory_order_relaxed);

	atomic_store_explicit(&p->seq, s + 1, memory_order_release);
}

void status_read(const struct status_pub *p, struct loop_status *out)
{
	for (;;) {
		uint64_t s1 = atomic_load_explicit(&p->seq, memory_order_acquire);

		if (s1 & 1)
			continue; /* a write is under way: it takes microseconds */
		memcpy(out, &p->s, sizeof(*out));
		atomic_thread_fence(memory_order_acquire);
		if (atomic_load_explicit(&p->seq, memory_order_relaxed) == s1)
			return;
	}
}
