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

static const char usage[] =
    "flexrigd -c RIG.yaml [--socket PATH] [--set KEY=VALUE]...\n"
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

int service_main(int argc, char **argv)
{
	static const struct option opts[] = {
		{"config", required_argument, NULL, 'c'},
		{"socket", required_argument, NULL, 'S'},
		{"set", required_argument, NULL, 's'},
		{"help", no_argument, NULL, 'h'},
		{0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage, .shortopts = "c:S:s:h", .longopts = opts};
	static struct cfg cfg, spare[2];
	static struct loop loop;
	static struct sock srv;
	static struct notify nfy;
	struct cfg_override over[64];
	const char *file = NULL, *sock = NULL;
	char err[CFG_ERR_MAX];
	struct sigaction sa;
	int opt, n_over = 0, ret;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'c':
			file = optarg;
			break;
		case 'S':
			sock = optarg;
			break;
		default: /* 's' */
			if (n_over == 64 || cfg_override_parse(optarg, &over[n_over])) {
				fprintf(stderr, "flexrigd: --set wants KEY=VALUE, got '%s'\n", optarg);
				return EXIT_USAGE;
			}
			n_over++;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	if (!file)
		return cmdline_usage_error(&cl);
	if (cfg_load(file, over, n_over, &cfg, err, sizeof(err))) {
		fprintf(stderr, "flexrigd: %s\n", err);
		return EXIT_CONFIG;
	}
	cfg.loop.clock = CFG_CLOCK_REAL; /* a service drives its rig in real time */
	if (!sock)
		sock = cfg.daemon.socket_path;

	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);
	sa.sa_handler = SIG_IGN;
	sigaction(SIGPIPE, &sa, NULL);
	if (notify_open(&nfy, &loop, err, sizeof(err)))
		fprintf(stderr, "flexrigd: warning: %s; not telling the service manager\n", err);

	ret = loop_init(&loop, &cfg, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrigd: %s\n", err);
		return ret == -EINVAL ? EXIT_CONFIG : EXIT_FAILURE;
	}
	make_parent(sock);
	ret = sock_open(&srv, &loop, &cfg, sock, cfg.daemon.group, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrigd: %s\n", err);
		loop_fini(&loop);
		return EXIT_FAILURE;
	}
	srv.hup = &hup_flag;
	srv.cfg_file = file;
	srv.over = over;
	srv.n_over = n_over;
	srv.spare[0] = &spare[0];
	srv.spare[1] = &spare[1];
	loop_rt_setup(&loop, stderr);
	if (sock_start(&srv)) {
		fprintf(stderr, "flexrigd: cannot start the control thread\n");
		sock_close(&srv);
		loop_fini(&loop);
		return EXIT_FAILURE;
	}
	fprintf(stderr, "flexrigd: %s on %s, %s backend, %.3g ms period, outputs at 0 V\n",
		cfg.name, sock, loop.hal.ops->name, cfg.loop.period_ms);
	if (notify_start(&nfy)) /* READY=1: config, HAL, model and socket up, outputs at 0 V */
		fprintf(stderr, "flexrigd: warning: cannot start the notify thread\n");

	loop_run(&loop, &stop_flag, false);
	notify_stop(&nfy); /* STOPPING=1 */

	hal_safe(&loop.hal);
	sock_close(&srv);   /* joins the socket thread */
	sock_collect(&srv); /* an experiment the loop ended on its way out */
	loop_fini(&loop);
	fprintf(stderr, "flexrigd: %s, outputs at 0 V\n",
		stop_flag ? "stopped by signal" : "shut down on request");
	return 0;
}
