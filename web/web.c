/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * web.c - `flexrig web`: a page of live traces for a running flexrigd,
 * and its event stream, over HTTP (libmicrohttpd).  A process of its own,
 * a control-socket client like `flexrig watch`: the daemon does no HTTP.
 * Read-only unless started with --allow-control (web/webauth.h says
 * who may then start and stop).  The page is built in (web/webassets.h);
 * /metrics is web/metrics.c's.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <getopt.h>
#include <grp.h>
#include <jansson.h>
#include <libgen.h>
#include <limits.h>
#include <microhttpd.h>
#include <netdb.h>
#include <pthread.h>
#include <pwd.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "cli/client.h"
#include "cli/cmd.h"
#include "config/cfg.h"
#include "config/errmsg.h"
#include "hal/clock.h"
#include "web/metrics.h"
#include "web/webassets.h"
#include "web/webauth.h"
#include "web/webfeed.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

#include "web/web_internal.h"

struct stream {
	struct web *w;
	struct webfeed_cursor *cur;
	bool greeted;
	bool may_control;
	char why[512];
};

struct post {
	char body[WEB_BODY_MAX + 1];
	size_t len;
	bool too_long;
};

static void mhd_log(void *cls, const char *fmt, va_list ap)
{
	(void)cls;
	fputs("flexrig web: ", stderr);
	vfprintf(stderr, fmt, ap);
}

static void addr_str(const struct sockaddr *sa, char *buf, size_t len)
{
	char ip[INET6_ADDRSTRLEN] = "?";

	if (sa && sa->sa_family == AF_INET) {
		const struct sockaddr_in *s4 = (const struct sockaddr_in *)sa;
		inet_ntop(AF_INET, &s4->sin_addr, ip, sizeof(ip));
		snprintf(buf, len, "%s:%u", ip, ntohs(s4->sin_port));
	} else if (sa && sa->sa_family == AF_INET6) {
		const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)sa;
		inet_ntop(AF_INET6, &s6->sin6_addr, ip, sizeof(ip));
		snprintf(buf, len, "[%s]:%u", ip, ntohs(s6->sin6_port));
	} else {
		snprintf(buf, len, "?");
	}
}

/* Headers every response carries. */
static void common_headers(struct MHD_Response *r)
{
	MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
	MHD_add_response_header(r, "Referrer-Policy", "no-referrer");
	MHD_add_response_header(r, "X-Frame-Options", "DENY");
}

static enum MHD_Result respond(struct MHD_Connection *c, unsigned status, const char *type,
			       const void *data, size_t len, enum MHD_ResponseMemoryMode mode)
{
	struct MHD_Response *r = MHD_create_response_from_buffer(len, (void *)data, mode);
	enum MHD_Result ret;

	if (!r)
		return MHD_NO;
	common_headers(r);
	MHD_add_response_header(r, "Content-Type", type);
	MHD_add_response_header(r, "Cache-Control", "no-store");
	ret = MHD_queue_response(c, status, r);
	MHD_destroy_response(r);
	return ret;
}

/* @o consumed. */
static enum MHD_Result respond_json(struct MHD_Connection *c, unsigned status, json_t *o)
{
	char *s = o ? json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10)) : NULL;

	json_decref(o);
	if (!s)
		return MHD_NO;
	return respond(c, status, "application/json", s, strlen(s), MHD_RESPMEM_MUST_FREE);
}

static enum MHD_Result respond_error(struct MHD_Connection *c, unsigned status, const char *msg)
{
	return respond_json(c, status, json_pack("{s:b, s:s}", "ok", 0, "error", msg));
}

