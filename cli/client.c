/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * client.c - the `flexrig` commands that talk to a running flexrigd over
 * its socket: status, start, stop, reset, shutdown, tail, watch.
 * Each sends one JSON request line and reads JSON lines back.
 */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <sys/uio.h>
#include <sys/un.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "cli/client.h"
#include "cli/cmd.h"
#include "config/cfg.h"
#include "config/cmdline.h"
#include "config/errmsg.h"
#include "config/exitcode.h"
#include "config/openfile.h"
#include "config/outfile.h"
#include "daemon/experiment.h"

#define DEFAULT_SOCKET "/run/flexrig/flexrigd.sock"

static volatile sig_atomic_t interrupted; /* the one mutable file-scope state */

static void on_int(int sig)
{
	(void)sig;
	interrupted = 1;
}

const char *client_socket_path(const char *opt)
{
	const char *env = getenv("FLEXRIG_SOCKET");
	return opt ? opt : env && env[0] ? env : DEFAULT_SOCKET;
}

/* @path is a Unix socket (connect(2) says ECONNREFUSED for a plain file too). */
static bool is_socket(const char *path)
{
	struct stat st;

	return !lstat(path, &st) && S_ISSOCK(st.st_mode);
}

/*
 * No socket at @path: which socket was tried, how to start a daemon on it
 * or the service, and the service's socket if one is there and @path is
 * not it.
 */
static void no_daemon(const char *path, char *err, size_t errlen)
{
	bool other = strcmp(path, DEFAULT_SOCKET) && is_socket(DEFAULT_SOCKET);

	errmsg(err, errlen,
	       "flexrigd is not running at %s (no socket there)%s%s%s: start one on it "
	       "(`flexrigd -c RIG.yaml --socket %s`), or the service (`systemctl start "
	       "flexrigd`, socket %s), or name a running daemon's socket (--socket, "
	       "$FLEXRIG_SOCKET)",
	       path, other ? "; the service's socket " : "", other ? DEFAULT_SOCKET : "",
	       other ? " is there" : "", path, DEFAULT_SOCKET);
}

int client_connect(const char *path, char *err, size_t errlen)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	int fd;

	if (strlen(path) >= sizeof(sa.sun_path)) {
		errmsg(err, errlen, "socket path too long: %s", path);
		return -ENAMETOOLONG;
	}
	memcpy(sa.sun_path, path, strlen(path) + 1);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		errmsg(err, errlen, "socket: %s", strerror(errno));
		return -errno;
	}
	if (connect(fd, (struct sockaddr *)&sa, sizeof(sa))) {
		int e = errno;
		if (e == ENOENT)
			no_daemon(path, err, errlen);
		else if (e == EACCES)
			errmsg(err, errlen,
			       "permission denied on %s: ask to be added to group 'flexrig'", path);
		else if (e == ECONNREFUSED && !is_socket(path))
			errmsg(err, errlen, "%s is not a socket: give flexrigd's (--socket)", path);
		else if (e == ECONNREFUSED)
			errmsg(err, errlen, "no flexrigd answers on %s (a stale socket)", path);
		else
			errmsg(err, errlen, "cannot connect to %s: %s", path, strerror(e));
		close(fd);
		return -e;
	}
	/* a daemon that stopped answering must not hang its clients */
	struct timeval tv = {.tv_sec = 5, .tv_usec = 0};
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
	setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
	return fd;
}

/* Read one line into @buf (without the newline).  Return its length, -1 at EOF/error. */
static ssize_t read_line(int fd, char *buf, size_t cap, char *pend, size_t *pend_len)
{
	for (;;) {
		char *nl = memchr(pend, '\n', *pend_len);
		if (nl) {
			size_t n = (size_t)(nl - pend);
			if (n >= cap)
				n = cap - 1;
			memcpy(buf, pend, n);
			buf[n] = '\0';
			size_t used = (size_t)(nl - pend) + 1;
			memmove(pend, pend + used, *pend_len - used);
			*pend_len -= used;
			return (ssize_t)n;
		}
		if (*pend_len == CLIENT_BUF) /* a line longer than we keep: drop it */
			*pend_len = 0;
		ssize_t r = recv(fd, pend + *pend_len, CLIENT_BUF - *pend_len, 0);
		if (r <= 0) {
			if (r < 0 && errno == EINTR && !interrupted)
				continue;
			return -1;
		}
		*pend_len += (size_t)r;
	}
}

