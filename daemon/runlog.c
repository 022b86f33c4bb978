/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runlog.c - the run directory's writer: it opens the directory, writes
 * run.csv's header and drains the record ring into its rows on a thread
 * of its own, and at the close has config.yaml (daemon/configsync.c) and
 * summary.json (daemon/summary.c) finished; the rows' text is
 * daemon/rowfmt.c's.
 *
 * Flush policy: the writer thread formats each popped record as one whole
 * row into its own buffer and hands the buffer to write(2) (no stdio for
 * rows) when the ring goes empty, when RUNLOG_FLUSH_MS has passed since
 * the last write, or when the buffer is nearly full.  It drains the ring
 * at least every RUNLOG_IDLE_NS (20 ms), and on a virtual clock, whose
 * rows come as fast as the loop can make them, every RUNLOG_POLL_NS
 * (1 ms), so that it keeps up with the loop instead of sleeping through
 * the start of a short run and formatting all of it after the loop's end
 * (1.8 ms of the paper run's wall time).  A kill -9 therefore loses at
 * most the rows of the last 20 ms on a real clock (2 at 100 Hz, 20 at
 * 1 kHz), and on a virtual clock at most RUNLOG_FLUSH_MS of the writer's
 * work plus what is still in the ring.  Since write(2) can be cut short
 * only at its end, every complete line in run.csv is a complete row and
 * at most the last line is torn, which runcsv_load drops.  run.csv is
 * fsync()ed at close only, so a power cut can lose what the kernel had
 * not yet written back.
 *
 * Nothing at the end waits on a timer: runlog_close wakes the writer out
 * of its sleep, the writer says when it has drained the ring, and the
 * syncs overlap the rest: config.yaml is written whole at open (a
 * temporary file) and synced and renamed into place by a thread of its
 * own while the experiment starts, run.csv is synced while summary.json
 * is computed from it; all three files are synced before runlog_close
 * returns 0.
 *
 * After the first write error (ENOSPC, EFBIG, EIO) run.csv is cut back to
 * its last whole row and no more rows are written; records keep being
 * popped (and counted as lost) so the RT thread never sees a full ring
 * because of the disk.  runlog_close reports the error.
 */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/outfile.h"
#include "daemon/configsync.h"
#include "daemon/rowfmt.h"
#include "daemon/runlog_internal.h"
#include "daemon/thread.h"
#include "hal/clock.h"
#include "hal/runcols.h"
#include "hal/runcsv.h"

#define RUNLOG_BUF_BYTES (256 * 1024) /* rows between two write(2)s */
#define RUNLOG_POLL_NS	 1000000      /* sleep after a drain that found many rows */
#define RUNLOG_IDLE_NS	 20000000     /* sleep after one that found few or none */
#define RUNLOG_MANY_ROWS 64	      /* more than a real clock makes in 20 ms */
#define NS_PER_MS	 1000000LL

_Static_assert(CFG_JOINTS == 2, "run.csv has two columns per joint");

/* ---------------------------------------------------------------------- */
/* The writer thread                                                      */
/* ---------------------------------------------------------------------- */

/* Remember the first I/O error only. */
static void set_io_error(struct runlog *w, int e)
{
	int none = 0;

	atomic_compare_exchange_strong(&w->io_error, &none, e);
}

/* write(2) the buffered rows; on error cut run.csv back to its last whole row. */
static void flush_rows(struct runlog *w)
{
	const char *p = w->buf;
	size_t left = w->buf_len;
	int fd = fileno(w->csv);

	if (!w->buf_len)
		return;
	while (left && !atomic_load(&w->io_error)) {
		ssize_t n = write(fd, p, left);

		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0) {
			set_io_error(w, n < 0 ? -errno : -EIO);
			break;
		}
		p += n;
		left -= (size_t)n;
	}
	if (left) {
		/* best effort: a failed truncate leaves a torn last line, which readers drop */
		if (ftruncate(fd, (off_t)w->file_bytes) == 0)
			lseek(fd, (off_t)w->file_bytes, SEEK_SET);
		atomic_fetch_add(&w->rows_lost, w->buf_rows);
	} else {
		w->file_bytes += (int64_t)w->buf_len;
		atomic_fetch_add(&w->rows, w->buf_rows);
	}
	w->buf_len = 0;
	w->buf_rows = 0;
	w->last_flush_ns = mono_ns();
}