static enum MHD_Result respond_asset(struct MHD_Connection *c, const struct web_asset *a)
{
	const char *inm = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "If-None-Match");
	bool same = inm && !strcmp(inm, a->etag);
	struct MHD_Response *r = MHD_create_response_from_buffer(same ? 0 : a->len, (void *)a->data,
								 MHD_RESPMEM_PERSISTENT);
	enum MHD_Result ret;

	if (!r)
		return MHD_NO;
	common_headers(r);
	MHD_add_response_header(r, "Content-Type", a->type);
	MHD_add_response_header(r, "ETag", a->etag);
	MHD_add_response_header(r, "Cache-Control", "no-cache");
	/* everything the page needs is served from here: nothing else may load */
	MHD_add_response_header(r, "Content-Security-Policy",
				"default-src 'none'; script-src 'self'; style-src 'self' "
				"'unsafe-inline'; connect-src 'self'; img-src 'self' data: blob:; "
				"base-uri 'none'; form-action 'none'; frame-ancestors 'none'");
	ret = MHD_queue_response(c, same ? MHD_HTTP_NOT_MODIFIED : MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return ret;
}

/* The request as webauth sees it.  @peer_buf and @local_buf hold the addresses. */
static void auth_req(struct web *w, struct MHD_Connection *c, struct webauth_req *r,
		     struct sockaddr_storage *local)
{
	const union MHD_ConnectionInfo *ci =
	    MHD_get_connection_info(c, MHD_CONNECTION_INFO_CLIENT_ADDRESS);
	const union MHD_ConnectionInfo *fi =
	    MHD_get_connection_info(c, MHD_CONNECTION_INFO_CONNECTION_FD);
	socklen_t llen = sizeof(*local);

	memset(r, 0, sizeof(*r));
	memset(local, 0, sizeof(*local));
	if (fi)
		getsockname(fi->connect_fd, (struct sockaddr *)local, &llen);
	r->control_enabled = w->allow_control;
	r->peer = ci ? ci->client_addr : (const struct sockaddr *)local;
	r->local = (const struct sockaddr *)local;
	r->host = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Host");
	r->origin = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Origin");
	r->content_type = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Type");
	r->daemon_known = webfeed_daemon_uid(&w->feed, &r->daemon_uid);
	r->group = w->group;
	r->group_name = w->group_name;
}

/* ---- the event stream ---- */

static size_t hello(struct stream *s, char *buf, size_t max)
{
	struct web *w = s->w;
	json_t *names = json_array(), *o;
	char *d;
	size_t n = 0;

	for (int i = 0; i < w->n_exp; i++)
		json_array_append_new(names, json_string(w->exp_name[i]));
	o = json_pack("{s:s, s:s, s:i, s:{s:b, s:b, s:s, s:o}}", "version", FLEXRIG_VERSION,
		      "socket", w->feed.sock, "backlog", (int)w->feed.n_slots, "control", "enabled",
		      w->allow_control, "allowed", s->may_control, "why", s->why, "experiments",
		      names);
	d = json_dumps(o, JSON_COMPACT);
	json_decref(o);
	if (d) {
		int k = snprintf(buf, max, "event: hello\ndata: %s\n\n", d);
		n = k > 0 && (size_t)k < max ? (size_t)k : 0;
	}
	free(d);
	return n;
}

static ssize_t stream_read(void *cls, uint64_t pos, char *buf, size_t max)
{
	struct stream *s = cls;
	static const char keepalive[] = ": keep-alive\n\n";
	ssize_t n;

	(void)pos;
	if (!s->greeted) {
		int k = snprintf(buf, max, "retry: 1000\n\n");
		size_t used = k > 0 && (size_t)k < max ? (size_t)k : 0;
		used += hello(s, buf + used, max - used);
		s->greeted = true;
		if (used)
			return (ssize_t)used;
	}
	/* thread per connection: blocking here blocks only this stream */
	n = webfeed_read(&s->w->feed, s->cur, buf, max, WEB_KEEPALIVE_MS);
	if (n < 0)
		return MHD_CONTENT_READER_END_OF_STREAM;
	if (n == 0 && max >= sizeof(keepalive) - 1) {
		memcpy(buf, keepalive, sizeof(keepalive) - 1);
		n = (ssize_t)sizeof(keepalive) - 1;
	}
	return n;
}

static void stream_free(void *cls)
{
	struct stream *s = cls;

	webfeed_detach(&s->w->feed, s->cur);
	free(s);
}