/* @s and a newline in one sendmsg, with the @n descriptors @fds (SCM_RIGHTS).  Return: 0 or -1. */
static int send_line(int fd, const char *s, const int *fds, int n)
{
	union {
		struct cmsghdr h;
		char b[CMSG_SPACE(sizeof(int) * CLIENT_FDS_MAX)];
	} u;
	struct iovec iov[2] = {{.iov_base = (void *)s, .iov_len = strlen(s)},
			       {.iov_base = "\n", .iov_len = 1}};
	struct msghdr m = {.msg_iov = iov, .msg_iovlen = 2};
	size_t want = iov[0].iov_len + 1;
	ssize_t r;

	if (n > 0) {
		memset(&u, 0, sizeof(u));
		m.msg_control = u.b;
		m.msg_controllen = CMSG_SPACE(sizeof(int) * (size_t)n);
		u.h.cmsg_level = SOL_SOCKET;
		u.h.cmsg_type = SCM_RIGHTS;
		u.h.cmsg_len = CMSG_LEN(sizeof(int) * (size_t)n);
		memcpy(CMSG_DATA(&u.h), fds, sizeof(int) * (size_t)n);
	}
	do
		r = sendmsg(fd, &m, MSG_NOSIGNAL);
	while (r < 0 && errno == EINTR);
	if (r < 0)
		return -1;
	/* the rest, if the socket took only part (the descriptors went with the first byte) */
	for (size_t done = (size_t)r; done < want;) {
		const char *p = done < iov[0].iov_len ? s + done : "\n";
		size_t len = done < iov[0].iov_len ? iov[0].iov_len - done : 1;

		r = send(fd, p, len, MSG_NOSIGNAL);
		if (r < 0 && errno == EINTR)
			continue;
		if (r < 0)
			return -1;
		done += (size_t)r;
	}
	return 0;
}

/* @req (consumed) sent with @fds, and the one reply line read as JSON; NULL with @err set. */
static json_t *exchange(int fd, json_t *req, const int *fds, int n, char *err, size_t errlen)
{
	static char pend[CLIENT_BUF], line[CLIENT_BUF];
	static size_t pend_len;
	char *s = json_dumps(req, JSON_COMPACT);
	json_error_t je;
	json_t *rep;

	json_decref(req);
	if (!s || send_line(fd, s, fds, n)) {
		errmsg(err, errlen, "lost the connection to flexrigd");
		free(s);
		return NULL;
	}
	free(s);
	if (read_line(fd, line, sizeof(line), pend, &pend_len) < 0) {
		errmsg(err, errlen, "flexrigd closed the connection");
		return NULL;
	}
	rep = json_loads(line, 0, &je);
	if (!rep)
		errmsg(err, errlen, "bad reply from flexrigd: %s", je.text);
	return rep;
}

/* @rep if it says "ok": true; else NULL with its error in @err and its exit code in @code. */
static json_t *accepted(json_t *rep, char *err, size_t errlen, int *code)
{
	const char *m;

	if (json_is_true(json_object_get(rep, "ok")))
		return rep;
	m = json_string_value(json_object_get(rep, "error"));
	if (code)
		*code = json_is_true(json_object_get(rep, "config_error"))   ? EXIT_CONFIG
			: json_is_true(json_object_get(rep, "output_error")) ? EXIT_IOERR
									     : 1;
	errmsg(err, errlen, "%s", m ? m : "flexrigd refused without saying why");
	json_decref(rep);
	return NULL;
}

json_t *client_request(int fd, json_t *req, char *err, size_t errlen, int *code)
{
	json_t *rep = exchange(fd, req, NULL, 0, err, errlen);

	return rep ? accepted(rep, err, errlen, code) : NULL;
}

