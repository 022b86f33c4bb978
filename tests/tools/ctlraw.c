/*
 * ctlraw.c - sends raw lines to a flexrigd socket, all in one
 * write(2) (so that the daemon reads them together, as a fast client's
 * would arrive), and prints each reply line it gets, one per line.
 *
 *   ctlraw SOCKET REPLIES TEXT
 * TEXT is sent as given, with \n in it meaning a newline and \t a tab.  Waits for
 * REPLIES lines, at most 3 s; exits 1 if fewer came.
 */
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

int main(int argc, char **argv)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	char out[65536], in[65536];
	size_t n = 0, have = 0;
	int fd, want, got = 0;
	struct timespec t0, t;

	if (argc != 4) {
		fprintf(stderr, "usage: ctlraw SOCKET REPLIES TEXT\n");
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
	if (write(fd, out, n) != (ssize_t)n) {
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
