/*
 * control.h - the daemon's control socket: a Unix stream socket speaking
 * line-delimited JSON.  One non-RT thread serves every client; it reads
 * the loop only through its published status and telemetry ring, and
 * steers it only through loop_submit / loop_command.
 *
 * Requests: {"cmd": "status" | "start" | "stop" | "safe" | "reset" |
 * "subscribe" | "shutdown", ...}.  Every reply has "ok": true, or
 * "ok": false with an "error" a person can act on.
 */
#ifndef FLEXRIG_CONTROL_H
#define FLEXRIG_CONTROL_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <signal.h>
#include <sys/types.h>

#include "config/cfg.h"
#include "daemon/loop.h"

#define CTL_LINE_MAX 65536       /* longest request line, bytes */
#define CTL_CLIENTS_MAX 64       /* clients at once */
#define CTL_OUT_MAX (512 * 1024) /* a client's unsent output, bytes */
#define CTL_SET_MAX 32           /* overrides in one start request */

enum ctl_op {
	CTL_STATUS,
	CTL_START,
	CTL_STOP,
	CTL_SAFE,
	CTL_RESET,
	CTL_SUBSCRIBE,
	CTL_SHUTDOWN,
};

/* A parsed request. */
struct ctl_req {
	enum ctl_op op;
	char file[CFG_PATH_MAX]; /* start: the experiment file, absolute */
	char out[CFG_PATH_MAX];  /* start: run directory; "" = the daemon's choice */
	int decimation;          /* subscribe: every Nth tick, >= 1 */
	int n_set;               /* start: overrides */
	char set_key[CTL_SET_MAX][128];
	char set_val[CTL_SET_MAX][128];
};

/*
 * ctl_parse - one request line (no newline) into @req.
 * Context: non-RT.  Return: 0, or -EINVAL with a message for the client in @err.
 */
int ctl_parse(const char *line, size_t len, struct ctl_req *req, char *err, size_t errlen);

/* true if @op moves the arm or changes the daemon's state.  Context: any. */
bool ctl_op_privileged(enum ctl_op op);

struct ctl_client;

/* A start being prepared off the control thread (parse, observer, profiles, run directory). */
enum prep_state { PREP_IDLE, PREP_BUSY, PREP_DONE };
struct ctl_prep {
	pthread_t thread;
	bool thread_started;
	pthread_mutex_t lock;
	pthread_cond_t wake;
	_Atomic int state;        /* enum prep_state */
	bool quit;                /* under lock */
	/* the request, set by the control thread before PREP_BUSY */
	struct ctl_req req;
	int slot;                 /* the asking client's slot, and its serial there */
	uint64_t serial;
	struct ctl_client *who;   /* a copy of its credentials */
	int cancel;               /* 0, or EXP_STOPPED / EXP_SAFE: a stop or safe came meanwhile */
	/* the result, set by the preparer before PREP_DONE */
	struct cfg *cfg;
	struct exp *e;            /* NULL: refused, with... */
	int kind;                 /* 'c' config error (78), 'o' output error (74), 'e' other */
	char dir[CFG_PATH_MAX];
	char msg[CFG_ERR_MAX + 192];
};

struct ctl {
	struct loop *loop;
	const struct cfg *rig;
	int listen_fd;
	char path[108];
	gid_t group;          /* peers in this group may command; (gid_t)-1: root only */
	struct ctl_client *clients;
	uint64_t pump_cursor; /* this thread's reader of the telemetry ring */
	pthread_t thread;
	bool thread_started;
	_Atomic bool quit;    /* set by ctl_close or a shutdown request */
	_Atomic bool shutdown_requested;
	/* the last experiment that ended */
	char last_name[CFG_NAME_MAX], last_dir[CFG_PATH_MAX], last_reason[256];
	uint64_t experiments;
	uint64_t started;         /* experiments handed to the loop */
	uint64_t ended[EXP_SHUTDOWN + 1]; /* experiments collected, by enum exp_end */
	uint64_t runlog_dropped;  /* records the collected experiments' run logs missed */
	uint64_t bad_requests; /* malformed, oversized or unknown lines */
	uint64_t records_dropped; /* telemetry not sent to slow subscribers */
	int statm_fd;             /* /proc/self/statm, for the status's RSS; -1 if none */
	int logged_state;         /* the loop state last written to the log */
	uint64_t trips;           /* times the loop was seen entering the tripped state */
	char last_trip[192];      /* the reason of the latest of them */
	uint64_t logged_idle_overruns; /* idle overruns last written to the log */
	int64_t idle_log_ns;      /* when: at most one such line a minute */
	/* SIGHUP: reload the rig's config from its file, when idle */
	volatile sig_atomic_t *hup;
	bool hup_waiting;         /* a SIGHUP came during an experiment: logged, to apply */
	const char *cfg_file;
	const struct cfg_override *over;
	int n_over;
	struct cfg *spare[2];     /* the two buffers a reload alternates between */
	int spare_next;
	struct ctl_prep prep;
	uint64_t next_serial;     /* of accepted clients */
};

/*
 * ctl_open - create the socket at @path (replacing a stale one; refusing
 * if a daemon answers there, or if @path is anything but a socket), mode
 * 0660, group @group_name if it exists.
 * Context: init.  Return: 0 or -errno with @err set.
 */
int ctl_open(struct ctl *c, struct loop *l, const struct cfg *rig, const char *path,
	     const char *group_name, char *err, size_t errlen);

/* ctl_start - serve in a thread of its own.  Context: init.  Return: 0 or -errno. */
int ctl_start(struct ctl *c);

/* ctl_close - stop the thread, finish a running experiment's log, close, unlink.  Context: init. */
void ctl_close(struct ctl *c);

/*
 * ctl_collect - finish an experiment that has ended (run log, summary)
 * and remember its result.  Called by the control thread; also by the
 * main thread after the loop has returned.  Context: non-RT.
 */
void ctl_collect(struct ctl *c);

#endif
