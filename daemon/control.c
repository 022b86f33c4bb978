/*
 * control.c - the control socket's thread: accept, read request lines,
 * answer, stream telemetry to subscribers, and finish experiments the
 * loop hands back.  Every socket is non-blocking and every client has a
 * bounded output buffer, so no client can stall this thread, and this
 * thread never makes the RT thread wait.
 */
#include <errno.h>
#include <malloc.h>
#include <fcntl.h>
#include <grp.h>
#include <inttypes.h>
#include <jansson.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "config/exitcode.h"
#include "daemon/control.h"
#include "config/jnum.h"
#include "hal/clock.h"
#include "model/shaping.h"
#include "daemon/thread.h"
#include "version.h"

#define PEER_GROUPS_MAX 64

struct ctl_client {
	int fd; /* -1: free slot */
	uid_t uid;
	gid_t gid, groups[PEER_GROUPS_MAX]; /* the peer's, from SO_PEERCRED / SO_PEERGROUPS */
	int n_groups;
	uint64_t serial; /* which client this slot holds: a start's reply goes to its asker only */
	bool waiting;    /* its start is being prepared: its next lines wait, replies stay in order */
	char *held;      /* what came after that start in the same read */
	size_t held_len;
	bool privileged;
	char *in;        /* grows as needed up to CTL_LINE_MAX; freed with the client */
	size_t in_len, in_cap;
	bool discarding; /* skipping the rest of an oversized line */
	char *out;       /* grows as needed up to CTL_OUT_MAX; freed with the client */
	size_t out_len, out_cap;
	bool subscribed;
	int decimation;
	uint64_t cursor, lost;
	bool closing; /* close once the output is flushed */
};

static const struct {
	const char *name;
	enum ctl_op op;
} ops[] = {
	{"status", CTL_STATUS}, {"start", CTL_START},	  {"stop", CTL_STOP},
	{"safe", CTL_SAFE},	{"reset", CTL_RESET},	  {"subscribe", CTL_SUBSCRIBE},
	{"shutdown", CTL_SHUTDOWN},
};

bool ctl_op_privileged(enum ctl_op op)
{
	return op != CTL_STATUS && op != CTL_SUBSCRIBE;
}

static bool key_allowed(enum ctl_op op, const char *key)
{
	if (!strcmp(key, "cmd"))
		return true;
	if (op == CTL_START)
		return !strcmp(key, "file") || !strcmp(key, "out") || !strcmp(key, "set");
	if (op == CTL_SUBSCRIBE)
		return !strcmp(key, "decimation");
	return false;
}

static int copy_str(json_t *v, const char *what, char *dst, size_t len, char *err, size_t errlen)
{
	if (!json_is_string(v)) {
		snprintf(err, errlen, "'%s' must be a string", what);
		return -EINVAL;
	}
	if (json_string_length(v) >= len || strlen(json_string_value(v)) != json_string_length(v)) {
		snprintf(err, errlen, "'%s' is too long or holds a NUL byte", what);
		return -EINVAL;
	}
	memcpy(dst, json_string_value(v), json_string_length(v) + 1);
	return 0;
}

int ctl_parse(const char *line, size_t len, struct ctl_req *req, char *err, size_t errlen)
{
	json_error_t je;
	json_t *o, *v;
	const char *key;
	int ret = -EINVAL;

	memset(req, 0, sizeof(*req));
	req->decimation = 1;
	size_t blank = 0;
	while (blank < len && (line[blank] == ' ' || line[blank] == '\t' || line[blank] == '\r'))
		blank++;
	if (blank == len) {
		snprintf(err, errlen, "an empty line: a request is a JSON object like "
				      "{\"cmd\": \"status\"}");
		return -EINVAL;
	}
	o = json_loadb(line, len, JSON_REJECT_DUPLICATES, &je);
	if (!o) {
		snprintf(err, errlen, "not JSON: %s at column %d", je.text, je.column);
		return -EINVAL;
	}
	if (!json_is_object(o)) {
		snprintf(err, errlen, "a request is a JSON object like {\"cmd\": \"status\"}");
		goto out;
	}
	v = json_object_get(o, "cmd");
	if (!json_is_string(v)) {
		snprintf(err, errlen, "missing \"cmd\": one of status, start, stop, safe, reset, "
				      "subscribe, shutdown");
		goto out;
	}
	size_t i;
	for (i = 0; i < sizeof(ops) / sizeof(ops[0]); i++)
		if (!strcmp(json_string_value(v), ops[i].name))
			break;
	if (i == sizeof(ops) / sizeof(ops[0])) {
		snprintf(err, errlen,
			 "unknown command '%.64s': one of status, start, stop, safe, reset, "
			 "subscribe, shutdown",
			 json_string_value(v));
		goto out;
	}
	req->op = ops[i].op;
	json_object_foreach(o, key, v)
	{
		if (!key_allowed(req->op, key)) {
			snprintf(err, errlen, "'%s' takes no key '%.64s'", ops[i].name, key);
			goto out;
		}
	}
	if (req->op == CTL_START) {
		v = json_object_get(o, "file");
		if (!v) {
			snprintf(err, errlen, "start needs \"file\": the experiment file's path");
			goto out;
		}
		if (copy_str(v, "file", req->file, sizeof(req->file), err, errlen))
			goto out;
		if (req->file[0] != '/') {
			snprintf(err, errlen, "\"file\" must be an absolute path (the daemon's "
					      "working directory is not yours)");
			goto out;
		}
		v = json_object_get(o, "out");
		if (v && copy_str(v, "out", req->out, sizeof(req->out), err, errlen))
			goto out;
		if (v && req->out[0] != '/') {
			snprintf(err, errlen, "\"out\" must be an absolute path (the daemon's "
					      "working directory is not yours); leave it out for "
					      "output.dir");
			goto out;
		}
		v = json_object_get(o, "set");
		if (v) {
			json_t *sv;
			const char *sk;
			if (!json_is_object(v)) {
				snprintf(err, errlen, "\"set\" is an object of KEY: \"VALUE\"");
				goto out;
			}
			json_object_foreach(v, sk, sv)
			{
				if (req->n_set == CTL_SET_MAX) {
					snprintf(err, errlen, "at most %d overrides", CTL_SET_MAX);
					goto out;
				}
				if (strlen(sk) >= sizeof(req->set_key[0])) {
					snprintf(err, errlen, "override key too long");
					goto out;
				}
				snprintf(req->set_key[req->n_set], sizeof(req->set_key[0]), "%s", sk);
				if (copy_str(sv, sk, req->set_val[req->n_set],
					     sizeof(req->set_val[0]), err, errlen))
					goto out;
				req->n_set++;
			}
		}
	}
	if (req->op == CTL_SUBSCRIBE) {
		v = json_object_get(o, "decimation");
		if (v) {
			if (!json_is_integer(v) || json_integer_value(v) < 1 ||
			    json_integer_value(v) > 100000) {
				snprintf(err, errlen, "\"decimation\" is an integer from 1 to 100000");
				goto out;
			}
			req->decimation = (int)json_integer_value(v);
		}
	}
	ret = 0;
out:
	json_decref(o);
	return ret;
}