/* The descriptors of a start, closed when it has been answered. */
struct start_fds {
	int fd[CLIENT_FDS_MAX];
	int n;
};

/* @fd into @f, its index returned. */
static int add_fd(struct start_fds *f, int fd)
{
	f->fd[f->n] = fd;
	return f->n++;
}

/* @name (a path of ours) absolute, symlinks resolved when it can. */
static void absolute(const char *name, char *out, size_t len)
{
	char cwd[PATH_MAX];

	if (realpath(name, out))
		return;
	if (name[0] != '/' && getcwd(cwd, sizeof(cwd)))
		errmsg(out, len, "%s/%s", cwd, name);
	else
		errmsg(out, len, "%s", name);
}

/* The run directory @out, made if missing and opened, with our rights.  Return: fd or -errno. */
static int open_out(const char *out, char *err, size_t errlen)
{
	int fd, ret = outfile_mkdir_p(out, err, errlen);

	if (ret)
		return ret;
	fd = open(out, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd < 0) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot open: %s", out, strerror(errno));
	}
	return fd < 0 ? ret : fd;
}

/*
 * The start's request: @file opened as "file", its name and our
 * directory, @out as "out", @set.  Return: the request, or NULL with
 * @err and @code set.
 */
static json_t *start_req(const char *file, const char *out, json_t *set, struct start_fds *f,
			 char *err, size_t errlen, int *code)
{
	char name[PATH_MAX], cwd[PATH_MAX];
	json_t *req;
	int fd = openfile_fd(file, CFG_FILE_MAX, err, errlen);

	if (fd < 0) {
		*code = EXIT_CONFIG;
		return NULL;
	}
	absolute(file, name, sizeof(name));
	req = json_pack("{s:s, s:i, s:s, s:s}", "cmd", "start", "file", add_fd(f, fd), "name", name,
			"cwd", getcwd(cwd, sizeof(cwd)) ? cwd : "/");
	if (out) {
		fd = open_out(out, err, errlen);
		if (fd < 0) {
			*code = EXIT_IOERR;
			json_decref(req);
			return NULL;
		}
		json_object_set_new(req, "out", json_integer(add_fd(f, fd)));
	}
	if (set && json_object_size(set))
		json_object_set(req, "set", set);
	return req;
}

/*
 * The CSV profiles a refusal asks for (need_profiles), opened with our
 * rights into @req's "profiles".  Return: 0, or -1 with @err and @code set.
 */
static int add_profiles(json_t *req, json_t *need, struct start_fds *f, char *err, size_t errlen,
			int *code)
{
	json_t *prof = json_array();

	for (size_t j = 0; j < 2; j++) {
		const char *path = json_string_value(json_array_get(need, j));
		int fd;

		if (!path) {
			json_array_append_new(prof, json_null());
			continue;
		}
		fd = openfile_fd(path, OPENFILE_ANY_SIZE, err, errlen);
		if (fd < 0) {
			errmsg(err + strlen(err), errlen - strlen(err),
			       " (profile.joints[%zu].file)", j);
			*code = EXIT_CONFIG;
			json_decref(prof);
			return -1;
		}
		json_array_append_new(prof, json_integer(add_fd(f, fd)));
	}
	json_object_set_new(req, "profiles", prof);
	return 0;
}

json_t *client_start(int sfd, const char *file, const char *out, json_t *set, char *err,
		     size_t errlen, int *code)
{
	struct start_fds f = {.n = 0};
	json_t *req = start_req(file, out, set, &f, err, errlen, code), *rep = NULL, *need;

	if (!req)
		goto out;
	json_incref(req);
	rep = exchange(sfd, req, f.fd, f.n, err, errlen);
	need = rep ? json_object_get(rep, "need_profiles") : NULL;
	if (json_is_array(need)) {
		/* the file names CSV profiles: ours to open, then the start once more */
		if (add_profiles(req, need, &f, err, errlen, code)) {
			json_decref(rep);
			rep = NULL;
			goto out;
		}
		json_decref(rep);
		json_incref(req);
		rep = exchange(sfd, req, f.fd, f.n, err, errlen);
	}
	if (!rep)
		*code = 1;
	else
		rep = accepted(rep, err, errlen, code);
out:
	json_decref(req);
	for (int i = 0; i < f.n; i++)
		close(f.fd[i]);
	return rep;
}

