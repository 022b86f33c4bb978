/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * socket.c - the socket's server: the socket file opened and closed, and
 * the thread that accepts clients, reads their request lines, carries
 * each out and streams telemetry to subscribers.  Every socket is
 * non-blocking and every client has a bounded output buffer
 * (daemon/conn.c), so no client can stall this thread, and this thread
 * never makes the RT thread wait.
 */
#include <errno.h>
#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "daemon/socket_internal.h"
#include "daemon/thread.h"

/* ---- requests ---- */

static void handle_line(struct sock *c, struct sock_client *cl, const char *line, size_t len)
{
	struct proto_req req;
	char err[256], msg[320];

	/* every line gets one reply: an empty one as a whitespace-only one does */
	if (proto_parse(line, len, &req, err, sizeof(err))) {
		c->bad_requests++;
		conn_reply(cl, proto_error(err));
		return;
	}
	if (proto_op_privileged(req.op) && !cl->privileged) {
		errmsg(msg, sizeof(msg),
		       "permission denied: '%s' moves the arm or changes the daemon; only root "
		       "and members of group '%s' may (you may: status, subscribe)",
		       proto_op_name(req.op), c->rig->daemon.group);
		conn_close_fds(cl);
		conn_reply(cl, proto_error(msg));
		return;
	}
	switch (req.op) {
	case PROTO_STATUS:
		conn_reply(cl, status_json(c));
		break;
	case PROTO_START:
		start_request(c, cl, &req);
		break;
	case PROTO_STOP:
		if (atomic_load(&c->prep.state) != PREP_IDLE)
			c->prep.cancel = EXP_STOPPED;
		loop_command(c->loop, LOOP_CMD_STOP);
		conn_reply(cl, json_pack("{s:b, s:f}", "ok", 1, "ramp_s", c->loop->stop_ramp_s));
		break;
	case PROTO_SAFE:
		if (atomic_load(&c->prep.state) != PREP_IDLE)
			c->prep.cancel = EXP_SAFE;
		loop_command(c->loop, LOOP_CMD_SAFE);
		conn_reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	case PROTO_RESET:
		if (atomic_load(&c->loop->state) != LOOP_TRIPPED) {
			conn_reply(cl, proto_error("the rig is not tripped: nothing to reset"));
			break;
		}
		loop_command(c->loop, LOOP_CMD_RESET);
		conn_reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	case PROTO_SUBSCRIBE:
		cl->subscribed = true;
		cl->decimation = req.decimation;
		cl->cursor = telem_head(&c->loop->telem);
		cl->lost = 0;
		conn_reply(cl, json_pack("{s:b, s:i, s:f}", "ok", 1, "decimation", req.decimation,
					 "period_s", (double)c->loop->period_ns * 1e-9));
		break;
	case PROTO_SHUTDOWN:
		atomic_store(&c->shutdown_requested, true);
		loop_command(c->loop, LOOP_CMD_SHUTDOWN);
		conn_reply(cl, json_pack("{s:b}", "ok", 1));
		break;
	}
}

/*
 * Request bytes @buf[0..n) of @cl, line by line.  A start handed to the
 * preparer makes the client wait: the bytes after it are held, and fed
 * again once the start is answered, so a client's replies come in the
 * order of its requests.
 */
void sock_feed(struct sock *c, struct sock_client *cl, const char *buf, size_t n)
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
		if (cl->in_len == PROTO_LINE_MAX) {
			c->bad_requests++;
			conn_reply(cl,
				   proto_error("request line too long (the limit is 65536 bytes)"));
			cl->discarding = true;
			cl->in_len = 0;
			continue;
		}
		if (!conn_reserve(&cl->in, &cl->in_cap, cl->in_len + 1, PROTO_LINE_MAX)) {
			cl->closing = true; /* out of memory: this client goes */
			cl->out_len = 0;
			return;
		}
		cl->in[cl->in_len++] = ch;
	}
}

/*
 * recv(2) of @cl's bytes, and the descriptors that came with them
 * (SCM_RIGHTS, close-on-exec) kept in @cl for the next start request, in
 * place of any no start took; more than PROTO_FDS_MAX are closed and the
 * start refused.
 */
