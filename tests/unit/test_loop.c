/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_loop.c - the controller end to end on the simulated rig: the paper
 * preset through the real loop, HAL, observer, ring and run log, checked
 * the way a user would check a run.
 */
#include <jansson.h>
#include <pthread.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "daemon/loop.h"
#include "hal/runcsv.h"
#include "daemon/runlog.h"
#include "hal/sim.h"
#include "test.h"

struct run_result {
	int state;
	struct run_stats st;
	char reason[256];
	char dir[256];
	double final_theta[2];
	double rms_err[4], max_err[4];
	double dac_after[2];
	double wall_s; /* around loop_run, as a user would time it */
	uint64_t telem_records, loop_ticks; /* published for subscribers; ticks run */
};

static bool run_unwatched; /* run_file: as flexrig run does, loop_init_unwatched */

/* Run @file with @n overrides through loop + run log into a fresh temp dir. */
static int run_file(const char *file, const char **keys, const char **vals, int n,
		    uint32_t faults, struct run_result *res)
{
	static struct cfg cfg;
	static struct loop loop;
	struct cfg_override over[16];
	char err[512];
	static const volatile sig_atomic_t no_stop = 0;

	memset(res, 0, sizeof(*res));
	for (int i = 0; i < n; i++) {
		over[i].key = keys[i];
		over[i].value = vals[i];
	}
	if (cfg_load(file, over, n, &cfg, err, sizeof(err))) {
		printf("    cfg_load: %s\n", err);
		return -1;
	}
	snprintf(res->dir, sizeof(res->dir), "/tmp/flexrig-test-loop-XXXXXX");
	if (!mkdtemp(res->dir))
		return -1;
	if ((run_unwatched ? loop_init_unwatched : loop_init)(&loop, &cfg, err, sizeof(err))) {
		printf("    loop_init: %s\n", err);
		return -1;
	}
	int code;
	struct exp *e = exp_prepare(&cfg, &loop, res->dir, err, sizeof(err), &code);
	if (!e) {
		printf("    exp_prepare: %s\n", err);
		loop_fini(&loop);
		return -1;
	}
	if (faults)
		sim_set_faults(loop.hal.priv, faults);
	CHECK(loop_submit(&loop, e) == 0);
	int64_t t0 = loop_now_ns();
	loop_run(&loop, &no_stop, true);
	res->wall_s = (double)(loop_now_ns() - t0) * 1e-9;
	res->telem_records = telem_head(&loop.telem);
	res->loop_ticks = loop.loop_tick;
	sim_dac_volts(loop.hal.priv, res->dac_after);
	hal_close(&loop.hal);
	e = loop_collect(&loop);
	if (!e) {
		printf("    no experiment came back from the loop\n");
		loop_fini(&loop);
		return -1;
	}
	res->state = e->end;
	for (int k = 0; k < 4; k++) {
		res->rms_err[k] = e->err.n ? sqrt(e->err.sum_sq[k] / (double)e->err.n) : 0;
		res->max_err[k] = e->err.max_abs[k];
	}
	int closed = exp_finish(e, &loop, &res->st, res->reason, sizeof(res->reason), err,
				sizeof(err));
	loop_fini(&loop);
	if (closed) {
		printf("    exp_finish: %s\n", err);
		return -1;
	}
	/* the user's view: the last row of run.csv */
	struct runcsv csv;
	char path[300];
	snprintf(path, sizeof(path), "%s/run.csv", res->dir);
	if (runcsv_load(path, &csv, err, sizeof(err))) {
		printf("    runcsv_load: %s\n", err);
		return -1;
	}
	if (csv.rows) {
		res->final_theta[0] = runcsv_get(&csv, csv.rows - 1, runcsv_col(&csv, "theta1_rad"));
		res->final_theta[1] = runcsv_get(&csv, csv.rows - 1, runcsv_col(&csv, "theta2_rad"));
	}
	if (csv.rows != res->st.ticks)
		printf("    run.csv has %zu rows for %llu ticks\n", csv.rows,
		       (unsigned long long)res->st.ticks);
	int rows_ok = csv.rows == res->st.ticks;
	runcsv_free(&csv);
	return rows_ok ? 0 : -1;
}

