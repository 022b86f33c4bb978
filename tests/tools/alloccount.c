/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * alloccount.c - counts the heap calls (malloc, calloc, realloc, free and
 * the aligned allocators) the RT thread makes, through the preloaded
 * tests/preload/libinterpose.so, which counts per thread.  The main
 * thread is the RT thread, as in flexrigd: it is armed, then runs
 * loop_run as the service does (taking experiments, idling between them)
 * while a second thread hands it experiments and collects them - the
 * allocating half, off the RT thread, not counted.  The experiments: the
 * paper's bang-bang, a segments profile plain and input-shaped, a CSV
 * profile, the closed loops (the Kalman filter and an LQR; PID on both
 * joints; setpoint moves, tip feedback), a stop with a ramp, a
 * trip (DAC write error) and a reset; on the virtual and on the real
 * clock.  Then the replay backend the same way.
 *
 * Prints one line per loop and exits 0 only if the RT thread made no heap
 * call at all, from arming (before the first experiment is taken) to the
 * return of loop_run (after the last one ended).  With PLUGIN, one loop
 * instead, on config/paper-lqr.yaml with control.type plugin: that
 * plugin's step (control.plugin.params PARAMS, a YAML flow mapping) is
 * held to the same rule.
 * Usage: LD_PRELOAD=build/preload/libinterpose.so alloccount [TMPDIR [PLUGIN [PARAMS]]]
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "daemon/loop.h"
#include "daemon/thread.h"
#include "hal/sim.h"
#include "tests/preload/interpose.h"

/* alloccount TMPDIR PLUGIN: one experiment with that control plugin, nothing else */
static bool plugin_only;

struct driver {
	struct loop *loop;
	const char *tmp;
	const char *file;
	const struct cfg_override *base;
	int n_base;
	bool replay;
	int experiments, failures;
};

static void nap_ms(int ms)
{
	struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
	nanosleep(&ts, NULL);
}

/* Wait (non-RT) until the loop has handed back an experiment, and finish it. */
static int finish(struct driver *d, const char *what)
{
	struct exp *e;
	struct run_stats st;
	char reason[256], err[CFG_ERR_MAX];

	for (int i = 0; !(e = loop_collect(d->loop)); i++) {
		if (i > 60000) {
			fprintf(stderr, "alloccount: %s never ended\n", what);
			return -1;
		}
		nap_ms(1);
	}
	if (exp_finish(e, d->loop, &st, reason, sizeof(reason), err, sizeof(err))) {
		fprintf(stderr, "alloccount: %s: run log: %s\n", what, err);
		return -1;
	}
	d->experiments++;
	return 0;
}

/* Prepare and submit one experiment with @n extra overrides. */
static int start(struct driver *d, const char *what, const struct cfg_override *over, int n)
{
	static struct cfg c;
	struct cfg_override all[32];
	char err[CFG_ERR_MAX], dir[CFG_PATH_MAX];
	struct exp *e;
	int code;

	memcpy(all, d->base, (size_t)d->n_base * sizeof(all[0]));
	memcpy(all + d->n_base, over, (size_t)n * sizeof(all[0]));
	if (cfg_load(d->file, all, d->n_base + n, &c, err, sizeof(err))) {
		fprintf(stderr, "alloccount: %s: %s\n", what, err);
		return -1;
	}
	static int serial;

	snprintf(dir, sizeof(dir), "%s/%s-%d", d->tmp, what, serial++);
	e = exp_prepare(&c, d->loop, dir, err, sizeof(err), &code);
	if (!e) {
		fprintf(stderr, "alloccount: %s: %s\n", what, err);
		return -1;
	}
	for (int i = 0; (code = loop_submit(d->loop, e)); i++) {
		if (i > 5000) {
			fprintf(stderr, "alloccount: %s: the loop never took it (%s%s%s)\n", what,
				strerror(-code), code == -EPERM ? ", tripped: " : "",
				code == -EPERM ? d->loop->trip_msg : "");
			e->end = EXP_SAFE;
			struct run_stats st;
			char reason[64];
			exp_finish(e, d->loop, &st, reason, sizeof(reason), err, sizeof(err));
			return -1;
		}
		nap_ms(1);
	}
	return 0;
}

