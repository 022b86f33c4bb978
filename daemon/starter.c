/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * starter.c - an experiment's way from a start request to the loop and
 * back: the checks of the socket thread, the preparer thread that does
 * the slow work (the file, observer, profiles, run directory), the
 * hand-over to the loop or the refusal, and the collection of an
 * experiment that has ended.
 */
#include <errno.h>
#include <malloc.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "config/exitcode.h"
#include "daemon/socket_internal.h"

/* The experiment must be for the rig the daemon drives. */
static bool same_rig(const struct cfg *a, const struct cfg *b, char *err, size_t errlen)
{
	static const char *const sections[] = {"rig.", "backend."};
	const void *pa[] = {&a->rig, &a->backend}, *pb[] = {&b->rig, &b->backend};
	const size_t size[] = {sizeof(a->rig), sizeof(a->backend)};

	for (int s = 0; s < 2; s++) {
		char what[256];

		if (!memcmp(pa[s], pb[s], size[s]))
			continue;
		if (!cfg_first_difference(a, b, sections[s], what, sizeof(what)))
			snprintf(what, sizeof(what),
				 "its %.*s section differs from the running rig's",
				 (int)strlen(sections[s]) - 1, sections[s]);
		errmsg(err, errlen,
		       "%s (%s, with flexrigd's own --set overrides if it was given any); an "
		       "experiment runs on the rig the daemon drives: `flexrig check` both and "
		       "compare",
		       what, b->source);
		return false;
	}
	if (a->loop.period_ms != b->loop.period_ms) {
		errmsg(err, errlen, "it asks for a %.3g ms period; the daemon runs at %.3g ms",
		       a->loop.period_ms, b->loop.period_ms);
		return false;
	}
	return true;
}

/* The descriptor the request's index @i names, or -1. */
static int passed(const struct sock_prep *p, int i)
{
	return i >= 0 && i < p->n_fds ? p->fds[i] : -1;
}

/*
 * Every CSV profile of the config came as a descriptor; else the paths
 * to pass into p->need and the message into p->msg (the names are the
 * file's, which the client passed: nothing it could not read itself).
 */
static bool profiles_passed(struct sock_prep *p)
{
	bool all = true;

	for (int j = 0; j < CFG_JOINTS; j++) {
		p->need[j][0] = '\0';
		if (p->cfg->profile[j].kind == CFG_PROFILE_CSV && passed(p, p->req.csv_fd[j]) < 0) {
			snprintf(p->need[j], sizeof(p->need[j]), "%s", p->cfg->profile[j].csv_path);
			if (all)
				errmsg(p->msg, sizeof(p->msg),
				       "%s: profile.joints[%d].file: %s came as no descriptor: the "
				       "client opens each CSV profile and passes it (\"profiles\")",
				       p->req.file, j, p->cfg->profile[j].csv_path);
			all = false;
		}
	}
	return all;
}

/*
 * The run directory the client passed as a descriptor: a directory its
 * peer may write and search (the mode bits; root may), named by the
 * kernel's own path of it, its files opened under /proc/self/fd/N so
 * that no path is resolved again.  Return: 0, or -1 with the refusal set.
 */
static int client_dir(struct sock_prep *p, struct exp_where *w, char *base, size_t len)
{
	char link[64];
	struct stat st;
	ssize_t n;
	int fd = passed(p, p->req.out_fd);

	p->kind = 'o';
	if (fd < 0 || fstat(fd, &st) || !S_ISDIR(st.st_mode)) {
		errmsg(p->msg, sizeof(p->msg),
		       "\"out\": no directory's descriptor came with the request");
		return -1;
	}
	if (!peer_may_write_dir(&p->who, &st)) {
		errmsg(p->msg, sizeof(p->msg),
		       "--out: uid %u may not write in the directory it passed, so the daemon "
		       "does not either",
		       (unsigned)p->who.uid);
		return -1;
	}
	snprintf(link, sizeof(link), "/proc/self/fd/%d", fd);
	n = readlink(link, p->dir, sizeof(p->dir) - 1);
	if (n <= 0 || p->dir[0] != '/') {
		errmsg(p->msg, sizeof(p->msg), "--out: the directory it passed has no name");
		return -1;
	}
	p->dir[n] = '\0';
	snprintf(base, len, "%s", link);
	w->base = base;
	w->dir_fd = fd;
	p->kind = 'c';
	return 0;
}

/* @err into @msg, @base (/proc/self/fd/N) at its start named @dir, as the client knows it. */
static void named(char *msg, size_t len, const char *err, const char *base, const char *dir)
{
	const char *at = base ? strstr(err, base) : NULL;

	if (at && base != dir)
		errmsg(msg, len, "%.*s%s%s", (int)(at - err), err, dir, at + strlen(base));
	else
		errmsg(msg, len, "%s", err);
}