/* ---- output ---- */

/*
 * Room for @need bytes in *@buf, doubling from 4 KiB up to @max: buffers
 * are sized by use, not by the worst case, so 64 idle client slots cost
 * nothing and an idle daemon stays small under mlockall.
 */
static bool reserve(char **buf, size_t *cap, size_t need, size_t max)
{
	size_t c = *cap ? *cap : 4096;
	char *p;

	if (need <= *cap)
		return true;
	if (need > max)
		return false;
	while (c < need)
		c *= 2;
	if (c > max)
		c = max;
	p = realloc(*buf, c);
	if (!p)
		return false;
	*buf = p;
	*cap = c;
	return true;
}

/* Queue @len bytes and a newline; false if they do not fit (nothing queued). */
static bool queue_line(struct ctl_client *cl, const char *buf, size_t len)
{
	if (!reserve(&cl->out, &cl->out_cap, cl->out_len + len + 1, CTL_OUT_MAX))
		return false;
	memcpy(cl->out + cl->out_len, buf, len);
	cl->out[cl->out_len + len] = '\n';
	cl->out_len += len + 1;
	return true;
}

/* A reply must arrive: a client that cannot take one is closed. */
static void reply(struct ctl_client *cl, json_t *o)
{
	char *s = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));

	json_decref(o);
	if (!s || !queue_line(cl, s, strlen(s))) {
		cl->closing = true; /* it has stopped reading its replies */
		cl->out_len = 0;
	}
	free(s);
}

static void reply_error(struct ctl_client *cl, const char *msg)
{
	reply(cl, json_pack("{s:b, s:s}", "ok", 0, "error", msg));
}

/* An error in the experiment file the client sent. */
static void reply_config_error(struct ctl_client *cl, const char *msg)
{
	reply(cl, json_pack("{s:b, s:s, s:b}", "ok", 0, "error", msg, "config_error", 1));
}

/* The run directory could not be made or written: the client exits 74. */
static void reply_output_error(struct ctl_client *cl, const char *msg)
{
	reply(cl, json_pack("{s:b, s:s, s:b}", "ok", 0, "error", msg, "output_error", 1));
}

static void flush_out(struct ctl_client *cl)
{
	while (cl->out_len) {
		ssize_t n = send(cl->fd, cl->out, cl->out_len, MSG_NOSIGNAL | MSG_DONTWAIT);
		if (n <= 0) {
			if (n < 0 && (errno == EAGAIN || errno == EINTR))
				return;
			cl->closing = true;
			cl->out_len = 0;
			return;
		}
		memmove(cl->out, cl->out + n, cl->out_len - (size_t)n);
		cl->out_len -= (size_t)n;
	}
}

static void drop_client(struct ctl_client *cl)
{
	close(cl->fd);
	cl->fd = -1;
	free(cl->in);
	free(cl->out);
	free(cl->held);
	cl->in = cl->out = cl->held = NULL;
	cl->in_len = cl->out_len = cl->in_cap = cl->out_cap = cl->held_len = 0;
	cl->subscribed = cl->discarding = cl->closing = cl->waiting = false;
}

/* ---- JSON of the loop's state ---- */

static json_t *pair(const double *v)
{
	return json_pack("[f, f]", v[0], v[1]);
}

/* [a, b] with null for what is not known (NaN: no estimator, no truth). */
static json_t *pair_or_null(double a, double b)
{
	return json_pack("[o, o]", jnum(a), jnum(b));
}

static json_t *record_json(const struct tick_record *r)
{
	double t = (double)r->t_ns * 1e-9;

	return json_pack("{s:I, s:I, s:f, s:s, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:I, s:I, "
			 "s:i, s:o, s:o, s:o, s:o, s:o, s:o}",
			 "tick", (json_int_t)r->tick, "loop_tick", (json_int_t)r->loop_tick, "t_s",
			 t, "state", loop_state_name((int)r->state), "cmd_V", pair(r->cmd_V),
			 "theta_rad", pair(r->theta_rad), "defl_m", pair(r->defl_m),
			 "model_theta_rad", pair(r->model_theta_rad), "model_defl_m",
			 pair(r->model_defl_m), "err_theta_rad", pair(r->err_theta_rad),
			 "err_defl_m", pair(r->err_defl_m), "setpoint_rad", pair(r->setpoint_rad),
			 "tip_rad", pair(r->tip_rad), "latency_ns", (json_int_t)r->latency_ns,
			 "compute_ns", (json_int_t)r->compute_ns, "faults", (int)r->faults,
			 "est_tip_rad", pair_or_null(r->est_tip_rad[0], r->est_tip_rad[1]),
			 "innov_theta_rad", pair_or_null(r->innov[0], r->innov[1]), "innov_defl_m",
			 pair_or_null(r->innov[2], r->innov[3]), "nis", jnum(r->nis),
			 "true_theta_rad", pair_or_null(r->true_theta_rad[0], r->true_theta_rad[1]),
			 "true_tip_rad", pair_or_null(r->true_tip_rad[0], r->true_tip_rad[1]));
}