static enum MHD_Result do_stream(struct web *w, struct MHD_Connection *c)
{
	struct webauth_req ar;
	struct sockaddr_storage local;
	struct MHD_Response *r;
	struct stream *s;
	char peer[80];
	uid_t uid;
	enum MHD_Result ret;

	auth_req(w, c, &ar, &local);
	addr_str(ar.peer, peer, sizeof(peer));
	s = calloc(1, sizeof(*s));
	if (!s)
		return MHD_NO;
	s->w = w;
	/* would a command from this page be taken?  The page greys its buttons if not. */
	ar.content_type = "application/json";
	ar.origin = NULL;
	s->may_control = !webauth_check(&ar, &uid, s->why, sizeof(s->why));
	if (s->may_control)
		s->why[0] = '\0';
	s->cur = webfeed_attach(&w->feed, peer);
	if (!s->cur) {
		free(s);
		return respond_error(c, MHD_HTTP_SERVICE_UNAVAILABLE,
				     "too many live pages open (32): close one");
	}
	r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, WEB_BLOCK, stream_read, s,
					      stream_free);
	if (!r) {
		stream_free(s);
		return MHD_NO;
	}
	common_headers(r);
	MHD_add_response_header(r, "Content-Type", "text/event-stream");
	MHD_add_response_header(r, "Cache-Control", "no-store");
	MHD_add_response_header(r, "X-Accel-Buffering", "no");
	ret = MHD_queue_response(c, MHD_HTTP_OK, r);
	MHD_destroy_response(r);
	return ret;
}

/* ---- commands ---- */

static enum MHD_Result do_command(struct web *w, struct MHD_Connection *c, const char *url,
				  const struct post *p)
{
	struct webauth_req ar;
	struct sockaddr_storage local;
	char why[512], peer[80], err[1024];
	const char *what = !strcmp(url, "/api/stop") ? "stop" : "start";
	json_t *req = NULL, *rep;
	uid_t uid = (uid_t)-1;
	int ret, fd, i = 0;

	auth_req(w, c, &ar, &local);
	addr_str(ar.peer, peer, sizeof(peer));
	ret = webauth_check(&ar, &uid, why, sizeof(why));
	if (ret) {
		fprintf(stderr, "flexrig web: refused %s from %s: %s\n", what, peer, why);
		return respond_error(
		    c, ret == -EAGAIN ? MHD_HTTP_SERVICE_UNAVAILABLE : MHD_HTTP_FORBIDDEN, why);
	}
	if (p->too_long)
		return respond_error(c, MHD_HTTP_CONTENT_TOO_LARGE, "command body too long");
	if (!strcmp(what, "stop")) {
		req = json_pack("{s:s}", "cmd", "stop");
	} else {
		json_t *body = json_loadb(p->body, p->len, 0, NULL);
		const char *name = json_string_value(json_object_get(body, "experiment"));
		for (i = 0; name && i < w->n_exp; i++)
			if (!strcmp(name, w->exp_name[i]))
				break;
		if (!name || i == w->n_exp) {
			json_decref(body);
			return respond_error(c, MHD_HTTP_BAD_REQUEST,
					     "start takes {\"experiment\": NAME}, one of those "
					     "flexrig web was started with (--experiment)");
		}
		json_decref(body);
	}
	/* the daemon sees this process's credentials, checked above for the person */
	pthread_mutex_lock(&w->ctl_lock);
	fd = client_connect(w->feed.sock, err, sizeof(err));
	rep = NULL;
	if (fd >= 0) {
		int code;

		/* a start: this process opens the file with its own rights and passes it */
		rep = req ? client_request(fd, req, err, sizeof(err), NULL)
			  : client_start(fd, w->exp_file[i], NULL, NULL, err, sizeof(err), &code);
		close(fd);
	} else {
		json_decref(req);
	}
	pthread_mutex_unlock(&w->ctl_lock);
	struct passwd pw, *res = NULL;
	char pwbuf[1024];
	const char *user =
	    getpwuid_r(uid, &pw, pwbuf, sizeof(pwbuf), &res) || !res ? "?" : pw.pw_name;
	fprintf(stderr, "flexrig web: %s for %s (uid %u) at %s: %s\n", what, user, (unsigned)uid,
		peer, rep ? "ok" : err);
	if (!rep)
		return respond_error(c, fd < 0 ? MHD_HTTP_SERVICE_UNAVAILABLE : MHD_HTTP_CONFLICT,
				     err);
	return respond_json(c, MHD_HTTP_OK, rep);
}

