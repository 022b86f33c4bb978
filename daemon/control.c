/*
 * control.c - the control socket's thread: accept, read request lines,
 * answer, stream telemetry to subscribers, and finish experiments the
 * loop hands back.  Every socket is non-blocking and every client has a
 * bounded output buffer, so no client can stall this thread, and this
 * thread never makes the RT thread wait.
 */
#include <errno.h>
#include <fcntl.h>
#include <grp.h>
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

#include "daemon/control.h"
#include "daemon/shaping.h"
#include "daemon/thread.h"

struct ctl_client {
	int fd; /* -1: free slot */
	uid_t uid;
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
	cl->in = cl->out = NULL;
	cl->in_len = cl->out_len = cl->in_cap = cl->out_cap = 0;
	cl->subscribed = cl->discarding = cl->closing = false;
}

/* ---- JSON of the loop's state ---- */

static json_t *pair(const double *v)
{
	return json_pack("[f, f]", v[0], v[1]);
}

static json_t *record_json(const struct tick_record *r)
{
	double t = (double)r->t_ns * 1e-9;

	return json_pack("{s:I, s:I, s:f, s:s, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:I, s:I, "
			 "s:i}",
			 "tick", (json_int_t)r->tick, "loop_tick", (json_int_t)r->loop_tick, "t_s",
			 t, "state", loop_state_name((int)r->state), "cmd_V", pair(r->cmd_V),
			 "theta_rad", pair(r->theta_rad), "defl_m", pair(r->defl_m),
			 "model_theta_rad", pair(r->model_theta_rad), "model_defl_m",
			 pair(r->model_defl_m), "err_theta_rad", pair(r->err_theta_rad),
			 "err_defl_m", pair(r->err_defl_m), "setpoint_rad", pair(r->setpoint_rad),
			 "tip_rad", pair(r->tip_rad), "latency_ns", (json_int_t)r->latency_ns,
			 "compute_ns", (json_int_t)r->compute_ns, "faults", (int)r->faults);
}

static json_t *status_json(struct ctl *c)
{
	struct loop_status s;
	json_t *o;

	status_read(&c->loop->status, &s);
	o = json_pack("{s:b, s:s, s:I, s:f, s:I, s:{s:I, s:I, s:I}, s:o}", "ok", 1, "state",
		      loop_state_name(s.state), "loop_tick", (json_int_t)s.loop_tick, "period_s",
		      (double)c->loop->period_ns * 1e-9, "overruns", (json_int_t)s.overruns,
		      "latency_ns", "p50", (json_int_t)s.latency_p50_ns, "p99",
		      (json_int_t)s.latency_p99_ns, "max", (json_int_t)s.latency_max_ns, "last",
		      record_json(&s.last));
	json_object_set_new(o, "backend", json_string(c->loop->hal.ops->name));
	if (s.state == LOOP_RUNNING || s.state == LOOP_STOPPING) {
		json_object_set_new(o, "experiment",
				    json_pack("{s:s, s:s, s:I, s:I, s:[f,f], s:[f,f], s:[f,f], "
					      "s:[f,f]}",
					      "name", s.exp_name, "dir", s.exp_dir, "tick",
					      (json_int_t)s.exp_tick, "ticks",
					      (json_int_t)s.exp_ticks, "rms_angle_error_rad",
					      s.err_rms[0], s.err_rms[1], "max_angle_error_rad",
					      s.err_max[0], s.err_max[1], "rms_deflection_error_m",
					      s.err_rms[2], s.err_rms[3], "max_deflection_error_m",
					      s.err_max[2], s.err_max[3]));
	}
	if (s.state == LOOP_TRIPPED)
		json_object_set_new(o, "trip_reason", json_string(s.trip_reason));
	if (c->experiments)
		json_object_set_new(o, "last_experiment",
				    json_pack("{s:s, s:s, s:s}", "name", c->last_name, "dir",
					      c->last_dir, "end_reason", c->last_reason));
	json_object_set_new(o, "experiments", json_integer((json_int_t)c->experiments));
	json_object_set_new(o, "bad_requests", json_integer((json_int_t)c->bad_requests));
	return o;
}