/* Resident set size from /proc/self/statm (its second field, in pages); -1 if unknown. */
static int64_t rss_bytes(const struct ctl *c)
{
	char buf[128];
	unsigned long long size, resident;
	ssize_t n = c->statm_fd >= 0 ? pread(c->statm_fd, buf, sizeof(buf) - 1, 0) : -1;

	if (n <= 0)
		return -1;
	buf[n] = '\0';
	if (sscanf(buf, "%llu %llu", &size, &resident) != 2)
		return -1;
	return (int64_t)resident * sysconf(_SC_PAGESIZE);
}

static json_t *status_json(struct ctl *c)
{
	struct loop_status s;
	struct exp *p;
	json_t *o, *ended;
	int64_t rss;
	uint64_t runlog_dropped;
	int clients = 0, subscribers = 0;

	status_read(&c->loop->status, &s);
	/*
	 * Started but not yet taken by the RT thread (at its next tick): it
	 * runs from the client's point of view.  @p stays valid while read:
	 * only this thread frees an experiment (ctl_collect).
	 */
	p = atomic_load(&c->loop->pending);
	if (s.state == LOOP_IDLE && p) {
		s.state = LOOP_RUNNING;
		snprintf(s.exp_name, sizeof(s.exp_name), "%s", p->cfg.name);
		snprintf(s.exp_dir, sizeof(s.exp_dir), "%s", p->log.dir);
		s.exp_tick = 0;
		s.exp_ticks = p->n_ticks;
		memset(s.err_rms, 0, sizeof(s.err_rms));
		memset(s.err_max, 0, sizeof(s.err_max));
	}
	o = json_pack("{s:b, s:s, s:I, s:f, s:I, s:{s:I, s:I, s:I}, s:o}", "ok", 1, "state",
		      loop_state_name(s.state), "loop_tick", (json_int_t)s.loop_tick, "period_s",
		      (double)c->loop->period_ns * 1e-9, "overruns", (json_int_t)s.overruns,
		      "latency_ns", "p50", (json_int_t)s.latency_p50_ns, "p99",
		      (json_int_t)s.latency_p99_ns, "max", (json_int_t)s.latency_max_ns, "last",
		      record_json(&s.last));
	json_object_set_new(o, "version", json_string(FLEXRIG_VERSION));
	json_object_set_new(o, "backend", json_string(c->loop->hal.ops->name));
	/* the tick's work (read, profile, write, observer), as latency_ns is its wake-up */
	json_object_set_new(o, "compute_ns",
			    json_pack("{s:I, s:I, s:I}", "p50", (json_int_t)s.compute_p50_ns,
				      "p99", (json_int_t)s.compute_p99_ns, "max",
				      (json_int_t)s.compute_max_ns));
	/* sums over the loop's life, for rates and means (Prometheus summaries) */
	json_object_set_new(o, "histograms",
			    json_pack("{s:I, s:I, s:I}", "count", (json_int_t)s.hist_count,
				      "latency_sum_ns", (json_int_t)s.latency_sum_ns,
				      "compute_sum_ns", (json_int_t)s.compute_sum_ns));
	runlog_dropped = c->runlog_dropped;
	if (s.state == LOOP_RUNNING || s.state == LOOP_STOPPING) {
		json_object_set_new(o, "experiment",
				    json_pack("{s:s, s:s, s:I, s:I, s:[f,f], s:[f,f], s:[f,f], "
					      "s:[f,f], s:I}",
					      "name", s.exp_name, "dir", s.exp_dir, "tick",
					      (json_int_t)s.exp_tick, "ticks",
					      (json_int_t)s.exp_ticks, "rms_angle_error_rad",
					      s.err_rms[0], s.err_rms[1], "max_angle_error_rad",
					      s.err_max[0], s.err_max[1], "rms_deflection_error_m",
					      s.err_rms[2], s.err_rms[3], "max_deflection_error_m",
					      s.err_max[2], s.err_max[3], "dropped_records",
					      (json_int_t)s.exp_dropped));
		/* not yet collected (a collected one is already in runlog_dropped) */
		if (!c->experiments || strcmp(s.exp_dir, c->last_dir))
			runlog_dropped += s.exp_dropped;
	}
	if (s.state == LOOP_TRIPPED)
		json_object_set_new(o, "trip_reason", json_string(s.trip_reason));
	if (c->experiments)
		json_object_set_new(o, "last_experiment",
				    json_pack("{s:s, s:s, s:s}", "name", c->last_name, "dir",
					      c->last_dir, "end_reason", c->last_reason));
	json_object_set_new(o, "idle_overruns", json_integer((json_int_t)s.idle_overruns));
	json_object_set_new(o, "experiments", json_integer((json_int_t)c->experiments));
	json_object_set_new(o, "experiments_started", json_integer((json_int_t)c->started));
	ended = json_object();
	for (int k = EXP_DONE; k <= EXP_SHUTDOWN; k++)
		json_object_set_new(ended, exp_end_name(k), json_integer((json_int_t)c->ended[k]));
	json_object_set_new(o, "experiments_ended", ended);
	json_object_set_new(o, "records_dropped",
			    json_pack("{s:I, s:I}", "run_log", (json_int_t)runlog_dropped,
				      "subscribers", (json_int_t)c->records_dropped));
	for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
		clients += c->clients[i].fd >= 0;
		subscribers += c->clients[i].fd >= 0 && c->clients[i].subscribed;
	}
	json_object_set_new(o, "clients",
			    json_pack("{s:i, s:i}", "connected", clients, "subscribed", subscribers));
	rss = rss_bytes(c);
	json_object_set_new(o, "rss_bytes", rss >= 0 ? json_integer((json_int_t)rss) : json_null());
	json_object_set_new(o, "trips", json_integer((json_int_t)c->trips));
	if (c->trips)
		json_object_set_new(o, "last_trip_reason", json_string(c->last_trip));
	json_object_set_new(o, "bad_requests", json_integer((json_int_t)c->bad_requests));
	return o;
}

/* ---- requests ---- */

