/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * socket_internal.h - what the socket's files share and nobody else
 * uses: a client's slot, and the steps one file hands to another
 * (daemon/socket.c serves, conn.c buffers, starter.c starts, status.c
 * reports, reload.c reloads).
 */
#ifndef FLEXRIG_SOCKET_INTERNAL_H
#define FLEXRIG_SOCKET_INTERNAL_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "daemon/peer.h"
#include "daemon/protocol.h"
#include "daemon/socket.h"

#define SOCK_CLIENTS_MAX 64	      /* clients at once */
#define SOCK_OUT_MAX	 (512 * 1024) /* a client's unsent output, bytes */

struct sock_client {
	int fd;		  /* -1: free slot */
	struct peer peer; /* from SO_PEERCRED / SO_PEERGROUPS */
	uint64_t serial;  /* which client this slot holds: a start's reply goes to its asker only */
	bool waiting; /* its start is being prepared: its next lines wait, replies stay in order */
	char *held;   /* what came after that start in the same read */
	size_t held_len;
	bool privileged;
	char *in; /* grows as needed up to PROTO_LINE_MAX; freed with the client */
	size_t in_len, in_cap;
	bool discarding; /* skipping the rest of an oversized line */
	char *out;	 /* grows as needed up to SOCK_OUT_MAX; freed with the client */
	size_t out_len, out_cap;
	bool subscribed;
	int decimation;
	uint64_t cursor, lost;
	bool closing; /* close once the output is flushed */
	/* descriptors passed (SCM_RIGHTS) with the bytes read last: the next
	 * start takes them; the next ones passed replace them */
	int fds[PROTO_FDS_MAX];
	int n_fds;
	bool fds_lost; /* more came than fit, or the kernel cut them */
};

/* conn.c: @cl's passed descriptors closed.  Context: the socket thread. */
void conn_close_fds(struct sock_client *cl);

/* conn.c: a client's buffers.  Context: the socket thread. */
bool conn_reserve(char **buf, size_t *cap, size_t need, size_t max);
bool conn_queue_line(struct sock_client *cl, const char *buf, size_t len);
void conn_reply(struct sock_client *cl, json_t *o);
void conn_flush(struct sock_client *cl);
void conn_drop(struct sock_client *cl);
void conn_free(struct sock_client *cl);

/* socket.c: request bytes of @cl, line by line.  Context: the socket thread. */
void sock_feed(struct sock *c, struct sock_client *cl, const char *buf, size_t n);

/* starter.c: the start request, the preparer thread, its result, its end. */
void start_request(struct sock *c, struct sock_client *cl, const struct proto_req *req);
void *prep_main(void *arg);
void finish_start(struct sock *c);
void prep_close(struct sock *c);

/* status.c: the status reply, and the journal's lines on the loop's state. */
json_t *status_json(struct sock *c);
void status_log_state(struct sock *c);
void status_log_idle_overruns(struct sock *c);

/* reload.c: a SIGHUP's reload, when no experiment runs.  Context: the socket thread. */
void sock_reload(struct sock *c);

#endif
