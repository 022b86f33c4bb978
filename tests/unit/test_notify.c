/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_notify.c - the service-manager messages: the STATUS= texts, and
 * the notify thread against a datagram socket of the test's own (READY,
 * WATCHDOG only while the heartbeat moves, STOPPING); and the sim's stall
 * fault that the watchdog tests use, from the API and from the config.
 */
#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "daemon/notify.h"
#include "hal/sim.h"
#include "test.h"

TEST(notify_status_texts)
{
	struct loop_status s;
	char buf[NOTIFY_STATUS_MAX];

	memset(&s, 0, sizeof(s));
	s.state = LOOP_IDLE;
	s.loop_tick = 1234;
	s.overruns = 2;
	notify_status_text(&s, 0, buf, sizeof(buf));
	CHECK_MSG(!strcmp(buf, "idle, outputs at 0 V: loop tick 1234, 2 overruns"), "%s", buf);

	s.state = LOOP_RUNNING;
	snprintf(s.exp_name, sizeof(s.exp_name), "paper");
	s.exp_tick = 230;
	s.exp_ticks = 500;
	s.err_rms[0] = 1.5e-3;
	s.err_rms[1] = 0.25e-3;
	s.err_rms[2] = 2e-5;
	s.err_rms[3] = 3e-5;
	notify_status_text(&s, 0, buf, sizeof(buf));
	CHECK_MSG(!strcmp(buf, "running paper: tick 230/500, error RMS 1.5/0.25 mrad, "
			       "0.02/0.03 mm, 2 overruns"),
		  "%s", buf);

	s.state = LOOP_TRIPPED;
	snprintf(s.trip_reason, sizeof(s.trip_reason), "joint 1 past its angle limit");
	notify_status_text(&s, 0, buf, sizeof(buf));
	CHECK_MSG(!strcmp(buf, "tripped: joint 1 past its angle limit (outputs at 0 V; "
			       "`flexrig reset` to clear)"),
		  "%s", buf);
	s.trip_reason[0] = '\0';
	notify_status_text(&s, 0, buf, sizeof(buf));
	CHECK_MSG(!strncmp(buf, "tripped: a fault, see the journal", 33), "%s", buf);

	/* a stall wins over whatever the last published state says */
	notify_status_text(&s, 2500000000LL, buf, sizeof(buf));
	CHECK_MSG(!strcmp(buf, "stalled: no tick for 2.5 s at loop tick 1234 (watchdog pings "
			       "withheld)"),
		  "%s", buf);

	/* truncated, still terminated, length reported as written */
	CHECK(notify_status_text(&s, 0, buf, 8) == 7 && strlen(buf) == 7);
}

static int64_t mono_ns(void)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

/* Publish a tick's heartbeat the way the RT loop does. */
static void beat(struct loop *l, uint64_t tick)
{
	struct loop_status *s = status_begin(&l->status);
	s->state = LOOP_IDLE;
	s->loop_tick = tick;
	s->heartbeat_ns = mono_ns();
	status_end(&l->status);
}

/* Count the messages on @fd that contain @what, for @ms milliseconds. */
static int count_msgs(int fd, const char *what, int ms, struct loop *l, bool beating)
{
	int64_t end = mono_ns() + (int64_t)ms * 1000000;
	int n = 0;
	uint64_t tick = 1;
	char buf[1024];

	while (mono_ns() < end) {
		struct pollfd p = {.fd = fd, .events = POLLIN};
		if (beating)
			beat(l, tick++);
		if (poll(&p, 1, 2) <= 0)
			continue;
		ssize_t k = recv(fd, buf, sizeof(buf) - 1, 0);
		if (k <= 0)
			continue;
		buf[k] = '\0';
		if (strstr(buf, what))
			n++;
	}
	return n;
}

