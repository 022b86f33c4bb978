/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * service.c - flexrigd in service mode: `flexrigd -c RIG.yaml [--socket PATH]`.
 * Opens the HAL with the DACs at 0 V, serves the socket (daemon/socket.c)
 * from a thread of its own, and runs the RT loop on the main thread until
 * a shutdown request, SIGTERM or SIGINT.  Every exit path passes through
 * the HAL's safe state.
 */
#include <errno.h>
#include <libgen.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "config/cmdline.h"
#include "config/exitcode.h"
#include "daemon/loop.h"
#include "daemon/notify.h"
#include "daemon/service.h"
#include "daemon/socket.h"

/* The only mutable file-scope state: what the signals asked for. */
static volatile sig_atomic_t stop_flag, hup_flag;

static void on_signal(int sig)
{
	if (sig == SIGHUP)
		hup_flag = 1;
	else
		stop_flag = 1;
}

#define OVERRIDES_MAX 64 /* --set options */

static const char usage[] = "flexrigd -c RIG.yaml [--socket PATH] [--set KEY=VALUE]...\n"
			    "       flexrigd --once FILE [--out DIR] [--set KEY=VALUE]... "
			    "[--clock virtual|real] [--quiet]\n"
			    "       flexrigd --version";

/* mkdir -p of @path's parent, for a socket in a directory nobody made yet */
static void make_parent(const char *path)
{
	char buf[256], *dir;

	snprintf(buf, sizeof(buf), "%s", path);
	dir = dirname(buf);
	for (char *p = dir + 1; *p; p++)
		if (*p == '/') {
			*p = '\0';
			mkdir(dir, 0755);
			*p = '/';
		}
	mkdir(dir, 0755);
}

/* What the command line asks for; it lives as long as the service (the reloads read @over). */
struct service_args {
	const char *file, *sock;
	struct cfg_override over[OVERRIDES_MAX];
	int n_over;
};

/* The service's parts: large, and pointed to by each other for its whole life. */
struct service {
	struct cfg cfg, spare[2]; /* the rig's config; two for SIGHUP reloads */
	struct loop loop;
	struct sock srv;
	struct notify nfy;
};

/* Step 1: the command line into @a.  Return: -1 to go on, or the exit code. */
static int parse_args(int argc, char **argv, struct service_args *a)
{
	static const struct option opts[] = {
	    {"config", required_argument, NULL, 'c'},
	    {"socket", required_argument, NULL, 'S'},
	    {"set", required_argument, NULL, 's'},
	    {"help", no_argument, NULL, 'h'},
	    {0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage, .shortopts = "c:S:s:h", .longopts = opts};
	int opt;

	memset(a, 0, sizeof(*a));
	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'c':
			a->file = optarg;
			break;
		case 'S':
			a->sock = optarg;
			break;
		default: /* 's' */
			if (a->n_over == OVERRIDES_MAX ||
			    cfg_override_parse(optarg, &a->over[a->n_over])) {
				fprintf(stderr, "flexrigd: --set wants KEY=VALUE, got '%s'\n",
					optarg);
				return EXIT_USAGE;
			}
			a->n_over++;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	if (!a->file)
		return cmdline_usage_error(&cl);
	return -1;
}

/*
 * Step 2: the rig's config @cfg, on the real clock, and the socket's path
 * (--socket, or daemon.socket_path).  Return: -1 to go on, or the exit code.
 */
static int load_config(struct service_args *a, struct cfg *cfg)
{
	char err[CFG_ERR_MAX];

	if (cfg_load(a->file, a->over, a->n_over, cfg, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: %s\n", err);
		return EXIT_CONFIG;
	}
	cfg->loop.clock = CFG_CLOCK_REAL; /* a service drives its rig in real time */
	if (exp_absolute_output_dir(cfg, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: %s\n", err);
		return EXIT_CONFIG;
	}
	if (!a->sock)
		a->sock = cfg->daemon.socket_path;
	return -1;
}

/* Step 3: SIGINT and SIGTERM stop the service, SIGHUP reloads; SIGPIPE ignored. */
static void catch_signals(void)
{
	struct sigaction sa;

	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);
	sa.sa_handler = SIG_IGN;
	sigaction(SIGPIPE, &sa, NULL);
}

/*
 * Step 4: the service up: the service manager's socket, the loop (the
 * HAL at 0 V), the socket and its thread; this thread made the
 * RT thread.  What fails is taken down again.  Return: -1 to go on (to
 * loop_run), or the exit code.
 */
static int start_service(const struct service_args *a, struct service *s)
{
	char err[CFG_ERR_MAX];
	int ret;

	if (notify_open(&s->nfy, &s->loop, err, sizeof(err)))
		fprintf(stderr, "flexrigd: warning: %s; not telling the service manager\n", err);

	ret = loop_init(&s->loop, &s->cfg, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrigd: %s\n", err);
		return ret == -EINVAL ? EXIT_CONFIG : EXIT_FAILURE;
	}
	/* a client's control plugins: only from the daemon's own config's directories */
	s->loop.plugin_dirs = s->cfg.daemon.plugin_dirs;
	make_parent(a->sock);
	ret = sock_open(&s->srv, &s->loop, &s->cfg, a->sock, s->cfg.daemon.group, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrigd: %s\n", err);
		loop_fini(&s->loop);
		return EXIT_FAILURE;
	}
	s->srv.hup = &hup_flag;
	s->srv.cfg_file = a->file;
	s->srv.over = a->over;
	s->srv.n_over = a->n_over;
	s->srv.spare[0] = &s->spare[0];
	s->srv.spare[1] = &s->spare[1];
	loop_rt_setup(&s->loop, stderr);
	if (sock_start(&s->srv)) {
		fprintf(stderr, "flexrigd: cannot start the socket thread\n");
		sock_close(&s->srv);
		loop_fini(&s->loop);
		return EXIT_FAILURE;
	}
	return -1;
}

int service_main(int argc, char **argv)
{
	static struct service s;
	struct service_args a;
	int code = parse_args(argc, argv, &a);

	if (code < 0)
		code = load_config(&a, &s.cfg);
	if (code >= 0)
		return code;
	catch_signals();
	code = start_service(&a, &s);
	if (code >= 0)
		return code;
	fprintf(stderr, "flexrigd: %s on %s, %s backend, %.3g ms period, outputs at 0 V\n",
		s.cfg.name, a.sock, s.loop.hal.ops->name, s.cfg.loop.period_ms);
	if (notify_start(&s.nfy)) /* READY=1: config, HAL, model and socket up, outputs at 0 V */
		fprintf(stderr, "flexrigd: warning: cannot start the notify thread\n");

	loop_run(&s.loop, &stop_flag, false);
	notify_stop(&s.nfy); /* STOPPING=1 */

	hal_safe(&s.loop.hal);
	sock_close(&s.srv);   /* joins the socket thread */
	sock_collect(&s.srv); /* an experiment the loop ended on its way out */
	loop_fini(&s.loop);
	fprintf(stderr, "flexrigd: %s, outputs at 0 V\n",
		stop_flag ? "stopped by signal" : "shut down on request");
	return 0;
}
