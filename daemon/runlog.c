/*
 * runlog.c - the run directory: config.yaml, run.csv and summary.json.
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

#include <jansson.h>

#include "config/errmsg.h"
#include "config/outfile.h"
#include "hal/clock.h"
#include "hal/runcsv.h"
#include "config/jnum.h"
#include "daemon/runlog.h"
#include "daemon/rowfmt.h"
#include "model/lqgdesign.h"
#include "model/shaping.h"
#include "daemon/thread.h"
#include "model/metrics.h"
#include "version.h"

#define RUNLOG_BUF_BYTES (256 * 1024) /* rows between two write(2)s */
#define RUNLOG_ROW_MAX	 1024	      /* one formatted row; the longest is ~460 bytes */
#define RUNLOG_POLL_NS	 1000000      /* sleep after a drain that found many rows */
#define RUNLOG_IDLE_NS	 20000000     /* sleep after one that found few or none */
#define RUNLOG_MANY_ROWS 64           /* more than a real clock makes in 20 ms */
#define NS_PER_MS	 1000000LL

const char *const runlog_columns[] = {
    "tick",
    "t_s",
    "cmd1_V",
    "cmd2_V",
    "enc1_counts",
    "enc2_counts",
    "bridge1_V",
    "bridge2_V",
    "theta1_rad",
    "theta2_rad",
    "defl1_m",
    "defl2_m",
    "model_theta1_rad",
    "model_theta2_rad",
    "model_defl1_m",
    "model_defl2_m",
    "err_theta1_rad",
    "err_theta2_rad",
    "err_defl1_m",
    "err_defl2_m",
    "latency_ns",
    "compute_ns",
    "faults",
    "state",
    "setpoint1_rad",
    "setpoint2_rad",
    "tip1_rad",
    "tip2_rad",
    "est_tip1_rad",
    "est_tip2_rad",
    "innov_theta1_rad",
    "innov_theta2_rad",
    "innov_defl1_m",
    "innov_defl2_m",
    "nis",
    "true_theta1_rad",
    "true_theta2_rad",
    "true_tip1_rad",
    "true_tip2_rad",
    NULL,
};
_Static_assert(sizeof(runlog_columns) / sizeof(runlog_columns[0]) == RUNLOG_NCOLS + 1,
	       "runlog_columns and RUNLOG_NCOLS disagree");
_Static_assert(CFG_JOINTS == 2, "run.csv has two columns per joint");

/* ---------------------------------------------------------------------- */
/* Rows                                                                   */
/* ---------------------------------------------------------------------- */

/*
 * The shortest of %.15g / %.16g / %.17g that reads back as exactly @v:
 * for the columns a replay feeds back into the loop (volts), so a replay
 * of run.csv sees bit-identical inputs.
 */
static void fmt_exact(char *s, size_t size, double v)
{
	for (int prec = 15; prec < 17; prec++) {
		snprintf(s, size, "%.*g", prec, v);
		if (strtod(s, NULL) == v)
			return;
	}
	snprintf(s, size, "%.17g", v);
}

/* t_ns as seconds with exactly nine decimals, without going through a double. */
static void fmt_seconds(char *s, size_t size, int64_t t_ns)
{
	uint64_t a = t_ns < 0 ? -(uint64_t)t_ns : (uint64_t)t_ns;

	snprintf(s, size, "%s%" PRIu64 ".%09" PRIu64, t_ns < 0 ? "-" : "", a / 1000000000u,
		 a % 1000000000u);
}

/* @v as "%.9g" (rowfmt_g9) at @p, then a comma.  Return: the end. */
static char *put_g9(char *p, double v)
{
	p += rowfmt_g9(p, v);
	*p++ = ',';
	return p;
}

static char *put_i64(char *p, int64_t v)
{
	p += rowfmt_i64(p, v);
	*p++ = ',';
	return p;
}

static char *put_str(char *p, const char *s)
{
	size_t n = strlen(s);

	memcpy(p, s, n);
	p[n] = ',';
	return p + n + 1;
}

