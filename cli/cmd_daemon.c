/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_daemon.c - the `flexrig` commands that talk to a running flexrigd
 * through the socket client (client.c): status, start, stop, reset,
 * shutdown, tail.  Each sends one JSON request line and reads JSON lines
 * back; `flexrig watch` is watch.c's.
 */
#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli/client.h"
#include "cli/cmd.h"
#include "config/cfg.h"
#include "config/cmdline.h"
#include "config/errmsg.h"
#include "config/exitcode.h"
#include "config/openfile.h"
#include "daemon/experiment.h"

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
	client_catch_interrupt(false);
	for (;;) {
		struct timespec ts = {0, 100 * 1000 * 1000};
		const char *ld;
		json_t *rep, *le;
		int code;

		nanosleep(&ts, NULL);
		if (client_interrupted()) {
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
	client_catch_interrupt(true);
	signal(SIGPIPE, SIG_IGN);
	for (size_t i = 0; i < sizeof(tail_cols) / sizeof(tail_cols[0]); i++)
		printf("%s%s", i ? "," : "", tail_cols[i]);
	printf("\n");
	while (!client_interrupted() && count != 0 &&
	       client_read_line(fd, line, sizeof(line), pend, &pend_len) >= 0) {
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