static ssize_t recv_fds(struct sock_client *cl, char *buf, size_t len)
{
	union {
		struct cmsghdr h;
		char b[CMSG_SPACE(sizeof(int) * PROTO_FDS_MAX)];
	} u;
	struct iovec iov = {.iov_base = buf, .iov_len = len};
	struct msghdr m = {
	    .msg_iov = &iov, .msg_iovlen = 1, .msg_control = u.b, .msg_controllen = sizeof(u.b)};
	ssize_t n = recvmsg(cl->fd, &m, MSG_DONTWAIT | MSG_CMSG_CLOEXEC);
	bool first = true;

	if (n < 0)
		return n;
	for (struct cmsghdr *h = CMSG_FIRSTHDR(&m); h; h = CMSG_NXTHDR(&m, h)) {
		size_t k;

		if (h->cmsg_level != SOL_SOCKET || h->cmsg_type != SCM_RIGHTS)
			continue;
		if (first) {
			conn_close_fds(cl); /* those no start took are replaced */
			first = false;
		}
		k = (h->cmsg_len - CMSG_LEN(0)) / sizeof(int);
		for (size_t i = 0; i < k; i++) {
			int fd;

			memcpy(&fd, CMSG_DATA(h) + i * sizeof(int), sizeof(int));
			if (cl->n_fds < PROTO_FDS_MAX) {
				cl->fds[cl->n_fds++] = fd;
			} else {
				close(fd);
				cl->fds_lost = true;
			}
		}
	}
	if (m.msg_flags & MSG_CTRUNC)
		cl->fds_lost = true;
	return n;
}

static void read_client(struct sock *c, struct sock_client *cl)
{
	char buf[16384];
	ssize_t n;

	if (cl->waiting) {
		/* its lines wait for its start's reply; only a hang-up is taken now */
		if (recv(cl->fd, buf, 1, MSG_DONTWAIT | MSG_PEEK) == 0)
			cl->closing = true;
		return;
	}
	n = recv_fds(cl, buf, sizeof(buf));
	if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
		cl->closing = true;
		cl->out_len = 0;
		return;
	}
	if (n > 0)
		sock_feed(c, cl, buf, (size_t)n);
}

/* Each new telemetry record, formatted once, to every subscriber it is due to. */
static void pump(struct sock *c)
{
	struct tick_record r;
	uint64_t lost = 0;

	while (telem_read(&c->loop->telem, &c->pump_cursor, &r, &lost)) {
		char *line = NULL;
		size_t len = 0;
		for (int i = 0; i < SOCK_CLIENTS_MAX; i++) {
			struct sock_client *cl = &c->clients[i];
			if (cl->fd < 0 || !cl->subscribed || cl->closing)
				continue;
			if (r.loop_tick < cl->cursor)
				continue;
			cl->cursor = r.loop_tick + 1;
			if (r.loop_tick % (uint64_t)cl->decimation)
				continue;
			if (!line) {
				line = proto_line(proto_record(&r));
				if (!line)
					break;
				len = strlen(line);
			}
			/* a slow reader loses records, never blocks anyone */
			if (!conn_queue_line(cl, line, len)) {
				cl->lost++;
				c->records_dropped++;
			}
		}
		free(line);
	}
}

static void accept_clients(struct sock *c)
{
	for (;;) {
		int fd = accept4(c->listen_fd, NULL, NULL, SOCK_NONBLOCK | SOCK_CLOEXEC);
		int i;

		if (fd < 0)
			return;
		for (i = 0; i < SOCK_CLIENTS_MAX && c->clients[i].fd >= 0; i++)
			;
		if (i == SOCK_CLIENTS_MAX) {
			static const char full[] =
			    "{\"ok\":false,\"error\":\"too many clients (64): try again later\"}\n";
			(void)!send(fd, full, sizeof(full) - 1, MSG_NOSIGNAL | MSG_DONTWAIT);
			close(fd);
			continue;
		}
		struct sock_client *cl = &c->clients[i];
		cl->fd = fd;
		cl->in_len = cl->out_len = 0;
		cl->subscribed = cl->discarding = cl->closing = false;
		cl->privileged = peer_cred(&cl->peer, fd) && peer_privileged(&cl->peer, c->group);
		cl->serial = ++c->next_serial;
	}
}

/* ---- the thread ---- */

