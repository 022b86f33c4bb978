/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * notify.h - flexrigd's messages to its service manager: READY=1 once the
 * rig is up at 0 V, STATUS= lines a person can read, WATCHDOG=1 only
 * while the RT loop's heartbeat advances, and STOPPING=1.  The datagram
 * protocol of sd_notify(3), spoken directly; without $NOTIFY_SOCKET every
 * call is a no-op.  A non-RT thread of its own reads the loop only
 * through status_read, so it never makes the RT thread wait.
 */
#ifndef FLEXRIG_NOTIFY_H
#define FLEXRIG_NOTIFY_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>
#include <sys/un.h>

#include "daemon/loop.h"

#define NOTIFY_STATUS_MAX 256 /* one STATUS= text, bytes */

struct notify {
	int fd;                      /* -1: no service manager; every call does nothing */
	struct sockaddr_un addr;
	socklen_t addr_len;
	int64_t watchdog_ns;         /* WatchdogSec=; 0 = no watchdog */
	const struct loop *loop;
	pthread_t thread;
	bool thread_started;
	pthread_mutex_t lock;        /* with @wake: lets notify_stop end a sleep early */
	pthread_cond_t wake;
	bool quit;                   /* under @lock */
	_Atomic uint64_t pings;      /* WATCHDOG=1 sent */
	_Atomic uint64_t withheld;   /* checks that found the heartbeat stuck */
};

/*
 * notify_open - read $NOTIFY_SOCKET, $WATCHDOG_USEC and $WATCHDOG_PID and
 * open the datagram socket, for the loop @l.  A missing NOTIFY_SOCKET is
 * not an error: @n then does nothing.  Call before any thread starts (it
 * reads the environment).  Context: init.  Return: 0 or -errno with @err set.
 */
int notify_open(struct notify *n, const struct loop *l, char *err, size_t errlen);

/*
 * notify_start - send READY=1 and a first STATUS=, and start the thread
 * that keeps STATUS= current and pings the watchdog while the loop ticks.
 * Call once the config, HAL and socket are up, outputs at 0 V.
 * Context: init.  Return: 0 or -errno (the thread could not start).
 */
int notify_start(struct notify *n);

/*
 * notify_stop - send STOPPING=1 with a last STATUS=, stop the thread and
 * close the socket.  Safe to call on an @n that was never started.
 * Context: init.
 */
void notify_stop(struct notify *n);

/*
 * notify_status_text - the STATUS= text for @s: "idle ...", "running
 * NAME: tick ...", "tripped: REASON ...", or, when @stalled_ns is not 0
 * (the heartbeat has not moved for that long), "stalled ...".
 * Context: any.  Return: strlen of @buf.
 */
size_t notify_status_text(const struct loop_status *s, int64_t stalled_ns, char *buf,
			  size_t len);

#endif
