/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * watch.c - `flexrig watch`: a live terminal view of a running flexrigd at
 * about 10 Hz: state, loop timing, angles, deflections, DAC volts, and the
 * observer error now / RMS / max with a sparkline of each.  Plain ANSI
 * escapes, sized for an 80x24 terminal over ssh; q or Ctrl-C quits and
 * the terminal is put back as it was.
 */
#include <getopt.h>
#include <jansson.h>
#include <locale.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "cli/client.h"
#include "cli/cmd.h"

#define TRACE_LEN 48 /* sparkline samples: 4.8 s at 10 Hz */
#define EOL "\033[K\r\n"

static volatile sig_atomic_t quit_flag; /* the one mutable file-scope state */

static void on_quit(int sig)
{
	(void)sig;
	quit_flag = 1;
}

struct trace {
	double v[TRACE_LEN];
	int n, head;
};

static void trace_add(struct trace *t, double v)
{
	t->v[t->head] = isfinite(v) ? v : 0;
	t->head = (t->head + 1) % TRACE_LEN;
	if (t->n < TRACE_LEN)
		t->n++;
}

/* One line of |error| as bars scaled to its own peak. */
static void sparkline(FILE *f, const struct trace *t, bool utf8)
{
	static const char *const blocks[] = {"\u2581", "\u2582", "\u2583", "\u2584",
					     "\u2585", "\u2586", "\u2587", "\u2588"};
	static const char ascii[] = " .:-=+*#";
	double peak = 0;

	for (int i = 0; i < t->n; i++)
		peak = fmax(peak, fabs(t->v[i]));
	for (int i = 0; i < t->n; i++) {
		double x = t->v[(t->head - t->n + i + TRACE_LEN) % TRACE_LEN];
		int k = peak > 0 ? (int)floor(fabs(x) / peak * 7.999) : 0;
		if (utf8)
			fputs(blocks[k], f);
		else
			fputc(ascii[k], f);
	}
}

/* Does the locale speak UTF-8 (for the sparklines' block characters)? */
static bool locale_utf8(void)
{
	const char *lang;

	setlocale(LC_CTYPE, "");
	lang = getenv("LC_ALL");
	if (!lang || !*lang)
		lang = getenv("LC_CTYPE");
	if (!lang || !*lang)
		lang = getenv("LANG");
	return lang && (strstr(lang, "UTF-8") || strstr(lang, "utf8") || strstr(lang, "UTF8"));
}

/* The observer's error now, its RMS and maximum over the experiment, and a trace of each. */
static void draw_errors(json_t *s, struct trace tr[4], bool utf8)
{
	static const char *const label[4] = {"angle 1 (mrad)", "angle 2 (mrad)", "defl 1 (mm)   ",
					     "defl 2 (mm)   "};
	json_t *last = json_object_get(s, "last"), *exp = json_object_get(s, "experiment");

	printf(EOL "observer error   now       RMS       max   trace" EOL);
	for (int k = 0; k < 4; k++) {
		const char *key = k < 2 ? "err_theta_rad" : "err_defl_m";
		const char *rk = k < 2 ? "rms_angle_error_rad" : "rms_deflection_error_m";
		const char *mk = k < 2 ? "max_angle_error_rad" : "max_deflection_error_m";
		double now_v = 1e3 * client_jget(last, key, k % 2);
		trace_add(&tr[k], now_v);
		printf("%s %8.3f  %8.3f  %8.3f   ", label[k], now_v,
		       exp ? 1e3 * client_jget(exp, rk, k % 2) : NAN,
		       exp ? 1e3 * client_jget(exp, mk, k % 2) : NAN);
		sparkline(stdout, &tr[k], utf8);
		fputs(EOL, stdout);
	}
}

/* Keys one at a time without echo (ISIG kept for ^C), the alternate screen; @saved to restore. */
static void screen_enter(struct termios *saved)
{
	struct termios raw;

	tcgetattr(STDIN_FILENO, saved);
	raw = *saved;
	raw.c_lflag &= ~(tcflag_t)(ICANON | ECHO);
	raw.c_cc[VMIN] = 0;
	raw.c_cc[VTIME] = 0;
	tcsetattr(STDIN_FILENO, TCSANOW, &raw);
	fputs("\033[?1049h\033[?25l\033[2J", stdout); /* alternate screen, no cursor */
}

/* Wait up to 100 ms for a key; q, Q or ^C ends the watch. */
static void read_keys(void)
{
	struct pollfd p = {.fd = STDIN_FILENO, .events = POLLIN};

	if (poll(&p, 1, 100) > 0) {
		char ch;
		while (read(STDIN_FILENO, &ch, 1) == 1)
			if (ch == 'q' || ch == 'Q' || ch == 3)
				quit_flag = 1;
	}
}

int cmd_watch(int argc, char **argv)
{
	static const struct option opts[] = {
		{"socket", required_argument, NULL, 'S'},
		{"help", no_argument, NULL, 'h'},
		{0, 0, 0, 0},
	};
	const char *sock = NULL;
	struct termios saved;
	struct trace tr[4] = {{{0}, 0, 0}};
	char err[512];
	bool utf8;
	int opt, fd, code = 0;

	optind = 1;
	while ((opt = getopt_long(argc, argv, "S:h", opts, NULL)) != -1) {
		if (opt == 'S') {
			sock = optarg;
		} else {
			fprintf(opt == 'h' ? stdout : stderr, "usage: flexrig watch [--socket PATH]\n");
			return opt == 'h' ? 0 : EXIT_USAGE;
		}
	}
	if (!isatty(STDIN_FILENO) || !isatty(STDOUT_FILENO)) {
		fprintf(stderr, "flexrig: watch needs a terminal; `flexrig status` or "
				"`flexrig tail` work in scripts\n");
		return EXIT_USAGE;
	}
	fd = client_connect(client_socket_path(sock), err, sizeof(err));
	if (fd < 0) {
		fprintf(stderr, "flexrig: %s\n", err);
		return 1;
	}
	utf8 = locale_utf8();

	struct sigaction sa = {.sa_handler = on_quit};
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);
	screen_enter(&saved);

	while (!quit_flag) {
		json_t *s = client_request(fd, json_pack("{s:s}", "cmd", "status"), err, sizeof(err),
					   NULL);
		time_t now = time(NULL);
		char clock[32];

		strftime(clock, sizeof(clock), "%H:%M:%S", localtime(&now));
		fputs("\033[H", stdout);
		printf("flexrig watch   q or Ctrl-C quits %38s" EOL, clock);
		if (!s) {
			printf(EOL "  %s" EOL "\033[J", err);
			fflush(stdout);
			code = 1;
			break;
		}
		client_print_status(stdout, s, EOL);
		draw_errors(s, tr, utf8);
		fputs("\033[J", stdout);
		fflush(stdout);
		json_decref(s);
		read_keys();
	}
	fputs("\033[?25h\033[?1049l", stdout); /* cursor back, main screen back */
	fflush(stdout);
	tcsetattr(STDIN_FILENO, TCSANOW, &saved);
	close(fd);
	if (code)
		fprintf(stderr, "flexrig: %s\n", err);
	return code;
}