/* Connect to the daemon, or say why not.  Return: the socket, or -1. */
static int dial(const char *sock)
{
	char err[512];
	int fd = client_connect(client_socket_path(sock), err, sizeof(err));

	if (fd < 0)
		fprintf(stderr, "flexrig: %s\n", err);
	return fd;
}

/* --socket PATH, then nothing else, for the one-shot commands.  Return: -1 or an exit code. */
static int parse_socket_only(int argc, char **argv, const char *usage, const char **sock)
{
	static const struct option opts[] = {
	    {"socket", required_argument, NULL, 'S'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage, .shortopts = "S:h", .longopts = opts};

	while (cmdline_next(&cl, argc, argv) != -1) /* 'S' */
		*sock = optarg;
	return cl.code;
}

/* One request on @fd (@req is taken), its reply; NULL after printing why. */
static json_t *ask(int fd, json_t *req)
{
	char err[512];
	json_t *rep = client_request(fd, req, err, sizeof(err), NULL);

	if (!rep)
		fprintf(stderr, "flexrig: %s\n", err);
	return rep;
}

/* One request, one reply on a connection of its own; NULL after printing why. */
static json_t *one_shot(const char *sock, json_t *req)
{
	int fd = dial(sock);
	json_t *rep;

	if (fd < 0) {
		json_decref(req);
		return NULL;
	}
	rep = ask(fd, req);
	close(fd);
	return rep;
}

double client_jget(json_t *o, const char *a, int i)
{
	json_t *v = json_object_get(o, a);
	if (json_is_array(v))
		v = json_array_get(v, (size_t)i);
	return json_is_number(v) ? json_number_value(v) : NAN;
}

void client_print_status(FILE *f, json_t *s, const char *eol)
{
	const char *state = json_string_value(json_object_get(s, "state"));
	json_t *exp = json_object_get(s, "experiment"), *last = json_object_get(s, "last");
	json_t *lat = json_object_get(s, "latency_ns");
	double period = json_number_value(json_object_get(s, "period_s"));

	if (exp)
		fprintf(f, "flexrigd: %s %s  (tick %lld of %lld, %.2f s)%s", state,
			json_string_value(json_object_get(exp, "name")),
			(long long)json_integer_value(json_object_get(exp, "tick")),
			(long long)json_integer_value(json_object_get(exp, "ticks")),
			(double)json_integer_value(json_object_get(exp, "tick")) * period, eol);
	else if (state && !strcmp(state, "tripped"))
		fprintf(f, "flexrigd: tripped: %s%s",
			json_string_value(json_object_get(s, "trip_reason")), eol);
	else
		fprintf(f, "flexrigd: %s%s", state ? state : "?", eol);
	fprintf(f,
		"loop: %s backend, %.1f ms period, tick %lld, latency p99 %.1f us, "
		"overruns %lld%s",
		json_string_value(json_object_get(s, "backend")), period * 1e3,
		(long long)json_integer_value(json_object_get(s, "loop_tick")),
		(double)json_integer_value(json_object_get(lat, "p99")) * 1e-3,
		(long long)json_integer_value(json_object_get(s, "overruns")), eol);
	fprintf(f, "%s          angle (rad)               deflection (mm)             DAC%s", eol,
		eol);
	fprintf(f, "          rig      model    error    rig      model    error     (V)%s", eol);
	for (int j = 0; j < 2; j++)
		fprintf(f, "joint %d  %8.4f %8.4f %8.4f  %8.4f %8.4f %8.4f  %7.3f%s", j + 1,
			client_jget(last, "theta_rad", j), client_jget(last, "model_theta_rad", j),
			client_jget(last, "err_theta_rad", j), 1e3 * client_jget(last, "defl_m", j),
			1e3 * client_jget(last, "model_defl_m", j),
			1e3 * client_jget(last, "err_defl_m", j), client_jget(last, "cmd_V", j),
			eol);
	if (exp) {
		fprintf(f, "%sobserver error   RMS              max%s", eol, eol);
		for (int j = 0; j < 2; j++)
			fprintf(f, "  joint %d  %8.2f mrad %7.4f mm  %8.2f mrad %7.4f mm%s", j + 1,
				1e3 * client_jget(exp, "rms_angle_error_rad", j),
				1e3 * client_jget(exp, "rms_deflection_error_m", j),
				1e3 * client_jget(exp, "max_angle_error_rad", j),
				1e3 * client_jget(exp, "max_deflection_error_m", j), eol);
	}
	json_t *le = json_object_get(s, "last_experiment");
	if (le)
		fprintf(f, "%slast experiment: %s: %s (%s)%s", eol,
			json_string_value(json_object_get(le, "name")),
			json_string_value(json_object_get(le, "end_reason")),
			json_string_value(json_object_get(le, "dir")), eol);
}

int cmd_status(int argc, char **argv)
{
	const char *sock = NULL;
	int r = parse_socket_only(argc, argv, "flexrig status [--socket PATH]", &sock);
	json_t *rep;

	if (r >= 0)
		return r;
	rep = one_shot(sock, json_pack("{s:s}", "cmd", "status"));
	if (!rep)
		return 1;
	client_print_status(stdout, rep, "\n");
	json_decref(rep);
	return 0;
}

static int simple(int argc, char **argv, const char *cmd, const char *usage, const char *done)
{
	const char *sock = NULL;
	int r = parse_socket_only(argc, argv, usage, &sock);
	json_t *rep;

	if (r >= 0)
		return r;
	rep = one_shot(sock, json_pack("{s:s}", "cmd", cmd));
	if (!rep)
		return 1;
	printf("%s\n", done);
	json_decref(rep);
	return 0;
}

/*
 * Poll status until the experiment has left the loop: state idle or
 * tripped.  Return: the final status (caller frees) or NULL on error.
 */
static json_t *wait_idle(int fd, double timeout_s, char *err, size_t errlen)
{
	for (double waited = 0; waited <= timeout_s; waited += 0.02) {
		struct timespec ts = {0, 20 * 1000 * 1000};
		json_t *s =
		    client_request(fd, json_pack("{s:s}", "cmd", "status"), err, errlen, NULL);
		const char *st = s ? json_string_value(json_object_get(s, "state")) : NULL;

		if (!s)
			return NULL;
		if (st && (!strcmp(st, "idle") || !strcmp(st, "tripped")))
			return s;
		json_decref(s);
		nanosleep(&ts, NULL);
	}
	errmsg(err, errlen, "the experiment did not end within %.0f s", timeout_s);
	return NULL;
}

int cmd_stop(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"socket", required_argument, NULL, 'S'},
	    {"no-wait", no_argument, NULL, 'n'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = "flexrig stop [--no-wait] [--socket PATH]",
			     .shortopts = "S:nh",
			     .longopts = opts};
	const char *sock = NULL;
	bool wait = true;
	char err[512];
	json_t *rep, *st;
	int opt, fd;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		if (opt == 'S')
			sock = optarg;
		else /* 'n' */
			wait = false;
	}
	if (cl.code >= 0)
		return cl.code;
	fd = dial(sock);
	if (fd < 0)
		return 1;
	rep = ask(fd, json_pack("{s:s}", "cmd", "stop"));
	if (!rep) {
		close(fd);
		return 1;
	}
	double ramp = json_number_value(json_object_get(rep, "ramp_s"));
	json_decref(rep);
	if (!wait) {
		printf("flexrig: stopping; the outputs go to 0 V\n");
		close(fd);
		return 0;
	}
	st = wait_idle(fd, ramp + 10, err, sizeof(err));
	close(fd);
	if (!st) {
		fprintf(stderr, "flexrig: %s\n", err);
		return 1;
	}
	printf("flexrig: stopped; the rig is %s with its outputs at 0 V\n",
	       json_string_value(json_object_get(st, "state")));
	json_decref(st);
	return 0;
}

