/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * protocol.h - the socket's wire format (docs/socket.md): a request line
 * parsed into a struct proto_req, and the JSON of the replies and the
 * telemetry records.  Requests: {"cmd": "status" | "start" | "stop" |
 * "safe" | "reset" | "subscribe" | "shutdown", ...}.  Every reply has
 * "ok": true, or "ok": false with an "error" a person can act on.
 */
#ifndef FLEXRIG_PROTOCOL_H
#define FLEXRIG_PROTOCOL_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "config/cfg.h"
#include "daemon/record.h"

#define PROTO_LINE_MAX 65536 /* longest request line, bytes */
#define PROTO_SET_MAX  32    /* overrides in one start request */

enum proto_op {
	PROTO_STATUS,
	PROTO_START,
	PROTO_STOP,
	PROTO_SAFE,
	PROTO_RESET,
	PROTO_SUBSCRIBE,
	PROTO_SHUTDOWN,
};

#define PROTO_FDS_MAX                                                                              \
	4 /* descriptors with one request: the file, two CSV profiles, the run dir                 \
	   */

/* A parsed request. */
struct proto_req {
	enum proto_op op;
	char file[CFG_PATH_MAX]; /* start: the experiment file's absolute name, as the client has it
				  */
	char cwd[CFG_PATH_MAX];	 /* start: the client's directory, the base of --set paths */
	/* start: indices into the descriptors passed with the line (SCM_RIGHTS), -1: none */
	int file_fd, out_fd, csv_fd[CFG_JOINTS];
	int decimation;		 /* subscribe: every Nth tick, >= 1 */
	int n_set;		 /* start: overrides */
	char set_key[PROTO_SET_MAX][128];
	char set_val[PROTO_SET_MAX][128];
};

/*
 * proto_parse - one request line (no newline) into @req.
 * Context: non-RT.  Return: 0, or -EINVAL with a message for the client in @err.
 */
int proto_parse(const char *line, size_t len, struct proto_req *req, char *err, size_t errlen);

/* true if @op moves the arm or changes the daemon's state.  Context: any. */
bool proto_op_privileged(enum proto_op op);

/* The command's name as a request spells it.  Context: any. */
const char *proto_op_name(enum proto_op op);

/*
 * proto_error - {"ok": false, "error": @msg}; proto_config_error adds
 * "config_error" (an error in the experiment file the client sent: it
 * exits 78), proto_output_error "output_error" (the run directory could
 * not be made or written: it exits 74).  Context: non-RT.
 */
json_t *proto_error(const char *msg);
json_t *proto_config_error(const char *msg);
json_t *proto_output_error(const char *msg);

/* proto_record - one telemetry record as a subscriber reads it.  Context: non-RT. */
json_t *proto_record(const struct tick_record *r);

/*
 * proto_line - @o as one compact line (no newline), @o released.
 * Context: non-RT.  Return: a string to free, or NULL (out of memory).
 */
char *proto_line(json_t *o);

#endif
