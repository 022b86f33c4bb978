/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * web_internal.h - what web.c (requests and set-up), webconn.c (who
 * may connect, and the reaper of slow requests) and webreq.c (requests
 * refused unread) share: the server's one context struct and its
 * connections' table.
 */
#ifndef FLEXRIG_WEB_INTERNAL_H
#define FLEXRIG_WEB_INTERNAL_H

#include <limits.h>
#include <microhttpd.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <sys/socket.h>
#include <sys/types.h>

#include "config/cfg.h"
#include "web/webfeed.h"

#define WEB_EXP_MAX	16 /* experiments --allow-control may start */
#define WEB_CONNECTIONS 64 /* HTTP connections at once (one thread each) */
#define WEB_PER_PEER	16 /* of those, from one address */
#define WEB_UNFINISHED	16 /* requests not yet arrived whole, from all peers: the oldest is cut */
#define WEB_TIMEOUT_S	60 /* a connection that takes nothing for this long is closed */
#define WEB_REQUEST_S                                                                              \
	10		       /* a request must arrive whole within this, from the connection     \
				* (or the previous reply) on */
#define WEB_SNDBUF	 32768 /* socket send buffer: how stale a stalled tab's bytes get */
#define WEB_BLOCK	 32768 /* stream bytes handed to libmicrohttpd at once */
#define WEB_KEEPALIVE_MS 5000  /* a stream with nothing to say says this often that it lives */
#define WEB_BODY_MAX	 4096  /* longest command body */

/*
 * A connection's request clock: from its accept (or its previous reply)
 * until its request has arrived whole.  The reaper shuts down a
 * connection whose clock passes WEB_REQUEST_S: a client that sends a
 * header line now and then holds a slot no longer than that.
 */
struct web_conn {
	bool used;
	int fd;
	bool in;	  /* the request is in (a handler runs, or a stream): no clock */
	int64_t since_ns; /* CLOCK_MONOTONIC when the clock started */
	struct sockaddr_storage peer; /* its address (the port aside): the per-peer limit */
	bool cut;		      /* shut down, not yet closed: counted nowhere */
};

struct web {
	struct webfeed feed;
	struct MHD_Daemon *mhd;
	pthread_mutex_t conn_lock; /* conns: the connections' threads and the reaper */
	struct web_conn conns[WEB_CONNECTIONS + 8];
	pthread_t reaper;
	_Atomic bool reaper_quit;
	char listen[128]; /* as printed */
	bool allow_control;
	gid_t group;
	char group_name[64];
	int n_exp;
	char exp_name[WEB_EXP_MAX][CFG_NAME_MAX];
	char exp_file[WEB_EXP_MAX][PATH_MAX];
	pthread_mutex_t ctl_lock; /* one command at a time: client_request is not reentrant */
};

/* libmicrohttpd's callbacks for a connection's life (webconn.c). */
void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
		  enum MHD_RequestTerminationCode toe);
void on_connection(void *cls, struct MHD_Connection *c, void **ctx,
		   enum MHD_ConnectionNotificationCode toe);
void *reaper_main(void *arg);

/* Why the request on @c (@method: the handler's) is refused unread, or NULL (webreq.c). */
const char *request_ambiguity(struct MHD_Connection *c, const char *method);

#endif
