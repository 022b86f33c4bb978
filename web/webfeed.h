/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webfeed.h - the `flexrig web` process's side of flexrigd: one control-
 * socket connection (subscribe at every tick, status polls), re-dialled
 * whenever the daemon goes away, and a broadcast ring of tick records as
 * Server-Sent Events that every browser stream reads with a cursor of its
 * own.  A stream that falls a whole ring behind loses the oldest records
 * and is told how many; nothing a browser does can stall the feed.  The
 * daemon's status and the state of the connection to it are not history:
 * a stream gets the latest of each whenever it changed.  No HTTP here
 * (web/web.c).
 */
#ifndef FLEXRIG_WEBFEED_H
#define FLEXRIG_WEBFEED_H

#include <jansson.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#define WEBFEED_SLOTS	    2048 /* default records kept: about 20 s at 100 Hz */
#define WEBFEED_SLOTS_MIN   64
#define WEBFEED_SLOTS_MAX   65536
#define WEBFEED_EVENT_MAX   1024 /* one record as an event, bytes (they are 300-600) */
#define WEBFEED_STATUS_MAX  8192 /* the status event, bytes */
#define WEBFEED_STREAMS_MAX 32	 /* browser streams at once */
#define WEBFEED_STATUS_MS   250	 /* status poll period */
#define WEBFEED_SILENT_MS   2000 /* no record for this long: the daemon is not answering */

/* One browser stream's place in the ring. */
struct webfeed_cursor {
	bool used;
	uint64_t next;			   /* next record to send */
	uint64_t lost;			   /* records it was too slow for */
	uint64_t sent;			   /* records sent */
	uint64_t status_seen, daemon_seen; /* versions of each it has sent */
	int64_t since_ns;		   /* CLOCK_MONOTONIC when it connected */
	char peer[64];			   /* address:port, for /api/stats */
};

struct webfeed_slot {
	uint64_t seq; /* event number */
	size_t len;
	char text[WEBFEED_EVENT_MAX];
};

struct webfeed {
	char sock[108];		   /* flexrigd's socket */
	pthread_mutex_t lock;	   /* everything below; held only to copy */
	pthread_cond_t more;	   /* broadcast on every change, and on quit */
	struct webfeed_slot *ring; /* n_slots */
	uint64_t n_slots;
	uint64_t head; /* records published */
	struct webfeed_cursor streams[WEBFEED_STREAMS_MAX];
	/* the latest of each, as events, and how often each changed */
	char status[WEBFEED_STATUS_MAX];
	size_t status_len;
	uint64_t status_seq;
	char status_raw[WEBFEED_STATUS_MAX]; /* the same reply as JSON, for /metrics */
	size_t status_raw_len;		     /* 0: none from the daemon connected now */
	char daemon[1024];
	size_t daemon_len;
	uint64_t daemon_seq;
	bool connected;		/* to flexrigd */
	uid_t daemon_uid;	/* SO_PEERCRED of the daemon, valid while connected */
	uint64_t records;	/* records received from the daemon */
	uint64_t upstream_lost; /* loop ticks the daemon did not send us */
	uint64_t connects;	/* successful dials */
	uint64_t streams_lost;	/* events lost by slow streams, all time */
	uint64_t last_loop_tick;
	bool have_tick;
	_Atomic bool quit;
	pthread_t thread;
	bool started;
};

/*
 * webfeed_init - the ring of @slots events and the locks, for the daemon
 * at @sock.  The ring is both what a new page starts with and how far a
 * stream may fall behind before it loses events.
 * Context: init.  Return: 0 or -errno with @err set.
 */
int webfeed_init(struct webfeed *f, const char *sock, unsigned slots, char *err, size_t errlen);

/* webfeed_start - dial and follow flexrigd in a thread of its own.  Context: init.  Return: 0 or
 * -errno. */
int webfeed_start(struct webfeed *f);

/* webfeed_stop - end the thread and wake every waiting stream.  Context: init. */
void webfeed_stop(struct webfeed *f);

/* webfeed_free - after webfeed_stop.  Context: init. */
void webfeed_free(struct webfeed *f);

/*
 * webfeed_attach - a cursor for a new stream, at the oldest record kept
 * (a new page starts with the last seconds already drawn).  @peer names
 * it in the stats.  Context: any.  Return: the cursor, or NULL if
 * WEBFEED_STREAMS_MAX streams are open.
 */
struct webfeed_cursor *webfeed_attach(struct webfeed *f, const char *peer);

/* webfeed_detach - the stream has ended.  Context: any. */
void webfeed_detach(struct webfeed *f, struct webfeed_cursor *c);

/*
 * webfeed_read - what @c has not had yet, as whole events into @buf: the
 * connection state ("daemon") if it changed, an "event: lost" if the
 * cursor was overtaken (it then resumes at the oldest record kept), the
 * records, and the latest "status" if it changed.  Waits up to @wait_ms
 * for something if there is nothing.
 * Context: a stream's own thread (it may block).  Return: bytes written,
 * 0 after @wait_ms with nothing new, or -ESHUTDOWN once the feed stops.
 */
ssize_t webfeed_read(struct webfeed *f, struct webfeed_cursor *c, char *buf, size_t max,
		     int wait_ms);

/*
 * webfeed_daemon_uid - the uid flexrigd runs as, from its socket.
 * Context: any.  Return: true if connected (*@uid set).
 */
bool webfeed_daemon_uid(struct webfeed *f, uid_t *uid);

/*
 * webfeed_status - the latest status reply of the daemon connected now
 * (with "web" added), as JSON text into @buf.  Context: any.  Return: its
 * length, or 0 if there is none (not connected, no reply yet, @cap too small).
 */
size_t webfeed_status(struct webfeed *f, char *buf, size_t cap);

/* webfeed_stats - the feed and every stream, as JSON (caller owns it).  Context: any. */
json_t *webfeed_stats(struct webfeed *f);

enum webfeed_line {
	WEBFEED_LINE_OTHER,  /* a reply we do not forward, or not JSON */
	WEBFEED_LINE_RECORD, /* a tick record: event "rec", forwarded as it came */
	WEBFEED_LINE_STATUS, /* a status reply: event "status", with "web" counters added */
};

/*
 * webfeed_take_line - what the feed does with one line from flexrigd;
 * gaps in the records' loop_tick are counted as upstream_lost.  Exposed
 * for the unit tests.  Context: the feed's thread.  Return: what it was.
 */
enum webfeed_line webfeed_take_line(struct webfeed *f, const char *line, size_t len);

#endif