static int run_one(struct driver *d, const char *what, const struct cfg_override *over, int n)
{
	return start(d, what, over, n) || finish(d, what) ? -1 : 0;
}

static void *driver_main(void *arg)
{
	struct driver *d = arg;
	char csv[CFG_PATH_MAX + 16];
	FILE *f;
	static const struct cfg_override paper[] = {{"loop.duration_s", "1"}};
	static const struct cfg_override segments[] = {
		{"loop.duration_s", "1"},
		{"profile.joints.1.type", "segments"},
		{"profile.joints.1.points", "[[0, 0], [0.3, 0.02], [0.6, -0.02], [0.9, 0]]"},
	};
	/* shaped: every delayed copy of the segments evaluated in the tick */
	static const struct cfg_override shaped[] = {
		{"loop.duration_s", "1"},
		{"profile.joints.1.type", "segments"},
		{"profile.joints.1.points", "[[0, 0], [0.3, 0.02], [0.6, -0.02], [0.9, 0]]"},
		{"profile.shaper.type", "zvd"},
	};
	struct cfg_override csvprof[] = {
		{"loop.duration_s", "1"},
		{"profile.joints.0.type", "csv"},
		{"profile.joints.0.file", csv},
		{"profile.joints.0.interp", "hold"},
	};
	/* closed loop: gentle gains (stable at the rig's 10 ms), both setpoint moves, tip feedback */
	static const struct cfg_override pid[] = {
		{"loop.duration_s", "1"},
		{"control.type", "pid"},
		{"control.feedback", "tip"},
		{"control.joints.0.kp_V_per_rad", "0.2"},
		{"control.joints.0.ki_V_per_rad_s", "0.1"},
		{"control.joints.0.kd_V_s_per_rad", "0.05"},
		{"control.joints.1.kp_V_per_rad", "0.1"},
		{"control.joints.1.ki_V_per_rad_s", "0.05"},
		{"control.joints.1.kd_V_s_per_rad", "0.01"},
		{"profile.joints.0.type", "min-jerk"},
		{"profile.joints.0.target_rad", "-0.1"},
		{"profile.joints.0.move_s", "0.5"},
		{"profile.joints.1.type", "trapezoid"},
		{"profile.joints.1.target_rad", "0.05"},
		{"profile.joints.1.move_s", "0.5"},
	};
	/* state feedback: the Kalman filter and the LQR with its integrals, a step and a min-jerk
	 * move, tip feedback */
	static const struct cfg_override lqr[] = {
	    {"loop.duration_s", "1"},
	    {"control.type", "lqr"},
	    {"control.design_modes", "2"},
	    {"control.feedback", "tip"},
	    {"control.lqr.integral_rad_s", "[0.01, 0.01]"},
	    {"estimator.type", "kalman"},
	    {"control.joints.0.limit_V", "0.5"},
	    {"control.joints.1.limit_V", "0.5"},
	    {"profile.joints.0.type", "min-jerk"},
	    {"profile.joints.0.target_rad", "-0.1"},
	    {"profile.joints.0.move_s", "0.5"},
	    {"profile.joints.1.type", "step"},
	    {"profile.joints.1.target_rad", "0.05"},
	};
	static const struct cfg_override ramp[] = {{"loop.duration_s", "5"},
						   {"loop.stop_ramp_s", "0.2"}};

	snprintf(csv, sizeof(csv), "%s/profile.csv", d->tmp);
	f = fopen(csv, "w");
	if (!f) {
		d->failures++;
		goto out;
	}
	fprintf(f, "time_s,volts\n");
	for (int i = 0; i <= 100; i++)
		fprintf(f, "%.2f,%.4f\n", i * 0.01, i < 50 ? -0.1 : 0.1);
	fclose(f);

	if (d->replay || plugin_only) {
		d->failures += run_one(d, d->replay ? "replay" : "plugin", paper, 1) != 0;
		goto out;
	}
	/* the closed loops first, from rest, as their gains were set for */
	d->failures += run_one(d, "lqr", lqr, (int)(sizeof(lqr) / sizeof(lqr[0]))) != 0;
	d->failures += run_one(d, "pid", pid, (int)(sizeof(pid) / sizeof(pid[0]))) != 0;
	d->failures += run_one(d, "paper", paper, 1) != 0;
	d->failures += run_one(d, "segments", segments, 3) != 0;
	d->failures += run_one(d, "shaped", shaped, 4) != 0;
	d->failures += run_one(d, "csv", csvprof, 4) != 0;
	/* a stop half-way, ramped down over 0.2 s */
	if (start(d, "ramp", ramp, 2) == 0) {
		nap_ms(100);
		loop_command(d->loop, LOOP_CMD_STOP);
		d->failures += finish(d, "ramp") != 0;
	} else {
		d->failures++;
	}
	/* a trip: the DAC refuses a write; then a reset and a clean run */
	if (start(d, "trip", paper, 1) == 0) {
		nap_ms(20);
		sim_set_faults(d->loop->hal.priv, SIM_FAULT_DAC_ERROR);
		d->failures += finish(d, "trip") != 0;
		sim_set_faults(d->loop->hal.priv, 0);
		/* (no run after it: the simulated arm coasts on, frictionless, from
		 * where the trip left it, and would soon be past the supervisor's
		 * angle limit on a virtual clock) */
		loop_command(d->loop, LOOP_CMD_RESET);
		for (int i = 0; atomic_load(&d->loop->state) != LOOP_IDLE && i < 5000; i++)
			nap_ms(1);
		d->failures += atomic_load(&d->loop->state) != LOOP_IDLE;
	} else {
		d->failures++;
	}
out:
	loop_command(d->loop, LOOP_CMD_SHUTDOWN);
	return NULL;
}