static void append_row(struct runlog *w, const struct tick_record *rec)
{
	int n;

	if (atomic_load_explicit(&w->io_error, memory_order_relaxed)) {
		atomic_fetch_add(&w->rows_lost, 1);
		return;
	}
	if (w->buf_cap - w->buf_len < ROWFMT_ROW_MAX)
		flush_rows(w);
	n = rowfmt_row(w->buf + w->buf_len, w->buf_cap - w->buf_len, rec);
	if (n < 0) {
		/* cannot happen with ROWFMT_ROW_MAX; never write a partial row */
		atomic_fetch_add(&w->rows_lost, 1);
		return;
	}
	w->buf_len += (size_t)n;
	w->buf_rows++;
}

/* Pop until the ring is empty, then write what is buffered.  Return: rows popped. */
static uint64_t drain(struct runlog *w)
{
	struct tick_record rec;
	uint64_t n = 0;

	while (ring_pop(w->ring, &rec)) {
		append_row(w, &rec);
		n++;
		if (mono_ns() - w->last_flush_ns >= RUNLOG_FLUSH_MS * NS_PER_MS)
			flush_rows(w);
	}
	flush_rows(w);
	return n;
}

/* Sleep @ns, or until runlog_close asks for the end. */
static void nap(struct runlog *w, int64_t ns)
{
	int64_t until_ns = mono_ns() + ns;
	struct timespec until = {.tv_sec = until_ns / 1000000000, .tv_nsec = until_ns % 1000000000};

	pthread_mutex_lock(&w->lock);
	while (!atomic_load_explicit(&w->stop, memory_order_relaxed))
		if (pthread_cond_timedwait(&w->wake, &w->lock, &until) == ETIMEDOUT)
			break;
	pthread_mutex_unlock(&w->lock);
}

static void *writer_main(void *arg)
{
	struct runlog *w = arg;
	int quiet = 0;					  /* drains in a row that found few rows */
	bool fast = w->cfg->loop.clock != CFG_CLOCK_REAL; /* rows as fast as the loop runs */

	for (;;) {
		/* read before draining: what was pushed before stop is drained below */
		bool stop = atomic_load_explicit(&w->stop, memory_order_acquire);

		quiet = drain(w) >= RUNLOG_MANY_ROWS ? 0 : quiet + 1;
		if (stop)
			break;
		/* rows coming fast (a virtual clock): back soon, the loop may be
		 * waiting for room; a real clock's few rows: back within 20 ms,
		 * 50 wake-ups a second rather than 1000 */
		nap(w, quiet >= 2 && !fast ? RUNLOG_IDLE_NS : RUNLOG_POLL_NS);
	}
	/* every row is in the file: runlog_close may read it back while we sync */
	pthread_mutex_lock(&w->lock);
	w->drained = true;
	pthread_cond_signal(&w->drained_cv);
	pthread_mutex_unlock(&w->lock);
	if (fsync(fileno(w->csv)))
		set_io_error(w, -errno);
	return NULL;
}

/* ---------------------------------------------------------------------- */
/* Opening                                                                */
/* ---------------------------------------------------------------------- */

/* The writer's lock and condition variables, on CLOCK_MONOTONIC as mono_ns. */
static int sync_init(struct runlog *w)
{
	pthread_condattr_t ca;
	int ret;

	ret = pthread_condattr_init(&ca);
	if (ret)
		return -ret;
	ret = pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	if (!ret)
		ret = pthread_cond_init(&w->wake, &ca);
	if (!ret) {
		ret = pthread_cond_init(&w->drained_cv, NULL);
		if (ret)
			pthread_cond_destroy(&w->wake);
	}
	pthread_condattr_destroy(&ca);
	if (!ret)
		pthread_mutex_init(&w->lock, NULL);
	return -ret;
}

static void sync_fini(struct runlog *w)
{
	pthread_cond_destroy(&w->wake);
	pthread_cond_destroy(&w->drained_cv);
	pthread_mutex_destroy(&w->lock);
}

/* Now, as ISO 8601 UTC with milliseconds: 2024-05-01T12:00:00.123Z */
static void iso_now(char *s, size_t size)
{
	struct timespec ts;
	struct tm tm;
	char base[32];

	clock_gettime(CLOCK_REALTIME, &ts);
	gmtime_r(&ts.tv_sec, &tm);
	strftime(base, sizeof(base), "%Y-%m-%dT%H:%M:%S", &tm);
	snprintf(s, size, "%s.%03ldZ", base, ts.tv_nsec / 1000000);
}