/* ---- /metrics ---- */

/* The daemon's latest status and this process's counters, for Prometheus. */
static enum MHD_Result do_metrics(struct web *w, struct MHD_Connection *c)
{
	const char *accept = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Accept");
	bool om = metrics_wants_openmetrics(accept);
	char *raw = malloc(WEBFEED_STATUS_MAX), *text;
	size_t n = raw ? webfeed_status(&w->feed, raw, WEBFEED_STATUS_MAX) : 0, len = 0;
	json_t *status = n ? json_loadb(raw, n, 0, NULL) : NULL, *feed = webfeed_stats(&w->feed);

	free(raw);
	text = metrics_render(status, feed, om, &len);
	json_decref(status);
	json_decref(feed);
	if (!text)
		return respond_error(c, MHD_HTTP_INTERNAL_SERVER_ERROR, "out of memory");
	return respond(c, MHD_HTTP_OK, om ? METRICS_TYPE_OPENMETRICS : METRICS_TYPE_TEXT, text, len,
		       MHD_RESPMEM_MUST_FREE);
}

/* ---- dispatch ---- */

/* 400, and the connection closed after it: what follows cannot be trusted. */
static enum MHD_Result respond_bad_request(struct MHD_Connection *c, const char *why)
{
	char *s = NULL;
	json_t *o = json_pack("{s:b, s:s}", "ok", 0, "error", why);
	struct MHD_Response *r;
	enum MHD_Result ret;

	if (o)
		s = json_dumps(o, JSON_COMPACT);
	json_decref(o);
	if (!s)
		return MHD_NO;
	r = MHD_create_response_from_buffer(strlen(s), s, MHD_RESPMEM_MUST_FREE);
	if (!r) {
		free(s);
		return MHD_NO;
	}
	common_headers(r);
	MHD_add_response_header(r, "Content-Type", "application/json");
	MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
	ret = MHD_queue_response(c, MHD_HTTP_BAD_REQUEST, r);
	MHD_destroy_response(r);
	return ret;
}

