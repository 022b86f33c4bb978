/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * client.h - talking to flexrigd's socket from the `flexrig`
 * commands (cli/client.c, cli/watch.c).
 */
#ifndef FLEXRIG_CLIENT_H
#define FLEXRIG_CLIENT_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <sys/types.h>

#define CLIENT_BUF     (1 << 20) /* longest reply line kept */
#define CLIENT_REPLY_S 5	 /* s a reply may take */
/* s a start's reply may take: the daemon prepares it first (the config, an
 * LQG's design, the arm at rest: loop.rest_wait_s), which on a slow machine
 * can be seconds */
#define CLIENT_START_REPLY_S 30

/* --socket PATH, else $FLEXRIG_SOCKET, else /run/flexrig/flexrigd.sock.  Context: any. */
const char *client_socket_path(const char *opt);

/*
 * client_connect - a connected socket, or -errno with a message a person
 * can act on (daemon not running, permission, stale socket) in @err.
 */
int client_connect(const char *path, char *err, size_t errlen);

/*
 * client_request - send @req (consumed), read one reply.  Return: the
 * reply if it says ok, else NULL with the daemon's error (or the
 * transport's) in @err, and in *@code (if not NULL) the exit code that
 * refusal means: EXIT_CONFIG a bad experiment file, EXIT_IOERR the run
 * directory could not be made or written, 1 anything else.
 */
json_t *client_request(int fd, json_t *req, char *err, size_t errlen, int *code);

#define CLIENT_FDS_MAX 4 /* descriptors with a start: the file, two CSV profiles, the run dir */

/*
 * client_start - start the experiment @file on the connection @fd: the
 * file opened with this process's rights and passed as a descriptor
 * (SCM_RIGHTS) with its absolute name and our directory (the base of the
 * relative paths in @set, {KEY: "VALUE"} or NULL); @out (NULL: the
 * daemon's output.dir), made if missing and opened as ours, passed the
 * same way; the CSV profiles the daemon then asks for opened and passed
 * too (docs/socket.md, "start").  The daemon opens none of these paths.
 * Context: non-RT, not reentrant (client_request).
 * Return: the "ok" reply, or NULL with @err and *@code set (78 the file,
 * 74 the run directory, 1 otherwise).
 */
json_t *client_start(int fd, const char *file, const char *out, json_t *set, char *err,
		     size_t errlen, int *code);

/*
 * client_read_line - one line from @fd into @buf (without its newline),
 * @pend / *@pend_len holding what came after it for the next call; a
 * signal caught by client_catch_interrupt ends the wait.
 * Return: its length, or -1 at the end, an error or a time-out.
 */
ssize_t client_read_line(int fd, char *buf, size_t cap, char *pend, size_t *pend_len);

/*
 * client_catch_interrupt - SIGINT (and SIGTERM if @term) from now on only
 * sets the flag client_interrupted() reads; a blocked read returns.
 */
void client_catch_interrupt(bool term);

/* client_interrupted - whether one of those signals came.  Context: any. */
bool client_interrupted(void);

/* client_safe - ask a running daemon for the safe state.  Return: 0 or -errno, @err set. */
int client_safe(const char *sock, char *err, size_t errlen);

/* The status screen; @eol ends each line ("\n", or "\033[K\r\n" in raw mode). */
void client_print_status(FILE *f, json_t *status, const char *eol);

/* Element @i of array @key of @o (or the number @key when not an array), NaN if absent. */
double client_jget(json_t *o, const char *key, int i);

#endif