/* The comment block and the column-name line, through stdio, before any row. */
static int write_header(struct runlog *w, const struct cfg *c)
{
	char name[CFG_NAME_MAX], now[64];
	FILE *f = w->csv;

	/* a comment line must stay one line */
	snprintf(name, sizeof(name), "%s", c->name);
	for (char *p = name; *p; p++)
		if ((unsigned char)*p < 0x20 || *p == 0x7f)
			*p = '?';
	iso_now(now, sizeof(now));

	fprintf(f, "# flexrig run log\n");
	fprintf(f, "# name: %s\n", name);
	fprintf(f, "# config_hash: %016" PRIx64 "\n", cfg_hash(c));
	fprintf(f, "# start_time: %s\n", now);
	fprintf(f, "# period_ns: %lld\n", (long long)llround(c->loop.period_ms * 1e6));
	fprintf(f, "# backend: %s\n", cfg_backend_name(c->backend.type));
	fprintf(f, "# clock: %s\n", c->loop.clock == CFG_CLOCK_REAL ? "real" : "virtual");
	fprintf(f, "# units: tick = loop periods from 0, s = seconds, V = volts, "
		   "counts = encoder counts, rad = radians, m = metres, ns = nanoseconds; "
		   "faults = HAL_FAULT_* bits, state = loop state\n");
	fprintf(f,
		"# flush: whole rows at least every %d ms; after a crash only the last "
		"line can be torn\n",
		RUNLOG_FLUSH_MS);
	for (int i = 0; i < RUNCOLS_N; i++)
		fprintf(f, "%s%s", i ? "," : "", runcols[i].name);
	fputc('\n', f);
	if (fflush(f) || ferror(f))
		return -(errno ? errno : EIO);
	w->file_bytes = (int64_t)ftello(f);
	return 0;
}

