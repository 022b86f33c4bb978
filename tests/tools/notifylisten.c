/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * notifylisten.c - plays the service manager's end of sd_notify(3) for
 * the tests: binds a datagram socket at PATH and prints every message it
 * receives as one line, "SECONDS VAR=VALUE|VAR=VALUE...", SECONDS on the
 * monotonic clock since it started.  Exits after --seconds S (default
 * 60) or on SIGTERM / SIGINT.  Not part of flexrig.
 *
 *   notifylisten PATH [--seconds S]
 */
#include <errno.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

static volatile sig_atomic_t done;

static void on_signal(int sig)
{
	(void)sig;
	done = 1;
}

static double now_s(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
	struct sockaddr_un sa = {.sun_family = AF_UNIX};
	struct sigaction act;
	double seconds = 60, t0;
	char buf[4096];
	int fd;

	if (argc != 2 && !(argc == 4 && !strcmp(argv[2], "--seconds"))) {
		fprintf(stderr, "usage: notifylisten PATH [--seconds S]\n");
		return 64;
	}
	if (argc == 4)
		seconds = atof(argv[3]);
	if (strlen(argv[1]) >= sizeof(sa.sun_path)) {
		fprintf(stderr, "notifylisten: path too long\n");
		return 64;
	}
	memset(&act, 0, sizeof(act));
	act.sa_handler = on_signal;
	sigaction(SIGTERM, &act, NULL);
	sigaction(SIGINT, &act, NULL);
	strcpy(sa.sun_path, argv[1]);
	unlink(argv[1]);
	fd = socket(AF_UNIX, SOCK_DGRAM, 0);
	if (fd < 0 || bind(fd, (struct sockaddr *)&sa, sizeof(sa))) {
		fprintf(stderr, "notifylisten: %s: %s\n", argv[1], strerror(errno));
		return 1;
	}
	setvbuf(stdout, NULL, _IOLBF, 0);
	t0 = now_s();
	while (!done && now_s() - t0 < seconds) {
		struct pollfd p = {.fd = fd, .events = POLLIN};
		ssize_t n;

		if (poll(&p, 1, 100) <= 0)
			continue;
		n = recv(fd, buf, sizeof(buf) - 1, 0);
		if (n < 0)
			continue;
		buf[n] = '\0';
		for (char *c = buf; *c; c++)
			if (*c == '\n')
				*c = '|';
		printf("%.3f %s\n", now_s() - t0, buf);
	}
	close(fd);
	unlink(argv[1]);
	return 0;
}