/* The peer's uid, gid and groups into @cl; false if they cannot be had. */
static bool peer_cred(struct ctl_client *cl, int fd)
{
	struct ucred cr;
	socklen_t len = sizeof(cr), glen = sizeof(cl->groups);

	cl->n_groups = 0;
	if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len))
		return false;
	cl->uid = cr.uid;
	cl->gid = cr.gid;
	/* more groups than fit: the test below sees only these, which errs
	 * on the side of refusing */
	if (!getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, cl->groups, &glen))
		cl->n_groups = (int)(glen / sizeof(gid_t));
	return true;
}

static bool peer_in_group(const struct ctl_client *cl, gid_t g)
{
	if (cl->gid == g)
		return true;
	for (int i = 0; i < cl->n_groups; i++)
		if (cl->groups[i] == g)
			return true;
	return false;
}

static bool peer_privileged(struct ctl *c, const struct ctl_client *cl)
{
	if (cl->uid == 0 || cl->uid == geteuid())
		return true;
	return c->group != (gid_t)-1 && peer_in_group(cl, c->group);
}

/* The mode bits @st grants the peer (owner, group or other): rwx as 4, 2, 1. */
static unsigned peer_bits(const struct ctl_client *cl, const struct stat *st)
{
	if (st->st_uid == cl->uid)
		return (st->st_mode >> 6) & 7;
	if (peer_in_group(cl, st->st_gid))
		return (st->st_mode >> 3) & 7;
	return st->st_mode & 7;
}

/*
 * Could the peer read @path itself?  The daemon reads a started file with
 * its own rights; it parses one only for a peer that could (root, or the
 * mode bits of the file and the search bits of every directory above it),
 * so that no reply ever quotes a byte its requester could not read.  ACLs
 * are not consulted: a file readable only through one is refused, never
 * leaked.  @path is absolute (ctl_parse).
 */
static bool peer_may_read(const struct ctl_client *cl, const char *path)
{
	char dir[CFG_PATH_MAX];
	struct stat st;

	if (cl->uid == 0)
		return true;
	snprintf(dir, sizeof(dir), "%s", path);
	for (char *p = dir + 1; (p = strchr(p, '/')); p++) {
		*p = '\0';
		if (stat(dir, &st) || !(peer_bits(cl, &st) & 1))
			return false;
		*p = '/';
	}
	return !stat("/", &st) && (peer_bits(cl, &st) & 1) && !stat(path, &st) &&
	       (peer_bits(cl, &st) & 4);
}

/* The experiment must be for the rig the daemon drives. */
static bool same_rig(const struct cfg *a, const struct cfg *b, char *err, size_t errlen)
{
	if (memcmp(&a->rig, &b->rig, sizeof(a->rig))) {
		snprintf(err, errlen, "its rig section differs from the running rig's (%s); "
				      "`flexrig check` both files and compare the rig: values",
			 b->source);
		return false;
	}
	if (memcmp(&a->backend, &b->backend, sizeof(a->backend))) {
		snprintf(err, errlen, "its backend section differs from the running rig's (%s)",
			 b->source);
		return false;
	}
	if (a->loop.period_ms != b->loop.period_ms) {
		snprintf(err, errlen, "it asks for a %.3g ms period; the daemon runs at %.3g ms",
			 a->loop.period_ms, b->loop.period_ms);
		return false;
	}
	return true;
}

static void reload(struct ctl *c);
static void feed(struct ctl *c, struct ctl_client *cl, const char *buf, size_t n);

/*
 * The work of a start that may take long: the file read and checked, the
 * observer, profiles (a CSV of a million rows), shaper and design, the run
 * directory and its writer.  On the preparer thread, so that the control
 * thread answers status, stop and safe meanwhile.  Reads c->rig, which no
 * reload replaces while a start is prepared.  Context: the preparer.
 */
static void prep_work(struct ctl *c)
{
	struct ctl_prep *p = &c->prep;
	const struct ctl_req *req = &p->req;
	struct cfg_override over[CTL_SET_MAX];
	char err[CFG_ERR_MAX + 64];
	int code;

	p->e = NULL;
	p->kind = 'c';
	p->dir[0] = '\0';
	for (int i = 0; i < req->n_set; i++) {
		over[i].key = req->set_key[i];
		over[i].value = req->set_val[i];
	}
	if (!peer_may_read(p->who, req->file)) {
		snprintf(p->msg, sizeof(p->msg),
			 "%s: uid %u could not read it: the daemon reads an experiment file only "
			 "for a client that could read it itself (make it readable to you)",
			 req->file, (unsigned)p->who->uid);
		return;
	}
	if (cfg_load_checked(req->file, over, req->n_set, exp_check, p->cfg, err, sizeof(err))) {
		snprintf(p->msg, sizeof(p->msg), "%s", err);
		malloc_trim(0); /* what the parse used goes back: the daemon's pages are locked */
		return;
	}
	for (int j = 0; j < CFG_JOINTS; j++) {
		const char *csv = p->cfg->profile[j].csv_path;

		if (p->cfg->profile[j].kind == CFG_PROFILE_CSV && !peer_may_read(p->who, csv)) {
			snprintf(p->msg, sizeof(p->msg),
				 "%s: profile.joints[%d].file: uid %u could not read %s, so the "
				 "daemon does not either",
				 req->file, j, (unsigned)p->who->uid, csv);
			return;
		}
	}
	if (!same_rig(p->cfg, c->rig, err, sizeof(err))) {
		snprintf(p->msg, sizeof(p->msg), "%s: %s", req->file, err);
		return;
	}
	p->cfg->loop.clock = CFG_CLOCK_REAL; /* a daemon drives a rig in real time */
	if (req->out[0]) {
		snprintf(p->dir, sizeof(p->dir), "%s", req->out);
	} else if ((code = exp_default_dir(c->rig->output.dir, p->cfg->name, p->dir,
					  sizeof(p->dir), err, sizeof(err)))) {
		p->kind = exit_for_output(code) == EXIT_IOERR ? 'o' : 'e';
		snprintf(p->msg, sizeof(p->msg), "%s", err);
		return;
	}
	p->e = exp_prepare(p->cfg, c->loop, p->dir, err, sizeof(err), &code);
	if (!p->e) {
		if (!req->out[0])
			rmdir(p->dir); /* made above for this run: leave none behind */
		p->kind = code == -EINVAL			     ? 'c'
			  : exit_for_output(code) == EXIT_IOERR ? 'o'
								: 'e'; /* memory, threads, fds */
		snprintf(p->msg, sizeof(p->msg), "%s", err);
	}
}

