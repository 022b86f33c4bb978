/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * telem.h - what the RT thread publishes for other threads to read
 * without ever making it wait: a broadcast ring of tick records (many
 * readers, each with its own cursor, none able to slow the writer) and a
 * seqlocked snapshot of the loop's status.
 */
#ifndef FLEXRIG_TELEM_H
#define FLEXRIG_TELEM_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "daemon/record.h"

#define TELEM_SLOTS 4096 /* 41 s at 100 Hz, 4 s at 1 kHz */

struct telem_slot {
	_Atomic uint64_t seq; /* 2k+1 while record k is written, 2k+2 when done */
	struct tick_record rec;
};

struct telem {
	struct telem_slot *slots;
	_Atomic uint64_t head; /* records published */
};

/* Context: init.  Return: 0 or -ENOMEM. */
int telem_init(struct telem *t);
void telem_free(struct telem *t);

/*
 * Publish one record; overwrites the oldest.  Nothing without a ring
 * (telem_free'd: a loop nobody watches).  Context: RT (one writer).
 */
void telem_publish(struct telem *t, const struct tick_record *rec);

/*
 * telem_read - the record at *@cursor, if published and not yet
 * overwritten.  A reader that fell more than TELEM_SLOTS behind is moved
 * to the oldest record still there, and *@lost counts what it missed.
 * Context: any reader thread.  Return: true with @rec filled and *@cursor
 * advanced, false if there is nothing new.
 */
bool telem_read(const struct telem *t, uint64_t *cursor, struct tick_record *rec,
		uint64_t *lost);

/* The next cursor a new reader should start at (skips the backlog).  Context: any. */
uint64_t telem_head(const struct telem *t);

/* The loop's status as readers see it. */
struct loop_status {
	int state;                 /* enum loop_state */
	uint64_t loop_tick;        /* ticks since the loop started */
	uint64_t exp_tick;         /* ticks of the current experiment */
	uint64_t exp_ticks;        /* planned ticks of the current experiment */
	char exp_name[128];
	char exp_dir[512];
	uint64_t overruns;
	uint64_t idle_overruns;    /* of those, with no experiment running */
	int64_t latency_p50_ns, latency_p99_ns, latency_max_ns;
	int64_t compute_p50_ns, compute_p99_ns, compute_max_ns; /* the tick's work */
	uint64_t hist_count;       /* ticks in the two histograms below */
	uint64_t latency_sum_ns, compute_sum_ns; /* over the loop's life */
	uint64_t exp_dropped;      /* records the running experiment's run log missed */
	double err_rms[4], err_max[4]; /* theta1, theta2, defl1, defl2 of the experiment */
	struct tick_record last;   /* the latest tick */
	char trip_reason[192];     /* why the loop tripped or the last experiment ended */
	int64_t heartbeat_ns;      /* monotonic time of the latest tick */
};

struct status_pub {
	_Atomic uint64_t seq;
	struct loop_status s;
};

/* Writer side: begin, fill s, end.  Context: RT (one writer). */
struct loop_status *status_begin(struct status_pub *p);
void status_end(struct status_pub *p);

/* A consistent copy.  Context: any reader. */
void status_read(const struct status_pub *p, struct loop_status *out);

#endif