/* Check the arguments and note where everything goes. */
static int set_paths(struct runlog *w, const struct cfg *c, const char *dir, const char *base,
		     struct ring *ring, char *err, size_t errlen)
{
	if (!c || !dir || !dir[0] || !ring || !ring->slots) {
		errmsg(err, errlen, "runlog: no config, directory or ring");
		return -EINVAL;
	}
	if (strlen(dir) >= sizeof(w->dir)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	snprintf(w->dir, sizeof(w->dir), "%s", dir);
	snprintf(w->base, sizeof(w->base), "%s", base);
	snprintf(w->csv_path, sizeof(w->csv_path), "%s/run.csv", base);
	w->cfg = c;
	w->ring = ring;
	return 0;
}

/* The row buffer, then run.csv created (never an existing one) with its header. */
static int open_csv(struct runlog *w, const struct cfg *c, char *err, size_t errlen)
{
	int fd, ret;

	w->buf_cap = RUNLOG_BUF_BYTES;
	w->buf = malloc(w->buf_cap);
	if (!w->buf) {
		errmsg(err, errlen, "runlog: out of memory");
		return -ENOMEM;
	}

	fd = open(w->csv_path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
	if (fd < 0) {
		ret = -errno;
		if (ret == -EEXIST)
			errmsg(err, errlen, "%s: exists; a run directory is used once",
			       w->csv_path);
		else
			errmsg(err, errlen, "%s: %s", w->csv_path, strerror(-ret));
		goto err_free_buf;
	}
	w->csv = fdopen(fd, "w");
	if (!w->csv) {
		ret = -errno;
		close(fd);
		errmsg(err, errlen, "%s: %s", w->csv_path, strerror(-ret));
		goto err_unlink_csv;
	}
	ret = write_header(w, c);
	if (ret) {
		errmsg(err, errlen, "%s: %s", w->csv_path, strerror(-ret));
		goto err_close_csv;
	}
	w->last_flush_ns = mono_ns();
	return 0;

err_close_csv:
	fclose(w->csv);
	w->csv = NULL;
err_unlink_csv:
	unlink(w->csv_path);
err_free_buf:
	free(w->buf);
	w->buf = NULL;
	return ret;
}

/* open_csv undone: run.csv closed and removed, the buffer freed. */
static void close_csv(struct runlog *w)
{
	fclose(w->csv);
	w->csv = NULL;
	unlink(w->csv_path);
	free(w->buf);
	w->buf = NULL;
}

/* The writer's lock and condition variables, and the writer thread on @cpus. */
static int start_writer(struct runlog *w, const cpu_set_t *cpus, char *err, size_t errlen)
{
	int ret = sync_init(w);

	if (ret) {
		errmsg(err, errlen, "runlog: %s", strerror(-ret));
		return ret;
	}
	/* no signals, and never the RT thread's policy or CPU (thread.h) */
	ret = thread_start(&w->thread, "flexrig-log", THREAD_STACK_SMALL, cpus, writer_main, w);
	if (ret) {
		errmsg(err, errlen, "runlog: writer thread: %s", strerror(-ret));
		sync_fini(w);
		return ret;
	}
	w->thread_started = true;
	return 0;
}

/*
 * runlog_open - create @dir (and parents), write config.yaml and the
 * run.csv header, and start the writer thread that drains @ring.  A run
 * directory is used once: an existing run.csv is an error, not
 * overwritten.  @c and @ring must stay valid until runlog_close.
 * Context: init.
 * Return: 0, or -errno with @err set (-ENOTDIR if @dir is a file,
 * -EEXIST if it already holds a run.csv, -EINVAL for bad arguments).
 */
int runlog_open(struct runlog *w, const struct cfg *c, const char *dir, struct ring *ring,
		const cpu_set_t *cpus, char *err, size_t errlen)
{
	int ret = outfile_mkdir_p(dir, err, errlen);

	if (ret) {
		memset(w, 0, sizeof(*w));
		w->dir_fd = -1;
		return ret;
	}
	return runlog_open_at(w, c, dir, dir, -1, ring, cpus, err, errlen);
}

int runlog_open_at(struct runlog *w, const struct cfg *c, const char *dir, const char *base,
		   int dir_fd, struct ring *ring, const cpu_set_t *cpus, char *err, size_t errlen)
{
	int ret;

	memset(w, 0, sizeof(*w));
	w->dir_fd = -1;
	ret = set_paths(w, c, dir, base, ring, err, errlen);
	if (ret)
		return ret;
	/* run.csv first, made exclusively: the directory is claimed before
	 * anything of a run that may be refused replaces what is there */
	ret = open_csv(w, c, err, errlen);
	if (ret)
		return ret;
	ret = configsync_begin(&w->config, w->base, c, err, errlen);
	if (ret)
		goto err_close_csv;
	configsync_start(&w->config, cpus);
	ret = start_writer(w, cpus, err, errlen);
	if (ret)
		goto err_config;
	w->dir_fd = dir_fd;
	return 0;

err_config:
	configsync_wait(&w->config); /* config.yaml stays, as it would have without the thread */
err_close_csv:
	close_csv(w);
	return ret;
}

/* ---------------------------------------------------------------------- */
/* Closing                                                                */
/* ---------------------------------------------------------------------- */

/*
 * runlog_close - stop and join the writer, drain what is left in the
 * ring, fsync and close run.csv, then read run.csv back (runcsv_load),
 * compute the step and observer metrics and write summary.json
 * atomically.  summary.json is written even after a write error, which is
 * then returned.  @st may be NULL: the loop figures then come from
 * run.csv.  Safe on a zeroed or already closed struct (returns 0).
 * Context: init (after the RT thread has stopped pushing).
 * Return: 0, or the first error as -errno with @err set: the writer's
 * I/O error, then reading run.csv back, then writing summary.json.
 */
int runlog_close(struct runlog *w, const struct run_stats *st, char *err, size_t errlen)
{
	struct runcsv csv;
	char msg[CFG_ERR_MAX], load_msg[CFG_ERR_MAX];
	int ret = 0, r, io, load, cfg;

	if (!w->csv) {
		free(w->buf);
		w->buf = NULL;
		return 0;
	}
	/* wake the writer for its last drain and wait for that, not for a timer */
	pthread_mutex_lock(&w->lock);
	atomic_store_explicit(&w->stop, true, memory_order_release);
	pthread_cond_signal(&w->wake);
	while (!w->drained)
		pthread_cond_wait(&w->drained_cv, &w->lock);
	pthread_mutex_unlock(&w->lock);

	/* read back from the page cache while the writer syncs run.csv */
	load = runcsv_load(w->csv_path, &csv, load_msg, sizeof(load_msg));

	pthread_join(w->thread, NULL);
	w->thread_started = false;
	sync_fini(w);
	cfg = configsync_wait(&w->config);
	if (fclose(w->csv))
		set_io_error(w, -errno);
	w->csv = NULL;
	free(w->buf);
	w->buf = NULL;

	io = atomic_load(&w->io_error);
	if (io) {
		ret = io;
		errmsg(err, errlen, "%s: %s (%" PRIu64 " rows written, %" PRIu64 " lost)",
		       w->csv_path, strerror(-io), (uint64_t)atomic_load(&w->rows),
		       (uint64_t)atomic_load(&w->rows_lost));
	}
	if (cfg && !ret) {
		ret = cfg;
		errmsg(err, errlen, "%s", w->config.msg);
	}
	if (load && !ret) {
		ret = load;
		errmsg(err, errlen, "%s", load_msg);
	}
	/* on failure csv is empty: the summary then has nulls for the metrics */
	r = summary_write(w, st, &csv, msg, sizeof(msg));
	if (r && !ret) {
		ret = r;
		errmsg(err, errlen, "%s", msg);
	}
	runcsv_free(&csv);
	if (w->dir_fd >= 0)
		close(w->dir_fd);
	w->dir_fd = -1;
	return ret;
}