/*
 * The work of a start that may take long: the file read and checked, the
 * observer, profiles (a CSV of a million rows), shaper and design, the run
 * directory and its writer.  On the preparer thread, so that the socket
 * thread answers status, stop and safe meanwhile.  Reads c->rig, which no
 * reload replaces while a start is prepared.  Context: the preparer.
 */
static void prep_work(struct sock *c)
{
	struct sock_prep *p = &c->prep;
	const struct proto_req *req = &p->req;
	struct cfg_override over[PROTO_SET_MAX];
	struct exp_where w = {.dir_fd = -1};
	char err[CFG_ERR_MAX + 64], base[64];
	int code, fd;

	p->e = NULL;
	p->kind = 'c';
	p->dir[0] = '\0';
	for (int i = 0; i < req->n_set; i++) {
		over[i].key = req->set_key[i];
		over[i].value = req->set_val[i];
	}
	fd = passed(p, req->file_fd);
	if (fd < 0) {
		errmsg(p->msg, sizeof(p->msg),
		       "\"file\": no descriptor %d came with the request (send the line and its "
		       "descriptors in one sendmsg, SCM_RIGHTS)",
		       req->file_fd);
		p->kind = 'e';
		return;
	}
	/* the client's own file, read from its descriptor; no path of it resolved here */
	if (cfg_load_fd_checked(fd, req->file, req->cwd, over, req->n_set, exp_check, p->cfg, err,
				sizeof(err))) {
		errmsg(p->msg, sizeof(p->msg), "%s", err);
		malloc_trim(0); /* what the parse used goes back: the daemon's pages are locked */
		return;
	}
	if (!profiles_passed(p)) {
		p->kind = 'p';
		return;
	}
	if (!same_rig(p->cfg, c->rig, err, sizeof(err))) {
		errmsg(p->msg, sizeof(p->msg), "%s: %s", req->file, err);
		return;
	}
	p->cfg->loop.clock = CFG_CLOCK_REAL; /* a daemon drives a rig in real time */
	w.csv_fd[0] = passed(p, req->csv_fd[0]);
	w.csv_fd[1] = passed(p, req->csv_fd[1]);
	if (req->out_fd >= 0) {
		if (client_dir(p, &w, base, sizeof(base)))
			return;
	} else if ((code = exp_default_dir(c->rig->output.dir, p->cfg->name, p->dir, sizeof(p->dir),
					   err, sizeof(err)))) {
		p->kind = exit_for_output(code) == EXIT_IOERR ? 'o' : 'e';
		errmsg(p->msg, sizeof(p->msg), "%s", err);
		return;
	} else {
		w.base = p->dir; /* under the daemon's own output.dir, made just now */
	}
	w.dir = p->dir;
	p->e = exp_prepare_at(p->cfg, c->loop, &w, err, sizeof(err), &code);
	if (p->e && w.dir_fd >= 0)
		p->fds[req->out_fd] = -1; /* the run log's now */
	if (!p->e) {
		if (req->out_fd < 0)
			rmdir(p->dir); /* made above for this run: leave none behind */
		p->kind = code == -EINVAL			? 'c'
			  : exit_for_output(code) == EXIT_IOERR ? 'o'
								: 'e'; /* memory, threads, fds */
		named(p->msg, sizeof(p->msg), err, w.base, p->dir);
	}
}

/* prep_work, then every descriptor the request passed closed but the one the run log took. */
static void prep_run(struct sock *c)
{
	struct sock_prep *p = &c->prep;

	prep_work(c);
	for (int i = 0; i < p->n_fds; i++)
		if (p->fds[i] >= 0)
			close(p->fds[i]);
	p->n_fds = 0;
}

void *prep_main(void *arg)
{
	struct sock *c = arg;
	struct sock_prep *p = &c->prep;

	pthread_mutex_lock(&p->lock);
	for (;;) {
		while (!p->quit && atomic_load(&p->state) != PREP_BUSY)
			pthread_cond_wait(&p->wake, &p->lock);
		if (p->quit)
			break;
		pthread_mutex_unlock(&p->lock);
		prep_run(c);
		atomic_store(&p->state, PREP_DONE);
		pthread_mutex_lock(&p->lock);
	}
	pthread_mutex_unlock(&p->lock);
	return NULL;
}