/* One loop on @file with @over, driven through its experiments; 0 if no heap call. */
static int one_loop(const char *label, const char *file, const struct cfg_override *over, int n,
		    bool replay, const char *tmp)
{
	static struct cfg rig;
	static struct loop loop;
	static const volatile sig_atomic_t no_stop = 0;
	struct driver d = {.loop = &loop, .tmp = tmp, .file = file, .base = over, .n_base = n,
			   .replay = replay};
	struct interpose_counts k;
	char err[CFG_ERR_MAX];
	pthread_t t;
	uint64_t ticks, total;

	if (cfg_load(file, over, n, &rig, err, sizeof(err)) ||
	    loop_init(&loop, &rig, err, sizeof(err))) {
		fprintf(stderr, "alloccount: %s: %s\n", label, err);
		return 1;
	}
	loop_rt_setup(&loop, stderr);
	if (thread_start(&t, "alloc-driver", THREAD_STACK_LARGE, NULL, driver_main, &d)) {
		fprintf(stderr, "alloccount: cannot start the driver thread\n");
		return 1;
	}
	interpose_count_arm();
	loop_run(&loop, &no_stop, false);
	k = interpose_count_read();
	ticks = loop.loop_tick;
	pthread_join(t, NULL);
	munlockall();
	loop_fini(&loop);
	total = k.malloc + k.calloc + k.realloc + k.free + k.aligned;
	printf("alloccount: %-34s RT thread: %llu ticks, %d experiments; malloc %llu, calloc %llu, "
	       "realloc %llu, free %llu, aligned %llu\n",
	       label, (unsigned long long)ticks, d.experiments, (unsigned long long)k.malloc,
	       (unsigned long long)k.calloc, (unsigned long long)k.realloc,
	       (unsigned long long)k.free, (unsigned long long)k.aligned);
	if (d.failures)
		fprintf(stderr, "alloccount: %s: %d experiment(s) did not run as planned\n", label,
			d.failures);
	return total || d.failures || !d.experiments;
}

