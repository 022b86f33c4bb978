/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * ctlload.c - loads a running flexrigd's socket the way a bad day
 * would: N subscribers at decimation 1, one client that subscribes and
 * never reads, and a client that sends malformed, oversized and unknown
 * lines.  Checks that every subscriber saw every tick (no gap in
 * loop_tick) and that the daemon answered every bad line with an error.
 *
 *   ctlload SOCKET [--subscribers N] [--malformed N] [--seconds S]
 * Prints one summary line; exits 1 on any gap or missing reply.
 */
#include <errno.h>
#include <jansson.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#define MAX_SUBS 64

static int dial(const char *path)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	int fd = socket(AF_UNIX, SOCK_STREAM, 0);

	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", path);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof(sa))) {
		perror("ctlload: connect");
		exit(2);
	}
	return fd;
}

static void say(int fd, const char *s)
{
	size_t n = strlen(s);
	while (n) {
		ssize_t w = write(fd, s, n);
		if (w <= 0) {
			perror("ctlload: write");
			exit(2);
		}
		s += w;
		n -= (size_t)w;
	}
}

static double now_s(void)
{
	struct timespec t;
	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

struct sub {
	int fd;
	char buf[1 << 16];
	size_t len;
	long long last; /* last loop_tick, -1 before the first */
	long long lines, gaps;
	bool got_reply;
};

/* Consume whole lines; count records and gaps in loop_tick. */
static void drain(struct sub *s)
{
	ssize_t r = recv(s->fd, s->buf + s->len, sizeof(s->buf) - s->len, MSG_DONTWAIT);
	char *p, *nl;

	if (r <= 0)
		return;
	s->len += (size_t)r;
	p = s->buf;
	while ((nl = memchr(p, '\n', s->len - (size_t)(p - s->buf)))) {
		json_t *o = json_loadb(p, (size_t)(nl - p), 0, NULL);
		if (o && json_object_get(o, "loop_tick")) {
			long long t = json_integer_value(json_object_get(o, "loop_tick"));
			if (s->last >= 0 && t != s->last + 1)
				s->gaps++;
			s->last = t;
			s->lines++;
		} else if (o) {
			s->got_reply = true;
		}
		json_decref(o);
		p = nl + 1;
	}
	s->len -= (size_t)(p - s->buf);
	memmove(s->buf, p, s->len);
}

int main(int argc, char **argv)
{
	int n_subs = 16, n_bad = 10000;
	double seconds = 3;
	static struct sub subs[MAX_SUBS];

	if (argc < 2) {
		fprintf(stderr, "usage: ctlload SOCKET [--subscribers N] [--malformed N] "
				"[--seconds S]\n");
		return 2;
	}
	for (int i = 2; i + 1 < argc; i += 2) {
		if (!strcmp(argv[i], "--subscribers"))
			n_subs = atoi(argv[i + 1]);
		else if (!strcmp(argv[i], "--malformed"))
			n_bad = atoi(argv[i + 1]);
		else if (!strcmp(argv[i], "--seconds"))
			seconds = atof(argv[i + 1]);
	}
	if (n_subs < 0 || n_subs > MAX_SUBS)
		n_subs = MAX_SUBS;

	for (int i = 0; i < n_subs; i++) {
		subs[i].fd = dial(argv[1]);
		subs[i].last = -1;
		say(subs[i].fd, "{\"cmd\":\"subscribe\",\"decimation\":1}\n");
	}
	/* subscribes, then never reads a byte */
	int deaf = dial(argv[1]);
	say(deaf, "{\"cmd\":\"subscribe\",\"decimation\":1}\n");

	/* the malformed lines, interleaved with a few oversized and unknown ones */
	int bad = dial(argv[1]);
	long long replies = 0;
	char rbuf[1 << 16];
	size_t rlen = 0;
	static char huge[70000];
	memset(huge, 'x', sizeof(huge) - 2);
	huge[sizeof(huge) - 2] = '\n';
	for (int i = 0; i < n_bad; i++) {
		const char *line = i % 1000 == 999 ? huge
				   : i % 3 == 0	    ? "{\"cmd\":\"frobnicate\"}\n"
				   : i % 3 == 1	    ? "{not json\n"
						    : "[\"cmd\", \"status\"]\n";
		say(bad, line);
		/* read replies as they come so that our own side never fills */
		struct pollfd p = {.fd = bad, .events = POLLIN};
		while (poll(&p, 1, 0) > 0) {
			ssize_t r = read(bad, rbuf + rlen, sizeof(rbuf) - rlen);
			if (r <= 0)
				break;
			for (ssize_t k = 0; k < r; k++)
				replies += rbuf[rlen + (size_t)k] == '\n';
		}
		for (int s = 0; s < n_subs; s++)
			drain(&subs[s]);
	}
	double end = now_s() + seconds;
	while (now_s() < end || replies < n_bad) {
		struct pollfd p[MAX_SUBS + 1];
		for (int s = 0; s < n_subs; s++)
			p[s] = (struct pollfd){.fd = subs[s].fd, .events = POLLIN};
		p[n_subs] = (struct pollfd){.fd = bad, .events = POLLIN};
		if (poll(p, (nfds_t)n_subs + 1, 100) <= 0 && now_s() > end + 5)
			break;
		for (int s = 0; s < n_subs; s++)
			if (p[s].revents & POLLIN)
				drain(&subs[s]);
		if (p[n_subs].revents & POLLIN) {
			ssize_t r = read(bad, rbuf, sizeof(rbuf));
			for (ssize_t k = 0; k < r; k++)
				replies += rbuf[k] == '\n';
		}
	}
	long long min_lines = -1, gaps = 0;
	for (int s = 0; s < n_subs; s++) {
		gaps += subs[s].gaps;
		if (min_lines < 0 || subs[s].lines < min_lines)
			min_lines = subs[s].lines;
	}
	printf("ctlload: %d subscribers, fewest records %lld, gaps %lld; %d bad lines, "
	       "%lld error replies; one client never read\n",
	       n_subs, min_lines, gaps, n_bad, replies);
	close(deaf);
	return gaps || replies < n_bad || (n_subs && min_lines < 10) ? 1 : 0;
}
