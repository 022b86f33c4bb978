/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd_canrig.c - `flexrig can-rig FILE`: the simulated rig served over a
 * CAN bus, for running whole experiments through the CAN backend with no
 * hardware.  It opens hal/sim.c with the same experiment file and plays
 * the drives' part of backend.can's protocol: on each SYNC it reads the
 * sim and sends the sensor frames; each complete set of command frames
 * is written to the sim, which steps its plant.  Without SYNC
 * (sync_id: -1) it sends the sensor frames every loop period on its own
 * clock, as a drive's cyclic messages would.
 *
 * Fault switches for tests: --fault silent (stop answering) or
 * --fault garbage (short and random frames) after --after N ticks.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/cfg.h"
#include "config/cmdline.h"
#include "cli/cmd.h"
#include "hal/canframe.h"
#include "hal/clock.h"
#include "hal/hal.h"
#include "hal/sim.h"

#define OVERRIDES_MAX 32

extern int can_socket_open(const char *ifname, const uint32_t *ids, int n_ids, bool errors,
			   char *err, size_t errlen) __attribute__((weak));
extern int can_send(int fd, uint32_t id, const uint8_t *data, unsigned len) __attribute__((weak));
extern int can_recv(int fd, uint32_t *id, uint8_t data[8], unsigned *len, bool *is_error)
	__attribute__((weak));

static volatile sig_atomic_t stop_flag; /* the one mutable file-scope state */

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

enum rig_fault { RIG_FAULT_NONE, RIG_FAULT_SILENT, RIG_FAULT_GARBAGE };

struct rig {
	const struct cfg *cfg;
	void *sim;
	int fd;
	int64_t period_ns;
	uint64_t ticks;      /* sensor sets sent (or due, when faulty) */
	uint64_t applied;    /* complete command sets written to the sim */
	double cmd_V[CFG_JOINTS];
	uint32_t cmd_seen;
	enum rig_fault fault;
	uint64_t fault_after;
	uint64_t rng;
	int send_errors;
};

static const char usage[] = "flexrig can-rig FILE [--set KEY=VALUE]... [--fault silent|garbage "
			    "[--after TICKS]]\n"
			    "  serves the simulated rig of FILE on backend.can.interface";

/* One tick's sensor frames: from the sim, or broken as the fault switch says. */
static void send_sensors(struct rig *r)
{
	const struct cfg_can *cc = &r->cfg->backend.can;
	struct canframe_tx tx;
	struct hal_in in;

	memset(&in, 0, sizeof(in));
	hal_sim_ops.read(r->sim, (int64_t)r->ticks * r->period_ns, &in);
	canframe_tx_sensors(cc, in.enc_counts, in.bridge_V, &tx);
	r->ticks++;
	if (r->fault != RIG_FAULT_NONE && r->ticks > r->fault_after) {
		if (r->fault == RIG_FAULT_SILENT)
			return;
		/* xorshift: random bytes, and every frame one byte short of its signals */
		for (int i = 0; i < tx.n; i++) {
			for (int b = 0; b < CANFRAME_DATA_MAX; b++) {
				r->rng ^= r->rng << 13;
				r->rng ^= r->rng >> 7;
				r->rng ^= r->rng << 17;
				tx.data[i][b] = (uint8_t)r->rng;
			}
			tx.len[i] = (uint8_t)(tx.len[i] - 1);
		}
	}
	for (int i = 0; i < tx.n; i++)
		if (can_send(r->fd, tx.id[i], tx.data[i], tx.len[i]))
			r->send_errors++;
}

static void on_frame(struct rig *r, uint32_t id, const uint8_t *data, unsigned len)
{
	const struct cfg_can *cc = &r->cfg->backend.can;
	const uint32_t all = (1u << CFG_JOINTS) - 1;

	if (cc->sync_id >= 0 && id == (uint32_t)cc->sync_id) {
		send_sensors(r);
		return;
	}
	if (canframe_rx_commands(cc, id, data, len, r->cmd_V, &r->cmd_seen) < 0)
		return; /* a short command frame is ignored: the drive keeps its last command */
	if ((r->cmd_seen & all) == all) {
		struct hal_out out = {{r->cmd_V[0], r->cmd_V[1]}};

		hal_sim_ops.write(r->sim, &out);
		r->applied++;
		r->cmd_seen = 0;
	}
}

static int serve(struct rig *r)
{
	const struct cfg_can *cc = &r->cfg->backend.can;
	int64_t next = mono_ns() + r->period_ns;

	while (!stop_flag) {
		struct pollfd p = {.fd = r->fd, .events = POLLIN};
		int timeout_ms = -1;
		uint32_t id = 0;
		uint8_t data[CANFRAME_DATA_MAX];
		unsigned len = 0;
		bool is_err = false;
		int got;

		if (cc->sync_id < 0) {
			int64_t left = next - mono_ns();

			if (left <= 0) {
				send_sensors(r);
				next += r->period_ns;
				continue;
			}
			timeout_ms = (int)((left + 999999) / 1000000);
		}
		if (poll(&p, 1, timeout_ms) < 0 && errno != EINTR) {
			perror("flexrig can-rig: poll");
			return -errno;
		}
		while ((got = can_recv(r->fd, &id, data, &len, &is_err)) == 1)
			if (!is_err)
				on_frame(r, id, data, len);
		if (got < 0) {
			fprintf(stderr, "flexrig can-rig: receive: %s\n", strerror(-got));
			return got;
		}
	}
	return 0;
}

