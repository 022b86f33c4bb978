/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webfeed.c - flexrigd's telemetry, fanned out to browser streams.  One
 * thread dials the socket, subscribes at every tick, polls status
 * four times a second and turns each line into an SSE event in a ring;
 * streams copy events out under a mutex that nobody holds for longer than
 * a copy.  Re-dials every half second while the daemon is gone.
 */
#include <errno.h>
#include <jansson.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "cli/client.h"
#include "config/errmsg.h"
#include "hal/clock.h"
#include "web/webfeed.h"

#define FEED_BUF  (1 << 20) /* longest line kept from the daemon */
#define REDIAL_MS 500

/* "event: NAME\ndata: DATA\n\n" into @buf; 0 if it does not fit. */
static size_t format_event(char *buf, size_t cap, const char *name, const char *data, size_t len)
{
	int head = snprintf(buf, cap, "event: %s\ndata: ", name);

	if (head < 0 || (size_t)head + len + 2 >= cap || memchr(data, '\n', len) ||
	    memchr(data, '\r', len))
		return 0;
	memcpy(buf + head, data, len);
	memcpy(buf + head + len, "\n\n", 2);
	return (size_t)head + len + 2;
}

/* Append a record to the ring.  Lock held. */
static int publish_locked(struct webfeed *f, const char *data, size_t len)
{
	struct webfeed_slot *s = &f->ring[f->head % f->n_slots];
	size_t n = format_event(s->text, sizeof(s->text), "rec", data, len);

	if (!n)
		return -EMSGSIZE;
	s->len = n;
	s->seq = f->head++;
	pthread_cond_broadcast(&f->more);
	return 0;
}

/* Replace the latest event of a kind, for every stream to pick up.  Lock held. */
static void latest_locked(struct webfeed *f, char *buf, size_t cap, size_t *len, uint64_t *seq,
			  const char *name, const char *data, size_t dlen)
{
	size_t n = format_event(buf, cap, name, data, dlen);

	if (!n)
		return;
	*len = n;
	(*seq)++;
	pthread_cond_broadcast(&f->more);
}

/* The "daemon" event: are we connected to flexrigd, and does it send. */
static void set_daemon(struct webfeed *f, bool connected, bool answering, const char *error)
{
	json_t *o = json_pack("{s:b, s:b, s:s}", "connected", connected, "answering", answering,
			      "socket", f->sock);
	char *s;

	if (error)
		json_object_set_new(o, "error", json_string(error));
	s = json_dumps(o, JSON_COMPACT);
	json_decref(o);
	if (!s)
		return;
	pthread_mutex_lock(&f->lock);
	f->connected = connected;
	if (!connected)
		f->status_len = f->status_raw_len = 0; /* the last status was the old daemon's */
	latest_locked(f, f->daemon, sizeof(f->daemon), &f->daemon_len, &f->daemon_seq, "daemon", s,
		      strlen(s));
	pthread_mutex_unlock(&f->lock);
	free(s);
}

enum webfeed_line webfeed_take_line(struct webfeed *f, const char *line, size_t len)
{
	json_t *o = json_loadb(line, len, 0, NULL), *lt;
	enum webfeed_line kind = WEBFEED_LINE_OTHER;

	if (!json_is_object(o))
		goto out;
	if (json_object_get(o, "ok")) {
		/* a status reply; the subscribe reply and errors are not forwarded */
		if (!json_is_true(json_object_get(o, "ok")) || !json_object_get(o, "state") ||
		    !json_object_get(o, "loop_tick"))
			goto out;
		pthread_mutex_lock(&f->lock);
		int streams = 0;
		for (int i = 0; i < WEBFEED_STREAMS_MAX; i++)
			streams += f->streams[i].used;
		json_object_set_new(o, "web",
				    json_pack("{s:i, s:I, s:I, s:I}", "streams", streams,
					      "streams_lost", (json_int_t)f->streams_lost,
					      "upstream_lost", (json_int_t)f->upstream_lost,
					      "records", (json_int_t)f->records));
		char *s = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));
		if (s) {
			latest_locked(f, f->status, sizeof(f->status), &f->status_len,
				      &f->status_seq, "status", s, strlen(s));
			size_t n = strlen(s);
			f->status_raw_len = n < sizeof(f->status_raw) ? n : 0;
			if (f->status_raw_len)
				memcpy(f->status_raw, s, n);
		}
		pthread_mutex_unlock(&f->lock);
		free(s);
		kind = WEBFEED_LINE_STATUS;
		goto out;
	}
	lt = json_object_get(o, "loop_tick");
	if (!json_is_integer(lt) || json_integer_value(lt) < 0)
		goto out;
	uint64_t tick = (uint64_t)json_integer_value(lt);
	pthread_mutex_lock(&f->lock);
	/* the daemon drops records for a subscriber that reads too slowly: us */
	if (f->have_tick && tick > f->last_loop_tick + 1)
		f->upstream_lost += tick - f->last_loop_tick - 1;
	f->last_loop_tick = tick;
	f->have_tick = true;
	f->records++;
	/* as it came: one line of compact JSON from the daemon */
	publish_locked(f, line, len);
	pthread_mutex_unlock(&f->lock);
	kind = WEBFEED_LINE_RECORD;