static void *prep_main(void *arg)
{
	struct ctl *c = arg;
	struct ctl_prep *p = &c->prep;

	pthread_mutex_lock(&p->lock);
	for (;;) {
		while (!p->quit && atomic_load(&p->state) != PREP_BUSY)
			pthread_cond_wait(&p->wake, &p->lock);
		if (p->quit)
			break;
		pthread_mutex_unlock(&p->lock);
		prep_work(c);
		atomic_store(&p->state, PREP_DONE);
		pthread_mutex_lock(&p->lock);
	}
	pthread_mutex_unlock(&p->lock);
	return NULL;
}

/* A start: checked here, then handed to the preparer thread (prep_work). */
static void start_request(struct ctl *c, struct ctl_client *cl, const struct ctl_req *req)
{
	struct ctl_prep *p = &c->prep;
	char msg[CFG_ERR_MAX + 128];
	int st;

	if (atomic_load(&p->state) != PREP_IDLE) {
		reply_error(cl, "another start is being prepared: try again in a moment");
		return;
	}
	ctl_collect(c); /* one that has just ended no longer holds the loop */
	if (c->hup && *c->hup)
		reload(c); /* a SIGHUP that waited for the last experiment comes first */
	st = atomic_load(&c->loop->state);
	if (st == LOOP_TRIPPED) {
		struct loop_status s;
		status_read(&c->loop->status, &s);
		snprintf(msg, sizeof(msg), "the rig is tripped (%s): `flexrig reset` first",
			 s.trip_reason);
		reply_error(cl, msg);
		return;
	}
	if (st != LOOP_IDLE || atomic_load(&c->loop->pending) || atomic_load(&c->loop->finished)) {
		reply_error(cl, "an experiment is running: `flexrig stop` it first");
		return;
	}
	p->req = *req;
	p->slot = (int)(cl - c->clients);
	p->serial = cl->serial;
	*p->who = *cl; /* only its credentials are read */
	p->cancel = 0;
	cl->waiting = true;
	pthread_mutex_lock(&p->lock);
	atomic_store(&p->state, PREP_BUSY);
	pthread_cond_signal(&p->wake);
	pthread_mutex_unlock(&p->lock);
}

/*
 * The prepared start: handed to the loop, or refused, and the asker told
 * (if still connected).  A stop or safe that came while it was prepared
 * ends it before it starts.  Context: the control thread.
 */
static void finish_start(struct ctl *c)
{
	struct ctl_prep *p = &c->prep;
	struct ctl_client *cl = &c->clients[p->slot];
	bool here = cl->fd >= 0 && cl->serial == p->serial;
	struct exp *e = p->e;
	struct run_stats rs;
	char err[CFG_ERR_MAX], reason[64];
	int code;

	if (!e) {
		if (here && p->kind == 'c')
			reply_config_error(cl, p->msg);
		else if (here && p->kind == 'o')
			reply_output_error(cl, p->msg);
		else if (here)
			reply_error(cl, p->msg);
		goto done;
	}
	code = p->cancel ? -ECANCELED : loop_submit(c->loop, e);
	if (code) {
		e->end = p->cancel ? p->cancel : EXP_SAFE;
		exp_finish(e, c->loop, &rs, reason, sizeof(reason), err, sizeof(err));
		if (code == -ECANCELED)
			fprintf(stderr, "flexrigd: experiment %s: %s before it started (%s)\n",
				p->cfg->name, exp_end_name(p->cancel), p->dir);
		if (here)
			reply_error(cl, code == -ECANCELED
						? "a stop or safe came while the experiment was prepared: "
						  "it did not start"
					: code == -EPERM ? "the rig is tripped: `flexrig reset` first"
							 : "an experiment is running: `flexrig stop` it first");
		goto done;
	}
	c->started++;
	fprintf(stderr, "flexrigd: experiment %s started by uid %u: %s into %s\n", p->cfg->name,
		(unsigned)p->who->uid, p->req.file, p->dir);
	/* hdf5: the client that waits for the run writes its run.h5 (flexrigd links no HDF5) */
	if (here)
		reply(cl, json_pack("{s:b, s:s, s:s, s:I, s:f, s:b}", "ok", 1, "experiment",
				    p->cfg->name, "dir", p->dir, "ticks", (json_int_t)e->n_ticks,
				    "duration_s", p->cfg->loop.duration_s, "hdf5",
				    p->cfg->output.hdf5 != 0));
done:
	p->e = NULL;
	p->cancel = 0;
	atomic_store(&p->state, PREP_IDLE);
	if (here) {
		char *held = cl->held;

		cl->waiting = false;
		cl->held = NULL;
		if (held)
			feed(c, cl, held, cl->held_len); /* may wait again, on a start of its own */
		free(held);
	}
}

static void handle_line(struct ctl *c, struct ctl_client *cl, const char *line, size_t len)
{
	struct ctl_req req;
	char err[256], msg[320];

	/* every line gets one reply: an empty one as a whitespace-only one does */
	if (ctl_parse(line, len, &req, err, sizeof(err))) {
		c->bad_requests++;
		reply_error(cl, err);
		return;
	}
	if (ctl_op_privileged(req.op) && !cl->privileged) {
		snprintf(msg, sizeof(msg),
			 "permission denied: '%s' moves the arm or changes the daemon; only root "
			 "and members of group '%s' may (you may: status, subscribe)",
			 ops[req.op].name, c->rig->daemon.group);
		reply_error(cl, msg);
		return;
	}
	switch (req.op) {
	case CTL_STATUS:
		reply(cl, status_json(c));
		break;
	case CTL_START:
		start_request(c, cl, &req);
		break;
	case CTL_STOP:
		if (atomic_load(&c->prep.state) != PREP_IDLE)
			c->prep.cancel = EXP_STOPPED;
		loop_command(c->loop, LOOP_CMD_STOP);
		reply(cl, json_pack("{s:b, s:f}", "ok", 1, "ramp_s", c->loop->stop_ramp_s));
		break;
	case CTL_SAFE:
		if (atomic_load(&c->prep.state) != PREP_IDLE)
			c->prep.cancel = EXP_SAFE;
		loop_command(c->loop, LOOP_CMD_SAFE);
		reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	case CTL_RESET:
		if (atomic_load(&c->loop->state) != LOOP_TRIPPED) {
			reply_error(cl, "the rig is not tripped: nothing to reset");
			break;
		}
		loop_command(c->loop, LOOP_CMD_RESET);
		reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	case CTL_SUBSCRIBE:
		cl->subscribed = true;
		cl->decimation = req.decimation;
		cl->cursor = telem_head(&c->loop->telem);
		cl->lost = 0;
		reply(cl, json_pack("{s:b, s:i, s:f}", "ok", 1, "decimation", req.decimation,
				    "period_s", (double)c->loop->period_ns * 1e-9));
		break;
	case CTL_SHUTDOWN:
		atomic_store(&c->shutdown_requested, true);
		loop_command(c->loop, LOOP_CMD_SHUTDOWN);
		reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	}
}