int cmd_reset(int argc, char **argv)
{
	const char *sock = NULL;
	int r = parse_socket_only(argc, argv, "flexrig reset [--socket PATH]", &sock), fd;
	json_t *rep;

	if (r >= 0)
		return r;
	fd = dial(sock);
	if (fd < 0)
		return 1;
	rep = ask(fd, json_pack("{s:s}", "cmd", "reset"));
	if (!rep) {
		close(fd);
		return 1;
	}
	json_decref(rep);
	/* a rig still beyond a limit trips again at its next tick: say so */
	struct timespec ts = {0, 100 * 1000 * 1000};
	nanosleep(&ts, NULL);
	rep = ask(fd, json_pack("{s:s}", "cmd", "status"));
	close(fd);
	if (!rep)
		return 1;
	const char *st = json_string_value(json_object_get(rep, "state"));
	if (st && !strcmp(st, "tripped")) {
		fprintf(stderr, "flexrig: reset, but the rig tripped again at once: %s\n",
			json_string_value(json_object_get(rep, "trip_reason")));
		json_decref(rep);
		return 1;
	}
	json_decref(rep);
	printf("flexrig: reset; the rig is idle and may move again\n");
	return 0;
}

int cmd_shutdown(int argc, char **argv)
{
	return simple(argc, argv, "shutdown", "flexrig shutdown [--socket PATH]",
		      "flexrig: flexrigd is shutting down with its outputs at 0 V");
}