out:
	json_decref(o);
	return kind;
}

static bool say(int fd, const char *line)
{
	size_t n = strlen(line);

	return send(fd, line, n, MSG_NOSIGNAL) == (ssize_t)n;
}

/* Follow one connection until it ends; @why says how. */
static void follow(struct webfeed *f, int fd, char *buf, char *why, size_t whylen)
{
	struct ucred cr;
	socklen_t crlen = sizeof(cr);
	size_t len = 0;
	int64_t now = mono_ns(), next_status = now, last_rec = now;
	bool answering = true;

	if (!say(fd, "{\"cmd\":\"subscribe\",\"decimation\":1}\n")) {
		errmsg(why, whylen, "flexrigd closed the connection");
		return;
	}
	pthread_mutex_lock(&f->lock);
	f->daemon_uid = getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &crlen) ? (uid_t)-1 : cr.uid;
	f->have_tick = false;
	f->connects++;
	pthread_mutex_unlock(&f->lock);
	set_daemon(f, true, true, NULL);

	while (!atomic_load(&f->quit)) {
		struct pollfd pfd = {.fd = fd, .events = POLLIN};
		int64_t wait_ms;

		now = mono_ns();
		if (now >= next_status) {
			if (!say(fd, "{\"cmd\":\"status\"}\n")) {
				errmsg(why, whylen, "flexrigd closed the connection");
				return;
			}
			next_status = now + (int64_t)WEBFEED_STATUS_MS * 1000000;
		}
		wait_ms = (next_status - now) / 1000000 + 1;
		if (wait_ms > 100)
			wait_ms = 100; /* notice quit soon */
		if (poll(&pfd, 1, (int)wait_ms) < 0 && errno != EINTR) {
			errmsg(why, whylen, "poll: %s", strerror(errno));
			return;
		}
		if (pfd.revents & (POLLIN | POLLHUP | POLLERR)) {
			ssize_t n = recv(fd, buf + len, FEED_BUF - len, MSG_DONTWAIT);
			if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
				errmsg(why, whylen,
				       n == 0 ? "flexrigd closed the connection"
					      : "lost the connection to flexrigd: %s",
				       strerror(errno));
				return;
			}
			if (n > 0)
				len += (size_t)n;
			char *p = buf, *nl;
			while ((nl = memchr(p, '\n', len - (size_t)(p - buf)))) {
				if (webfeed_take_line(f, p, (size_t)(nl - p)) ==
				    WEBFEED_LINE_RECORD)
					last_rec = mono_ns();
				p = nl + 1;
			}
			len -= (size_t)(p - buf);
			memmove(buf, p, len);
			if (len == FEED_BUF) /* a line longer than we keep */
				len = 0;
		}
		now = mono_ns();
		if (answering && now - last_rec > (int64_t)WEBFEED_SILENT_MS * 1000000) {
			answering = false;
			set_daemon(f, true, false,
				   "no telemetry from flexrigd for 2 s (its loop may "
				   "be stuck)");
		} else if (!answering && now - last_rec < (int64_t)WEBFEED_SILENT_MS * 1000000) {
			answering = true;
			set_daemon(f, true, true, NULL);
		}
	}
	errmsg(why, whylen, "flexrig web is shutting down");
}