/*
 * cmd_canrig - the `can-rig` subcommand.  Context: init (a whole program).
 * Return: 0 stopped by SIGINT/SIGTERM, 1 failure, 64 usage, 78 bad config.
 */
/* can-rig's options into @over and @r.  Return: -1 to go on, or the exit code. */
static int canrig_options(int argc, char **argv, struct cfg_override *over, int *n_over,
			  struct rig *r)
{
	static const struct option opts[] = {
		{"set", required_argument, NULL, 's'},
		{"fault", required_argument, NULL, 'f'},
		{"after", required_argument, NULL, 'a'},
		{"help", no_argument, NULL, 'h'},
		{0, 0, 0, 0},
	};
	struct cmdline cl = {.usage = usage,
			     .shortopts = "s:f:a:h",
			     .longopts = opts,
			     .min_args = 1,
			     .max_args = 1};
	char *end;
	int opt;

	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 's':
			if (*n_over == OVERRIDES_MAX ||
			    cfg_override_parse(optarg, &over[*n_over])) {
				fprintf(stderr, "flexrig can-rig: --set wants KEY=VALUE, got '%s'\n",
					optarg);
				return EXIT_USAGE;
			}
			(*n_over)++;
			break;
		case 'f':
			if (!strcmp(optarg, "silent"))
				r->fault = RIG_FAULT_SILENT;
			else if (!strcmp(optarg, "garbage"))
				r->fault = RIG_FAULT_GARBAGE;
			else {
				fprintf(stderr, "flexrig can-rig: --fault is silent or garbage\n");
				return EXIT_USAGE;
			}
			break;
		case 'a':
			r->fault_after = strtoull(optarg, &end, 10);
			if (!*optarg || *end) {
				fprintf(stderr, "flexrig can-rig: --after wants a tick count\n");
				return EXIT_USAGE;
			}
			break;
		}
	}
	return cl.code >= 0 ? cl.code : -1;
}

/* The CAN ids the rig listens to: SYNC (if used) and each DAC frame's, once each. */
static int listen_ids(const struct cfg *c, uint32_t *ids)
{
	int n_ids = 0;

	if (c->backend.can.sync_id >= 0)
		ids[n_ids++] = (uint32_t)c->backend.can.sync_id;
	for (int j = 0; j < CFG_JOINTS; j++) {
		bool dup = false;

		for (int k = 0; k < n_ids; k++)
			dup |= ids[k] == (uint32_t)c->backend.can.dac[j].id;
		if (!dup)
			ids[n_ids++] = (uint32_t)c->backend.can.dac[j].id;
	}
	return n_ids;
}

int cmd_canrig(int argc, char **argv)
{
	struct cfg_override over[OVERRIDES_MAX];
	int n_over = 0, ret, n_ids;
	char err[CFG_ERR_MAX];
	static struct cfg c;
	struct rig r = {.rng = 0x9e3779b97f4a7c15ULL};
	uint32_t ids[2 + CFG_JOINTS];
	struct sigaction sa;
	double dac[2];

	ret = canrig_options(argc, argv, over, &n_over, &r);
	if (ret >= 0)
		return ret;
	if (!can_socket_open) {
		fprintf(stderr, "flexrig can-rig: this build has no CAN support\n");
		return EXIT_FAILURE;
	}
	ret = cfg_load(argv[optind], over, n_over, &c, err, sizeof(err));
	if (!ret)
		ret = canframe_check(&c.backend.can, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig can-rig: %s\n", err);
		return EXIT_CONFIG;
	}
	r.cfg = &c;
	r.period_ns = (int64_t)llround(c.loop.period_ms * 1e6);
	ret = hal_sim_ops.open(&c, &r.sim, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "flexrig can-rig: %s\n", err);
		return ret == -EINVAL ? EXIT_CONFIG : EXIT_FAILURE;
	}
	hal_sim_ops.safe(r.sim);
	n_ids = listen_ids(&c, ids);
	r.fd = can_socket_open(c.backend.can.interface, ids, n_ids, false, err, sizeof(err));
	if (r.fd < 0) {
		fprintf(stderr, "flexrig can-rig: %s\n", err);
		hal_sim_ops.close(r.sim);
		return EXIT_FAILURE;
	}
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	fprintf(stderr, "flexrig can-rig: serving the simulated rig of %s on %s (%s)\n",
		argv[optind], c.backend.can.interface,
		c.backend.can.sync_id >= 0 ? "answers SYNC" : "cyclic, no SYNC");

	ret = serve(&r);

	sim_dac_volts(r.sim, dac);
	printf("can-rig: %llu ticks served, %llu command sets applied, %d send errors; "
	       "DACs at %.4f V, %.4f V\n",
	       (unsigned long long)r.ticks, (unsigned long long)r.applied, r.send_errors, dac[0],
	       dac[1]);
	close(r.fd);
	hal_sim_ops.close(r.sim);
	return ret ? EXIT_FAILURE : 0;
}