/*
 * Request bytes @buf[0..n) of @cl, line by line.  A start handed to the
 * preparer makes the client wait: the bytes after it are held, and fed
 * again once the start is answered, so a client's replies come in the
 * order of its requests.
 */
static void feed(struct ctl *c, struct ctl_client *cl, const char *buf, size_t n)
{
	for (size_t i = 0; i < n; i++) {
		char ch = buf[i];
		if (ch == '\n') {
			if (!cl->discarding)
				handle_line(c, cl, cl->in, cl->in_len);
			cl->in_len = 0;
			cl->discarding = false;
			if (cl->waiting && i + 1 < n) {
				cl->held = malloc(n - i - 1);
				if (!cl->held) {
					cl->closing = true; /* out of memory: this client goes */
					return;
				}
				memcpy(cl->held, buf + i + 1, n - i - 1);
				cl->held_len = n - i - 1;
			}
			if (cl->waiting)
				return;
			continue;
		}
		if (cl->discarding)
			continue;
		if (cl->in_len == CTL_LINE_MAX) {
			c->bad_requests++;
			reply_error(cl, "request line too long (the limit is 65536 bytes)");
			cl->discarding = true;
			cl->in_len = 0;
			continue;
		}
		if (!reserve(&cl->in, &cl->in_cap, cl->in_len + 1, CTL_LINE_MAX)) {
			cl->closing = true; /* out of memory: this client goes */
			cl->out_len = 0;
			return;
		}
		cl->in[cl->in_len++] = ch;
	}
}

static void read_client(struct ctl *c, struct ctl_client *cl)
{
	char buf[16384];
	ssize_t n;

	if (cl->waiting) {
		/* its lines wait for its start's reply; only a hang-up is taken now */
		if (recv(cl->fd, buf, 1, MSG_DONTWAIT | MSG_PEEK) == 0)
			cl->closing = true;
		return;
	}
	n = recv(cl->fd, buf, sizeof(buf), MSG_DONTWAIT);
	if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
		cl->closing = true;
		cl->out_len = 0;
		return;
	}
	if (n > 0)
		feed(c, cl, buf, (size_t)n);
}

/* Each new telemetry record, formatted once, to every subscriber it is due to. */
static void pump(struct ctl *c)
{
	struct tick_record r;
	uint64_t lost = 0;

	while (telem_read(&c->loop->telem, &c->pump_cursor, &r, &lost)) {
		char *line = NULL;
		size_t len = 0;
		for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
			struct ctl_client *cl = &c->clients[i];
			if (cl->fd < 0 || !cl->subscribed || cl->closing)
				continue;
			if (r.loop_tick < cl->cursor)
				continue;
			cl->cursor = r.loop_tick + 1;
			if (r.loop_tick % (uint64_t)cl->decimation)
				continue;
			if (!line) {
				json_t *o = record_json(&r);
				line = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));
				json_decref(o);
				if (!line)
					break;
				len = strlen(line);
				line[len] = '\0';
			}
			/* a slow reader loses records, never blocks anyone */
			if (!queue_line(cl, line, len)) {
				cl->lost++;
				c->records_dropped++;
			}
		}
		free(line);
	}
}

