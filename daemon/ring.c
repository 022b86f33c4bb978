/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * ring.c - the SPSC record ring: head and tail are free-running 64-bit
 * counters (index = counter & mask), published with release stores and
 * read with acquire loads, so a slot's bytes are visible before the
 * counter that hands it over.  No locks, no allocation after ring_init.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "daemon/ring.h"

/* Larger than any sane ring; keeps capacity * sizeof(record) far from overflow. */
#define RING_CAPACITY_MAX ((size_t)1 << 28)

/*
 * Write to every page of @p so that it is backed by real memory now and
 * not on the first push, should MAP_POPULATE (best effort) have left a
 * page out.  The touch goes through a volatile pointer, which a compiler
 * cannot drop.
 */
static void prefault(void *p, size_t bytes)
{
	volatile unsigned char *b = p;
	long page = sysconf(_SC_PAGESIZE);
	size_t step = page > 0 ? (size_t)page : 4096;

	for (size_t i = 0; i < bytes; i += step)
		b[i] = 0;
	if (bytes)
		b[bytes - 1] = 0;
}

/*
 * ring_init - room for at least @capacity records, rounded up to a power
 * of two.  The slots are allocated and prefaulted here.
 * Context: init.
 * Return: 0, -EINVAL (@capacity is 0 or above 2^28), or -ENOMEM.
 */
int ring_init(struct ring *r, size_t capacity)
{
	size_t cap = 1;

	memset(r, 0, sizeof(*r));
	if (capacity == 0 || capacity > RING_CAPACITY_MAX)
		return -EINVAL;
	while (cap < capacity)
		cap <<= 1;
	/* mapped with its pages (MAP_POPULATE: one system call, where touching
	 * each page of a fresh allocation is a fault each, ~11 us on a VM) */
	r->slots = mmap(NULL, cap * sizeof(*r->slots), PROT_READ | PROT_WRITE,
			MAP_PRIVATE | MAP_ANONYMOUS | MAP_POPULATE, -1, 0);
	if (r->slots == MAP_FAILED) {
		r->slots = NULL;
		return -ENOMEM;
	}
	prefault(r->slots, cap * sizeof(*r->slots));
	r->mask = cap - 1;
	atomic_init(&r->head, 0);
	atomic_init(&r->tail, 0);
	atomic_init(&r->dropped, 0);
	return 0;
}

/*
 * ring_free - release the slots.  Safe on a zeroed or already freed ring.
 * Context: init (neither side may be using the ring).
 */
void ring_free(struct ring *r)
{
	if (r->slots)
		munmap(r->slots, (r->mask + 1) * sizeof(*r->slots));
	memset(r, 0, sizeof(*r));
}

/*
 * ring_push - copy @rec into the next free slot.  Never blocks.
 * Context: RT (the single producer).
 * Return: true if stored; false if the ring was full (the record is
 * dropped and counted in @r->dropped).
 */
bool ring_push(struct ring *r, const struct tick_record *rec)
{
	uint64_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
	/* acquire: the consumer has finished reading a slot before it frees it */
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);

	if (head - tail > r->mask) {
		/* only the producer writes @dropped, but readers are on other threads */
		atomic_store_explicit(&r->dropped,
				      atomic_load_explicit(&r->dropped, memory_order_relaxed) + 1,
				      memory_order_relaxed);
		return false;
	}
	r->slots[head & r->mask] = *rec;
	/* release: the slot's bytes are visible before the new head */
	atomic_store_explicit(&r->head, head + 1, memory_order_release);
	return true;
}

/*
 * ring_pop - copy the oldest record out into @rec and free its slot.
 * Context: the single consumer (the log writer), any non-RT thread.
 * Return: true if a record was copied; false if the ring was empty.
 */
bool ring_pop(struct ring *r, struct tick_record *rec)
{
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	/* acquire: pairs with the producer's release of head */
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);

	if (head == tail)
		return false;
	*rec = r->slots[tail & r->mask];
	/* release: our read of the slot is done before the producer may reuse it */
	atomic_store_explicit(&r->tail, tail + 1, memory_order_release);
	return true;
}

/*
 * ring_used - records waiting.  From a third thread it is a snapshot that
 * may already be stale.  Context: any.
 */
size_t ring_used(const struct ring *r)
{
	/* tail first: head only grows, so head read later is >= this tail */
	uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	uint64_t used = head - tail;

	return used > r->mask + 1 ? r->mask + 1 : (size_t)used;
}

/* ring_free_slots - capacity minus ring_used().  Context: any. */
size_t ring_free_slots(const struct ring *r)
{
	if (!r->slots)
		return 0;
	return r->mask + 1 - ring_used(r);
}