/* The poll set: the listening socket (map -1), then each client.  Return: its size. */
static int poll_set(struct sock *c, struct pollfd *pfd, int *map, bool *subscribers)
{
	int n = 0;

	pfd[n].fd = c->listen_fd;
	pfd[n].events = POLLIN;
	map[n++] = -1;
	for (int i = 0; i < SOCK_CLIENTS_MAX; i++) {
		struct sock_client *cl = &c->clients[i];
		if (cl->fd < 0)
			continue;
		pfd[n].fd = cl->fd;
		pfd[n].events =
		    (cl->closing || cl->waiting ? 0 : POLLIN) | (cl->out_len ? POLLOUT : 0);
		map[n++] = i;
		*subscribers |= cl->subscribed;
	}
	return n;
}

/* What poll reported: new clients accepted, lines read, broken ones dropped. */
static void take_events(struct sock *c, const struct pollfd *pfd, const int *map, int n)
{
	for (int k = 0; k < n; k++) {
		if (map[k] < 0) {
			if (pfd[k].revents & POLLIN)
				accept_clients(c);
			continue;
		}
		struct sock_client *cl = &c->clients[map[k]];
		if (pfd[k].revents & (POLLERR | POLLNVAL)) {
			conn_drop(cl);
			continue;
		}
		if (pfd[k].revents & (POLLIN | POLLHUP))
			read_client(c, cl);
	}
}

/* Output flushed; a client closing with nothing left to send is dropped. */
static void flush_clients(struct sock *c)
{
	for (int i = 0; i < SOCK_CLIENTS_MAX; i++) {
		struct sock_client *cl = &c->clients[i];
		if (cl->fd < 0)
			continue;
		conn_flush(cl);
		if (cl->closing && !cl->out_len)
			conn_drop(cl);
	}
}

static void *sock_main(void *arg)
{
	struct sock *c = arg;
	struct pollfd pfd[SOCK_CLIENTS_MAX + 1];
	int map[SOCK_CLIENTS_MAX + 1];

	while (!atomic_load(&c->quit)) {
		bool subscribers = false;
		int n = poll_set(c, pfd, map, &subscribers);

		/* 5 ms: telemetry reaches subscribers within a tick or so; with
		 * none, 25 ms is soon enough to collect an experiment that ended,
		 * and an idle daemon wakes 40 times a second, not 200 */
		if (poll(pfd, (nfds_t)n, subscribers ? 5 : 25) < 0 && errno != EINTR)
			break;
		take_events(c, pfd, map, n);
		pump(c);
		status_log_state(c);
		status_log_idle_overruns(c);
		sock_collect(c); /* an experiment that ended frees the loop for a waiting reload */
		if (c->hup && *c->hup)
			sock_reload(c);
		flush_clients(c);
		if (atomic_load(&c->prep.state) == PREP_DONE)
			finish_start(c);
		sock_collect(c);
	}
	return NULL;
}

/* ---- open and close ---- */

/* The client slots and the preparer's config.  Return: 0 or -ENOMEM. */
static int alloc_slots(struct sock *c)
{
	c->clients = calloc(SOCK_CLIENTS_MAX, sizeof(*c->clients));
	c->prep.cfg = malloc(sizeof(*c->prep.cfg));
	if (!c->clients || !c->prep.cfg)
		return -ENOMEM;
	pthread_mutex_init(&c->prep.lock, NULL);
	pthread_cond_init(&c->prep.wake, NULL);
	for (int i = 0; i < SOCK_CLIENTS_MAX; i++)
		c->clients[i].fd = -1; /* buffers come with a client (conn_reserve) */
	return 0;
}

static void free_slots(struct sock *c)
{
	for (int i = 0; c->clients && i < SOCK_CLIENTS_MAX; i++)
		conn_free(&c->clients[i]);
	free(c->clients);
	c->clients = NULL;
	free(c->prep.cfg);
	c->prep.cfg = NULL;
}

/* A socket file that somebody answers on belongs to a live daemon: refused. */
static int refuse_live(const struct sockaddr_un *sa, const char *path, char *err, size_t errlen)
{
	int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);

	if (fd >= 0 && connect(fd, (const struct sockaddr *)sa, sizeof(*sa)) == 0) {
		close(fd);
		errmsg(err, errlen, "another flexrigd is already serving %s", path);
		return -EADDRINUSE;
	}
	if (fd >= 0)
		close(fd);
	return 0;
}