static void accept_clients(struct ctl *c)
{
	for (;;) {
		int fd = accept4(c->listen_fd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
		int i;

		if (fd < 0)
			return;
		for (i = 0; i < CTL_CLIENTS_MAX && c->clients[i].fd >= 0; i++)
			;
		if (i == CTL_CLIENTS_MAX) {
			static const char full[] =
				"{\"ok\":false,\"error\":\"too many clients (64): try again later\"}\n";
			(void)!send(fd, full, sizeof(full) - 1, MSG_NOSIGNAL | MSG_DONTWAIT);
			close(fd);
			continue;
		}
		struct ctl_client *cl = &c->clients[i];
		cl->fd = fd;
		cl->in_len = cl->out_len = 0;
		cl->subscribed = cl->discarding = cl->closing = false;
		cl->privileged = peer_cred(cl, fd) && peer_privileged(c, cl);
		cl->serial = ++c->next_serial;
	}
}

void ctl_collect(struct ctl *c)
{
	struct exp *e = loop_collect(c->loop);
	struct run_stats st;
	char err[CFG_ERR_MAX];

	if (!e)
		return;
	/* counted here, off the RT thread, as the experiment is handed back */
	if (e->end >= EXP_DONE && e->end <= EXP_SHUTDOWN)
		c->ended[e->end]++;
	snprintf(c->last_name, sizeof(c->last_name), "%s", e->cfg.name);
	snprintf(c->last_dir, sizeof(c->last_dir), "%s", e->log.dir);
	if (exp_finish(e, c->loop, &st, c->last_reason, sizeof(c->last_reason), err, sizeof(err)))
		snprintf(c->last_reason + strlen(c->last_reason),
			 sizeof(c->last_reason) - strlen(c->last_reason), "; run log: %s", err);
	c->runlog_dropped += st.dropped_records;
	c->experiments++;
	fprintf(stderr, "flexrigd: experiment %s: %s (%s)\n", c->last_name, c->last_reason,
		c->last_dir);
}

/* The journal hears of every trip and reset, with the reason. */
static void log_state(struct ctl *c)
{
	int st = atomic_load(&c->loop->state);

	if (st == c->logged_state)
		return;
	if (st == LOOP_TRIPPED) {
		struct loop_status s;
		status_read(&c->loop->status, &s);
		fprintf(stderr, "flexrigd: tripped: %s; outputs at 0 V until `flexrig reset`\n",
			s.trip_reason);
		c->trips++;
		snprintf(c->last_trip, sizeof(c->last_trip), "%s", s.trip_reason);
	} else if (c->logged_state == LOOP_TRIPPED && st == LOOP_IDLE) {
		fprintf(stderr, "flexrigd: reset: the rig is idle and may move again\n");
	}
	c->logged_state = st;
}

/*
 * SIGHUP: reload the rig's config when no experiment runs.  What a running
 * loop can take is swapped in at its next idle tick (the rig section,
 * safety limits, output directory); a change of backend or period needs
 * a restart and is refused with a message.  A SIGHUP during an experiment
 * is logged at once and applied when it ends, before any other start.
 */
static void reload(struct ctl *c)
{
	struct cfg *n = c->spare[c->spare_next];
	char err[CFG_ERR_MAX];
	int st = atomic_load(&c->loop->state);

	if ((st != LOOP_IDLE && st != LOOP_TRIPPED) || atomic_load(&c->loop->pending) ||
	    atomic_load(&c->loop->finished) || atomic_load(&c->loop->cfg_next) ||
	    atomic_load(&c->prep.state) != PREP_IDLE) {
		if (!c->hup_waiting)
			fprintf(stderr, "flexrigd: SIGHUP during an experiment: %s is reloaded "
					"when it ends\n",
				c->cfg_file);
		c->hup_waiting = true;
		return; /* keep *hup set: try again when no experiment runs */
	}
	*c->hup = 0;
	if (cfg_load(c->cfg_file, c->over, c->n_over, n, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: reload refused, keeping the running config: %s\n", err);
		c->hup_waiting = false;
		return;
	}
	n->loop.clock = CFG_CLOCK_REAL;
	if (memcmp(&n->backend, &c->rig->backend, sizeof(n->backend)) ||
	    n->loop.period_ms != c->rig->loop.period_ms || n->loop.cpu != c->rig->loop.cpu ||
	    strcmp(n->loop.other_cpus, c->rig->loop.other_cpus)) {
		fprintf(stderr,
			"flexrigd: reload refused: %s changes the backend or the period, or "
			"loop.cpu or loop.other_cpus, which needs a restart (systemctl restart "
			"flexrigd)\n",
			c->cfg_file);
		c->hup_waiting = false;
		return;
	}
	if (loop_reload(c->loop, n)) {
		*c->hup = 1; /* an experiment started meanwhile */
		return;
	}
	c->rig = n;
	c->spare_next ^= 1;
	fprintf(stderr, "flexrigd: reloaded %s (rig, safety limits, output directory)%s\n",
		c->cfg_file, c->hup_waiting ? ", after the experiment that ran at the SIGHUP" : "");
	c->hup_waiting = false;
}

/*
 * Overruns with no experiment running are no trip (the outputs are at
 * 0 V) but a sign of a loaded machine: logged, at most once a minute.
 */
static void log_idle_overruns(struct ctl *c)
{
	struct loop_status s;
	int64_t now = mono_ns();

	if (c->idle_log_ns && now - c->idle_log_ns < 60 * 1000000000LL)
		return;
	status_read(&c->loop->status, &s);
	if (s.idle_overruns == c->logged_idle_overruns)
		return;
	fprintf(stderr, "flexrigd: %" PRIu64 " ticks overran while idle (%" PRIu64 " in all; "
			"counted, no trip: nothing is driven)\n",
		s.idle_overruns - c->logged_idle_overruns, s.idle_overruns);
	c->logged_idle_overruns = s.idle_overruns;
	c->idle_log_ns = now;
}

static void *ctl_main(void *arg)
{
	struct ctl *c = arg;
	struct pollfd pfd[CTL_CLIENTS_MAX + 1];
	int map[CTL_CLIENTS_MAX + 1];

	while (!atomic_load(&c->quit)) {
		bool subscribers = false;
		int n = 0;

		pfd[n].fd = c->listen_fd;
		pfd[n].events = POLLIN;
		map[n++] = -1;
		for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
			struct ctl_client *cl = &c->clients[i];
			if (cl->fd < 0)
				continue;
			pfd[n].fd = cl->fd;
			pfd[n].events = (cl->closing || cl->waiting ? 0 : POLLIN) | (cl->out_len ? POLLOUT : 0);
			map[n++] = i;
			subscribers |= cl->subscribed;
		}
		/* 5 ms: telemetry reaches subscribers within a tick or so; with
		 * none, 25 ms is soon enough to collect an experiment that ended,
		 * and an idle daemon wakes 40 times a second, not 200 */
		if (poll(pfd, (nfds_t)n, subscribers ? 5 : 25) < 0 && errno != EINTR)
			break;
		for (int k = 0; k < n; k++) {
			if (map[k] < 0) {
				if (pfd[k].revents & POLLIN)
					accept_clients(c);
				continue;
			}
			struct ctl_client *cl = &c->clients[map[k]];
			if (pfd[k].revents & (POLLERR | POLLNVAL)) {
				drop_client(cl);
				continue;
			}
			if (pfd[k].revents & (POLLIN | POLLHUP))
				read_client(c, cl);
		}
		pump(c);
		log_state(c);
		log_idle_overruns(c);
		ctl_collect(c); /* an experiment that ended frees the loop for a waiting reload */
		if (c->hup && *c->hup)
			reload(c);
		for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
			struct ctl_client *cl = &c->clients[i];
			if (cl->fd < 0)
				continue;
			flush_out(cl);
			if (cl->closing && !cl->out_len)
				drop_client(cl);
		}
		if (atomic_load(&c->prep.state) == PREP_DONE)
			finish_start(c);
		ctl_collect(c);
	}
	return NULL;
}