TEST(loop_paper_preset_on_sim_virtual_clock)
{
	struct run_result r;

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &r) == 0);
	CHECK(r.state == EXP_DONE);
	CHECK_MSG(r.st.ticks >= 499 && r.st.ticks <= 501, "ticks %llu",
		  (unsigned long long)r.st.ticks);
	CHECK(r.st.overruns == 0);
	CHECK(r.st.dropped_records == 0);
	/* the arm went where the bang-bang sends it (docs/model.md, Drive) */
	CHECK_NEAR(r.final_theta[0], -0.50, 0.05);
	CHECK_NEAR(r.final_theta[1], 0.35, 0.05);
	/* the observer tracks the sim closely but not exactly: the sim has
	 * four modes, a finer step, quantised DACs, encoders of 3.1 mrad a
	 * count, and noise; within three counts RMS */
	for (int j = 0; j < 2; j++) {
		CHECK_MSG(r.rms_err[j] > 1e-4 && r.rms_err[j] < 1e-2, "angle RMS err %d = %g", j,
			  r.rms_err[j]);
		CHECK_MSG(r.rms_err[2 + j] > 1e-7 && r.rms_err[2 + j] < 1e-3,
			  "defl RMS err %d = %g m", j, r.rms_err[2 + j]);
	}
	CHECK(r.dac_after[0] == 0 && r.dac_after[1] == 0);
	/* summary.json says the same */
	char path[300];
	json_error_t je;
	snprintf(path, sizeof(path), "%s/summary.json", r.dir);
	json_t *s = json_load_file(path, 0, &je);
	CHECK(s != NULL);
	if (s) {
		CHECK(json_integer_value(json_object_get(s, "ticks")) == (json_int_t)r.st.ticks);
		json_t *l0 = json_array_get(
			json_object_get(json_object_get(s, "rig"), "links"), 0);
		CHECK_NEAR(json_number_value(json_object_get(l0, "steady_state_rad")), -0.50, 0.05);
		json_decref(s);
	}
	test_rm_rf(r.dir);
}

TEST(loop_observer_error_grows_with_mismatch)
{
	struct run_result a, b;
	const char *k[] = {"backend.sim.payload_mass_kg"}, *v[] = {"0.05"};

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &a) == 0);
	CHECK(run_file("config/paper.yaml", k, v, 1, 0, &b) == 0);
	/* the rig carries 50 g that the model does not know about */
	for (int j = 0; j < 2; j++)
		CHECK_MSG(b.rms_err[j] > 3 * a.rms_err[j], "joint %d: %g vs %g", j, b.rms_err[j],
			  a.rms_err[j]);
	CHECK_MSG(b.rms_err[2] > 1.5 * a.rms_err[2], "defl RMS %g vs %g", b.rms_err[2], a.rms_err[2]);
	test_rm_rf(a.dir);
	test_rm_rf(b.dir);
}

TEST(loop_sim_is_deterministic_for_a_seed)
{
	struct run_result a, b, c;
	const char *k[] = {"backend.sim.seed"}, *v[] = {"2"};

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &a) == 0);
	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &b) == 0);
	CHECK(run_file("config/paper.yaml", k, v, 1, 0, &c) == 0);
	for (int i = 0; i < 4; i++) {
		CHECK(a.rms_err[i] == b.rms_err[i]);
		CHECK(a.max_err[i] == b.max_err[i]);
	}
	/* another seed, other noise */
	CHECK(a.rms_err[2] != c.rms_err[2]);
	test_rm_rf(a.dir);
	test_rm_rf(b.dir);
	test_rm_rf(c.dir);
}

/*
 * A loop nobody can watch (flexrig run) publishes no telemetry, and its
 * run is the same: every row of run.csv but the two timing columns, to
 * the byte, and the summary's figures.
 */
TEST(loop_unwatched_publishes_nothing_and_runs_the_same)
{
	struct run_result a, b;
	char pa[300], pb[300];
	FILE *fa, *fb;
	char la[2048], lb[2048];
	int rows = 0, diff = 0;

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &a) == 0);
	run_unwatched = true;
	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, 0, &b) == 0);
	run_unwatched = false;
	CHECK_MSG(a.telem_records == a.loop_ticks && a.loop_ticks >= 500,
		  "watched: %llu records for %llu ticks", (unsigned long long)a.telem_records,
		  (unsigned long long)a.loop_ticks);
	CHECK_MSG(b.telem_records == 0 && b.loop_ticks == a.loop_ticks,
		  "unwatched: %llu records for %llu ticks", (unsigned long long)b.telem_records,
		  (unsigned long long)b.loop_ticks);
	snprintf(pa, sizeof(pa), "%s/run.csv", a.dir);
	snprintf(pb, sizeof(pb), "%s/run.csv", b.dir);
	fa = fopen(pa, "r");
	fb = fopen(pb, "r");
	CHECK(fa && fb);
	while (fa && fb && fgets(la, sizeof(la), fa) && fgets(lb, sizeof(lb), fb)) {
		char *ca = la, *cb = lb;

		if (la[0] == '#')
			continue;
		rows++;
		/* fields 21 and 22 (latency_ns, compute_ns) are times, not results */
		for (int f = 1; f <= 39 && ca && cb; f++) {
			char *ea = strchr(ca, ','), *eb = strchr(cb, ',');
			size_t na = ea ? (size_t)(ea - ca) : strlen(ca),
			       nb = eb ? (size_t)(eb - cb) : strlen(cb);

			if (f != 21 && f != 22 && (na != nb || memcmp(ca, cb, na)))
				diff++;
			ca = ea ? ea + 1 : NULL;
			cb = eb ? eb + 1 : NULL;
		}
	}
	if (fa)
		fclose(fa);
	if (fb)
		fclose(fb);
	CHECK_MSG(rows == 501 && diff == 0, "%d rows, %d fields differ", rows, diff);
	for (int i = 0; i < 4; i++)
		CHECK(a.rms_err[i] == b.rms_err[i] && a.max_err[i] == b.max_err[i]);
	test_rm_rf(a.dir);
	test_rm_rf(b.dir);
}

