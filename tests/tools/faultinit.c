/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * faultinit.c - the init path of `flexrig run` (daemon/experiment.c: load,
 * open the loop and its HAL, prepare the experiment, run it, close the
 * HAL, finish the run log, free the loop) in-process, with the Nth
 * allocation, open or file read failing (tests/preload/libinterpose.so),
 * for N = 1, 2, ... until none is hit.  What a process exit hides is
 * checked here: whenever the sim backend is open its DACs hold 0 V
 * outside the run, the loop leaves them at 0 V, and every path that
 * opened the HAL closes it.  Leaks of every unwind accumulate in this one
 * process, for LeakSanitizer (SANITIZE=1) or valgrind to report at exit.
 * Prints one line per class; exits 0 if every N unwound that way.
 * Usage: LD_PRELOAD=.../libinterpose.so faultinit [TMPDIR]
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "daemon/loop.h"
#include "hal/sim.h"
#include "tests/preload/interpose.h"

static int dac_violations, open_leaks;

static bool dacs_zero(const struct loop *l)
{
	double v[2];

	if (!l->hal.ops)
		return true;
	sim_dac_volts(l->hal.priv, v);
	return v[0] == 0.0 && v[1] == 0.0;
}

/* experiment_main's sequence, in order.  Return: 0 done, 1 a clean failure. */
static int one_run(const char *dir)
{
	static struct cfg cfg;
	static struct loop loop;
	static const volatile sig_atomic_t no_stop = 0;
	static const struct cfg_override over[] = {{"loop.duration_s", "0.05"}};
	char err[CFG_ERR_MAX], reason[256];
	struct run_stats st;
	struct exp *e;
	int ret, code = 0;

	if (cfg_load("config/paper.yaml", over, 1, &cfg, err, sizeof(err)))
		return 1;
	if (loop_init(&loop, &cfg, err, sizeof(err))) {
		open_leaks += loop.hal.ops != NULL; /* a failed init leaves nothing open */
		return 1;
	}
	dac_violations += !dacs_zero(&loop); /* opened at 0 V */
	e = exp_prepare(&cfg, &loop, dir, err, sizeof(err), &ret);
	if (!e) {
		dac_violations += !dacs_zero(&loop); /* never driven */
		loop_fini(&loop);
		open_leaks += loop.hal.ops != NULL;
		return 1;
	}
	loop_submit(&loop, e);
	loop_run(&loop, &no_stop, true);
	dac_violations += !dacs_zero(&loop); /* the loop leaves them at 0 V */
	hal_close(&loop.hal);
	e = loop_collect(&loop);
	if (!e || exp_finish(e, &loop, &st, reason, sizeof(reason), err, sizeof(err)))
		code = 1;
	loop_fini(&loop);
	open_leaks += loop.hal.ops != NULL;
	return code;
}

int main(int argc, char **argv)
{
	static const char *const names[] = {"alloc", "open", "read"};
	char tmp[256], dir[320], cmd[300];
	int bad = 0;

	if (!interpose_fault_set) {
		fprintf(stderr, "faultinit: run me with LD_PRELOAD=.../libinterpose.so\n");
		return 2;
	}
	snprintf(tmp, sizeof(tmp), "%s/flexrig-faultinit-XXXXXX", argc > 1 ? argv[1] : "/tmp");
	if (!mkdtemp(tmp)) {
		perror("faultinit: mkdtemp");
		return 2;
	}
	/* once without faults: one-time set-up (stdio, time zone) out of the way */
	snprintf(dir, sizeof(dir), "%s/warm", tmp);
	if (one_run(dir)) {
		fprintf(stderr, "faultinit: the run fails without any fault\n");
		return 1;
	}
	for (int c = 0; c < 3; c++) {
		long n, failed = 0, clean = 0;

		for (n = 1;; n++) {
			int r;

			snprintf(dir, sizeof(dir), "%s/%s-%ld", tmp, names[c], n);
			interpose_fault_set(c, n);
			r = one_run(dir);
			long hits = interpose_fault_hits();
			interpose_fault_set(-1, 0);
			if (!hits)
				break;
			if (r)
				failed++;
			else
				clean++;
		}
		printf("faultinit %s: %ld calls broken one at a time: %ld failed, %ld worked around; "
		       "DACs off 0 V %d times, HAL left open %d times\n",
		       names[c], n - 1, failed, clean, dac_violations, open_leaks);
		bad |= n == 1 || dac_violations || open_leaks;
	}
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", tmp);
	if (system(cmd))
		fprintf(stderr, "faultinit: could not remove %s\n", tmp);
	return bad;
}
