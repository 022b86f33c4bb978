/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runlog.h - the run directory of one experiment: a writer thread drains
 * the record ring into run.csv (whole rows only, written at least every
 * RUNLOG_FLUSH_MS, so a crash loses at most that much and can tear only
 * the very last line, which runcsv_load drops), and at the end writes
 * summary.json.  Never touched by the RT thread except through the ring.
 */
#ifndef FLEXRIG_RUNLOG_H
#define FLEXRIG_RUNLOG_H

#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "config/cfg.h"
#include "daemon/configsync.h"
#include "daemon/ring.h"
#include "hal/runcols.h"

struct lqg_margins;

#define RUNLOG_FLUSH_MS 100	  /* run.csv is flushed at least this often */
#define RUNLOG_NCOLS	RUNCOLS_N /* run.csv's columns: the table of hal/runcols.c */

/* What the loop knows at the end, for summary.json. */
struct run_stats {
	uint64_t ticks;
	uint64_t overruns;
	uint64_t dropped_records;
	int64_t period_ns;
	int64_t latency_p50_ns, latency_p99_ns, latency_max_ns;
	int64_t latency_p999_ns; /* p99.9: one tick in a thousand wakes later */
	int64_t compute_p50_ns, compute_p99_ns, compute_max_ns;
	int64_t compute_p999_ns;
	double wall_s;		/* wall time of the run */
	const char *clock;	/* "virtual" or "real" */
	const char *end_reason; /* "completed", "stopped", "fault: ..." */
	/* control.type plugin: who, and how it behaved (NULL name: none) */
	const char *plugin_name, *plugin_version, *plugin_path;
	uint64_t plugin_clamped;    /* outputs clamped (not finite, or beyond the limits) */
	int64_t plugin_step_max_ns; /* its longest step */
};

struct runlog {
	char dir[CFG_PATH_MAX];	 /* the run directory's name, for records and messages */
	char base[CFG_PATH_MAX]; /* where its files are opened: dir, or /proc/self/fd/N of dir_fd */
	int dir_fd;		 /* a client's directory, passed as a descriptor; -1: none */
	char csv_path[CFG_PATH_MAX + 16];
	FILE *csv;
	struct ring *ring; /* drained by the writer: free it only after runlog_close */
	pthread_t thread;
	bool thread_started;
	/* runlog_close -> writer: stop (drain and exit) and the wake-up that
	 * cuts its sleep short; writer -> runlog_close: drained (the ring is
	 * empty and every row written: run.csv can be read back) */
	pthread_mutex_t lock;
	pthread_cond_t wake, drained_cv;
	bool drained;	       /* under lock */
	_Atomic bool stop;     /* set by runlog_close (under lock) */
	_Atomic uint64_t rows; /* rows written */
	_Atomic int io_error;  /* first write error (-errno), 0 if none */
	const struct cfg *cfg; /* must stay valid until runlog_close */
	/* the run's LQR's margins, from its design at start (summary.json's
	 * "margins"), valid as long; NULL: designed again from cfg */
	const struct lqg_margins *margins;
	/* config.yaml: written by runlog_open, synced and renamed into place
	 * by a thread of its own while the experiment starts (joined by
	 * runlog_close, which reports its error) */
	struct configsync config;
	/* Owned by the writer thread (by runlog_close once it is joined): */
	char *buf;		    /* whole rows not yet written to run.csv */
	size_t buf_len, buf_cap;    /* bytes */
	uint64_t buf_rows;	    /* rows in buf */
	int64_t file_bytes;	    /* run.csv length up to the last whole row */
	int64_t last_flush_ns;	    /* CLOCK_MONOTONIC of the last write(2) */
	_Atomic uint64_t rows_lost; /* rows popped but not written (after an I/O error) */
};

/*
 * runlog_open - create @dir (and parents), write config.yaml (the
 * resolved config, cfg_print) and the run.csv header, start the writer
 * on the CPUs @cpus (NULL: the caller's).  Context: init.
 * Return: 0 or -errno with @err set.
 */
int runlog_open(struct runlog *w, const struct cfg *c, const char *dir, struct ring *ring,
		const cpu_set_t *cpus, char *err, size_t errlen);

/*
 * runlog_open_at - runlog_open into a directory that exists: its files
 * opened under @base (@dir itself, or /proc/self/fd/N of the descriptor
 * @dir_fd a client passed, so that no path is resolved again), @dir only
 * naming it.  run.csv is made first (O_EXCL): a directory that holds a
 * run already is refused before config.yaml is written.  On success the
 * run log owns @dir_fd (-1: none) and closes it in runlog_close; on
 * failure it stays the caller's.  Context: init.
 * Return: 0 or -errno with @err set (-EEXIST: a run is there).
 */
int runlog_open_at(struct runlog *w, const struct cfg *c, const char *dir, const char *base,
		   int dir_fd, struct ring *ring, const cpu_set_t *cpus, char *err, size_t errlen);

/*
 * runlog_close - drain the ring, flush, sync and close run.csv, then
 * compute the metrics from run.csv and write summary.json; config.yaml,
 * run.csv and summary.json are on disk when it returns 0.  Safe on a
 * zeroed struct.  Context: init.  Return: 0 or -errno with @err set.
 */
int runlog_close(struct runlog *w, const struct run_stats *st, char *err, size_t errlen);

#endif