/* A start: checked here, then handed to the preparer thread (prep_work). */
void start_request(struct sock *c, struct sock_client *cl, const struct proto_req *req)
{
	struct sock_prep *p = &c->prep;
	char msg[CFG_ERR_MAX + 128];
	int st;

	if (cl->fds_lost) {
		conn_close_fds(cl);
		conn_reply(cl, proto_error("more descriptors came than a start takes (4), or the "
					   "kernel cut them: not started"));
		return;
	}
	if (atomic_load(&p->state) != PREP_IDLE) {
		conn_close_fds(cl);
		conn_reply(cl,
			   proto_error("another start is being prepared: try again in a moment"));
		return;
	}
	sock_collect(c); /* one that has just ended no longer holds the loop */
	if (c->hup && *c->hup)
		sock_reload(c); /* a SIGHUP that waited for the last experiment comes first */
	st = atomic_load(&c->loop->state);
	if (st == LOOP_TRIPPED) {
		struct loop_status s;
		status_read(&c->loop->status, &s);
		errmsg(msg, sizeof(msg), "the rig is tripped (%s): `flexrig reset` first",
		       s.trip_reason);
		conn_close_fds(cl);
		conn_reply(cl, proto_error(msg));
		return;
	}
	if (st != LOOP_IDLE || atomic_load(&c->loop->pending) || atomic_load(&c->loop->finished)) {
		conn_close_fds(cl);
		conn_reply(cl, proto_error("an experiment is running: `flexrig stop` it first"));
		return;
	}
	p->req = *req;
	memcpy(p->fds, cl->fds, sizeof(p->fds)); /* the preparer's now, to close */
	p->n_fds = cl->n_fds;
	cl->n_fds = 0;
	p->slot = (int)(cl - c->clients);
	p->serial = cl->serial;
	p->who = cl->peer; /* only its credentials are read */
	p->cancel = 0;
	cl->waiting = true;
	pthread_mutex_lock(&p->lock);
	atomic_store(&p->state, PREP_BUSY);
	pthread_cond_signal(&p->wake);
	pthread_mutex_unlock(&p->lock);
}

/* A refused start's reply: exit 78 for the file, 74 for the run directory. */
static json_t *refusal(const struct sock_prep *p)
{
	if (p->kind == 'c')
		return proto_config_error(p->msg);
	if (p->kind == 'o')
		return proto_output_error(p->msg);
	if (p->kind == 'p') {
		json_t *o = proto_error(p->msg), *need = json_array();

		for (int j = 0; j < CFG_JOINTS; j++)
			json_array_append_new(need, p->need[j][0] ? json_string(p->need[j])
								  : json_null());
		json_object_set_new(o, "need_profiles", need);
		return o;
	}
	return proto_error(p->msg);
}

/*
 * The prepared start: handed to the loop, or refused, and the asker told.
 * A stop or safe that came while it was prepared ends it before it
 * starts, and so does the asker's leaving (its deadline passed, or it
 * was interrupted): nobody would know the arm moves.  Context: the
 * socket thread.
 */
void finish_start(struct sock *c)
{
	struct sock_prep *p = &c->prep;
	struct sock_client *cl = &c->clients[p->slot];
	bool here = cl->fd >= 0 && cl->serial == p->serial;
	struct exp *e = p->e;
	struct run_stats rs;
	char err[CFG_ERR_MAX], reason[64];
	int code;

	if (!e) {
		if (here)
			conn_reply(cl, refusal(p));
		goto done;
	}
	code = p->cancel || !here ? -ECANCELED : loop_submit(c->loop, e);
	if (code) {
		e->end = p->cancel ? p->cancel : EXP_SAFE;
		exp_finish(e, c->loop, &rs, reason, sizeof(reason), err, sizeof(err));
		if (code == -ECANCELED && !p->cancel)
			fprintf(stderr,
				"flexrigd: experiment %s: its client left before it was prepared: "
				"not started (%s)\n",
				p->cfg->name, p->dir);
		else if (code == -ECANCELED)
			fprintf(stderr, "flexrigd: experiment %s: %s before it started (%s)\n",
				p->cfg->name, exp_end_name(p->cancel), p->dir);
		if (here)
			conn_reply(cl, proto_error(code == -ECANCELED
						       ? "a stop or safe came while the experiment "
							 "was prepared: it did not start"
						   : code == -EPERM
						       ? "the rig is tripped: `flexrig reset` first"
						       : "an experiment is running: `flexrig stop` "
							 "it first"));
		goto done;
	}
	c->started++;
	fprintf(stderr, "flexrigd: experiment %s started by uid %u: %s into %s\n", p->cfg->name,
		(unsigned)p->who.uid, p->req.file, p->dir);
	/* hdf5: the client that waits for the run writes its run.h5 (flexrigd links no HDF5) */
	if (here)
		conn_reply(cl,
			   json_pack("{s:b, s:s, s:s, s:I, s:f, s:b}", "ok", 1, "experiment",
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
			sock_feed(c, cl, held,
				  cl->held_len); /* may wait again, on a start of its own */
		free(held);
	}
}

/* The preparer stopped (after the start it is on, if any); one prepared and never started is
 * finished. */
void prep_close(struct sock *c)
{
	struct sock_prep *p = &c->prep;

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

void sock_collect(struct sock *c)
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
		errmsg(c->last_reason + strlen(c->last_reason),
		       sizeof(c->last_reason) - strlen(c->last_reason), "; run log: %s", err);
	c->runlog_dropped += st.dropped_records;
	c->experiments++;
	fprintf(stderr, "flexrigd: experiment %s: %s (%s)\n", c->last_name, c->last_reason,
		c->last_dir);
}
