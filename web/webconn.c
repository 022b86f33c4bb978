/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webconn.c - who may hold a connection to `flexrig web`: the table of
 * open connections, a per-address and a global limit on requests not yet
 * arrived whole (the oldest is cut first, so that one slow peer on
 * loopback cannot starve the others), and the reaper thread that shuts
 * down a connection whose request takes longer than WEB_REQUEST_S.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "hal/clock.h"
#include "web/web_internal.h"

void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
		  enum MHD_RequestTerminationCode toe)
{
	struct web *w = cls;
	const union MHD_ConnectionInfo *ci =
	    MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
	struct web_conn *wc = ci ? ci->socket_context : NULL;

	(void)toe;
	free(*con_cls); /* a POST's body, or NULL */
	*con_cls = NULL;
	if (wc) { /* kept alive: the next request has WEB_REQUEST_S from here */
		pthread_mutex_lock(&w->conn_lock);
		wc->in = false;
		wc->since_ns = mono_ns();
		pthread_mutex_unlock(&w->conn_lock);
	}
}

/* The same address, the port aside. */
static bool same_peer(const struct sockaddr_storage *a, const struct sockaddr_storage *b)
{
	if (a->ss_family != b->ss_family)
		return false;
	if (a->ss_family == AF_INET)
		return !memcmp(&((const struct sockaddr_in *)a)->sin_addr,
			       &((const struct sockaddr_in *)b)->sin_addr, sizeof(struct in_addr));
	if (a->ss_family == AF_INET6)
		return !memcmp(&((const struct sockaddr_in6 *)a)->sin6_addr,
			       &((const struct sockaddr_in6 *)b)->sin6_addr,
			       sizeof(struct in6_addr));
	return true;
}

/* @wc's connection shut down: its own thread sees the end and closes it. */
static void cut(struct web_conn *wc)
{
	shutdown(wc->fd, SHUT_RDWR);
	wc->in = wc->cut = true; /* once */
}

/*
 * Room for the new connection @nc, under conn_lock: past WEB_UNFINISHED
 * requests not yet arrived whole (from anyone), or past WEB_PER_PEER
 * connections from its address, the oldest unfinished one (of all, or of
 * that address) is cut; a peer at its limit with no unfinished request
 * (all streams) has @nc refused.  On loopback every client is the same
 * peer: the half-sent requests of one are cut, the others are served.
 */
static void make_room(struct web *w, struct web_conn *nc)
{
	struct web_conn *old_all = NULL, *old_peer = NULL;
	int unfinished = 0, peer = 0;

	for (size_t i = 0; i < sizeof(w->conns) / sizeof(w->conns[0]); i++) {
		struct web_conn *wc = &w->conns[i];
		bool mine;

		if (!wc->used || wc->cut || wc == nc)
			continue;
		mine = same_peer(&wc->peer, &nc->peer);
		peer += mine;
		if (wc->in)
			continue;
		unfinished++;
		if (!old_all || wc->since_ns < old_all->since_ns)
			old_all = wc;
		if (mine && (!old_peer || wc->since_ns < old_peer->since_ns))
			old_peer = wc;
	}
	if (peer >= WEB_PER_PEER) {
		if (old_peer) {
			if (old_peer == old_all)
				old_all = NULL;
			cut(old_peer);
			unfinished--;
		} else {
			cut(nc);
			return;
		}
	}
	if (unfinished >= WEB_UNFINISHED && old_all)
		cut(old_all);
}

void on_connection(void *cls, struct MHD_Connection *c, void **ctx,
		   enum MHD_ConnectionNotificationCode toe)
{
	struct web *w = cls;
	const union MHD_ConnectionInfo *fi;
	struct web_conn *wc = *ctx;
	int sz = WEB_SNDBUF;

	if (toe == MHD_CONNECTION_NOTIFY_CLOSED) {
		if (wc) {
			pthread_mutex_lock(&w->conn_lock);
			wc->used = false;
			pthread_mutex_unlock(&w->conn_lock);
		}
		*ctx = NULL;
		return;
	}
	fi = MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
	if (!fi)
		return;
	/* a tab that stops reading holds at most this much, then loses records */
	setsockopt(fi->connect_fd, SOL_SOCKET, SO_SNDBUF, &sz, sizeof(sz));
	/* its request clock starts now */
	pthread_mutex_lock(&w->conn_lock);
	for (size_t i = 0; i < sizeof(w->conns) / sizeof(w->conns[0]); i++)
		if (!w->conns[i].used) {
			const union MHD_ConnectionInfo *ai =
			    MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);

			w->conns[i] =
			    (struct web_conn){true, fi->connect_fd, false, mono_ns(), {0}, false};
			if (ai && ai->client_addr)
				memcpy(&w->conns[i].peer, ai->client_addr,
				       ai->client_addr->sa_family == AF_INET6
					   ? sizeof(struct sockaddr_in6)
					   : sizeof(struct sockaddr_in));
			*ctx = &w->conns[i];
			make_room(w, &w->conns[i]);
			break;
		}
	pthread_mutex_unlock(&w->conn_lock);
}

/*
 * Once a second: a connection whose request has not arrived whole within
 * WEB_REQUEST_S is shut down; its own thread then sees the end of the
 * stream and closes it as any other.
 */
void *reaper_main(void *arg)
{
	struct web *w = arg;
	const struct timespec second = {1, 0};

	while (!atomic_load(&w->reaper_quit)) {
		int64_t now = mono_ns();

		pthread_mutex_lock(&w->conn_lock);
		for (size_t i = 0; i < sizeof(w->conns) / sizeof(w->conns[0]); i++) {
			struct web_conn *wc = &w->conns[i];

			if (wc->used && !wc->in &&
			    now - wc->since_ns > (int64_t)WEB_REQUEST_S * 1000000000)
				cut(wc);
		}
		pthread_mutex_unlock(&w->conn_lock);
		nanosleep(&second, NULL);
	}
	return NULL;
}