TEST(notify_watchdog_follows_heartbeat)
{
	static struct loop l;
	static struct notify n;
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	char err[256], pid[32], buf[1024];
	int fd;
	ssize_t k;

	snprintf(sa.sun_path, sizeof(sa.sun_path), "/tmp/flexrig-test-notify-%d", (int)getpid());
	unlink(sa.sun_path);
	fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	CHECK(fd >= 0 && bind(fd, (struct sockaddr *)&sa, sizeof(sa)) == 0);
	snprintf(pid, sizeof(pid), "%d", (int)getpid());
	setenv("NOTIFY_SOCKET", sa.sun_path, 1);
	setenv("WATCHDOG_USEC", "40000", 1); /* 40 ms: a look every 10 ms */
	setenv("WATCHDOG_PID", pid, 1);
	memset(&l, 0, sizeof(l));
	beat(&l, 0);
	CHECK(notify_open(&n, &l, err, sizeof(err)) == 0);
	CHECK(n.watchdog_ns == 40000000);
	CHECK(notify_start(&n) == 0);
	k = recv(fd, buf, sizeof(buf) - 1, 0);
	CHECK(k > 0);
	buf[k > 0 ? k : 0] = '\0';
	CHECK_MSG(!strncmp(buf, "READY=1\nSTATUS=idle", 19), "first message: %s", buf);

	int live = count_msgs(fd, "WATCHDOG=1", 200, &l, true);
	CHECK_MSG(live >= 10, "%d pings in 200 ms with the heartbeat moving", live);
	count_msgs(fd, "WATCHDOG=1", 20, &l, false); /* one look may still see the last beat */
	int stuck = count_msgs(fd, "WATCHDOG=1", 200, &l, false);
	CHECK_MSG(stuck == 0, "%d pings in 200 ms with the heartbeat stuck", stuck);
	CHECK(atomic_load(&n.withheld) >= 10);
	live = count_msgs(fd, "WATCHDOG=1", 100, &l, true);
	CHECK_MSG(live >= 4, "%d pings once the heartbeat moves again", live);

	notify_stop(&n);
	int stopping = count_msgs(fd, "STOPPING=1", 50, &l, false);
	CHECK(stopping == 1);
	unsetenv("NOTIFY_SOCKET");
	unsetenv("WATCHDOG_USEC");
	unsetenv("WATCHDOG_PID");
	close(fd);
	unlink(sa.sun_path);
}

TEST(notify_without_manager_does_nothing)
{
	static struct loop l;
	static struct notify n;
	char err[256];

	unsetenv("NOTIFY_SOCKET");
	setenv("WATCHDOG_USEC", "40000", 1);
	CHECK(notify_open(&n, &l, err, sizeof(err)) == 0 && n.fd < 0);
	CHECK(notify_start(&n) == 0 && !n.thread_started);
	notify_stop(&n);
	/* another process's watchdog is not ours */
	setenv("NOTIFY_SOCKET", "/tmp/flexrig-test-notify-none", 1);
	setenv("WATCHDOG_PID", "1", 1);
	CHECK(notify_open(&n, &l, err, sizeof(err)) == 0 && n.watchdog_ns == 0);
	notify_stop(&n);
	setenv("NOTIFY_SOCKET", "relative/path", 1);
	CHECK(notify_open(&n, &l, err, sizeof(err)) == -EINVAL && strstr(err, "relative/path"));
	notify_stop(&n);
	unsetenv("NOTIFY_SOCKET");
	unsetenv("WATCHDOG_USEC");
	unsetenv("WATCHDOG_PID");
}

struct reader {
	struct hal *hal;
	_Atomic int done;
};

static void *read_once(void *arg)
{
	struct reader *r = arg;
	struct hal_in in = {0}; /* zeroed, as the loop's sense() hands it over */

	hal_read(r->hal, 0, &in);
	atomic_store(&r->done, 1);
	return NULL;
}

static void sleep_ms(int ms)
{
	struct timespec t = {.tv_sec = 0, .tv_nsec = ms * 1000000L};
	nanosleep(&t, NULL);
}

TEST(sim_stall_fault_blocks_reads)
{
	static struct cfg c;
	static struct hal h;
	struct cfg_override over[] = {{"backend.sim.fault_stall_after_s", "0.05"}};
	struct reader r = {.hal = &h};
	struct hal_in in = {0}; /* zeroed, as the loop's sense() hands it over */
	pthread_t t;
	char err[512];

	/* from the config: 0.05 s at 10 ms is five reads, then the sixth blocks */
	CHECK(cfg_load("config/paper.yaml", over, 1, &c, err, sizeof(err)) == 0);
	CHECK(c.backend.sim.fault_stall_after_s == 0.05);
	CHECK(hal_open(&h, &c, err, sizeof(err)) == 0);
	for (int i = 0; i < 5; i++)
		CHECK(hal_read(&h, 0, &in) == 0);
	CHECK(pthread_create(&t, NULL, read_once, &r) == 0);
	sleep_ms(100);
	CHECK_MSG(!atomic_load(&r.done), "the sixth read returned despite the stall");
	sim_set_faults(h.priv, 0); /* the API switches it off again */
	for (int i = 0; i < 100 && !atomic_load(&r.done); i++)
		sleep_ms(5);
	CHECK(atomic_load(&r.done));
	pthread_join(t, NULL);
	CHECK(hal_read(&h, 0, &in) == 0); /* once only: later reads go on */

	/* from the API alone */
	atomic_store(&r.done, 0);
	sim_set_faults(h.priv, SIM_FAULT_STALL);
	CHECK(pthread_create(&t, NULL, read_once, &r) == 0);
	sleep_ms(50);
	CHECK(!atomic_load(&r.done));
	sim_set_faults(h.priv, 0);
	pthread_join(t, NULL);
	CHECK(atomic_load(&r.done));
	hal_close(&h);
}