TEST(loop_real_clock_keeps_time)
{
	struct run_result r;
	/* overruns on a busy machine are not this test's subject: no trip on them */
	const char *k[] = {"loop.clock", "loop.duration_s", "safety.max_consecutive_overruns"},
		   *v[] = {"real", "1.0", "0"};

	CHECK(run_file("config/paper.yaml", k, v, 3, 0, &r) == 0);
	CHECK_MSG(r.state == EXP_DONE, "ended: %s", r.reason);
	CHECK(r.st.ticks == 100);
	CHECK(r.st.dropped_records == 0);
	/* 100 ticks on absolute 10 ms deadlines: at least 1 s, well under 2 */
	CHECK_MSG(r.wall_s >= 1.0 && r.wall_s < 2.0, "wall %.6f s", r.wall_s);
	CHECK(r.st.latency_max_ns > 0);
	CHECK(r.st.latency_p50_ns <= r.st.latency_p99_ns);
	CHECK(r.st.latency_p99_ns <= r.st.latency_max_ns);
	test_rm_rf(r.dir);
}

TEST(loop_dac_fault_trips_to_safe)
{
	struct run_result r;

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, SIM_FAULT_DAC_ERROR, &r) == 0);
	CHECK(r.state == EXP_FAULT);
	CHECK(strstr(r.reason, "DAC write failed") != NULL);
	CHECK(r.dac_after[0] == 0 && r.dac_after[1] == 0);
	test_rm_rf(r.dir);
}

TEST(loop_read_timeout_trips_to_safe)
{
	struct run_result r;

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, SIM_FAULT_READ_TIMEOUT, &r) == 0);
	CHECK(r.state == EXP_FAULT);
	CHECK_MSG(strstr(r.reason, "read timed out") != NULL, "reason: %s", r.reason);
	CHECK(r.st.ticks == 0);
	test_rm_rf(r.dir);
}

TEST(loop_zero_drops_at_1khz)
{
	struct run_result r;
	const char *k[] = {"loop.period_ms", "model.substeps", "backend.sim.substeps",
			   "loop.clock", "loop.duration_s", "safety.max_consecutive_overruns"},
		   *v[] = {"1", "1", "5", "real", "1.0", "0"};

	/* real clock: the RT thread never waits for the writer, so a drop
	 * would show; the writer must keep up with 1000 rows a second */
	CHECK(run_file("config/paper.yaml", k, v, 6, 0, &r) == 0);
	CHECK_MSG(r.state == EXP_DONE, "ended: %s", r.reason);
	CHECK(r.st.ticks == 1000);
	CHECK(r.st.dropped_records == 0);
	test_rm_rf(r.dir);
}

/* Each limit of the supervisor trips the rig with its own reason, 0 V out. */
TEST(loop_supervisor_limits_trip_with_a_reason)
{
	static const struct {
		const char *key, *value, *says;
	} cases[] = {
		{"safety.theta_limit_rad", "[0.2, 100]", "hub 1 at -0.2"},
		{"safety.deflection_limit_m", "[0.0005, 0.05]", "at its gauge, beyond +/-0.5 mm"},
		{"safety.dac_limit_V", "[0.1, 10]", "joint 1 commanded -0.15 V, beyond the limit of +/-0.1 V"},
		{"safety.rate_limit_rad_per_s", "[0.5, 40]", "beyond the limit of 0.5 rad/s"},
	};
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		struct run_result r;
		const char *k[] = {cases[i].key}, *v[] = {cases[i].value};

		CHECK(run_file("config/paper.yaml", k, v, 1, 0, &r) == 0);
		CHECK_MSG(r.state == EXP_FAULT, "%s: state %d", cases[i].key, r.state);
		CHECK_MSG(strstr(r.reason, "supervisor: ") && strstr(r.reason, cases[i].says),
			  "%s: reason '%s'", cases[i].key, r.reason);
		CHECK(r.st.ticks < 500);
		CHECK(r.dac_after[0] == 0 && r.dac_after[1] == 0);
		test_rm_rf(r.dir);
	}
}

