/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_web.c - flexrig web's parts that need no HTTP: the feed's ring
 * (order, lapping with a count, the latest status and connection state),
 * its reading of the daemon's lines, and who may command the arm from a
 * browser (the peer's user as the kernel reports it, Host and Origin).
 */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "web/webauth.h"
#include "web/webfeed.h"
#include "test.h"

static int count(const char *hay, const char *needle)
{
	int n = 0;

	for (const char *p = hay; (p = strstr(p, needle)); p += strlen(needle))
		n++;
	return n;
}

static void rec_line(char *buf, size_t len, unsigned tick)
{
	snprintf(buf, len, "{\"tick\":0,\"loop_tick\":%u,\"t_s\":0.0,\"state\":\"idle\"}", tick);
}

TEST(web_feed_ring_order_and_lapping)
{
	static struct webfeed f;
	static char buf[1 << 16];
	char err[256], line[128];
	struct webfeed_cursor *fast, *slow;
	ssize_t n;

	CHECK(webfeed_init(&f, "/x", 10, err, sizeof(err)) == -EINVAL);
	CHECK(webfeed_init(&f, "/nonexistent.sock", 64, err, sizeof(err)) == 0);
	fast = webfeed_attach(&f, "127.0.0.1:1");
	slow = webfeed_attach(&f, "127.0.0.1:2");
	CHECK(fast && slow && fast != slow);

	/* the first read: the connection state as it is before any dial */
	n = webfeed_read(&f, fast, buf, sizeof(buf), 10);
	CHECK(n > 0 && strstr(buf, "event: daemon\ndata: {\"connected\":false"));
	n = webfeed_read(&f, fast, buf, sizeof(buf), 10);
	CHECK(n == 0); /* nothing new within 10 ms */

	for (unsigned i = 0; i < 10; i++) {
		rec_line(line, sizeof(line), i);
		CHECK(webfeed_take_line(&f, line, strlen(line)) == WEBFEED_LINE_RECORD);
	}
	n = webfeed_read(&f, fast, buf, sizeof(buf), 10);
	CHECK(n > 0);
	buf[n] = '\0';
	CHECK(count(buf, "event: rec\ndata: {") == 10);
	CHECK(strstr(buf, "\"loop_tick\":0,") < strstr(buf, "\"loop_tick\":9,"));
	/* a small buffer takes whole events only */
	rec_line(line, sizeof(line), 10);
	webfeed_take_line(&f, line, strlen(line));
	rec_line(line, sizeof(line), 11);
	webfeed_take_line(&f, line, strlen(line));
	n = webfeed_read(&f, fast, buf, 80, 10);
	CHECK(n > 0 && n < 80);
	buf[n] = '\0';
	CHECK(count(buf, "event: rec") == 1 && buf[n - 1] == '\n' && buf[n - 2] == '\n');
	n = webfeed_read(&f, fast, buf, sizeof(buf), 10);
	buf[n] = '\0';
	CHECK(count(buf, "\"loop_tick\":11,") == 1);

	/* 100 more: the slow cursor (still at 0) is overtaken by 112 - 64 */
	for (unsigned i = 12; i < 112; i++) {
		rec_line(line, sizeof(line), i);
		webfeed_take_line(&f, line, strlen(line));
	}
	json_t *st = webfeed_stats(&f);
	json_t *ss = json_object_get(st, "streams");
	CHECK(json_array_size(ss) == 2);
	CHECK(json_integer_value(json_object_get(json_array_get(ss, 1), "lost")) == 48);
	CHECK(json_integer_value(json_object_get(json_array_get(ss, 1), "lag")) == 112);
	json_decref(st);
	n = webfeed_read(&f, slow, buf, sizeof(buf), 10);
	buf[n] = '\0';
	CHECK(strstr(buf, "event: lost\ndata: {\"lost\":48,\"total\":48}"));
	CHECK(count(buf, "event: rec") == 64 && strstr(buf, "\"loop_tick\":48,"));
	CHECK(f.streams_lost == 48 && slow->lost == 48);
	/* a gap in the daemon's loop_tick is what the daemon dropped for us */
	rec_line(line, sizeof(line), 120);
	webfeed_take_line(&f, line, strlen(line));
	CHECK(f.upstream_lost == 8 && f.records == 113);

	webfeed_detach(&f, slow);
	st = webfeed_stats(&f);
	CHECK(json_array_size(json_object_get(st, "streams")) == 1);
	json_decref(st);
	webfeed_stop(&f);
	CHECK(webfeed_read(&f, fast, buf, sizeof(buf), 1000) == -ESHUTDOWN);
	webfeed_free(&f);
}

TEST(web_feed_status_is_latest_only)
{
	static struct webfeed f;
	static char buf[1 << 16];
	char err[256];
	const char *status = "{\"ok\":true,\"state\":\"idle\",\"loop_tick\":5,\"period_s\":0.01}";
	const char *status2 =
	    "{\"ok\":true,\"state\":\"running\",\"loop_tick\":6,\"period_s\":0.01}";
	struct webfeed_cursor *c;
	ssize_t n;

	CHECK(webfeed_init(&f, "/nonexistent.sock", 64, err, sizeof(err)) == 0);
	f.connected = true;
	c = webfeed_attach(&f, "peer");
	CHECK(webfeed_take_line(&f, "{\"ok\":true,\"decimation\":1,\"period_s\":0.01}", 41) ==
	      WEBFEED_LINE_OTHER);
	CHECK(webfeed_take_line(&f, "not json", 8) == WEBFEED_LINE_OTHER);
	CHECK(webfeed_take_line(&f, status, strlen(status)) == WEBFEED_LINE_STATUS);
	CHECK(webfeed_take_line(&f, status2, strlen(status2)) == WEBFEED_LINE_STATUS);
	n = webfeed_read(&f, c, buf, sizeof(buf), 10);
	buf[n] = '\0';
	/* one status, the newest, with the web process's own counters */
	CHECK(count(buf, "event: status\n") == 1 && strstr(buf, "\"state\":\"running\""));
	CHECK(strstr(buf, "\"web\":{\"streams\":1,"));
	CHECK(webfeed_read(&f, c, buf, sizeof(buf), 10) == 0);
	webfeed_stop(&f);
	webfeed_free(&f);
}

/* A loopback TCP connection: *@srv is the accepted end. */
static int loop_pair(int *cli, int *srv)
{
	struct sockaddr_in a = {.sin_family = AF_INET, .sin_addr.s_addr = htonl(INADDR_LOOPBACK)};
	socklen_t len = sizeof(a);
	int l = socket(AF_INET, SOCK_STREAM, 0);

	if (l < 0 || bind(l, (struct sockaddr *)&a, sizeof(a)) || listen(l, 1) ||
	    getsockname(l, (struct sockaddr *)&a, &len))
		return -1;
	*cli = socket(AF_INET, SOCK_STREAM, 0);
	if (*cli < 0 || connect(*cli, (struct sockaddr *)&a, sizeof(a)))
		return -1;
	*srv = accept(l, NULL, NULL);
	close(l);
	return *srv < 0 ? -1 : 0;
}

TEST(web_auth_peer_user_from_the_kernel)
{
	struct sockaddr_storage peer, local;
	socklen_t pl = sizeof(peer), ll = sizeof(local);
	uid_t uid = 12345;
	int cli, srv;

	CHECK(loop_pair(&cli, &srv) == 0);
	getpeername(srv, (struct sockaddr *)&peer, &pl);
	getsockname(srv, (struct sockaddr *)&local, &ll);
	CHECK(webauth_is_loopback((struct sockaddr *)&peer));
	CHECK_MSG(webauth_peer_uid((struct sockaddr *)&peer, (struct sockaddr *)&local, &uid) == 0,
		  "sock_diag lookup failed");
	CHECK(uid == geteuid());
	/* after the peer has gone there is no socket to ask about */
	close(cli);
	close(srv);
	usleep(10000);
	int r = webauth_peer_uid((struct sockaddr *)&peer, (struct sockaddr *)&local, &uid);
	CHECK_MSG(r == -ENOENT || (r == 0 && uid == geteuid()), "lookup of a closed pair: %d", r);

	struct sockaddr_in far = {.sin_family = AF_INET};
	inet_pton(AF_INET, "192.0.2.7", &far.sin_addr);
	CHECK(!webauth_is_loopback((struct sockaddr *)&far));
	struct sockaddr_in6 mapped = {.sin6_family = AF_INET6};
	inet_pton(AF_INET6, "::ffff:127.0.0.1", &mapped.sin6_addr);
	CHECK(webauth_is_loopback((struct sockaddr *)&mapped));
}

TEST(web_auth_host_names)
{
	CHECK(webauth_host_is_local("localhost:8080"));
	CHECK(webauth_host_is_local("LOCALHOST"));
	CHECK(webauth_host_is_local("127.0.0.1:8080"));
	CHECK(webauth_host_is_local("127.1.2.3"));
	CHECK(webauth_host_is_local("[::1]:8080"));
	CHECK(!webauth_host_is_local("[::2]:8080"));
	CHECK(!webauth_host_is_local("evil.example:8080"));
	CHECK(!webauth_host_is_local("localhost.evil.example"));
	CHECK(!webauth_host_is_local("128.0.0.1"));
	CHECK(!webauth_host_is_local(""));
	CHECK(!webauth_host_is_local(NULL));
	CHECK(!webauth_host_is_local("[::1"));
}

TEST(web_auth_rules)
{
	struct sockaddr_storage peer, local;
	socklen_t pl = sizeof(peer), ll = sizeof(local);
	char why[512];
	uid_t uid;
	int cli, srv;

	CHECK(webauth_uid_may_control(0, 999, (gid_t)-1));
	CHECK(webauth_uid_may_control(999, 999, (gid_t)-1));
	CHECK(!webauth_uid_may_control(65534, 0, (gid_t)-1));
	CHECK(webauth_uid_may_control(65534, 0, 65534)); /* nobody's own group, if asked */
	CHECK(!webauth_uid_may_control(65534, 0, 0));

	CHECK(loop_pair(&cli, &srv) == 0);
	getpeername(srv, (struct sockaddr *)&peer, &pl);
	getsockname(srv, (struct sockaddr *)&local, &ll);
	struct webauth_req ok =
			       {
				   .control_enabled = true,
				   .peer = (struct sockaddr *)&peer,
				   .local = (struct sockaddr *)&local,
				   .host = "127.0.0.1:8080",
				   .origin = "http://127.0.0.1:8080",
				   .content_type = "application/json",
				   .daemon_known = true,
				   .daemon_uid = geteuid(),
				   .group = (gid_t)-1,
				   .group_name = "flexrig",
			       },
			   r;
	CHECK(webauth_check(&ok, &uid, why, sizeof(why)) == 0 && uid == geteuid());
	r = ok;
	r.content_type = "application/json; charset=utf-8";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == 0);
	r = ok;
	r.origin = NULL; /* curl, or a same-origin GET-like client */
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == 0);

	r = ok;
	r.control_enabled = false;
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM &&
	      strstr(why, "--allow-control"));
	r = ok;
	r.content_type = "text/plain";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM &&
	      strstr(why, "application/json"));
	r = ok;
	r.content_type = "application/jsonp";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM);
	r = ok;
	r.host = "rebound.example:8080";
	r.origin = "http://rebound.example:8080";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM &&
	      strstr(why, "rebound.example"));
	r = ok;
	r.origin = "http://evil.example";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM && strstr(why, "Origin"));
	r = ok;
	r.origin = "null";
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM);
	r = ok;
	struct sockaddr_in far = {.sin_family = AF_INET, .sin_port = htons(4000)};
	inet_pton(AF_INET, "192.0.2.7", &far.sin_addr);
	r.peer = (struct sockaddr *)&far;
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM && strstr(why, "192.0.2.7:4000"));
	r = ok;
	r.daemon_known = false;
	CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EAGAIN);
	if (geteuid() != 0) {
		r = ok;
		r.daemon_uid = geteuid() + 1;
		CHECK(webauth_check(&r, &uid, why, sizeof(why)) == -EPERM &&
		      strstr(why, "permission denied"));
	}
	close(cli);
	close(srv);
}