int ctl_open(struct ctl *c, struct loop *l, const struct cfg *rig, const char *path,
	     const char *group_name, char *err, size_t errlen)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	struct group *gr;
	int fd, ret;

	memset(c, 0, sizeof(*c));
	c->loop = l;
	c->rig = rig;
	c->listen_fd = -1;
	c->statm_fd = -1;
	c->group = (gid_t)-1;
	if (strlen(path) >= sizeof(sa.sun_path)) {
		snprintf(err, errlen, "socket path too long (%zu bytes; the limit is %zu): %s",
			 strlen(path), sizeof(sa.sun_path) - 1, path);
		return -ENAMETOOLONG;
	}
	snprintf(c->path, sizeof(c->path), "%s", path);
	memcpy(sa.sun_path, path, strlen(path) + 1);
	c->clients = calloc(CTL_CLIENTS_MAX, sizeof(*c->clients));
	c->prep.cfg = malloc(sizeof(*c->prep.cfg));
	c->prep.who = malloc(sizeof(*c->prep.who));
	if (!c->clients || !c->prep.cfg || !c->prep.who)
		goto err_nomem;
	pthread_mutex_init(&c->prep.lock, NULL);
	pthread_cond_init(&c->prep.wake, NULL);
	for (int i = 0; i < CTL_CLIENTS_MAX; i++)
		c->clients[i].fd = -1; /* buffers come with a client (reserve) */
	/* a socket file that somebody answers on belongs to a live daemon */
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd >= 0 && connect(fd, (struct sockaddr *)&sa, sizeof(sa)) == 0) {
		close(fd);
		snprintf(err, errlen, "another flexrigd is already serving %s", path);
		ret = -EADDRINUSE;
		goto err_clients;
	}
	if (fd >= 0)
		close(fd);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0) {
		ret = -errno;
		snprintf(err, errlen, "socket: %s", strerror(errno));
		goto err_clients;
	}
	/* a stale socket is replaced; anything else of that name is not ours to remove */
	struct stat st;
	if (!lstat(path, &st) && !S_ISSOCK(st.st_mode)) {
		snprintf(err, errlen, "%s exists and is not a socket: not replacing it", path);
		ret = -EEXIST;
		goto err_close;
	}
	unlink(path);
	mode_t old = umask(0117); /* created 0660 */
	ret = bind(fd, (struct sockaddr *)&sa, sizeof(sa));
	umask(old);
	if (ret || listen(fd, 32)) {
		ret = -errno;
		snprintf(err, errlen, "cannot listen on %s: %s", path, strerror(errno));
		goto err_close;
	}
	gr = group_name && group_name[0] ? getgrnam(group_name) : NULL;
	if (gr) {
		c->group = gr->gr_gid;
		if (chown(path, (uid_t)-1, gr->gr_gid))
			fprintf(stderr, "flexrigd: warning: chgrp %s %s: %s\n", group_name, path,
				strerror(errno));
	}
	if (chmod(path, 0660))
		fprintf(stderr, "flexrigd: warning: chmod 0660 %s: %s\n", path, strerror(errno));
	c->listen_fd = fd;
	c->pump_cursor = telem_head(&l->telem);
	/* opened once: a status request reads it again, it opens nothing */
	c->statm_fd = open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
	return 0;

err_close:
	close(fd);
	goto err_clients;
err_nomem:
	snprintf(err, errlen, "out of memory");
	ret = -ENOMEM;
err_clients:
	for (int i = 0; c->clients && i < CTL_CLIENTS_MAX; i++) {
		free(c->clients[i].in);
		free(c->clients[i].out);
	}
	free(c->clients);
	c->clients = NULL;
	free(c->prep.cfg);
	free(c->prep.who);
	c->prep.cfg = NULL;
	c->prep.who = NULL;
	return ret;
}

int ctl_start(struct ctl *c)
{
	/* SCHED_OTHER and off loop.cpu: they are started after loop_rt_setup, on
	 * the RT thread, and must share neither its priority nor its CPU */
	int ret = thread_start(&c->prep.thread, "flexrig-prep", THREAD_STACK_LARGE,
			       loop_other_cpus(c->loop), prep_main, c);

	if (ret)
		return ret;
	c->prep.thread_started = true;
	ret = thread_start(&c->thread, "flexrig-ctl", THREAD_STACK_LARGE, loop_other_cpus(c->loop), ctl_main, c);
	if (ret)
		return ret;
	c->thread_started = true;
	return 0;
}

/* The preparer stopped (after the start it is on, if any); one prepared and never started is finished. */
static void prep_close(struct ctl *c)
{
	struct ctl_prep *p = &c->prep;

	if (p->thread_started) {
		pthread_mutex_lock(&p->lock);
		p->quit = true;
		pthread_cond_signal(&p->wake);
		pthread_mutex_unlock(&p->lock);
		pthread_join(p->thread, NULL);
		p->thread_started = false;
	}
	if (atomic_load(&p->state) == PREP_DONE && p->e) {
		struct run_stats rs;
		char reason[64], err[CFG_ERR_MAX];

		p->e->end = EXP_SHUTDOWN;
		exp_finish(p->e, c->loop, &rs, reason, sizeof(reason), err, sizeof(err));
		p->e = NULL;
	}
	atomic_store(&p->state, PREP_IDLE);
}

void ctl_close(struct ctl *c)
{
	atomic_store(&c->quit, true);
	if (c->thread_started)
		pthread_join(c->thread, NULL);
	c->thread_started = false;
	prep_close(c);
	if (c->clients) {
		for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
			if (c->clients[i].fd >= 0) {
				flush_out(&c->clients[i]);
				close(c->clients[i].fd);
			}
			free(c->clients[i].in);
			free(c->clients[i].out);
			free(c->clients[i].held);
		}
		free(c->clients);
		c->clients = NULL;
	}
	if (c->listen_fd >= 0) {
		close(c->listen_fd);
		unlink(c->path);
		c->listen_fd = -1;
	}
	if (c->statm_fd >= 0)
		close(c->statm_fd);
	c->statm_fd = -1;
	free(c->prep.cfg);
	free(c->prep.who);
	c->prep.cfg = NULL;
	c->prep.who = NULL;
}
