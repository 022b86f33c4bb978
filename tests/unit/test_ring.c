/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_ring.c - the SPSC record ring: capacity rounding, fill / drain /
 * wrap-around in one thread, drop counting, and two-thread stress runs
 * in which every record must arrive whole, in order, and popped + dropped
 * must equal pushed.
 */
#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <string.h>
#include <time.h>

#include "daemon/ring.h"
#include "test.h"

/* Every field derived from the tick, so a torn or stale copy shows. */
static void make_rec(struct tick_record *r, uint64_t i)
{
	memset(r, 0, sizeof(*r));
	r->tick = i;
	r->t_ns = (int64_t)i * 7;
	r->cmd_V[0] = (double)i * 0.5;
	r->cmd_V[1] = -(double)i;
	r->enc_counts[1] = (int64_t)i * 3;
	r->err_defl_m[1] = (double)i + 0.25;
	r->compute_ns = (int64_t)i;
	r->faults = ~(uint32_t)i;
	r->state = (uint32_t)i;
}

static bool rec_ok(const struct tick_record *r)
{
	uint64_t i = r->tick;

	return r->t_ns == (int64_t)i * 7 && r->cmd_V[0] == (double)i * 0.5 &&
	       r->cmd_V[1] == -(double)i && r->enc_counts[1] == (int64_t)i * 3 &&
	       r->err_defl_m[1] == (double)i + 0.25 && r->compute_ns == (int64_t)i &&
	       r->faults == ~(uint32_t)i && r->state == (uint32_t)i;
}

TEST(ring_init_rounds_capacity_up)
{
	static const size_t ask[] = {1, 2, 3, 5, 8, 9, 1000, 1024, 1025};
	static const size_t got[] = {1, 2, 4, 8, 8, 16, 1024, 1024, 2048};
	struct ring r;

	for (size_t k = 0; k < sizeof(ask) / sizeof(ask[0]); k++) {
		CHECK(ring_init(&r, ask[k]) == 0);
		CHECK_MSG(r.mask + 1 == got[k], "capacity %zu -> %zu, want %zu", ask[k], r.mask + 1,
			  got[k]);
		CHECK(ring_used(&r) == 0);
		CHECK(ring_free_slots(&r) == got[k]);
		ring_free(&r);
	}
	CHECK(ring_init(&r, 0) == -EINVAL);
	ring_free(&r);
}

TEST(ring_free_is_safe_on_zeroed_and_twice)
{
	struct ring r;

	memset(&r, 0, sizeof(r));
	ring_free(&r);
	CHECK(ring_used(&r) == 0);
	CHECK(ring_free_slots(&r) == 0);
	CHECK(ring_init(&r, 4) == 0);
	ring_free(&r);
	ring_free(&r);
	CHECK(r.slots == NULL);
}

TEST(ring_fill_drain_wrap)
{
	struct ring r;
	struct tick_record in, out;
	uint64_t next_in = 0, next_out = 0;

	CHECK(ring_init(&r, 4) == 0);

	/* fill: four fit, the fifth is refused and counted */
	for (int k = 0; k < 4; k++) {
		make_rec(&in, next_in++);
		CHECK(ring_push(&r, &in));
	}
	CHECK(ring_used(&r) == 4);
	CHECK(ring_free_slots(&r) == 0);
	make_rec(&in, 999);
	CHECK(!ring_push(&r, &in));
	CHECK(!ring_push(&r, &in));
	CHECK(atomic_load(&r.dropped) == 2);
	CHECK(ring_used(&r) == 4);

	/* half drain, refill across the end of the slot array */
	for (int k = 0; k < 2; k++) {
		CHECK(ring_pop(&r, &out));
		CHECK(out.tick == next_out++ && rec_ok(&out));
	}
	CHECK(ring_used(&r) == 2);
	for (int k = 0; k < 2; k++) {
		make_rec(&in, next_in++);
		CHECK(ring_push(&r, &in));
	}
	CHECK(ring_used(&r) == 4);

	/* full drain, in order, then empty */
	while (ring_pop(&r, &out)) {
		CHECK(out.tick == next_out && rec_ok(&out));
		next_out++;
	}
	CHECK(next_out == 6);
	CHECK(ring_used(&r) == 0);
	CHECK(ring_free_slots(&r) == 4);
	CHECK(!ring_pop(&r, &out));

	/* many wraps with an uneven stride */
	for (int round = 0; round < 1000; round++) {
		for (int k = 0; k < 3; k++) {
			make_rec(&in, next_in++);
			CHECK(ring_push(&r, &in));
		}
		for (int k = 0; k < 3; k++) {
			CHECK(ring_pop(&r, &out));
			CHECK(out.tick == next_out && rec_ok(&out));
			next_out++;
		}
	}
	CHECK(next_out == 3006);
	CHECK(atomic_load(&r.dropped) == 2);
	ring_free(&r);
}

