/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * notify.c - READY, STATUS, WATCHDOG and STOPPING for the service manager,
 * in the datagram protocol of sd_notify(3): one AF_UNIX datagram of
 * VAR=VALUE lines to the socket named by $NOTIFY_SOCKET.  No libsystemd:
 * the protocol is a documented interface, a few lines long, and the
 * daemon then builds and runs the same with or without systemd.  The
 * watchdog is pinged from this thread, never from the RT loop, and only
 * while the loop's heartbeat moves, so a stuck loop gets killed.
 */
#include <errno.h>
#include <inttypes.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "daemon/notify.h"

#define STATUS_EVERY_NS 1000000000LL /* a STATUS= update at most once a second */
#define STALLED_NS 500000000LL       /* a heartbeat older than this is a stall */

static void send_msg(const struct notify *n, const char *msg)
{
	if (n->fd < 0)
		return;
	/* a full or vanished manager socket loses a message; nothing waits on it */
	(void)!sendto(n->fd, msg, strlen(msg), MSG_NOSIGNAL | MSG_DONTWAIT,
		      (const struct sockaddr *)&n->addr, n->addr_len);
}

int notify_open(struct notify *n, const struct loop *l, char *err, size_t errlen)
{
	const char *path = getenv("NOTIFY_SOCKET");
	const char *usec = getenv("WATCHDOG_USEC");
	const char *pid = getenv("WATCHDOG_PID");
	size_t len;

	memset(n, 0, sizeof(*n));
	n->fd = -1;
	n->loop = l;
	pthread_mutex_init(&n->lock, NULL);
	{
		pthread_condattr_t ca;
		pthread_condattr_init(&ca);
		pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
		pthread_cond_init(&n->wake, &ca);
		pthread_condattr_destroy(&ca);
	}
	if (!path || !path[0])
		return 0;
	len = strlen(path);
	if ((path[0] != '/' && path[0] != '@') || len >= sizeof(n->addr.sun_path)) {
		errmsg(err, errlen, "NOTIFY_SOCKET '%s' is not a socket path", path);
		return -EINVAL;
	}
	n->addr.sun_family = AF_UNIX;
	memcpy(n->addr.sun_path, path, len);
	if (path[0] == '@')
		n->addr.sun_path[0] = '\0'; /* the abstract namespace */
	n->addr_len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + len + (path[0] == '/'));
	/* sd_watchdog_enabled(3): WATCHDOG_PID, when set, must name this process */
	if (usec && (!pid || strtoll(pid, NULL, 10) == (long long)getpid())) {
		long long us = strtoll(usec, NULL, 10);
		if (us > 0)
			n->watchdog_ns = us * 1000;
	}
	n->fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	if (n->fd < 0) {
		errmsg(err, errlen, "notify socket: %s", strerror(errno));
		return -errno;
	}
	return 0;
}

size_t notify_status_text(const struct loop_status *s, int64_t stalled_ns, char *buf, size_t len)
{
	int k;

	if (stalled_ns)
		k = snprintf(buf, len,
			     "stalled: no tick for %.1f s at loop tick %" PRIu64
			     " (watchdog pings withheld)",
			     (double)stalled_ns * 1e-9, s->loop_tick);
	else if (s->state == LOOP_TRIPPED)
		k = snprintf(buf, len, "tripped: %s (outputs at 0 V; `flexrig reset` to clear)",
			     s->trip_reason[0] ? s->trip_reason : "a fault, see the journal");
	else if (s->state == LOOP_RUNNING || s->state == LOOP_STOPPING)
		k = snprintf(buf, len,
			     "%s %s: tick %" PRIu64 "/%" PRIu64
			     ", error RMS %.3g/%.3g mrad, %.3g/%.3g mm, %" PRIu64 " overruns",
			     s->state == LOOP_RUNNING ? "running" : "stopping", s->exp_name,
			     s->exp_tick, s->exp_ticks, s->err_rms[0] * 1e3, s->err_rms[1] * 1e3,
			     s->err_rms[2] * 1e3, s->err_rms[3] * 1e3, s->overruns);
	else if (s->state == LOOP_EXITED)
		k = snprintf(buf, len, "stopping: loop ended, outputs at 0 V");
	else
		k = snprintf(buf, len, "idle, outputs at 0 V: loop tick %" PRIu64 ", %" PRIu64
			     " overruns", s->loop_tick, s->overruns);
	if (k < 0)
		k = 0;
	return (size_t)k < len ? (size_t)k : len ? len - 1 : 0;
}