/*
 * One row, with its newline, into @p: the columns of runlog_columns, as
 * "%" PRIu64 ",%s,%s,%s,%" PRId64 ",...,%.9g\n" would write them (the
 * numbers by rowfmt, printf's own output without its cost).  Return: its
 * length, or -1 if it did not fit.
 */
static int format_row(char *p, size_t room, const struct tick_record *r)
{
	char t[32], cmd[2][32], br[2][32], row[RUNLOG_ROW_MAX], *q = row;
	const double mid[] = {r->theta_rad[0],	   r->theta_rad[1],	  r->defl_m[0],
			      r->defl_m[1],	   r->model_theta_rad[0], r->model_theta_rad[1],
			      r->model_defl_m[0],  r->model_defl_m[1],	  r->err_theta_rad[0],
			      r->err_theta_rad[1], r->err_defl_m[0],	  r->err_defl_m[1]};
	const double tail[] = {r->setpoint_rad[0],
			       r->setpoint_rad[1],
			       r->tip_rad[0],
			       r->tip_rad[1],
			       r->est_tip_rad[0],
			       r->est_tip_rad[1],
			       r->innov[0],
			       r->innov[1],
			       r->innov[2],
			       r->innov[3],
			       r->nis,
			       r->true_theta_rad[0],
			       r->true_theta_rad[1],
			       r->true_tip_rad[0],
			       r->true_tip_rad[1]};
	size_t n;

	/* 39 numbers of at most 24 characters and their commas: within the row */
	_Static_assert(RUNLOG_NCOLS * 25 < RUNLOG_ROW_MAX, "a row may not fit RUNLOG_ROW_MAX");
	fmt_seconds(t, sizeof(t), r->t_ns);
	for (int j = 0; j < 2; j++) {
		fmt_exact(cmd[j], sizeof(cmd[j]), r->cmd_V[j]);
		fmt_exact(br[j], sizeof(br[j]), r->bridge_V[j]);
	}
	q += rowfmt_u64(q, r->tick);
	*q++ = ',';
	q = put_str(q, t);
	q = put_str(q, cmd[0]);
	q = put_str(q, cmd[1]);
	q = put_i64(q, r->enc_counts[0]);
	q = put_i64(q, r->enc_counts[1]);
	q = put_str(q, br[0]);
	q = put_str(q, br[1]);
	for (size_t i = 0; i < sizeof(mid) / sizeof(mid[0]); i++)
		q = put_g9(q, mid[i]);
	q = put_i64(q, r->latency_ns);
	q = put_i64(q, r->compute_ns);
	q = put_i64(q, r->faults);
	q = put_i64(q, r->state);
	for (size_t i = 0; i < sizeof(tail) / sizeof(tail[0]); i++)
		q = put_g9(q, tail[i]);
	q[-1] = '\n'; /* the last comma */
	n = (size_t)(q - row);
	if (n >= room)
		return -1;
	memcpy(p, row, n);
	p[n] = '\0';
	return (int)n;
}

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
	if (w->buf_cap - w->buf_len < RUNLOG_ROW_MAX)
		flush_rows(w);
	n = format_row(w->buf + w->buf_len, w->buf_cap - w->buf_len, rec);
	if (n < 0) {
		/* cannot happen with RUNLOG_ROW_MAX; never write a partial row */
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
	int quiet = 0; /* drains in a row that found few rows */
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

/*
 * config.yaml's first half (outfile_begin): formatted and written to its
 * temporary file, so that a full disk refuses the experiment before it
 * starts; config_sync_main (or config_sync) does the rest.
 */
static int config_begin(struct runlog *w, const struct cfg *c, char *err, size_t errlen)
{
	char path[CFG_PATH_MAX + 16], *text = NULL;
	size_t len = 0;
	FILE *f;
	int ret;

	snprintf(path, sizeof(path), "%s/config.yaml", w->dir);
	f = open_memstream(&text, &len);
	if (!f) {
		errmsg(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	cfg_print(c, f);
	ret = ferror(f);
	if (fclose(f) || ret) {
		free(text);
		errmsg(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	ret = outfile_begin(&w->cfg_out, path, text, len, err, errlen);
	free(text);
	return ret;
}

/* config.yaml's second half: fsync, rename into place, the directory's fsync. */
static void config_sync(struct runlog *w)
{
	w->cfg_error = outfile_commit(&w->cfg_out, w->cfg_msg, sizeof(w->cfg_msg));
}

static void *config_sync_main(void *arg)
{
	config_sync(arg);
	return NULL;
}

/* Wait for config.yaml to be in place.  Return: its error (0 or -errno, with cfg_msg). */
static int config_wait(struct runlog *w)
{
	if (w->cfg_thread_started) {
		pthread_join(w->cfg_thread, NULL);
		w->cfg_thread_started = false;
	}
	return w->cfg_error;
}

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
	for (int i = 0; runlog_columns[i]; i++)
		fprintf(f, "%s%s", i ? "," : "", runlog_columns[i]);
	fputc('\n', f);
	if (fflush(f) || ferror(f))
		return -(errno ? errno : EIO);
	w->file_bytes = (int64_t)ftello(f);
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
	int fd, ret;

	memset(w, 0, sizeof(*w));
	if (!c || !dir || !dir[0] || !ring || !ring->slots) {
		errmsg(err, errlen, "runlog: no config, directory or ring");
		return -EINVAL;
	}
	if (strlen(dir) >= sizeof(w->dir)) {
		errmsg(err, errlen, "%s: path too long", dir);
		return -ENAMETOOLONG;
	}
	snprintf(w->dir, sizeof(w->dir), "%s", dir);
	snprintf(w->csv_path, sizeof(w->csv_path), "%s/run.csv", dir);
	w->cfg = c;
	w->ring = ring;

	ret = outfile_mkdir_p(w->dir, err, errlen);
	if (ret)
		return ret;
	ret = config_begin(w, c, err, errlen);
	if (ret)
		return ret;
	/* its sync overlaps what follows, and the start of the experiment;
	 * without a thread it is done here */
	if (thread_start(&w->cfg_thread, "flexrig-sync", THREAD_STACK_SMALL, cpus, config_sync_main,
			 w) == 0)
		w->cfg_thread_started = true;
	else
		config_sync(w);

	w->buf_cap = RUNLOG_BUF_BYTES;
	w->buf = malloc(w->buf_cap);
	if (!w->buf) {
		errmsg(err, errlen, "runlog: out of memory");
		ret = -ENOMEM;
		goto err_free_buf;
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

	ret = sync_init(w);
	if (ret) {
		errmsg(err, errlen, "runlog: %s", strerror(-ret));
		goto err_close_csv;
	}
	/* no signals, and never the RT thread's policy or CPU (thread.h) */
	ret = thread_start(&w->thread, "flexrig-log", THREAD_STACK_SMALL, cpus, writer_main, w);
	if (ret) {
		errmsg(err, errlen, "runlog: writer thread: %s", strerror(-ret));
		goto err_sync_fini;
	}
	w->thread_started = true;
	return 0;

err_sync_fini:
	sync_fini(w);
err_close_csv:
	fclose(w->csv);
	w->csv = NULL;
err_unlink_csv:
	unlink(w->csv_path);
err_free_buf:
	free(w->buf);
	w->buf = NULL;
	config_wait(w); /* config.yaml stays, as it would have without the thread */
	return ret;
}

/* ---------------------------------------------------------------------- */
/* summary.json                                                           */
/* ---------------------------------------------------------------------- */

/* Builds a JSON tree; any failed allocation is remembered, not checked at each call. */
struct jb {
	bool oom;
};

static json_t *jint(int64_t v)
{
	return json_integer((json_int_t)v);
}

static void jset(struct jb *b, json_t *obj, const char *key, json_t *v)
{
	/* jansson drops @v if @obj is NULL */
	if (!v || json_object_set_new(obj, key, v))
		b->oom = true;
}

static void jpush(struct jb *b, json_t *arr, json_t *v)
{
	if (!v || json_array_append_new(arr, v))
		b->oom = true;
}

/* Column @name as a new array; NULL if it is absent or empty (or no memory). */
static double *column(const struct runcsv *csv, const char *name)
{
	int c = runcsv_col(csv, name);
	double *y;

	if (c < 0 || csv->rows == 0)
		return NULL;
	y = malloc(csv->rows * sizeof(*y));
	if (!y)
		return NULL;
	for (size_t i = 0; i < csv->rows; i++)
		y[i] = runcsv_get(csv, i, c);
	return y;
}

/* {"steady_state_rad", "settling_time_s", "overshoot_pct", "max_deflection_mm", "settled"} */
static json_t *link_json(struct jb *b, const struct runcsv *csv, const double *t,
			 const char *theta_col, const char *defl_col)
{
	json_t *o = json_object();
	double *y = column(csv, theta_col), *d = column(csv, defl_col);
	struct step_metrics m;

	if (t && y && metrics_step(t, y, csv->rows, &m) == 0) {
		jset(b, o, "steady_state_rad", jnum(m.steady_state));
		jset(b, o, "settling_time_s", jnum(m.settling_time_s));
		jset(b, o, "overshoot_pct", jnum(m.overshoot_pct));
		jset(b, o, "settled", json_boolean(m.settled));
	} else {
		jset(b, o, "steady_state_rad", json_null());
		jset(b, o, "settling_time_s", json_null());
		jset(b, o, "overshoot_pct", json_null());
		jset(b, o, "settled", json_null());
	}
	jset(b, o, "max_deflection_mm",
	     d ? jnum(1e3 * metrics_max_abs(d, csv->rows)) : json_null());
	free(y);
	free(d);
	return o;
}

/* {"links": [link 1, link 2]} for the rig (prefix "") or the model ("model_"). */
static json_t *side_json(struct jb *b, const struct runcsv *csv, const double *t,
			 const char *prefix)
{
	json_t *o = json_object(), *links = json_array();

	for (int j = 1; j <= 2; j++) {
		char th[64], de[64];

		snprintf(th, sizeof(th), "%stheta%d_rad", prefix, j);
		snprintf(de, sizeof(de), "%sdefl%d_m", prefix, j);
		jpush(b, links, link_json(b, csv, t, th, de));
	}
	jset(b, o, "links", links);
	return o;
}

/* rms / max of the observer's errors, [joint 1, joint 2]; deflections in mm. */
static json_t *observer_json(struct jb *b, const struct runcsv *csv)
{
	json_t *o = json_object();
	json_t *rms_a = json_array(), *max_a = json_array();
	json_t *rms_d = json_array(), *max_d = json_array();

	for (int j = 1; j <= 2; j++) {
		char name[64];
		double *ea, *ed;

		snprintf(name, sizeof(name), "err_theta%d_rad", j);
		ea = column(csv, name);
		snprintf(name, sizeof(name), "err_defl%d_m", j);
		ed = column(csv, name);
		jpush(b, rms_a, ea ? jnum(metrics_rms(ea, csv->rows)) : json_null());
		jpush(b, max_a, ea ? jnum(metrics_max_abs(ea, csv->rows)) : json_null());
		jpush(b, rms_d, ed ? jnum(1e3 * metrics_rms(ed, csv->rows)) : json_null());
		jpush(b, max_d, ed ? jnum(1e3 * metrics_max_abs(ed, csv->rows)) : json_null());
		free(ea);
		free(ed);
	}
	jset(b, o, "rms_angle_error_rad", rms_a);
	jset(b, o, "max_angle_error_rad", max_a);
	jset(b, o, "rms_deflection_error_mm", rms_d);
	jset(b, o, "max_deflection_error_mm", max_d);
	return o;
}

static json_t *pair_json(struct jb *b, double x, double y)
{
	json_t *a = json_array();

	jpush(b, a, jnum(x));
	jpush(b, a, jnum(y));
	return a;
}

/*
 * The Kalman filter's innovation statistics, and on a rig that knows its
 * truth (the sim) the tip-angle error of the estimate beside those of
 * the open-loop observer (metrics_estimation).  null without either.
 */
static json_t *estimator_json(struct jb *b, const struct runcsv *csv)
{
	double *cols[METRICS_EST_COLS];
	struct metrics_estimation m;
	json_t *o;

	for (int i = 0; i < METRICS_EST_COLS; i++)
		cols[i] = column(csv, metrics_estimation_columns[i]);
	metrics_estimation((const double *const *)cols, csv->rows, &m);
	for (int i = 0; i < METRICS_EST_COLS; i++)
		free(cols[i]);
	if (!m.have_estimate && !m.have_truth)
		return json_null();
	o = json_object();
	if (m.have_estimate) {
		jset(b, o, "innovation_rms_theta_rad", pair_json(b, m.innov_rms[0], m.innov_rms[1]));
		jset(b, o, "innovation_rms_defl_m", pair_json(b, m.innov_rms[2], m.innov_rms[3]));
		jset(b, o, "nis_mean", jnum(m.nis_mean));
		jset(b, o, "nis_expected", json_integer(4));
	}
	if (m.have_truth) {
		jset(b, o, "tip_error_rms_rad",
		     m.have_estimate ? pair_json(b, m.tip_rms_rad[0], m.tip_rms_rad[1])
				     : json_null());
		jset(b, o, "observer_tip_error_rms_rad",
		     pair_json(b, m.obs_tip_rms_rad[0], m.obs_tip_rms_rad[1]));
		jset(b, o, "observer_model_tip_error_rms_rad",
		     pair_json(b, m.own_tip_rms_rad[0], m.own_tip_rms_rad[1]));
	}
	return o;
}

static json_t *pct_json(struct jb *b, int64_t p50, int64_t p99, int64_t p999, int64_t max)
{
	json_t *o = json_object();

	jset(b, o, "p50", jint(p50));
	jset(b, o, "p99", jint(p99));
	jset(b, o, "p999", jint(p999)); /* p99.9 */
	jset(b, o, "max", jint(max));
	return o;
}

/* p50/p99/p99.9/max of a run.csv column, for a summary without run_stats. */
static json_t *pct_from_csv(struct jb *b, const struct runcsv *csv, const char *name)
{
	double *y = column(csv, name);
	json_t *o;

	if (!y)
		return pct_json(b, 0, 0, 0, 0);
	o = pct_json(b, llround(metrics_percentile(y, csv->rows, 50)),
		     llround(metrics_percentile(y, csv->rows, 99)),
		     llround(metrics_percentile(y, csv->rows, 99.9)),
		     llround(metrics_percentile(y, csv->rows, 100)));
	free(y);
	return o;
}

/* The designed shaper (it was designed the same way at start, so it succeeds). */
static json_t *shaper_json(const struct cfg *c)
{
	struct shaping sh;
	char err[CFG_ERR_MAX];

	if (shaping_design(&sh, c, NULL, err, sizeof(err)))
		return json_pack("{s:s, s:s}", "type", cfg_shaper_type_name(c->shaper.type),
				 "error", err);
	return shaping_json(&sh);
}

/* The LQR's margins (designed the same way at start, so it succeeds), or null. */
static json_t *margins_json(const struct cfg *c)
{
	struct lqg_margins mg;
	char err[CFG_ERR_MAX];

	if (lqg_design_margins(c, &mg, err, sizeof(err)))
		return json_pack("{s:s}", "error", err);
	return lqg_margins_json(&mg);
}

static json_t *summary_json(struct jb *b, const struct runlog *w, const struct run_stats *st,
			    const struct runcsv *csv)
{
	const struct cfg *c = w->cfg;
	json_t *root = json_object(), *loop = json_object();
	double *t = column(csv, "t_s");
	char hash[32];
	int io = atomic_load(&w->io_error);

	snprintf(hash, sizeof(hash), "%016" PRIx64, cfg_hash(c));
	jset(b, root, "name", json_string(c->name));
	jset(b, root, "version", json_string(FLEXRIG_VERSION));
	jset(b, root, "config_hash", json_string(hash));
	jset(b, root, "start_time", json_string(csv->start_time));
	jset(b, root, "ticks", jint(st ? (int64_t)st->ticks : (int64_t)csv->rows));
	jset(b, root, "overruns", st ? jint((int64_t)st->overruns) : json_null());
	jset(b, root, "dropped_records",
	     jint((int64_t)(st ? st->dropped_records : atomic_load(&w->ring->dropped))));
	jset(b, root, "rows_written", jint((int64_t)atomic_load(&w->rows)));
	jset(b, root, "rows_lost", jint((int64_t)atomic_load(&w->rows_lost)));
	jset(b, root, "io_error", io ? json_string(strerror(-io)) : json_null());
	jset(b, root, "end_reason", json_string(st && st->end_reason ? st->end_reason : "unknown"));
	jset(b, root, "wall_s", st ? jnum(st->wall_s) : json_null());
	jset(b, root, "clock",
	     json_string(st && st->clock		   ? st->clock
			 : c->loop.clock == CFG_CLOCK_REAL ? "real"
							   : "virtual"));
	jset(b, root, "rig", side_json(b, csv, t, ""));
	jset(b, root, "model", side_json(b, csv, t, "model_"));
	jset(b, root, "observer", observer_json(b, csv));
	jset(b, root, "estimator", estimator_json(b, csv));
	jset(b, root, "shaper", shaper_json(c));
	jset(b, root, "margins", margins_json(c));

	jset(b, loop, "period_ns",
	     jint(st ? st->period_ns : (int64_t)llround(c->loop.period_ms * 1e6)));
	if (st) {
		jset(b, loop, "latency_ns",
		     pct_json(b, st->latency_p50_ns, st->latency_p99_ns, st->latency_p999_ns,
			      st->latency_max_ns));
		jset(b, loop, "compute_ns",
		     pct_json(b, st->compute_p50_ns, st->compute_p99_ns, st->compute_p999_ns,
			      st->compute_max_ns));
	} else {
		jset(b, loop, "latency_ns", pct_from_csv(b, csv, "latency_ns"));
		jset(b, loop, "compute_ns", pct_from_csv(b, csv, "compute_ns"));
	}
	jset(b, root, "loop", loop);
	free(t);
	return root;
}

/* json_dump_callback's sink: our own buffer, so that a failed append is known */
struct dumpbuf {
	char *p;
	size_t len, cap;
	bool oom;
};

static int dump_cb(const char *buf, size_t size, void *data)
{
	struct dumpbuf *d = data;

	if (d->oom)
		return -1;
	if (d->len + size + 2 > d->cap) {
		size_t c = d->cap ? d->cap : 8192;
		char *q;

		while (c < d->len + size + 2)
			c *= 2;
		q = realloc(d->p, c);
		if (!q) {
			d->oom = true;
			return -1;
		}
		d->p = q;
		d->cap = c;
	}
	memcpy(d->p + d->len, buf, size);
	d->len += size;
	return 0;
}

static int write_summary(const struct runlog *w, const struct run_stats *st,
			 const struct runcsv *csv, char *err, size_t errlen)
{
	struct jb b = {.oom = false};
	json_t *root = summary_json(&b, w, st, csv);
	struct dumpbuf d = {0};
	char path[CFG_PATH_MAX + 16];
	int ret;

	/*
	 * Not json_dumps: jansson ignores a failed append of an object key,
	 * so under memory pressure json_dumps can return invalid JSON (a key
	 * missing its name, found by tests/fault/fault-init.sh).  Our sink
	 * remembers any failure.
	 */
	if (!b.oom &&
	    json_dump_callback(root, dump_cb, &d, JSON_INDENT(2) | JSON_REAL_PRECISION(12)))
		d.oom = true;
	json_decref(root);
	if (b.oom || d.oom || !d.p) {
		free(d.p);
		errmsg(err, errlen, "%s/summary.json: out of memory", w->dir);
		return -ENOMEM;
	}
	/* a trailing newline for cat and diff (dump_cb kept room for it) */
	d.p[d.len] = '\n';
	d.p[d.len + 1] = '\0';
	snprintf(path, sizeof(path), "%s/summary.json", w->dir);
	ret = outfile_write(path, d.p, d.len + 1, err, errlen);
	free(d.p);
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
	cfg = config_wait(w);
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
		errmsg(err, errlen, "%s", w->cfg_msg);
	}
	if (load && !ret) {
		ret = load;
		errmsg(err, errlen, "%s", load_msg);
	}
	/* on failure csv is empty: the summary then has nulls for the metrics */
	r = write_summary(w, st, &csv, msg, sizeof(msg));
	if (r && !ret) {
		ret = r;
		errmsg(err, errlen, "%s", msg);
	}
	runcsv_free(&csv);
	return ret;
}
