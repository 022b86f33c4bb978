/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * ctlraw.c - sends raw lines to a flexrigd socket, all in one
 * write(2) (so that the daemon reads them together, as a fast client's
 * would arrive), and prints each reply line it gets, one per line.
 *
 *   ctlraw SOCKET REPLIES TEXT [FILE...]
 * TEXT is sent as given, with \n in it meaning a newline and \t a tab.  Waits for
 * REPLIES lines, at most 3 s; exits 1 if fewer came.  Each FILE is opened
 * (a directory O_DIRECTORY) and passed with TEXT as a descriptor
 * (SCM_RIGHTS), FILE number i as index i of a start request.
 */
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

/* @out's @n bytes, the first with the @nf files @files opened and passed.  Return: 0 or -1. */
static int send_all(int fd, const char *out, size_t n, char **files, int nf)
{
	union {
		struct cmsghdr h;
		char b[CMSG_SPACE(sizeof(int) * 4)];
	} u;
	struct iovec iov = {.iov_base = (void *)out, .iov_len = n};
	struct msghdr m = {.msg_iov = &iov, .msg_iovlen = 1};
	int fds[4];
	ssize_t r;

	for (int i = 0; i < nf; i++) {
		fds[i] = open(files[i], O_RDONLY | O_CLOEXEC | O_NONBLOCK);
		if (fds[i] < 0) {
			perror(files[i]);
			return -1;
		}
	}
	if (nf) {
		memset(&u, 0, sizeof(u));
		m.msg_control = u.b;
		m.msg_controllen = CMSG_SPACE(sizeof(int) * (size_t)nf);
		u.h.cmsg_level = SOL_SOCKET;
		u.h.cmsg_type = SCM_RIGHTS;
		u.h.cmsg_len = CMSG_LEN(sizeof(int) * (size_t)nf);
		memcpy(CMSG_DATA(&u.h), fds, sizeof(int) * (size_t)nf);
	}
	r = sendmsg(fd, &m, MSG_NOSIGNAL);
	for (int i = 0; i < nf; i++)
		close(fds[i]);
	return r == (ssize_t)n ? 0 : -1;
}

int main(int argc, char **argv)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	char out[65536], in[65536];
	size_t n = 0, have = 0;
	int fd, want, got = 0;
	struct timespec t0, t;

	if (argc < 4 || argc > 4 + 4) {
		fprintf(stderr, "usage: ctlraw SOCKET REPLIES TEXT [FILE...]\n");
		return 2;
	}
	want = atoi(argv[2]);
	for (const char *p = argv[3]; *p && n < sizeof(out); p++) {
		if (p[0] == '\\' && (p[1] == 'n' || p[1] == 't')) {
			out[n++] = p[1] == 'n' ? '\n' : '\t';
			p++;
		} else {
			out[n++] = *p;
		}
	}
	fd = socket(AF_UNIX, SOCK_STREAM, 0);
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", argv[1]);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof(sa))) {
		perror("ctlraw: connect");
		return 2;
	}
	if (send_all(fd, out, n, argv + 4, argc - 4)) {
		perror("ctlraw: write");
		return 2;
	}
	clock_gettime(CLOCK_MONOTONIC, &t0);
	while (got < want) {
		struct pollfd pfd = {.fd = fd, .events = POLLIN};
		ssize_t r;

		clock_gettime(CLOCK_MONOTONIC, &t);
		if (t.tv_sec - t0.tv_sec >= 3)
			break;
		if (poll(&pfd, 1, 100) <= 0)
			continue;
		r = read(fd, in + have, sizeof(in) - 1 - have);
		if (r <= 0)
			break;
		have += (size_t)r;
		for (char *nl; got < want && (nl = memchr(in, '\n', have));) {
			size_t len = (size_t)(nl - in) + 1;

			fwrite(in, 1, len, stdout);
			memmove(in, in + len, have - len);
			have -= len;
			got++;
		}
	}
	close(fd);
	if (got < want) {
		fprintf(stderr, "ctlraw: %d of %d replies\n", got, want);
		return 1;
	}
	return 0;
}