/* A socket listening at @path, created 0660.  Return: its fd, or -errno. */
static int listen_at(const struct sockaddr_un *sa, const char *path, char *err, size_t errlen)
{
	struct stat st;
	mode_t old;
	int fd, ret;

	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0) {
		ret = -errno;
		errmsg(err, errlen, "socket: %s", strerror(errno));
		return ret;
	}
	/* a stale socket is replaced; anything else of that name is not ours to remove */
	if (!lstat(path, &st) && !S_ISSOCK(st.st_mode)) {
		errmsg(err, errlen, "%s exists and is not a socket: not replacing it", path);
		close(fd);
		return -EEXIST;
	}
	unlink(path);
	old = umask(0117); /* created 0660 */
	ret = bind(fd, (const struct sockaddr *)sa, sizeof(*sa));
	umask(old);
	if (ret || listen(fd, 32)) {
		ret = -errno;
		errmsg(err, errlen, "cannot listen on %s: %s", path, strerror(errno));
		close(fd);
		return ret;
	}
	return fd;
}

/* The socket file's group, @group_name if it exists, and its mode; a failure is warned of. */
static void set_owner(struct sock *c, const char *path, const char *group_name)
{
	struct group *gr = group_name && group_name[0] ? getgrnam(group_name) : NULL;

	if (gr) {
		c->group = gr->gr_gid;
		if (chown(path, (uid_t)-1, gr->gr_gid))
			fprintf(stderr, "flexrigd: warning: chgrp %s %s: %s\n", group_name, path,
				strerror(errno));
	}
	if (chmod(path, 0660))
		fprintf(stderr, "flexrigd: warning: chmod 0660 %s: %s\n", path, strerror(errno));
}

int sock_open(struct sock *c, struct loop *l, const struct cfg *rig, const char *path,
	      const char *group_name, char *err, size_t errlen)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	int ret;

	memset(c, 0, sizeof(*c));
	c->loop = l;
	c->rig = rig;
	c->listen_fd = -1;
	c->statm_fd = -1;
	c->group = (gid_t)-1;
	if (strlen(path) >= sizeof(sa.sun_path)) {
		errmsg(err, errlen, "socket path too long (%zu bytes; the limit is %zu): %s",
		       strlen(path), sizeof(sa.sun_path) - 1, path);
		return -ENAMETOOLONG;
	}
	snprintf(c->path, sizeof(c->path), "%s", path);
	memcpy(sa.sun_path, path, strlen(path) + 1);
	if (alloc_slots(c)) {
		errmsg(err, errlen, "out of memory");
		free_slots(c);
		return -ENOMEM;
	}
	ret = refuse_live(&sa, path, err, errlen);
	if (!ret)
		ret = listen_at(&sa, path, err, errlen);
	if (ret < 0) {
		free_slots(c);
		return ret;
	}
	set_owner(c, path, group_name);
	c->listen_fd = ret;
	c->pump_cursor = telem_head(&l->telem);
	/* opened once: a status request reads it again, it opens nothing */
	c->statm_fd = open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
	return 0;
}

int sock_start(struct sock *c)
{
	/* SCHED_OTHER and off loop.cpu: they are started after loop_rt_setup, on
	 * the RT thread, and must share neither its priority nor its CPU */
	int ret = thread_start(&c->prep.thread, "flexrig-prep", THREAD_STACK_LARGE,
			       loop_other_cpus(c->loop), prep_main, c);

	if (ret)
		return ret;
	c->prep.thread_started = true;
	ret = thread_start(&c->thread, "flexrig-ctl", THREAD_STACK_LARGE, loop_other_cpus(c->loop),
			   sock_main, c);
	if (ret)
		return ret;
	c->thread_started = true;
	return 0;
}

void sock_close(struct sock *c)
{
	atomic_store(&c->quit, true);
	if (c->thread_started)
		pthread_join(c->thread, NULL);
	c->thread_started = false;
	prep_close(c);
	if (c->clients) {
		for (int i = 0; i < SOCK_CLIENTS_MAX; i++) {
			if (c->clients[i].fd >= 0) {
				conn_flush(&c->clients[i]);
				close(c->clients[i].fd);
			}
		}
	}
	free_slots(c);
	if (c->listen_fd >= 0) {
		close(c->listen_fd);
		unlink(c->path);
		c->listen_fd = -1;
	}
	if (c->statm_fd >= 0)
		close(c->statm_fd);
	c->statm_fd = -1;
}