int client_safe(const char *sock, char *err, size_t errlen)
{
	int fd = client_connect(client_socket_path(sock), err, errlen);
	json_t *rep;

	if (fd < 0)
		return fd;
	rep = client_request(fd, json_pack("{s:s}", "cmd", "safe"), err, errlen, NULL);
	close(fd);
	if (!rep)
		return strstr(err, "permission denied") ? -EPERM : -EIO;
	json_decref(rep);
	return 0;
}

/* What `flexrig start` was asked: the file, --out, --set, --socket, --wait. */
struct start_args {
	const char *file, *out, *sock;
	json_t *set;
	bool wait;
};

/* One option @opt of `flexrig start` into @a.  Return: -1 or an exit code. */
static int start_option(int opt, const struct cmdline *cl, struct start_args *a)
{
	char *eq;

	switch (opt) {
	case 'S':
		a->sock = optarg;
		break;
	case 'o':
		if (!optarg[0]) {
			fprintf(stderr, "flexrig: --out needs a directory, got ''\n");
			return cmdline_usage_error(cl);
		}
		a->out = optarg;
		break;
	case 's':
		eq = strchr(optarg, '=');
		if (!eq) {
			fprintf(stderr, "flexrig: --set wants KEY=VALUE, got '%s'\n", optarg);
			return cmdline_usage_error(cl);
		}
		*eq = '\0';
		json_object_set_new(a->set, optarg, json_string(eq + 1));
		break;
	case 'w':
		a->wait = true;
		break;
	}
	return -1;
}

