/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * client.c - the socket client: the socket's path, the connection (and
 * what to say when there is none), JSON request lines and their replies,
 * a start's files passed as descriptors, the status printed, the safe
 * request.  The commands that use it are cmd_daemon.c's and watch.c's.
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

void client_catch_interrupt(bool term)
{
	struct sigaction sa = {.sa_handler = on_int};

	sigaction(SIGINT, &sa, NULL);
	if (term)
		sigaction(SIGTERM, &sa, NULL);
}

bool client_interrupted(void)
{
	return interrupted;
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

/* How long a reply may take on @fd, in seconds (SO_RCVTIMEO). */
static void reply_deadline(int fd, int seconds)
{
	struct timeval tv = {.tv_sec = seconds, .tv_usec = 0};

	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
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
	reply_deadline(fd, CLIENT_REPLY_S);
	struct timeval tv = {.tv_sec = CLIENT_REPLY_S, .tv_usec = 0};
	setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof(tv));
	return fd;
}

/* Read one line into @buf (without the newline).  Return its length, -1 at EOF/error. */
ssize_t client_read_line(int fd, char *buf, size_t cap, char *pend, size_t *pend_len)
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
	errno = 0; /* EAGAIN below is this read's time-out, not an older call's */
	if (client_read_line(fd, line, sizeof(line), pend, &pend_len) < 0) {
		struct timeval tv;
		socklen_t len = sizeof(tv);

		if ((errno == EAGAIN || errno == EWOULDBLOCK) &&
		    !getsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, &len))
			errmsg(err, errlen, "flexrigd did not answer within %ld s",
			       (long)tv.tv_sec);
		else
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

/*
 * The run directory @dfd, just made by us, given to flexrigd on @sfd when
 * it runs as a user of its own (the service's): it writes its files there
 * with its own rights, so the directory gets the daemon's group (when we
 * are in it, as its clients are) and g+rwx, setgid so that the run's
 * files are that group's too and we can read them.  A daemon run as root
 * or as us needs nothing; where we cannot, the daemon's own error says why.
 */
static void share_out(int sfd, int dfd)
{
	struct ucred uc;
	socklen_t len = sizeof(uc);
	struct stat sb;

	if (getsockopt(sfd, SOL_SOCKET, SO_PEERCRED, &uc, &len) || uc.uid == 0 ||
	    uc.uid == geteuid() || fstat(dfd, &sb) || sb.st_uid != geteuid())
		return;
	if (sb.st_gid != uc.gid && fchown(dfd, (uid_t)-1, uc.gid))
		return;
	(void)fchmod(dfd, (sb.st_mode & 07777) | S_IRWXG | S_ISGID);
}

/* The run directory @out, made if missing and opened, with our rights.  Return: fd or -errno. */
static int open_out(int sfd, const char *out, char *err, size_t errlen)
{
	bool made = access(out, F_OK) != 0;
	int fd, ret = outfile_mkdir_p(out, err, errlen);

	if (ret)
		return ret;
	fd = open(out, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (fd < 0) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot open: %s", out, strerror(errno));
	} else if (made) {
		share_out(sfd, fd);
	}
	return fd < 0 ? ret : fd;
}

/*
 * The start's request: @file opened as "file", its name and our
 * directory, @out as "out", @set.  Return: the request, or NULL with
 * @err and @code set.
 */
static json_t *start_req(int sfd, const char *file, const char *out, json_t *set,
			 struct start_fds *f, char *err, size_t errlen, int *code)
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
		fd = open_out(sfd, out, err, errlen);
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
	json_t *req = start_req(sfd, file, out, set, &f, err, errlen, code), *rep = NULL, *need;

	if (!req)
		goto out;
	/* a start is answered once it is prepared: the design, and the arm at rest */
	reply_deadline(sfd, CLIENT_START_REPLY_S);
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
	reply_deadline(sfd, CLIENT_REPLY_S);
	json_decref(req);
	for (int i = 0; i < f.n; i++)
		close(f.fd[i]);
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