/* Sleep @ns or until notify_stop.  Return: true if it is time to quit. */
static bool nap(struct notify *n, int64_t ns)
{
	struct timespec until;
	bool quit;

	clock_gettime(CLOCK_MONOTONIC, &until);
	until.tv_sec += (time_t)(ns / 1000000000);
	until.tv_nsec += (long)(ns % 1000000000);
	if (until.tv_nsec >= 1000000000) {
		until.tv_sec++;
		until.tv_nsec -= 1000000000;
	}
	pthread_mutex_lock(&n->lock);
	while (!n->quit && pthread_cond_timedwait(&n->wake, &n->lock, &until) != ETIMEDOUT)
		;
	quit = n->quit;
	pthread_mutex_unlock(&n->lock);
	return quit;
}

static void *notify_main(void *arg)
{
	struct notify *n = arg;
	struct loop_status s;
	char msg[NOTIFY_STATUS_MAX + 8], last[NOTIFY_STATUS_MAX + 8] = "";
	int64_t last_hb = -1, last_status = loop_now_ns(); /* notify_start sent one */
	/* four looks per watchdog interval; with no watchdog, one per status update */
	int64_t every = n->watchdog_ns ? n->watchdog_ns / 4 : STATUS_EVERY_NS;

	if (every > STATUS_EVERY_NS)
		every = STATUS_EVERY_NS;
	if (every < 1000000)
		every = 1000000;
	do {
		int64_t now = loop_now_ns(), stalled = 0;

		status_read(&n->loop->status, &s);
		/* the first tick may be a period away; a heartbeat of 0 is not a stall */
		if (s.heartbeat_ns && now - s.heartbeat_ns > STALLED_NS)
			stalled = now - s.heartbeat_ns;
		if (n->watchdog_ns) {
			if (s.heartbeat_ns != last_hb && now - s.heartbeat_ns < n->watchdog_ns / 2) {
				send_msg(n, "WATCHDOG=1");
				atomic_fetch_add(&n->pings, 1);
			} else {
				atomic_fetch_add(&n->withheld, 1);
			}
			last_hb = s.heartbeat_ns;
		}
		if (now - last_status >= STATUS_EVERY_NS || (stalled && !strstr(last, "stalled"))) {
			memcpy(msg, "STATUS=", 7);
			notify_status_text(&s, stalled, msg + 7, NOTIFY_STATUS_MAX);
			if (strcmp(msg, last)) {
				send_msg(n, msg);
				memcpy(last, msg, sizeof(last));
			}
			last_status = now;
		}
	} while (!nap(n, every));
	return NULL;
}

int notify_start(struct notify *n)
{
	struct loop_status s;
	char msg[NOTIFY_STATUS_MAX + 16];
	pthread_attr_t attr;
	struct sched_param sp = {.sched_priority = 0};
	int ret;

	if (n->fd < 0)
		return 0;
	status_read(&n->loop->status, &s);
	memcpy(msg, "READY=1\nSTATUS=", 15);
	notify_status_text(&s, 0, msg + 15, NOTIFY_STATUS_MAX);
	send_msg(n, msg);
	/* not the RT thread's policy, which threads would otherwise inherit */
	pthread_attr_init(&attr);
	pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
	pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
	pthread_attr_setschedparam(&attr, &sp);
	pthread_attr_setstacksize(&attr, 256 * 1024); /* mlockall locks all of it */
	if (loop_other_cpus(n->loop)) /* nor the RT thread's CPU, on which it is started */
		pthread_attr_setaffinity_np(&attr, sizeof(cpu_set_t), loop_other_cpus(n->loop));
	ret = pthread_create(&n->thread, &attr, notify_main, n);
	pthread_attr_destroy(&attr);
	if (ret)
		return -ret;
	n->thread_started = true;
	return 0;
}

void notify_stop(struct notify *n)
{
	if (n->thread_started) {
		pthread_mutex_lock(&n->lock);
		n->quit = true;
		pthread_cond_signal(&n->wake);
		pthread_mutex_unlock(&n->lock);
		pthread_join(n->thread, NULL);
		n->thread_started = false;
	}
	send_msg(n, "STOPPING=1\nSTATUS=stopping: loop ended, outputs at 0 V");
	if (n->fd >= 0)
		close(n->fd);
	n->fd = -1;
	pthread_cond_destroy(&n->wake);
	pthread_mutex_destroy(&n->lock);
}