/* ---- requests ---- */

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

static void do_start(struct ctl *c, struct ctl_client *cl, const struct ctl_req *req)
{
	static struct cfg ecfg; /* this thread only */
	struct cfg_override over[CTL_SET_MAX];
	char err[CFG_ERR_MAX + 64], msg[CFG_ERR_MAX + 128], dir[CFG_PATH_MAX];
	struct exp *e;
	int code, st;

	ctl_collect(c); /* one that has just ended no longer holds the loop */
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
	for (int i = 0; i < req->n_set; i++) {
		over[i].key = req->set_key[i];
		over[i].value = req->set_val[i];
	}
	if (cfg_load_checked(req->file, over, req->n_set, shaping_check, &ecfg, err, sizeof(err))) {
		reply_config_error(cl, err);
		return;
	}
	if (!same_rig(&ecfg, c->rig, err, sizeof(err))) {
		snprintf(msg, sizeof(msg), "%s: %s", req->file, err);
		reply_config_error(cl, msg);
		return;
	}
	ecfg.loop.clock = CFG_CLOCK_REAL; /* a daemon drives a rig in real time */
	if (req->out[0]) {
		snprintf(dir, sizeof(dir), "%s", req->out);
	} else if (exp_default_dir(c->rig->output.dir, ecfg.name, dir, sizeof(dir))) {
		reply_error(cl, "no free run directory name (too long, or 999 this second)");
		return;
	}
	e = exp_prepare(&ecfg, c->loop, dir, err, sizeof(err), &code);
	if (!e) {
		if (code == -EINVAL)
			reply_config_error(cl, err);
		else
			reply_error(cl, err);
		return;
	}
	code = loop_submit(c->loop, e);
	if (code) {
		struct run_stats rs;
		char reason[64];
		e->end = EXP_SAFE;
		exp_finish(e, c->loop, &rs, reason, sizeof(reason), err, sizeof(err));
		reply_error(cl, code == -EPERM ? "the rig is tripped: `flexrig reset` first"
					       : "an experiment is running: `flexrig stop` it first");
		return;
	}
	fprintf(stderr, "flexrigd: experiment %s started by uid %u: %s into %s\n", ecfg.name,
		(unsigned)cl->uid, req->file, dir);
	reply(cl, json_pack("{s:b, s:s, s:s, s:I, s:f}", "ok", 1, "experiment", ecfg.name, "dir",
			    dir, "ticks", (json_int_t)e->n_ticks, "duration_s",
			    ecfg.loop.duration_s));
}

static void handle_line(struct ctl *c, struct ctl_client *cl, const char *line, size_t len)
{
	struct ctl_req req;
	char err[256], msg[320];

	if (len == 0)
		return;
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
		do_start(c, cl, &req);
		break;
	case CTL_STOP:
		loop_command(c->loop, LOOP_CMD_STOP);
		reply(cl, json_pack("{s:b, s:f}", "ok", 1, "ramp_s", c->loop->stop_ramp_s));
		break;
	case CTL_SAFE:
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

static void read_client(struct ctl *c, struct ctl_client *cl)
{
	char buf[16384];
	ssize_t n = recv(cl->fd, buf, sizeof(buf), MSG_DONTWAIT);

	if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
		cl->closing = true;
		cl->out_len = 0;
		return;
	}
	for (ssize_t i = 0; i < n; i++) {
		char ch = buf[i];
		if (ch == '\n') {
			if (!cl->discarding)
				handle_line(c, cl, cl->in, cl->in_len);
			cl->in_len = 0;
			cl->discarding = false;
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

static bool peer_privileged(struct ctl *c, int fd, uid_t *uid_out)
{
	struct ucred cr;
	socklen_t len = sizeof(cr);
	gid_t groups[256];
	socklen_t glen = sizeof(groups);

	if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len))
		return false;
	*uid_out = cr.uid;
	if (cr.uid == 0 || cr.uid == geteuid())
		return true;
	if (c->group == (gid_t)-1)
		return false;
	if (cr.gid == c->group)
		return true;
	if (!getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &glen))
		for (size_t i = 0; i < glen / sizeof(gid_t); i++)
			if (groups[i] == c->group)
				return true;
	return false;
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
		cl->privileged = peer_privileged(c, fd, &cl->uid);
	}
}