static void *feed_main(void *arg)
{
	struct webfeed *f = arg;
	char err[512], last[512] = "";
	char *buf = malloc(FEED_BUF);

	if (!buf) {
		set_daemon(f, false, false, "flexrig web: out of memory");
		return NULL;
	}
	while (!atomic_load(&f->quit)) {
		int fd = client_connect(f->sock, err, sizeof(err));

		if (fd >= 0) {
			follow(f, fd, buf, err, sizeof(err));
			close(fd);
			if (atomic_load(&f->quit))
				break;
		}
		/* one event per change of reason, not one per attempt */
		if (fd >= 0 || strcmp(err, last))
			set_daemon(f, false, false, err);
		snprintf(last, sizeof(last), "%s", fd >= 0 ? "" : err);
		for (int i = 0; i < REDIAL_MS / 50 && !atomic_load(&f->quit); i++) {
			struct timespec ts = {0, 50 * 1000 * 1000};
			nanosleep(&ts, NULL);
		}
	}
	free(buf);
	return NULL;
}

int webfeed_init(struct webfeed *f, const char *sock, unsigned slots, char *err, size_t errlen)
{
	pthread_condattr_t ca;

	memset(f, 0, sizeof(*f));
	if (strlen(sock) >= sizeof(f->sock)) {
		errmsg(err, errlen, "socket path too long: %s", sock);
		return -ENAMETOOLONG;
	}
	snprintf(f->sock, sizeof(f->sock), "%s", sock);
	if (slots < WEBFEED_SLOTS_MIN || slots > WEBFEED_SLOTS_MAX) {
		errmsg(err, errlen, "a backlog of %u events is outside [%d, %d]", slots,
		       WEBFEED_SLOTS_MIN, WEBFEED_SLOTS_MAX);
		return -EINVAL;
	}
	f->n_slots = slots;
	f->ring = calloc(slots, sizeof(*f->ring)); /* pages are touched as the ring fills */
	if (!f->ring) {
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	pthread_mutex_init(&f->lock, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&f->more, &ca);
	pthread_condattr_destroy(&ca);
	/* until the thread has dialled once */
	static const char data[] =
	    "{\"connected\":false,\"answering\":false,\"error\":\"connecting\"}";
	f->daemon_len = format_event(f->daemon, sizeof(f->daemon), "daemon", data, strlen(data));
	f->daemon_seq = 1;
	return 0;
}

int webfeed_start(struct webfeed *f)
{
	int ret = pthread_create(&f->thread, NULL, feed_main, f);

	if (ret)
		return -ret;
	f->started = true;
	return 0;
}

void webfeed_stop(struct webfeed *f)
{
	atomic_store(&f->quit, true);
	pthread_mutex_lock(&f->lock);
	pthread_cond_broadcast(&f->more);
	pthread_mutex_unlock(&f->lock);
	if (f->started)
		pthread_join(f->thread, NULL);
	f->started = false;
}

void webfeed_free(struct webfeed *f)
{
	free(f->ring);
	f->ring = NULL;
	pthread_cond_destroy(&f->more);
	pthread_mutex_destroy(&f->lock);
}

static uint64_t oldest_locked(const struct webfeed *f)
{
	return f->head > f->n_slots ? f->head - f->n_slots : 0;
}

struct webfeed_cursor *webfeed_attach(struct webfeed *f, const char *peer)
{
	struct webfeed_cursor *c = NULL;

	pthread_mutex_lock(&f->lock);
	for (int i = 0; i < WEBFEED_STREAMS_MAX; i++) {
		if (!f->streams[i].used) {
			c = &f->streams[i];
			memset(c, 0, sizeof(*c));
			c->used = true;
			c->next = oldest_locked(f);
			c->since_ns = mono_ns();
			snprintf(c->peer, sizeof(c->peer), "%s", peer ? peer : "");
			break;
		}
	}
	pthread_mutex_unlock(&f->lock);
	return c;
}

void webfeed_detach(struct webfeed *f, struct webfeed_cursor *c)
{
	pthread_mutex_lock(&f->lock);
	c->used = false;
	pthread_mutex_unlock(&f->lock);
}

ssize_t webfeed_read(struct webfeed *f, struct webfeed_cursor *c, char *buf, size_t max,
		     int wait_ms)
{
	struct timespec until;
	size_t n = 0;
	uint64_t oldest;

	clock_gettime(CLOCK_MONOTONIC, &until);
	until.tv_sec += wait_ms / 1000;
	until.tv_nsec += (long)(wait_ms % 1000) * 1000000;
	if (until.tv_nsec >= 1000000000) {
		until.tv_sec++;
		until.tv_nsec -= 1000000000;
	}
	pthread_mutex_lock(&f->lock);
	while (!atomic_load(&f->quit) && c->next >= f->head && c->daemon_seen == f->daemon_seq &&
	       c->status_seen == f->status_seq)
		if (pthread_cond_timedwait(&f->more, &f->lock, &until) == ETIMEDOUT)
			break;
	if (atomic_load(&f->quit)) {
		pthread_mutex_unlock(&f->lock);
		return -ESHUTDOWN;
	}
	if (c->daemon_seen != f->daemon_seq) {
		if (f->daemon_len <= max) {
			memcpy(buf, f->daemon, f->daemon_len);
			n = f->daemon_len;
		}
		c->daemon_seen = f->daemon_seq;
	}
	oldest = oldest_locked(f);
	if (c->next < oldest) {
		uint64_t missed = oldest - c->next;
		int k = snprintf(
		    buf + n, max - n, "event: lost\ndata: {\"lost\":%llu,\"total\":%llu}\n\n",
		    (unsigned long long)missed, (unsigned long long)(c->lost + missed));
		if (k < 0 || (size_t)k >= max - n) {
			pthread_mutex_unlock(&f->lock);
			return (ssize_t)n;
		}
		n += (size_t)k;
		c->lost += missed;
		f->streams_lost += missed;
		c->next = oldest;
	}
	while (c->next < f->head) {
		const struct webfeed_slot *s = &f->ring[c->next % f->n_slots];
		if (n + s->len > max) {
			if (n == 0) { /* cannot ever fit: skip it rather than spin */
				c->lost++;
				f->streams_lost++;
				c->next++;
				continue;
			}
			break;
		}
		memcpy(buf + n, s->text, s->len);
		n += s->len;
		c->next++;
		c->sent++;
	}
	/* the status last: it is the newest thing said (none while disconnected) */
	if (c->status_seen != f->status_seq && n + f->status_len <= max) {
		memcpy(buf + n, f->status, f->status_len);
		n += f->status_len;
		c->status_seen = f->status_seq;
	} else if (c->status_seen != f->status_seq && n == 0) {
		c->status_seen = f->status_seq; /* cannot fit even alone: never mind it */
	}
	pthread_mutex_unlock(&f->lock);
	return (ssize_t)n;
}

bool webfeed_daemon_uid(struct webfeed *f, uid_t *uid)
{
	bool ok;

	pthread_mutex_lock(&f->lock);
	ok = f->connected && f->daemon_uid != (uid_t)-1;
	*uid = f->daemon_uid;
	pthread_mutex_unlock(&f->lock);
	return ok;
}

size_t webfeed_status(struct webfeed *f, char *buf, size_t cap)
{
	size_t n;

	pthread_mutex_lock(&f->lock);
	n = f->connected && f->status_raw_len < cap ? f->status_raw_len : 0;
	memcpy(buf, f->status_raw, n);
	pthread_mutex_unlock(&f->lock);
	return n;
}

json_t *webfeed_stats(struct webfeed *f)
{
	json_t *o, *streams = json_array();
	int64_t now = mono_ns();

	pthread_mutex_lock(&f->lock);
	uint64_t oldest = oldest_locked(f);
	for (int i = 0; i < WEBFEED_STREAMS_MAX; i++) {
		const struct webfeed_cursor *c = &f->streams[i];
		if (!c->used)
			continue;
		/* what it has lost, counting what it will find overwritten */
		uint64_t pending = c->next < oldest ? oldest - c->next : 0;
		json_array_append_new(
		    streams, json_pack("{s:s, s:I, s:I, s:I, s:f}", "peer", c->peer, "lag",
				       (json_int_t)(f->head - c->next), "lost",
				       (json_int_t)(c->lost + pending), "sent", (json_int_t)c->sent,
				       "age_s", (double)(now - c->since_ns) * 1e-9));
	}
	o = json_pack("{s:{s:b, s:s, s:I, s:I, s:I}, s:I, s:i, s:I, s:o}", "daemon", "connected",
		      f->connected, "socket", f->sock, "connects", (json_int_t)f->connects,
		      "records", (json_int_t)f->records, "upstream_lost",
		      (json_int_t)f->upstream_lost, "events", (json_int_t)f->head, "slots",
		      (int)f->n_slots, "streams_lost", (json_int_t)f->streams_lost, "streams",
		      streams);
	pthread_mutex_unlock(&f->lock);
	return o;
}
