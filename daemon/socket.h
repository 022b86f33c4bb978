/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * socket.h - the daemon's socket: a Unix stream socket speaking
 * line-delimited JSON (daemon/protocol.h, docs/socket.md).  One non-RT
 * thread serves every client; it reads the loop only through its
 * published status and telemetry ring, and steers it only through
 * loop_submit / loop_command.  A start's slow work runs on a preparer
 * thread of its own (daemon/starter.c).
 */
#ifndef FLEXRIG_SOCKET_H
#define FLEXRIG_SOCKET_H

#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "config/cfg.h"
#include "daemon/loop.h"
#include "daemon/peer.h"
#include "daemon/protocol.h"

struct sock_client;

/* A start being prepared off the socket thread (parse, observer, profiles, run directory). */
enum prep_state { PREP_IDLE, PREP_BUSY, PREP_DONE };
struct sock_prep {
	pthread_t thread;
	bool thread_started;
	pthread_mutex_t lock;
	pthread_cond_t wake;
	_Atomic int state; /* enum prep_state */
	bool quit;	   /* under lock */
	/* the request, set by the socket thread before PREP_BUSY */
	struct proto_req req;
	int slot; /* the asking client's slot, and its serial there */
	uint64_t serial;
	struct peer who; /* a copy of its credentials */
	int fds[PROTO_FDS_MAX]; /* the descriptors that came with it, the preparer's to close */
	int n_fds;
	int cancel;	 /* 0, or EXP_STOPPED / EXP_SAFE: a stop or safe came meanwhile */
	/* the result, set by the preparer before PREP_DONE */
	struct cfg *cfg;
	struct exp *e; /* NULL: refused, with... */
	int kind; /* 'c' config error (78), 'o' output error (74), 'p' profiles wanted, 'e' other */
	char need[CFG_JOINTS][CFG_PATH_MAX]; /* 'p': the CSV profiles to pass ("" none) */
	char dir[CFG_PATH_MAX];
	char msg[CFG_ERR_MAX + 192];
};

struct sock {
	struct loop *loop;
	const struct cfg *rig;
	int listen_fd;
	char path[108];
	gid_t group; /* peers in this group may command; (gid_t)-1: root only */
	struct sock_client *clients;
	uint64_t pump_cursor; /* this thread's reader of the telemetry ring */
	pthread_t thread;
	bool thread_started;
	_Atomic bool quit; /* set by sock_close or a shutdown request */
	_Atomic bool shutdown_requested;
	/* the last experiment that ended */
	char last_name[CFG_NAME_MAX], last_dir[CFG_PATH_MAX], last_reason[256];
	uint64_t experiments;
	uint64_t started;		  /* experiments handed to the loop */
	uint64_t ended[EXP_SHUTDOWN + 1]; /* experiments collected, by enum exp_end */
	uint64_t runlog_dropped;	  /* records the collected experiments' run logs missed */
	uint64_t bad_requests;		  /* malformed, oversized or unknown lines */
	uint64_t records_dropped;	  /* telemetry not sent to slow subscribers */
	int statm_fd;			  /* /proc/self/statm, for the status's RSS; -1 if none */
	int logged_state;		  /* the loop state last written to the log */
	uint64_t trips;			  /* times the loop was seen entering the tripped state */
	char last_trip[192];		  /* the reason of the latest of them */
	uint64_t logged_idle_overruns;	  /* idle overruns last written to the log */
	int64_t idle_log_ns;		  /* when: at most one such line a minute */
	/* SIGHUP: reload the rig's config from its file, when idle */
	volatile sig_atomic_t *hup;
	bool hup_waiting; /* a SIGHUP came during an experiment: logged, to apply */
	const char *cfg_file;
	const struct cfg_override *over;
	int n_over;
	struct cfg *spare[2]; /* the two buffers a reload alternates between */
	int spare_next;
	struct sock_prep prep;
	uint64_t next_serial; /* of accepted clients */
};

/*
 * sock_open - create the socket at @path (replacing a stale one; refusing
 * if a daemon answers there, or if @path is anything but a socket), mode
 * 0660, group @group_name if it exists.
 * Context: init.  Return: 0 or -errno with @err set.
 */
int sock_open(struct sock *c, struct loop *l, const struct cfg *rig, const char *path,
	      const char *group_name, char *err, size_t errlen);

/* sock_start - serve in a thread of its own.  Context: init.  Return: 0 or -errno. */
int sock_start(struct sock *c);

/* sock_close - stop the thread, finish a running experiment's log, close, unlink.  Context: init.
 */
void sock_close(struct sock *c);

/*
 * sock_collect - finish an experiment that has ended (run log, summary)
 * and remember its result.  Called by the socket thread; also by the
 * main thread after the loop has returned.  Context: non-RT.
 */
void sock_collect(struct sock *c);

#endif