/* The command line of `flexrig start` into @a.  Return: -1 go on, else the exit code. */
static int start_options(int argc, char **argv, struct start_args *a)
{
	static const struct option opts[] = {
	    {"socket", required_argument, NULL, 'S'}, {"out", required_argument, NULL, 'o'},
	    {"set", required_argument, NULL, 's'},    {"wait", no_argument, NULL, 'w'},
	    {"help", no_argument, NULL, 'h'},	      {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = "flexrig start FILE [--wait] [--out DIR] "
				      "[--set KEY=VALUE]... [--socket PATH]",
			     .shortopts = "S:o:s:wh",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	int opt, code;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		code = start_option(opt, &cl, a);
		if (code >= 0)
			return code;
	}
	if (cl.code >= 0)
		return cl.code;
	a->file = argv[optind];
	return -1;
}

/*
 * Start what @a says and say what started; its run directory into @dir,
 * whether this client writes its run.h5 into @hdf5.
 * Return: the connection, or -1 with the exit code in @code.
 */
static int send_start(const struct start_args *a, char *dir, size_t dirlen, bool *hdf5, int *code)
{
	char err[1024];
	int fd = openfile_fd(a->file, CFG_FILE_MAX, err, sizeof(err));
	json_t *rep;

	/* a file that cannot be opened is the config's error, daemon or not */
	if (fd < 0) {
		fprintf(stderr, "flexrig: %s\n", err);
		*code = EXIT_CONFIG;
		return -1;
	}
	close(fd);
	fd = client_connect(client_socket_path(a->sock), err, sizeof(err));
	if (fd < 0) {
		fprintf(stderr, "flexrig: %s\n", err);
		*code = 1;
		return -1;
	}
	rep = client_start(fd, a->file, a->out, a->set, err, sizeof(err), code);
	if (!rep) {
		fprintf(stderr, "flexrig: %s\n", err);
		close(fd);
		return -1;
	}
	*hdf5 = json_is_true(json_object_get(rep, "hdf5"));
	snprintf(dir, dirlen, "%s", json_string_value(json_object_get(rep, "dir")));
	printf("flexrig: started %s (%lld ticks, %.3g s) into %s\n",
	       json_string_value(json_object_get(rep, "experiment")),
	       (long long)json_integer_value(json_object_get(rep, "ticks")),
	       json_number_value(json_object_get(rep, "duration_s")), dir);
	json_decref(rep);
	return fd;
}

/*
 * The run in @dir has ended as @le (status's last_experiment) says: its
 * summary, and its run.h5 with output.hdf5.  Return: the exit code.
 */
static int start_ended(json_t *le, const char *dir, bool hdf5)
{
	const char *why = json_string_value(json_object_get(le, "end_reason"));
	int code;

	/* "completed; run log: ..." ran but lost rows: an output error */
	code = why && !strcmp(why, "completed")		? 0
	       : why && !strncmp(why, "completed;", 10) ? EXIT_IOERR
							: 1;
	if (experiment_print_summary(dir, stdout) && !code) {
		/* it completed, but its record is not ours to read (a run log's
		 * own error, a full disk, keeps its 74) */
		fprintf(stderr,
			"flexrig: the run in %s completed but its summary could not be read\n",
			dir);
		return EXIT_NOINPUT;
	}
	if (code)
		fprintf(stderr, "flexrig: %s\n", why);
	/* output.hdf5: this client writes run.h5, from a run log that is whole */
	if (hdf5 && why && !strstr(why, "run log:")) {
		int e = export_after_run ? export_after_run("flexrig", dir, false) : 1;

		if (!export_after_run)
			fprintf(stderr, "flexrig: output.hdf5: this flexrig was built "
					"without libhdf5, so no run.h5\n");
		if (e && !code)
			code = e;
	}
	return code;
}

/* --wait: until the daemon reports the run in @dir as its last.  Return: the exit code. */
static int start_wait(int fd, const char *dir, bool hdf5)
{
	struct sigaction sa = {.sa_handler = on_int};

	sigaction(SIGINT, &sa, NULL);
	for (;;) {
		struct timespec ts = {0, 100 * 1000 * 1000};
		const char *ld;
		json_t *rep, *le;
		int code;

		nanosleep(&ts, NULL);
		if (interrupted) {
			fprintf(stderr, "flexrig: interrupted; the experiment goes on "
					"(`flexrig stop` stops it)\n");
			return 130;
		}
		rep = ask(fd, json_pack("{s:s}", "cmd", "status"));
		if (!rep)
			return 1;
		le = json_object_get(rep, "last_experiment");
		ld = le ? json_string_value(json_object_get(le, "dir")) : NULL;
		if (ld && !strcmp(ld, dir)) {
			code = start_ended(le, dir, hdf5);
			json_decref(rep);
			return code;
		}
		json_decref(rep);
	}
}

int cmd_start(int argc, char **argv)
{
	struct start_args a = {.set = json_object()};
	char dir[PATH_MAX];
	bool hdf5 = false;
	int fd, code = start_options(argc, argv, &a);

	if (code < 0) {
		fd = send_start(&a, dir, sizeof(dir), &hdf5, &code);
		if (fd >= 0) {
			code = a.wait ? start_wait(fd, dir, hdf5) : 0;
			close(fd);
		}
	}
	json_decref(a.set);
	return code;
}

static const char *const tail_cols[] = {"loop_tick",
					"tick",
					"t_s",
					"state",
					"cmd1_V",
					"cmd2_V",
					"theta1_rad",
					"theta2_rad",
					"defl1_m",
					"defl2_m",
					"model_theta1_rad",
					"model_theta2_rad",
					"model_defl1_m",
					"model_defl2_m",
					"err_theta1_rad",
					"err_theta2_rad",
					"err_defl1_m",
					"err_defl2_m",
					"latency_ns",
					"faults"};

int cmd_tail(int argc, char **argv)
{
	static const struct option opts[] = {
	    {"socket", required_argument, NULL, 'S'},
	    {"decimation", required_argument, NULL, 'd'},
	    {"count", required_argument, NULL, 'n'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = "flexrig tail [--decimation N] [--count N] [--socket PATH]",
			     .shortopts = "S:d:n:h",
			     .longopts = opts};
	static char pend[CLIENT_BUF], line[CLIENT_BUF];
	const char *sock = NULL;
	size_t pend_len = 0;
	long dec = 1, count = -1;
	char *end;
	int opt, fd;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		if (opt == 'S') {
			sock = optarg;
		} else { /* 'd' or 'n' */
			long v = strtol(optarg, &end, 10);
			if (*end || v < 1) {
				fprintf(stderr, "flexrig: --%s wants a whole number >= 1\n",
					opt == 'd' ? "decimation" : "count");
				return EXIT_USAGE;
			}
			*(opt == 'd' ? &dec : &count) = v;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	fd = dial(sock);
	if (fd < 0)
		return 1;
	json_t *rep = ask(fd, json_pack("{s:s, s:i}", "cmd", "subscribe", "decimation", (int)dec));
	if (!rep) {
		close(fd);
		return 1;
	}
	json_decref(rep);
	struct sigaction sa = {.sa_handler = on_int};
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	signal(SIGPIPE, SIG_IGN);
	for (size_t i = 0; i < sizeof(tail_cols) / sizeof(tail_cols[0]); i++)
		printf("%s%s", i ? "," : "", tail_cols[i]);
	printf("\n");
	while (!interrupted && count != 0 &&
	       read_line(fd, line, sizeof(line), pend, &pend_len) >= 0) {
		json_t *r = json_loads(line, 0, NULL);
		if (!r)
			continue;
		printf("%lld,%lld,%.6f,%s",
		       (long long)json_integer_value(json_object_get(r, "loop_tick")),
		       (long long)json_integer_value(json_object_get(r, "tick")),
		       json_number_value(json_object_get(r, "t_s")),
		       json_string_value(json_object_get(r, "state")));
		static const char *const pairs[] = {
		    "cmd_V",	    "theta_rad",     "defl_m",	  "model_theta_rad",
		    "model_defl_m", "err_theta_rad", "err_defl_m"};
		for (size_t k = 0; k < sizeof(pairs) / sizeof(pairs[0]); k++)
			printf(",%.9g,%.9g", client_jget(r, pairs[k], 0),
			       client_jget(r, pairs[k], 1));
		printf(",%lld,%d\n",
		       (long long)json_integer_value(json_object_get(r, "latency_ns")),
		       (int)json_integer_value(json_object_get(r, "faults")));
		json_decref(r);
		if (fflush(stdout) == EOF)
			break; /* the reader went away */
		if (count > 0)
			count--;
	}
	close(fd);
	return 0;
}