struct stress {
	struct ring ring;
	uint64_t n;
	uint64_t refused; /* producer's own count of failed pushes */
	_Atomic bool done;
};

static void *producer(void *arg)
{
	struct stress *s = arg;
	struct tick_record rec;

	for (uint64_t i = 0; i < s->n; i++) {
		make_rec(&rec, i);
		if (!ring_push(&s->ring, &rec))
			s->refused++;
	}
	atomic_store_explicit(&s->done, true, memory_order_release);
	return NULL;
}

/*
 * Push @n records through a ring of @capacity from a second thread; the
 * consumer first waits for a drop (so the drop path is always taken),
 * then pops, napping every @nap_every pops.
 */
static void stress(size_t capacity, uint64_t n, uint64_t nap_every)
{
	static struct stress s;
	struct tick_record rec;
	uint64_t popped = 0, gaps = 0, bad = 0, prev = 0;
	bool first = true;
	pthread_t th;
	struct timespec nap = {0, 100000}, t0, t1;

	memset(&s, 0, sizeof(s));
	s.n = n;
	CHECK(ring_init(&s.ring, capacity) == 0);
	CHECK(pthread_create(&th, NULL, producer, &s) == 0);

	clock_gettime(CLOCK_MONOTONIC, &t0);
	do {
		nanosleep(&nap, NULL);
		clock_gettime(CLOCK_MONOTONIC, &t1);
	} while (atomic_load(&s.ring.dropped) == 0 && !atomic_load(&s.done) &&
		 t1.tv_sec - t0.tv_sec < 5);

	for (;;) {
		bool fin = atomic_load_explicit(&s.done, memory_order_acquire);

		while (ring_pop(&s.ring, &rec)) {
			if (!rec_ok(&rec))
				bad++;
			if (first) {
				gaps += rec.tick;
				first = false;
			} else if (rec.tick <= prev) {
				bad++;
			} else {
				gaps += rec.tick - prev - 1;
			}
			prev = rec.tick;
			popped++;
			if (nap_every && popped % nap_every == 0)
				nanosleep(&nap, NULL);
		}
		if (fin)
			break;
	}
	pthread_join(th, NULL);
	if (!first)
		gaps += n - 1 - prev; /* dropped after the last popped one */

	CHECK_MSG(bad == 0, "%llu torn or out-of-order records", (unsigned long long)bad);
	CHECK_MSG(popped + atomic_load(&s.ring.dropped) == n, "popped %llu + dropped %llu != %llu",
		  (unsigned long long)popped, (unsigned long long)atomic_load(&s.ring.dropped),
		  (unsigned long long)n);
	CHECK(atomic_load(&s.ring.dropped) == s.refused);
	/* every missing tick is a counted drop, and only those */
	CHECK_MSG(gaps == atomic_load(&s.ring.dropped), "gaps %llu, dropped %llu",
		  (unsigned long long)gaps, (unsigned long long)atomic_load(&s.ring.dropped));
	CHECK(atomic_load(&s.ring.dropped) > 0);
	CHECK(popped >= capacity);
	CHECK(ring_used(&s.ring) == 0);
	ring_free(&s.ring);
}

TEST(ring_stress_two_threads_1M)
{
	stress(1024, 1000000, 50000);
}

TEST(ring_stress_two_threads_tiny_ring)
{
	/* capacity 4: the indices wrap all the time and the two sides collide */
	stress(4, 1000000, 0);
}