int main(int argc, char **argv)
{
	char tmp[256], rec[CFG_PATH_MAX + 32], cmd[CFG_PATH_MAX + 32];
	/* on the virtual clock the idle ticks between experiments run flat out:
	 * thousands of simulated seconds in which the frictionless sim arm,
	 * left turning by the ramped stop, passes the default 100 rad limit */
	static const struct cfg_override virt[] = {{"loop.clock", "virtual"},
						   {"safety.theta_limit_rad", "[1e6, 1e6]"},
						   {"loop.rest_rate_rad_per_s", "1e4"},
						   {"loop.rest_deflection_m", "10"}};
	/* counting heap calls, not timing: a late tick on a busy machine must not
	 * trip it; and the experiments follow each other at once, the arm still
	 * turning from the last (a start from rest is service/start-rest.sh's) */
	static const struct cfg_override real[] = {{"loop.clock", "real"},
						   {"loop.period_ms", "2"},
						   {"safety.max_consecutive_overruns", "0"},
						   {"loop.rest_rate_rad_per_s", "1e4"},
						   {"loop.rest_deflection_m", "10"}};
	struct cfg_override replay[] = {{"loop.clock", "virtual"},
					{"backend.type", "replay"},
					{"backend.replay.file", rec}};
	struct cfg_override plugin[] = {{"loop.clock", "virtual"},
					{"safety.theta_limit_rad", "[1e6, 1e6]"},
					{"control.type", "plugin"},
					{"control.plugin.path", argc > 2 ? argv[2] : ""},
					{"control.plugin.params", argc > 3 ? argv[3] : "{}"}};
	int bad = 0;

	if (!interpose_count_arm || !interpose_count_read) {
		fprintf(stderr, "alloccount: run me with LD_PRELOAD=.../libinterpose.so\n");
		return 2;
	}
	/* the counter counts: a malloc and a free on an armed thread are seen */
	void *volatile probe;
	interpose_count_arm();
	probe = malloc(16 + (size_t)argc);
	free(probe);
	struct interpose_counts self = interpose_count_read();
	if (self.malloc != 1 || self.free != 1) {
		fprintf(stderr, "alloccount: the interposer saw %llu mallocs and %llu frees of 1\n",
			(unsigned long long)self.malloc, (unsigned long long)self.free);
		return 2;
	}
	snprintf(tmp, sizeof(tmp), "%s/flexrig-alloccount-XXXXXX", argc > 1 ? argv[1] : "/tmp");
	if (!mkdtemp(tmp)) {
		perror("alloccount: mkdtemp");
		return 2;
	}
	if (argc > 2) {
		plugin_only = true;
		bad |= one_loop("plugin, sim, virtual clock", "config/paper-lqr.yaml", plugin,
				(int)(sizeof(plugin) / sizeof(plugin[0])), false, tmp);
		goto done;
	}
	bad |= one_loop("sim, virtual clock", "config/paper.yaml", virt,
			(int)(sizeof(virt) / sizeof(virt[0])), false, tmp);
	bad |= one_loop("sim, real clock, 2 ms", "config/paper.yaml", real,
			(int)(sizeof(real) / sizeof(real[0])), false, tmp);
	/* the replay backend plays back the paper preset's run.csv: the sim
	 * loop's third experiment (serial 2, after the closed loops) */
	snprintf(rec, sizeof(rec), "%s/paper-2/run.csv", tmp);
	bad |= one_loop("replay, virtual clock", "config/paper.yaml", replay, 3, true, tmp);
done:
	snprintf(cmd, sizeof(cmd), "rm -rf '%s'", tmp);
	if (system(cmd))
		fprintf(stderr, "alloccount: could not remove %s\n", tmp);
	printf("alloccount: %s\n", bad ? "FAIL: the RT thread used the heap, or a run failed"
				       : "ok: no heap calls on the RT thread");
	return bad;
}