void ctl_collect(struct ctl *c)
{
	struct exp *e = loop_collect(c->loop);
	struct run_stats st;
	char err[CFG_ERR_MAX];

	if (!e)
		return;
	snprintf(c->last_name, sizeof(c->last_name), "%s", e->cfg.name);
	snprintf(c->last_dir, sizeof(c->last_dir), "%s", e->log.dir);
	if (exp_finish(e, c->loop, &st, c->last_reason, sizeof(c->last_reason), err, sizeof(err)))
		snprintf(c->last_reason + strlen(c->last_reason),
			 sizeof(c->last_reason) - strlen(c->last_reason), "; run log: %s", err);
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
	} else if (c->logged_state == LOOP_TRIPPED && st == LOOP_IDLE) {
		fprintf(stderr, "flexrigd: reset: the rig is idle and may move again\n");
	}
	c->logged_state = st;
}

/*
 * SIGHUP: reload the rig's config when no experiment runs.  What a running
 * loop can take is swapped in at its next idle tick (the rig section,
 * safety limits, output directory); a change of backend or period needs
 * a restart and is refused with a message.
 */
static void reload(struct ctl *c)
{
	struct cfg *n = c->spare[c->spare_next];
	char err[CFG_ERR_MAX];
	int st = atomic_load(&c->loop->state);

	if ((st != LOOP_IDLE && st != LOOP_TRIPPED) || atomic_load(&c->loop->pending) ||
	    atomic_load(&c->loop->cfg_next))
		return; /* keep *hup set: try again when no experiment runs */
	*c->hup = 0;
	if (cfg_load(c->cfg_file, c->over, c->n_over, n, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: reload refused, keeping the running config: %s\n", err);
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
		return;
	}
	if (loop_reload(c->loop, n)) {
		*c->hup = 1; /* an experiment started meanwhile */
		return;
	}
	c->rig = n;
	c->spare_next ^= 1;
	fprintf(stderr, "flexrigd: reloaded %s (rig, safety limits, output directory)\n",
		c->cfg_file);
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
			pfd[n].events = (cl->closing ? 0 : POLLIN) | (cl->out_len ? POLLOUT : 0);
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
	c->group = (gid_t)-1;
	if (strlen(path) >= sizeof(sa.sun_path)) {
		snprintf(err, errlen, "socket path too long (%zu bytes; the limit is %zu): %s",
			 strlen(path), sizeof(sa.sun_path) - 1, path);
		return -ENAMETOOLONG;
	}
	snprintf(c->path, sizeof(c->path), "%s", path);
	memcpy(sa.sun_path, path, strlen(path) + 1);
	c->clients = calloc(CTL_CLIENTS_MAX, sizeof(*c->clients));
	if (!c->clients)
		goto err_nomem;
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
	unlink(path); /* stale */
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
	return ret;
}

int ctl_start(struct ctl *c)
{
	/* SCHED_OTHER and off loop.cpu: it is started after loop_rt_setup, on the
	 * RT thread, and must share neither its priority nor its CPU */
	int ret = thread_start(&c->thread, "flexrig-ctl", THREAD_STACK_LARGE,
			       loop_other_cpus(c->loop), ctl_main, c);

	if (ret)
		return ret;
	c->thread_started = true;
	return 0;
}

void ctl_close(struct ctl *c)
{
	atomic_store(&c->quit, true);
	if (c->thread_started)
		pthread_join(c->thread, NULL);
	c->thread_started = false;
	if (c->clients) {
		for (int i = 0; i < CTL_CLIENTS_MAX; i++) {
			if (c->clients[i].fd >= 0) {
				flush_out(&c->clients[i]);
				close(c->clients[i].fd);
			}
			free(c->clients[i].in);
			free(c->clients[i].out);
		}
		free(c->clients);
		c->clients = NULL;
	}
	if (c->listen_fd >= 0) {
		close(c->listen_fd);
		unlink(c->path);
		c->listen_fd = -1;
	}
}
