/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * conn.c - a socket client's buffers: input and output grown by use up to
 * bounds, replies queued as lines, output flushed without blocking, the
 * slot freed.  A client that stops reading loses its connection (replies)
 * or its records (telemetry), never the socket thread's time.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "daemon/socket_internal.h"

/*
 * Room for @need bytes in *@buf, doubling from 4 KiB up to @max: buffers
 * are sized by use, not by the worst case, so 64 idle client slots cost
 * nothing and an idle daemon stays small under mlockall.
 */
bool conn_reserve(char **buf, size_t *cap, size_t need, size_t max)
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
bool conn_queue_line(struct sock_client *cl, const char *buf, size_t len)
{
	if (!conn_reserve(&cl->out, &cl->out_cap, cl->out_len + len + 1, SOCK_OUT_MAX))
		return false;
	memcpy(cl->out + cl->out_len, buf, len);
	cl->out[cl->out_len + len] = '\n';
	cl->out_len += len + 1;
	return true;
}

/* A reply must arrive: a client that cannot take one is closed. */
void conn_reply(struct sock_client *cl, json_t *o)
{
	char *s = proto_line(o);

	if (!s || !conn_queue_line(cl, s, strlen(s))) {
		cl->closing = true; /* it has stopped reading its replies */
		cl->out_len = 0;
	}
	free(s);
}

void conn_flush(struct sock_client *cl)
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

void conn_close_fds(struct sock_client *cl)
{
	for (int i = 0; i < cl->n_fds; i++)
		close(cl->fds[i]);
	cl->n_fds = 0;
	cl->fds_lost = false;
}

/* The buffers freed, the slot left as it is. */
void conn_free(struct sock_client *cl)
{
	conn_close_fds(cl);
	free(cl->in);
	free(cl->out);
	free(cl->held);
	cl->in = cl->out = cl->held = NULL;
}

void conn_drop(struct sock_client *cl)
{
	close(cl->fd);
	cl->fd = -1;
	conn_free(cl);
	cl->in_len = cl->out_len = cl->in_cap = cl->out_cap = cl->held_len = 0;
	cl->subscribed = cl->discarding = cl->closing = cl->waiting = false;
}