TEST(loop_supervisor_frozen_bridge_trips)
{
	struct run_result r;

	CHECK(run_file("config/paper.yaml", NULL, NULL, 0, SIM_FAULT_FROZEN_BRIDGE, &r) == 0);
	CHECK(r.state == EXP_FAULT);
	CHECK_MSG(strstr(r.reason, "bridge 1 has not changed for 0.5 s: frozen"), "reason '%s'",
		  r.reason);
	CHECK(r.st.ticks == 50);
	test_rm_rf(r.dir);
}

TEST(loop_supervisor_off_for_replay_and_when_disabled)
{
	struct run_result r;
	const char *k[] = {"safety.stale_s"}, *v[] = {"0"};

	/* with staleness off, a frozen bridge is only a wrong reading */
	CHECK(run_file("config/paper.yaml", k, v, 1, SIM_FAULT_FROZEN_BRIDGE, &r) == 0);
	CHECK(r.state == EXP_DONE);
	test_rm_rf(r.dir);
}

/* Sets the sim's one-tick overrun fault again and again until @until_ns, then stops the loop. */
struct overrun_hammer {
	void *sim;
	int64_t until_ns;
	volatile sig_atomic_t stop;
};

static void *hammer_main(void *arg)
{
	struct overrun_hammer *h = arg;
	const struct timespec ms = {0, 1000000};

	while (loop_now_ns() < h->until_ns) {
		sim_set_faults(h->sim, SIM_FAULT_OVERRUN);
		nanosleep(&ms, NULL);
	}
	h->stop = 1;
	return NULL;
}

/*
 * Every tick overruns for 0.4 s on the real clock: idle, that is counted
 * and never a trip (nothing is driven); with an experiment running it
 * trips after safety.max_consecutive_overruns (3) in a row.
 */
TEST(loop_idle_overruns_count_but_never_trip)
{
	static struct cfg cfg;
	static struct loop loop;
	struct cfg_override over[] = {{"loop.clock", "real"}, {"loop.duration_s", "5"}};
	struct overrun_hammer h = {0};
	char err[512], dir[] = "/tmp/flexrig-test-loop-XXXXXX";
	pthread_t t;
	int code;

	CHECK(cfg_load("config/paper.yaml", over, 2, &cfg, err, sizeof(err)) == 0);
	CHECK(loop_init(&loop, &cfg, err, sizeof(err)) == 0);
	h.sim = loop.hal.priv;
	h.until_ns = loop_now_ns() + 400000000LL;
	CHECK(pthread_create(&t, NULL, hammer_main, &h) == 0);
	loop_run(&loop, &h.stop, false);
	pthread_join(t, NULL);
	CHECK_MSG(loop.idle_overruns >= 6, "idle overruns %llu", (unsigned long long)loop.idle_overruns);
	CHECK(loop.overruns == loop.idle_overruns);
	CHECK_MSG(loop.trip_msg[0] == '\0', "tripped while idle: %s", loop.trip_msg);
	loop_fini(&loop);

	/* the same with an experiment running: a trip, 0 V */
	CHECK(mkdtemp(dir) != NULL);
	CHECK(loop_init(&loop, &cfg, err, sizeof(err)) == 0);
	struct exp *e = exp_prepare(&cfg, &loop, dir, err, sizeof(err), &code);
	CHECK_MSG(e != NULL, "%s", err);
	if (!e) {
		loop_fini(&loop);
		return;
	}
	CHECK(loop_submit(&loop, e) == 0);
	h.sim = loop.hal.priv;
	h.stop = 0;
	h.until_ns = loop_now_ns() + 400000000LL;
	CHECK(pthread_create(&t, NULL, hammer_main, &h) == 0);
	loop_run(&loop, &h.stop, true);
	pthread_join(t, NULL);
	e = loop_collect(&loop);
	CHECK(e && e->end == EXP_FAULT);
	CHECK_MSG(strstr(loop.trip_msg, "ticks in a row overran"), "trip: '%s'", loop.trip_msg);
	if (e) {
		struct run_stats st;
		char reason[256];
		exp_finish(e, &loop, &st, reason, sizeof(reason), err, sizeof(err));
	}
	loop_fini(&loop);
	test_rm_rf(dir);
}