/* The request on @c has arrived whole: its clock stops until the reply is done. */
static void request_in(struct web *w, struct MHD_Connection *c)
{
	const union MHD_ConnectionInfo *ci =
	    MHD_get_connection_info(c, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
	struct web_conn *wc = ci ? ci->socket_context : NULL;

	if (!wc)
		return;
	pthread_mutex_lock(&w->conn_lock);
	wc->in = true;
	pthread_mutex_unlock(&w->conn_lock);
}

static json_t *stats_json(struct web *w)
{
	json_t *o = webfeed_stats(&w->feed);

	json_object_set_new(o, "listen", json_string(w->listen));
	json_object_set_new(o, "control", json_boolean(w->allow_control));
	return o;
}

static enum MHD_Result handle(void *cls, struct MHD_Connection *c, const char *url,
			      const char *method, const char *version, const char *upload,
			      size_t *upload_size, void **con_cls)
{
	struct web *w = cls;

	(void)version;
	if (!*con_cls) {
		const char *bad = request_ambiguity(c, method);
		if (bad)
			return respond_bad_request(c, bad);
	}
	if (!strcmp(method, "POST")) {
		struct post *p = *con_cls;
		if (!p) {
			p = calloc(1, sizeof(*p));
			*con_cls = p;
			return p ? MHD_YES : MHD_NO;
		}
		if (*upload_size) {
			size_t n = *upload_size;
			if (p->len + n > WEB_BODY_MAX) {
				p->too_long = true;
			} else {
				memcpy(p->body + p->len, upload, n);
				p->len += n;
			}
			*upload_size = 0;
			return MHD_YES;
		}
		request_in(w, c); /* the body is in: the request is whole */
		if (strcmp(url, "/api/start") && strcmp(url, "/api/stop"))
			return respond_error(c, MHD_HTTP_NOT_FOUND, "no such command");
		return do_command(w, c, url, p);
	}
	request_in(w, c);
	if (strcmp(method, "GET") && strcmp(method, "HEAD")) {
		struct MHD_Response *r =
		    MHD_create_response_from_buffer(0, NULL, MHD_RESPMEM_PERSISTENT);
		enum MHD_Result ret;
		if (!r)
			return MHD_NO;
		common_headers(r);
		MHD_add_response_header(r, "Allow", "GET, HEAD, POST");
		ret = MHD_queue_response(c, MHD_HTTP_METHOD_NOT_ALLOWED, r);
		MHD_destroy_response(r);
		return ret;
	}
	if (!strcmp(url, "/api/stream"))
		return do_stream(w, c);
	if (!strcmp(url, "/api/stats"))
		return respond_json(c, MHD_HTTP_OK, stats_json(w));
	if (!strcmp(url, "/metrics"))
		return do_metrics(w, c);
	if (!strcmp(url, "/index.html"))
		url = "/";
	for (size_t i = 0; i < web_n_assets; i++)
		if (!strcmp(url, web_assets[i].path))
			return respond_asset(c, &web_assets[i]);
	return respond_error(c, MHD_HTTP_NOT_FOUND, "not found");
}

/* ---- set-up ---- */

/* "HOST:PORT", "[V6]:PORT" or ":PORT" into a listening socket.  Return: fd or -errno. */
static int listen_on(const char *spec, struct web *w, char *err, size_t errlen)
{
	char host[256], port[16];
	const char *colon;
	struct addrinfo hints = {.ai_socktype = SOCK_STREAM,
				 .ai_flags = AI_PASSIVE | AI_NUMERICSERV},
			*res;
	struct sockaddr_storage bound;
	socklen_t blen = sizeof(bound);
	int fd, one = 1, ret;

	if (spec[0] == '[') {
		const char *end = strchr(spec, ']');
		if (!end || end[1] != ':')
			goto bad;
		snprintf(host, sizeof(host), "%.*s", (int)(end - spec - 1), spec + 1);
		colon = end + 1;
	} else {
		colon = strrchr(spec, ':');
		if (!colon)
			goto bad;
		snprintf(host, sizeof(host), "%.*s", (int)(colon - spec), spec);
	}
	snprintf(port, sizeof(port), "%s", colon + 1);
	if (!port[0] || strspn(port, "0123456789") != strlen(port))
		goto bad;
	ret = getaddrinfo(host[0] ? host : NULL, port, &hints, &res);
	if (ret) {
		errmsg(err, errlen, "--listen %s: %s", spec, gai_strerror(ret));
		return -EINVAL;
	}
	fd = socket(res->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0) {
		ret = -errno;
		freeaddrinfo(res);
		errmsg(err, errlen, "socket: %s", strerror(-ret));
		return ret;
	}
	setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
	if (bind(fd, res->ai_addr, res->ai_addrlen) || listen(fd, 64)) {
		ret = -errno;
		errmsg(err, errlen, "cannot listen on %s: %s", spec, strerror(-ret));
		freeaddrinfo(res);
		close(fd);
		return ret;
	}
	freeaddrinfo(res);
	getsockname(fd, (struct sockaddr *)&bound, &blen);
	addr_str((struct sockaddr *)&bound, w->listen, sizeof(w->listen));
	return fd;
bad:
	errmsg(err, errlen, "--listen wants HOST:PORT, [IPV6]:PORT or :PORT, got '%s'", spec);
	return -EINVAL;
}

static int add_experiment(struct web *w, const char *file)
{
	static struct cfg cfg; /* init only */
	char err[CFG_ERR_MAX];

	if (w->n_exp == WEB_EXP_MAX) {
		fprintf(stderr, "flexrig web: at most %d --experiment files\n", WEB_EXP_MAX);
		return EXIT_USAGE;
	}
	if (!realpath(file, w->exp_file[w->n_exp])) {
		fprintf(stderr, "flexrig web: %s: %s\n", file, strerror(errno));
		return EXIT_CONFIG;
	}
	if (cfg_load(w->exp_file[w->n_exp], NULL, 0, &cfg, err, sizeof(err))) {
		fprintf(stderr, "flexrig web: %s\n", err);
		return EXIT_CONFIG;
	}
	for (int i = 0; i < w->n_exp; i++)
		if (!strcmp(w->exp_name[i], cfg.name)) {
			fprintf(stderr, "flexrig web: two experiments are called '%s'\n", cfg.name);
			return EXIT_USAGE;
		}
	snprintf(w->exp_name[w->n_exp], sizeof(w->exp_name[0]), "%s", cfg.name);
	w->n_exp++;
	return 0;
}

static const char usage_text[] =
    "usage: flexrig web [--listen HOST:PORT] [--socket PATH] [--backlog N]\n"
    "                   [--allow-control [--experiment FILE]... [--group NAME]]\n"
    "  --listen HOST:PORT  where to serve (default 127.0.0.1:8080; port 0: any free one)\n"
    "  --socket PATH       flexrigd's socket\n"
    "  --allow-control     let the page stop the experiment, and start the --experiment\n"
    "                      files, for users flexrigd would take commands from\n"
    "  --group NAME        the daemon's daemon.group (default flexrig)\n"
    "  --backlog N         events kept (default 2048, about 20 s at 100 Hz): what a new\n"
    "                      page starts with, and how far a slow one may fall behind\n";

/* The command line of flexrig web. */
struct web_args {
	const char *listen, *sock, *group;
	long backlog;
};

/* Parse @argv into @a and @w's options.  Return: -1 to go on, or the exit code. */
static int web_options(struct web *w, struct web_args *a, int argc, char **argv)
{
	static const struct option opts[] = {
	    {"listen", required_argument, NULL, 'l'},  {"socket", required_argument, NULL, 'S'},
	    {"allow-control", no_argument, NULL, 'C'}, {"experiment", required_argument, NULL, 'e'},
	    {"group", required_argument, NULL, 'g'},   {"backlog", required_argument, NULL, 'b'},
	    {"help", no_argument, NULL, 'h'},	       {0, 0, 0, 0},
	};
	char *end;
	int opt, code;

	optind = 1;
	while ((opt = getopt_long(argc, argv, "l:S:Ce:g:b:h", opts, NULL)) != -1) {
		switch (opt) {
		case 'l':
			a->listen = optarg;
			break;
		case 'S':
			a->sock = optarg;
			break;
		case 'C':
			w->allow_control = true;
			break;
		case 'e':
			code = add_experiment(w, optarg);
			if (code)
				return code;
			break;
		case 'g':
			a->group = optarg;
			break;
		case 'b':
			a->backlog = strtol(optarg, &end, 10);
			if (*end || a->backlog < WEBFEED_SLOTS_MIN ||
			    a->backlog > WEBFEED_SLOTS_MAX) {
				fprintf(stderr,
					"flexrig web: --backlog wants a whole number from %d "
					"to %d\n",
					WEBFEED_SLOTS_MIN, WEBFEED_SLOTS_MAX);
				return EXIT_USAGE;
			}
			break;
		case 'h':
			fputs(usage_text, stdout);
			return 0;
		default:
			fputs(usage_text, stderr);
			return EXIT_USAGE;
		}
	}
	if (optind != argc) {
		fputs(usage_text, stderr);
		return EXIT_USAGE;
	}
	if (w->n_exp && !w->allow_control) {
		fprintf(stderr, "flexrig web: --experiment only means something with "
				"--allow-control\n");
		return EXIT_USAGE;
	}
	return -1;
}

/* libmicrohttpd on the listening @fd, and the reaper; on failure @fd is closed.  Return: 0 or 1. */
static int web_serve(struct web *w, int fd)
{
	struct sockaddr_storage ss;
	socklen_t sslen = sizeof(ss);

	getsockname(fd, (struct sockaddr *)&ss, &sslen);
	w->mhd = MHD_start_daemon(
	    MHD_USE_THREAD_PER_CONNECTION | MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_POLL |
		MHD_USE_ERROR_LOG | (ss.ss_family == AF_INET6 ? MHD_USE_IPv6 : 0),
	    0, NULL, NULL, handle, w, MHD_OPTION_EXTERNAL_LOGGER, mhd_log, w,
	    MHD_OPTION_LISTEN_SOCKET, fd, MHD_OPTION_CONNECTION_LIMIT, (unsigned)WEB_CONNECTIONS,
	    MHD_OPTION_PER_IP_CONNECTION_LIMIT, (unsigned)WEB_CONNECTIONS, /* make_room's */
	    MHD_OPTION_STRICT_FOR_CLIENT, (int)1, MHD_OPTION_CONNECTION_TIMEOUT,
	    (unsigned)WEB_TIMEOUT_S, MHD_OPTION_NOTIFY_COMPLETED, on_completed, w,
	    MHD_OPTION_NOTIFY_CONNECTION, on_connection, w, MHD_OPTION_END);
	if (!w->mhd) {
		fprintf(stderr, "flexrig web: libmicrohttpd would not start on %s\n", w->listen);
		close(fd);
		return 1;
	}
	if (pthread_create(&w->reaper, NULL, reaper_main, w)) {
		fprintf(stderr, "flexrig web: cannot start the reaper thread\n");
		MHD_stop_daemon(w->mhd);
		return 1;
	}
	return 0;
}

int cmd_web(int argc, char **argv)
{
	static struct web w;
	struct web_args a = {
	    .listen = "127.0.0.1:8080", .group = "flexrig", .backlog = WEBFEED_SLOTS};
	char err[1024];
	sigset_t sigs;
	int fd, code, sig;

	memset(&w, 0, sizeof(w));
	code = web_options(&w, &a, argc, argv);
	if (code >= 0)
		return code;
	snprintf(w.group_name, sizeof(w.group_name), "%s", a.group);
	struct group *gr = getgrnam(a.group);
	w.group = gr ? gr->gr_gid : (gid_t)-1;
	pthread_mutex_init(&w.ctl_lock, NULL);
	pthread_mutex_init(&w.conn_lock, NULL);

	if (webfeed_init(&w.feed, client_socket_path(a.sock), (unsigned)a.backlog, err,
			 sizeof(err))) {
		fprintf(stderr, "flexrig web: %s\n", err);
		return 1;
	}
	fd = listen_on(a.listen, &w, err, sizeof(err));
	if (fd < 0) {
		fprintf(stderr, "flexrig web: %s\n", err);
		code = fd == -EINVAL ? EXIT_USAGE : 1;
		goto err_feed;
	}
	/* SIGINT and SIGTERM are taken by sigwait below, in no other thread */
	sigemptyset(&sigs);
	sigaddset(&sigs, SIGINT);
	sigaddset(&sigs, SIGTERM);
	pthread_sigmask(SIG_BLOCK, &sigs, NULL);
	signal(SIGPIPE, SIG_IGN);

	if (webfeed_start(&w.feed)) {
		fprintf(stderr, "flexrig web: cannot start the feed thread\n");
		code = 1;
		close(fd);
		goto err_feed;
	}
	code = web_serve(&w, fd);
	if (code)
		goto err_stop;
	if (w.allow_control)
		printf("flexrig web: http://%s/ for flexrigd at %s; commands: stop and start of "
		       "%d experiment(s), for root, flexrigd's user and group '%s'\n",
		       w.listen, w.feed.sock, w.n_exp, a.group);
	else
		printf("flexrig web: http://%s/ for flexrigd at %s (read-only)\n", w.listen,
		       w.feed.sock);
	fflush(stdout);

	while (sigwait(&sigs, &sig) == 0 && sig != SIGINT && sig != SIGTERM)
		;
	atomic_store(&w.reaper_quit, true);
	pthread_join(w.reaper, NULL);
	webfeed_stop(&w.feed); /* every stream ends: its read returns -ESHUTDOWN */
	MHD_stop_daemon(w.mhd);
	webfeed_free(&w.feed);
	return 0;

err_stop:
	webfeed_stop(&w.feed);
err_feed:
	webfeed_free(&w.feed);
	return code;
}
