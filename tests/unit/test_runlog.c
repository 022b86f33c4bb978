/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_runlog.c - the run directory end to end: records through the ring
 * and a real writer thread into run.csv, read back with runcsv_load, and
 * summary.json checked against known step metrics; kill -9 and write
 * errors mid-run; runcsv on torn, short, malformed and foreign files.
 */
#include <dirent.h>
#include <errno.h>
#include <ftw.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "config/cfg.h"
#include "daemon/ring.h"
#include "daemon/runlog.h"
#include "hal/runcsv.h"
#include "test.h"

#define PERIOD_NS 1000000 /* 1 ms */
#define TAU1_S	  0.2
#define TAU2_S	  0.1

/* ---------------------------------------------------------------------- */
/* Helpers                                                                */
/* ---------------------------------------------------------------------- */

static int rm_one(const char *path, const struct stat *sb, int flag, struct FTW *ftw)
{
	return remove(path);
}

static void rm_rf(const char *dir)
{
	nftw(dir, rm_one, 16, FTW_DEPTH | FTW_PHYS);
}

static void make_tmpdir(char *buf, size_t size)
{
	snprintf(buf, size, "/tmp/flexrig-test-XXXXXX");
	if (!mkdtemp(buf))
		buf[0] = '\0';
}

static int write_file(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	if (!f)
		return -errno;
	fputs(text, f);
	return fclose(f) ? -errno : 0;
}

static void cfg_for_test(struct cfg *c, const char *name)
{
	cfg_defaults(c);
	snprintf(c->name, sizeof(c->name), "%s", name);
	c->loop.period_ms = PERIOD_NS / 1e6;
}

/* A step response in theta, a ringing deflection, an observer 10 % low. */
static void make_rec(struct tick_record *r, uint64_t i)
{
	double t = (double)i * PERIOD_NS * 1e-9;

	memset(r, 0, sizeof(*r));
	r->tick = i;
	r->t_ns = (int64_t)i * PERIOD_NS;
	r->cmd_V[0] = (double)i / 3.0; /* no short decimal form */
	r->cmd_V[1] = -0.1 * (double)i;
	r->enc_counts[0] = (int64_t)i * 17 - 5000;
	r->enc_counts[1] = -(int64_t)i;
	r->bridge_V[0] = sin((double)i);
	r->bridge_V[1] = 1e-7 * cos((double)i);
	r->theta_rad[0] = 1.0 - exp(-t / TAU1_S);
	r->theta_rad[1] = -0.5 * (1.0 - exp(-t / TAU2_S));
	r->defl_m[0] = 2e-3 * exp(-t) * sin(20.0 * t);
	r->defl_m[1] = -1e-3 * exp(-2.0 * t) * sin(30.0 * t);
	for (int j = 0; j < 2; j++) {
		r->model_theta_rad[j] = 0.9 * r->theta_rad[j];
		r->model_defl_m[j] = 0.5 * r->defl_m[j];
		r->err_theta_rad[j] = r->theta_rad[j] - r->model_theta_rad[j];
		r->err_defl_m[j] = r->defl_m[j] - r->model_defl_m[j];
		r->setpoint_rad[j] = (j ? -0.5 : 1.0) * (t > 0.1);
		r->tip_rad[j] = r->theta_rad[j] + 0.2 * r->defl_m[j];
	}
	/* the estimator's columns: numbers on odd ticks, NaN (no estimator) on even ones;
	 * the truth always */
	for (int j = 0; j < 2; j++) {
		r->est_tip_rad[j] = i % 2 ? r->tip_rad[j] + 1e-4 : NAN;
		r->innov[j] = i % 2 ? 1e-3 * (double)(j + 1) : NAN;
		r->innov[2 + j] = i % 2 ? -1e-6 * (double)i : NAN;
		r->true_theta_rad[j] = r->theta_rad[j] + 1e-3;
		r->true_tip_rad[j] = r->tip_rad[j] - 1e-3;
	}
	r->nis = i % 2 ? 0.25 * (double)(i % 9) : NAN;
	r->latency_ns = (int64_t)((i * 37) % 5000);
	r->compute_ns = 1000 + (int64_t)(i % 7);
	r->faults = i % 3 ? 1u << (i % 5) : 0;
	r->state = 1;
}

/* Push, waiting when the ring is full: the test producer may wait, the RT one never. */
static void push_wait(struct ring *r, const struct tick_record *rec)
{
	const struct timespec nap = {0, 50000};

	while (!ring_push(r, rec))
		nanosleep(&nap, NULL);
}

static bool near_rel(double a, double b, double rel)
{
	return fabs(a - b) <= rel * fabs(b) || a == b;
}

/* The value at a dotted path in @root: "rig.links.0.settling_time_s"; NULL if absent. */
static json_t *jat(json_t *root, const char *path)
{
	char buf[256], *save = NULL;
	json_t *v = root;

	snprintf(buf, sizeof(buf), "%s", path);
	for (char *k = strtok_r(buf, ".", &save); k && v; k = strtok_r(NULL, ".", &save)) {
		if (json_is_array(v))
			v = json_array_get(v, (size_t)atoi(k));
		else
			v = json_object_get(v, k);
	}
	return v;
}

static double jnum_at(json_t *root, const char *path)
{
	json_t *v = jat(root, path);

	if (!json_is_number(v)) {
		test_fail(__FILE__, __LINE__, "summary.json: %s is not a number", path);
		return NAN;
	}
	return json_number_value(v);
}

static const char *jstr_at(json_t *root, const char *path)
{
	const char *s = json_string_value(jat(root, path));

	return s ? s : "(missing)";
}

/* ---------------------------------------------------------------------- */
/* The writer, end to end                                                 */
/* ---------------------------------------------------------------------- */

#define N_ROWS 3000

/* config.yaml is exactly cfg_print of the config */
static void check_config_yaml(const char *dir, const struct cfg *c)
{
	char path[192], *yaml = NULL;
	size_t yaml_len = 0;
	FILE *f;

	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	f = open_memstream(&yaml, &yaml_len);
	cfg_print(c, f);
	fclose(f);
	f = fopen(path, "r");
	CHECK(f != NULL);
	if (f) {
		char *got = calloc(1, yaml_len + 2);
		size_t n = fread(got, 1, yaml_len + 1, f);

		CHECK(yaml_len > 0 && n == yaml_len && !memcmp(got, yaml, yaml_len));
		free(got);
		fclose(f);
	}
	free(yaml);
}

/* run.csv as text: the comment block, one exact column line, N rows */
static void check_csv_text(const char *dir, const struct cfg *c)
{
	char path[192], line_want[1024] = "", *line = NULL;
	size_t cap = 0;
	int comments = 0, rows = 0, header_lines = 0;
	bool saw_title = false, saw_name = false, saw_hash = false, saw_time = false;
	bool saw_period = false, saw_units = false;
	FILE *f;

	for (size_t k = 0; k < RUNCOLS_N; k++) {
		strcat(line_want, k ? "," : "");
		strcat(line_want, runcols[k].name);
	}
	strcat(line_want, "\n");
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	f = fopen(path, "r");
	CHECK(f != NULL);
	while (f && getline(&line, &cap, f) > 0) {
		char want[64];

		if (!strncmp(line, "# ", 2)) {
			CHECK(header_lines == 0 && rows == 0);
			comments++;
			saw_title |= !strcmp(line, "# flexrig run log\n") && comments == 1;
			saw_name |= !strcmp(line, "# name: unit-step\n");
			snprintf(want, sizeof(want), "# config_hash: %016" PRIx64 "\n",
				 cfg_hash(c));
			saw_hash |= !strcmp(line, want);
			saw_period |= !strcmp(line, "# period_ns: 1000000\n");
			saw_units |= !strncmp(line, "# units: ", 9);
			if (!strncmp(line, "# start_time: ", 14)) {
				int Y, M, D, h, m, s;
				char z = 0;

				saw_time = sscanf(line + 14, "%4d-%2d-%2dT%2d:%2d:%2d.%*3d%c", &Y,
						  &M, &D, &h, &m, &s, &z) == 7 &&
					   z == 'Z' && Y >= 2024;
			}
		} else if (header_lines == 0) {
			header_lines++;
			CHECK_MSG(!strcmp(line, line_want), "column line: %s", line);
		} else {
			rows++;
		}
	}
	if (f)
		fclose(f);
	free(line);
	CHECK(saw_title && saw_name && saw_hash && saw_time && saw_period && saw_units);
	CHECK(header_lines == 1);
	CHECK_MSG(rows == N_ROWS, "%d rows", rows);
}

/* Row @v of run.csv read back is the record @r: volts exact, the rest to %.9g. */
static bool row_round_trips(const double *v, const struct tick_record *r)
{
	bool ok = v[0] == (double)r->tick && llround(v[1] * 1e9) == r->t_ns &&
		  v[2] == r->cmd_V[0] && v[3] == r->cmd_V[1] && /* exact */
		  v[4] == (double)r->enc_counts[0] && v[5] == (double)r->enc_counts[1] &&
		  v[6] == r->bridge_V[0] && v[7] == r->bridge_V[1] && /* exact */
		  v[20] == (double)r->latency_ns && v[21] == (double)r->compute_ns &&
		  v[22] == (double)r->faults && v[23] == (double)r->state;
	const double *phys[12] = {
	    &r->theta_rad[0],	  &r->theta_rad[1],	  &r->defl_m[0],
	    &r->defl_m[1],	  &r->model_theta_rad[0], &r->model_theta_rad[1],
	    &r->model_defl_m[0],  &r->model_defl_m[1],	  &r->err_theta_rad[0],
	    &r->err_theta_rad[1], &r->err_defl_m[0],	  &r->err_defl_m[1],
	};
	const double *est[7] = {&r->est_tip_rad[0], &r->est_tip_rad[1], &r->innov[0], &r->innov[1],
				&r->innov[2],	    &r->innov[3],	&r->nis};

	for (int k = 0; k < 12; k++)
		ok = ok && near_rel(v[8 + k], *phys[k], 6e-9); /* %.9g */
	for (int j = 0; j < 2; j++)
		ok = ok && near_rel(v[24 + j], r->setpoint_rad[j], 6e-9) &&
		     near_rel(v[26 + j], r->tip_rad[j], 6e-9) &&
		     near_rel(v[35 + j], r->true_theta_rad[j], 6e-9) &&
		     near_rel(v[37 + j], r->true_tip_rad[j], 6e-9);
	/* NaN (no estimator) reads back as NaN, numbers as themselves */
	for (int k = 0; k < 7; k++)
		ok = ok && (isnan(*est[k]) ? isnan(v[28 + k]) : near_rel(v[28 + k], *est[k], 6e-9));
	return ok;
}

/* values round-trip through runcsv_load */
static void check_csv_values(const char *dir, const struct cfg *c, const struct tick_record *recs)
{
	char path[192], err[CFG_ERR_MAX];
	struct runcsv csv;

	snprintf(path, sizeof(path), "%s/run.csv", dir);
	CHECK_MSG(runcsv_load(path, &csv, err, sizeof(err)) == 0, "%s", err);
	CHECK(csv.rows == N_ROWS);
	CHECK(csv.cols == RUNLOG_NCOLS);
	for (size_t k = 0; k < csv.cols && k < RUNLOG_NCOLS; k++)
		CHECK(!strcmp(csv.names[k], runcols[k].name));
	CHECK(csv.config_hash == cfg_hash(c));
	CHECK(!strcmp(csv.name, "unit-step"));
	CHECK(!strncmp(csv.start_time, "20", 2) && strchr(csv.start_time, 'Z'));
	for (size_t i = 0; i < csv.rows && i < N_ROWS; i++) {
		bool ok = row_round_trips(&csv.data[i * csv.cols], &recs[i]);

		CHECK_MSG(ok, "row %zu does not round-trip", i);
		if (!ok)
			break;
	}
	runcsv_free(&csv);
}

/* summary.json: the run's figures as given, the metrics as the records make them */
static void check_summary(const char *dir, const struct tick_record *recs)
{
	char path[192];
	double rms_e1 = 0, max_e1 = 0, max_d1 = 0, max_ed2 = 0;
	json_error_t jerr;
	json_t *sum;

	snprintf(path, sizeof(path), "%s/summary.json.tmp", dir);
	CHECK(access(path, F_OK) != 0);
	snprintf(path, sizeof(path), "%s/summary.json", dir);
	sum = json_load_file(path, 0, &jerr);
	CHECK_MSG(sum != NULL, "summary.json: %s", jerr.text);
	if (!sum)
		return;
	for (int i = 0; i < N_ROWS; i++) {
		rms_e1 += recs[i].err_theta_rad[0] * recs[i].err_theta_rad[0];
		max_e1 = fmax(max_e1, fabs(recs[i].err_theta_rad[0]));
		max_d1 = fmax(max_d1, fabs(recs[i].defl_m[0]));
		max_ed2 = fmax(max_ed2, fabs(recs[i].err_defl_m[1]));
	}
	rms_e1 = sqrt(rms_e1 / N_ROWS);

	CHECK(!strcmp(jstr_at(sum, "name"), "unit-step"));
	CHECK(jnum_at(sum, "ticks") == N_ROWS);
	CHECK(jnum_at(sum, "overruns") == 3);
	CHECK(jnum_at(sum, "dropped_records") == 0);
	CHECK(jnum_at(sum, "rows_written") == N_ROWS);
	CHECK(!strcmp(jstr_at(sum, "end_reason"), "completed"));
	CHECK(!strcmp(jstr_at(sum, "clock"), "virtual"));
	CHECK(jnum_at(sum, "wall_s") == 3.25);

	/* theta1 = 1 - exp(-t/0.2): steady 1, settles at 0.2 ln 50 = 0.782 s */
	CHECK_NEAR(jnum_at(sum, "rig.links.0.steady_state_rad"), 1.0, 1e-5);
	CHECK_NEAR(jnum_at(sum, "rig.links.0.settling_time_s"), TAU1_S * log(50.0), 1e-3);
	CHECK_NEAR(jnum_at(sum, "rig.links.0.overshoot_pct"), 0.0, 1e-3);
	CHECK_NEAR(jnum_at(sum, "rig.links.0.max_deflection_mm"), 1e3 * max_d1, 1e-7);
	CHECK_NEAR(jnum_at(sum, "rig.links.1.steady_state_rad"), -0.5, 1e-6);
	CHECK_NEAR(jnum_at(sum, "rig.links.1.settling_time_s"), TAU2_S * log(50.0), 1e-3);
	CHECK(jat(sum, "rig.links.2") == NULL);
	/* the model is 0.9 x the rig: same settling, steady 0.9 */
	CHECK_NEAR(jnum_at(sum, "model.links.0.steady_state_rad"), 0.9, 1e-5);
	CHECK_NEAR(jnum_at(sum, "model.links.0.settling_time_s"), TAU1_S * log(50.0), 1e-3);
	CHECK_NEAR(jnum_at(sum, "model.links.0.max_deflection_mm"), 0.5e3 * max_d1, 1e-7);
	/* observer error = 0.1 theta, 0.5 defl */
	CHECK_NEAR(jnum_at(sum, "observer.rms_angle_error_rad.0"), rms_e1, 1e-8);
	CHECK_NEAR(jnum_at(sum, "observer.max_angle_error_rad.0"), max_e1, 1e-8);
	CHECK_NEAR(jnum_at(sum, "observer.max_deflection_error_mm.1"), 1e3 * max_ed2, 1e-7);
	CHECK(jnum_at(sum, "observer.rms_deflection_error_mm.0") > 0);
	CHECK(json_array_size(jat(sum, "observer.rms_angle_error_rad")) == 2);
	CHECK(jnum_at(sum, "loop.period_ns") == PERIOD_NS);
	CHECK(jnum_at(sum, "loop.latency_ns.p50") == 2500);
	CHECK(jnum_at(sum, "loop.latency_ns.p99") == 4950);
	CHECK(jnum_at(sum, "loop.latency_ns.p999") == 4995);
	CHECK(jnum_at(sum, "loop.latency_ns.max") == 4999);
	CHECK(jnum_at(sum, "loop.compute_ns.p50") == 1003);
	CHECK(jnum_at(sum, "loop.compute_ns.max") == 1006);
	json_decref(sum);
}

TEST(runlog_writes_run_csv_and_summary)
{
	static struct tick_record recs[N_ROWS];
	char tmp[64], dir[128], err[CFG_ERR_MAX];
	struct cfg c;
	struct ring ring;
	struct runlog w;
	struct run_stats st = {
	    .ticks = N_ROWS,
	    .overruns = 3,
	    .dropped_records = 0,
	    .period_ns = PERIOD_NS,
	    .latency_p50_ns = 2500,
	    .latency_p99_ns = 4950,
	    .latency_p999_ns = 4995,
	    .latency_max_ns = 4999,
	    .compute_p50_ns = 1003,
	    .compute_p99_ns = 1006,
	    .compute_max_ns = 1006,
	    .wall_s = 3.25,
	    .clock = "virtual",
	    .end_reason = "completed",
	};

	make_tmpdir(tmp, sizeof(tmp));
	CHECK(tmp[0]);
	snprintf(dir, sizeof(dir), "%s/runs/a/b", tmp); /* parents created too */
	cfg_for_test(&c, "unit-step");
	CHECK(ring_init(&ring, 64) == 0); /* small: the writer must keep up */
	CHECK_MSG(runlog_open(&w, &c, dir, &ring, NULL, err, sizeof(err)) == 0, "%s", err);

	for (uint64_t i = 0; i < N_ROWS; i++) {
		make_rec(&recs[i], i);
		push_wait(&ring, &recs[i]);
	}
	CHECK_MSG(runlog_close(&w, &st, err, sizeof(err)) == 0, "%s", err);
	CHECK(atomic_load(&w.rows) == N_ROWS); /* push_wait's refused pushes count as drops */
	CHECK(ring_used(&ring) == 0);

	check_config_yaml(dir, &c);
	check_csv_text(dir, &c);
	check_csv_values(dir, &c, recs);
	check_summary(dir, recs);

	/* closing again is a no-op */
	CHECK(runlog_close(&w, &st, err, sizeof(err)) == 0);
	ring_free(&ring);
	rm_rf(tmp);
}

TEST(runlog_summary_without_stats_uses_run_csv)
{
	char tmp[64], path[128], err[CFG_ERR_MAX];
	struct cfg c;
	struct ring ring;
	struct runlog w;
	struct tick_record rec;
	json_t *sum;

	make_tmpdir(tmp, sizeof(tmp));
	cfg_for_test(&c, "no-stats");
	CHECK(ring_init(&ring, 4096) == 0);
	CHECK_MSG(runlog_open(&w, &c, tmp, &ring, NULL, err, sizeof(err)) == 0, "%s", err);
	for (uint64_t i = 0; i < 1000; i++) {
		make_rec(&rec, i);
		rec.latency_ns = (int64_t)i + 1; /* 1 .. 1000 */
		push_wait(&ring, &rec);
	}
	CHECK_MSG(runlog_close(&w, NULL, err, sizeof(err)) == 0, "%s", err);
	snprintf(path, sizeof(path), "%s/summary.json", tmp);
	sum = json_load_file(path, 0, NULL);
	CHECK(sum != NULL);
	if (sum) {
		CHECK(jnum_at(sum, "ticks") == 1000);
		CHECK(jnum_at(sum, "loop.latency_ns.p50") == 500);
		CHECK(jnum_at(sum, "loop.latency_ns.p99") == 990);
		CHECK(jnum_at(sum, "loop.latency_ns.p999") == 999);
		CHECK(jnum_at(sum, "loop.latency_ns.max") == 1000);
		CHECK(jnum_at(sum, "loop.period_ns") == PERIOD_NS);
		json_decref(sum);
	}
	ring_free(&ring);
	rm_rf(tmp);
}

TEST(runlog_open_errors)
{
	char tmp[64], path[128], sub[160], err[CFG_ERR_MAX];
	struct cfg c;
	struct ring ring;
	struct runlog w;

	make_tmpdir(tmp, sizeof(tmp));
	cfg_for_test(&c, "errors");
	CHECK(ring_init(&ring, 16) == 0);

	/* the directory exists as a file, or below a file */
	snprintf(path, sizeof(path), "%s/file", tmp);
	CHECK(write_file(path, "x\n") == 0);
	err[0] = '\0';
	CHECK(runlog_open(&w, &c, path, &ring, NULL, err, sizeof(err)) == -ENOTDIR);
	CHECK(strstr(err, "not a directory") != NULL);
	CHECK(runlog_close(&w, NULL, err, sizeof(err)) == 0); /* nothing to close */
	snprintf(sub, sizeof(sub), "%s/sub", path);
	CHECK(runlog_open(&w, &c, sub, &ring, NULL, err, sizeof(err)) == -ENOTDIR);

	/* an existing empty directory is fine; a used one is refused */
	snprintf(path, sizeof(path), "%s/exists", tmp);
	CHECK(mkdir(path, 0755) == 0);
	CHECK_MSG(runlog_open(&w, &c, path, &ring, NULL, err, sizeof(err)) == 0, "%s", err);
	CHECK(runlog_close(&w, NULL, err, sizeof(err)) == 0);
	CHECK(runlog_open(&w, &c, path, &ring, NULL, err, sizeof(err)) == -EEXIST);
	CHECK(strstr(err, "run.csv") != NULL);

	CHECK(runlog_open(&w, &c, "", &ring, NULL, err, sizeof(err)) == -EINVAL);
	ring_free(&ring);
	rm_rf(tmp);
}

/*
 * config.yaml is synced and renamed into place off the caller's thread
 * (runlog_open returns first): runlog_close waits for it and reports its
 * failure (here a directory in its way, which rename(2) cannot replace)
 * as an error, after writing run.csv and summary.json all the same, with
 * no temporary file left; a run without such trouble leaves the three
 * files and nothing else.
 */
TEST(runlog_config_sync_error_is_reported_at_close)
{
	char tmp[64], dir[128], path[192], err[CFG_ERR_MAX];
	struct tick_record rec;
	struct cfg c;
	struct ring ring;
	struct runlog w;
	struct stat sb;

	make_tmpdir(tmp, sizeof(tmp));
	cfg_for_test(&c, "cfg-sync");
	CHECK(ring_init(&ring, 64) == 0);
	for (int k = 0; k < 2; k++) {
		snprintf(dir, sizeof(dir), "%s/run-%d", tmp, k);
		CHECK(mkdir(dir, 0755) == 0);
		if (k) { /* a non-empty directory where config.yaml goes */
			snprintf(path, sizeof(path), "%s/config.yaml", dir);
			CHECK(mkdir(path, 0755) == 0);
			snprintf(path, sizeof(path), "%s/config.yaml/x", dir);
			CHECK(write_file(path, "x\n") == 0);
		}
		if (k) {
			/* not a file in config.yaml's place: refused before anything is
			 * written, and left as it is (outfile_check_target) */
			snprintf(path, sizeof(path), "%s/config.yaml", dir);
			CHECK(runlog_open(&w, &c, dir, &ring, NULL, err, sizeof(err)) == -EEXIST);
			CHECK_MSG(strstr(err, path) &&
				      strstr(err, "not a regular file (a directory)"),
				  "err: %s", err);
			CHECK(stat(path, &sb) == 0 && S_ISDIR(sb.st_mode));
			snprintf(path, sizeof(path), "%s/run.csv", dir);
			CHECK(stat(path, &sb) != 0);
			continue;
		}
		CHECK_MSG(runlog_open(&w, &c, dir, &ring, NULL, err, sizeof(err)) == 0, "%s", err);
		for (uint64_t i = 0; i < 10; i++) {
			make_rec(&rec, i);
			push_wait(&ring, &rec);
		}
		err[0] = '\0';
		int ret = runlog_close(&w, NULL, err, sizeof(err));
		snprintf(path, sizeof(path), "%s/config.yaml", dir);
		if (k) {
			CHECK_MSG(ret == -EISDIR, "runlog_close: %d (%s)", ret, err);
			CHECK_MSG(strstr(err, path) != NULL, "err: %s", err);
			CHECK(stat(path, &sb) == 0 && S_ISDIR(sb.st_mode));
		} else {
			CHECK_MSG(ret == 0, "runlog_close: %s", err);
			CHECK(stat(path, &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size > 0);
		}
		snprintf(path, sizeof(path), "%s/summary.json", dir);
		CHECK(stat(path, &sb) == 0 && sb.st_size > 0);
		/* run.csv, summary.json, config.yaml: nothing else, no temporary */
		DIR *d = opendir(dir);
		struct dirent *e;
		int n = 0;

		while (d && (e = readdir(d)))
			if (e->d_name[0] != '.') {
				n++;
				CHECK_MSG(!strcmp(e->d_name, "run.csv") ||
					      !strcmp(e->d_name, "summary.json") ||
					      !strcmp(e->d_name, "config.yaml"),
					  "left in %s: %s", dir, e->d_name);
			}
		if (d)
			closedir(d);
		CHECK(n == 3);
	}
	ring_free(&ring);
	rm_rf(tmp);
}

TEST(runlog_close_on_zeroed_struct)
{
	struct runlog w;
	char err[64];

	memset(&w, 0, sizeof(w));
	CHECK(runlog_close(&w, NULL, err, sizeof(err)) == 0);
}

/* ---------------------------------------------------------------------- */
/* Crashes and write errors, in a child process                           */
/* ---------------------------------------------------------------------- */

/* Report the failing line through @fd and leave: the child must not run the harness. */
#define CHILD_CHECK(fd, cond)                                                                      \
	do {                                                                                       \
		if (!(cond)) {                                                                     \
			int line_ = __LINE__;                                                      \
			if (write(fd, &line_, sizeof(line_)) < 0)                                  \
				_exit(3);                                                          \
			_exit(2);                                                                  \
		}                                                                                  \
	} while (0)

TEST(runlog_kill9_leaves_only_whole_rows)
{
	for (int round = 0; round < 4; round++) {
		char tmp[64], path[128], err[CFG_ERR_MAX];
		struct runcsv csv;
		struct timespec wait = {0, (60 + 45 * round) * 1000000L};
		int ready[2];
		pid_t pid;
		char byte;
		int st;

		make_tmpdir(tmp, sizeof(tmp));
		CHECK(pipe(ready) == 0);
		fflush(stdout);
		pid = fork();
		CHECK(pid >= 0);
		if (pid == 0) {
			static struct cfg c;
			static struct ring ring;
			static struct runlog w;
			struct tick_record rec;
			const struct timespec nap = {0, 1000000};

			cfg_for_test(&c, "kill9");
			if (ring_init(&ring, 4096) ||
			    runlog_open(&w, &c, tmp, &ring, NULL, err, sizeof(err)))
				_exit(1);
			/* open (fsyncs included) is not what this kills: the rows are */
			if (write(ready[1], "r", 1) != 1)
				_exit(1);
			for (uint64_t i = 0;; i++) {
				make_rec(&rec, i);
				push_wait(&ring, &rec);
				if (i % 200 == 199)
					nanosleep(&nap, NULL);
			}
		}
		close(ready[1]);
		CHECK(read(ready[0], &byte, 1) == 1);
		close(ready[0]);
		nanosleep(&wait, NULL);
		kill(pid, SIGKILL);
		waitpid(pid, &st, 0);
		CHECK(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);

		snprintf(path, sizeof(path), "%s/run.csv", tmp);
		CHECK_MSG(runcsv_load(path, &csv, err, sizeof(err)) == 0, "round %d: %s", round,
			  err);
		CHECK_MSG(csv.rows > 0, "round %d: no rows", round);
		CHECK(csv.cols == RUNLOG_NCOLS);
		for (size_t i = 0; i < csv.rows; i++) {
			if (runcsv_get(&csv, i, 0) != (double)i) {
				CHECK_MSG(0, "round %d: row %zu has tick %.0f", round, i,
					  runcsv_get(&csv, i, 0));
				break;
			}
		}
		runcsv_free(&csv);
		rm_rf(tmp);
	}
}

TEST(runlog_write_error_is_reported_and_file_stays_whole)
{
	char tmp[64];
	int fds[2], line = 0, st;
	pid_t pid;

	make_tmpdir(tmp, sizeof(tmp));
	CHECK(pipe(fds) == 0);
	fflush(stdout);
	pid = fork();
	CHECK(pid >= 0);
	if (pid == 0) {
		static struct cfg c;
		static struct ring ring;
		static struct runlog w;
		static struct runcsv csv;
		struct tick_record rec;
		struct rlimit rl;
		struct stat sb;
		char err[CFG_ERR_MAX], path[128];
		const rlim_t limit = 600000; /* bytes: more than two 256 KiB writes */
		json_t *sum;
		uint64_t n = 5000;

		close(fds[0]);
		signal(SIGXFSZ, SIG_IGN); /* writes past the limit fail with EFBIG instead */
		CHILD_CHECK(fds[1], getrlimit(RLIMIT_FSIZE, &rl) == 0);
		rl.rlim_cur = limit;
		CHILD_CHECK(fds[1], setrlimit(RLIMIT_FSIZE, &rl) == 0);

		cfg_for_test(&c, "efbig");
		CHILD_CHECK(fds[1], ring_init(&ring, 256) == 0);
		CHILD_CHECK(fds[1], runlog_open(&w, &c, tmp, &ring, NULL, err, sizeof(err)) == 0);
		for (uint64_t i = 0; i < n; i++) {
			make_rec(&rec, i);
			push_wait(&ring, &rec); /* would hang if the writer stopped popping */
		}
		CHILD_CHECK(fds[1], runlog_close(&w, NULL, err, sizeof(err)) == -EFBIG);
		CHILD_CHECK(fds[1], strstr(err, "run.csv") != NULL);
		CHILD_CHECK(fds[1], atomic_load(&w.rows) > 0 && atomic_load(&w.rows) < n);
		CHILD_CHECK(fds[1], atomic_load(&w.rows) + atomic_load(&w.rows_lost) == n);

		snprintf(path, sizeof(path), "%s/run.csv", tmp);
		CHILD_CHECK(fds[1], stat(path, &sb) == 0 && sb.st_size <= (off_t)limit);
		/* cut back to whole rows: it loads, with exactly the rows counted */
		CHILD_CHECK(fds[1], runcsv_load(path, &csv, err, sizeof(err)) == 0);
		CHILD_CHECK(fds[1], csv.rows == atomic_load(&w.rows));
		for (size_t i = 0; i < csv.rows; i++)
			CHILD_CHECK(fds[1], runcsv_get(&csv, i, 0) == (double)i);

		snprintf(path, sizeof(path), "%s/summary.json", tmp);
		sum = json_load_file(path, 0, NULL);
		CHILD_CHECK(fds[1], sum != NULL);
		CHILD_CHECK(fds[1], json_is_string(json_object_get(sum, "io_error")));
		CHILD_CHECK(fds[1], json_integer_value(json_object_get(sum, "rows_written")) ==
					(json_int_t)csv.rows);
		_exit(0);
	}
	close(fds[1]);
	waitpid(pid, &st, 0);
	if (read(fds[0], &line, sizeof(line)) != sizeof(line))
		line = 0;
	close(fds[0]);
	CHECK_MSG(WIFEXITED(st) && WEXITSTATUS(st) == 0, "child failed (status %d) at %s:%d", st,
		  __FILE__, line);
	rm_rf(tmp);
}

/* ---------------------------------------------------------------------- */
/* runcsv on hand-made files                                              */
/* ---------------------------------------------------------------------- */

static const char csv_head[] = "# flexrig run log\n"
			       "# name: hand\n"
			       "# config_hash: 00000000deadbeef\n"
			       "# start_time: 2024-05-01T12:00:00.000Z\n"
			       "tick,t_s,theta1_rad\n";

static int load_text(const char *text, struct runcsv *csv, char *err, size_t errlen, char *path,
		     size_t pathlen)
{
	char tmp[64];
	int ret;

	make_tmpdir(tmp, sizeof(tmp));
	snprintf(path, pathlen, "%s/run.csv", tmp);
	ret = write_file(path, text);
	if (!ret)
		ret = runcsv_load(path, csv, err, errlen);
	unlink(path);
	rmdir(tmp);
	return ret;
}

TEST(runcsv_torn_last_line_is_dropped)
{
	char text[512], err[256], path[128];
	struct runcsv csv;

	/* no newline after the last row: what a crash mid-write leaves */
	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001,0.25\n2,0.002,0.1\n3,0.00", csv_head);
	CHECK_MSG(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == 0, "%s", err);
	CHECK(csv.rows == 3);
	CHECK(csv.cols == 3);
	CHECK(csv.torn_line == 9); /* five header lines, three rows, then the torn one */
	CHECK(csv.config_hash == 0xdeadbeefULL);
	CHECK(!strcmp(csv.name, "hand"));
	CHECK(!strcmp(csv.start_time, "2024-05-01T12:00:00.000Z"));
	CHECK(runcsv_col(&csv, "theta1_rad") == 2);
	CHECK(runcsv_col(&csv, "nope") == -1);
	CHECK(runcsv_get(&csv, 2, 0) == 2.0);
	CHECK(runcsv_get(&csv, 1, 2) == 0.25);
	runcsv_free(&csv);

	/* a complete-looking last row without its newline is also dropped */
	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001,0.25", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == 0);
	CHECK(csv.rows == 1);
	CHECK(csv.torn_line == 7);
	runcsv_free(&csv);

	/* a file that ends on a whole row is not torn */
	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001,0.25\n", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == 0);
	CHECK(csv.rows == 2);
	CHECK(csv.torn_line == 0);
	runcsv_free(&csv);
}

/*
 * runcsv_load reads every number as strtod does, to the bit (it has a
 * fast path of its own for the short decimals of run.csv): random doubles
 * of every magnitude in the formats flexrig and other programs write,
 * random digit strings with random exponents, and the edges of the fast
 * path (19 and 20 digits, 2^53 and past it, exponents 22 and 23, hex,
 * inf, nan, signs, a bare point, a quoted value, a leading blank).
 */
static void format_as(char *s, size_t size, int how, double v)
{
	switch (how) {
	case 0:
		snprintf(s, size, "%.9g", v);
		break;
	case 1:
		snprintf(s, size, "%.15g", v);
		break;
	case 2:
		snprintf(s, size, "%.17g", v);
		break;
	case 3:
		snprintf(s, size, "%.3e", v);
		break;
	case 4:
		snprintf(s, size, "%.12f", v);
		break;
	case 5:
		snprintf(s, size, "%g", v);
		break;
	case 6:
		snprintf(s, size, "%.20g", v);
		break;
	default:
		snprintf(s, size, "%a", v);
		break;
	}
}

TEST(runcsv_numbers_read_as_strtod_reads_them)
{
	enum { COLS = 8, ROWS = 4000 };
	/* clang-format off */
	static const char *edges[] = {
	    "0", "-0", "+0", "0.0", "-0.000", "00012", "1.", "-5.", ".5", "+.25", "5.e3",
	    "1e22", "1e23", "1E-22", "1e-23", "123e-25", "4.5e+0", "7e0005", "7e-0005",
	    "9007199254740992", "9007199254740993", "9007199254740991e-3",
	    "1234567890123456789", "12345678901234567890", "0.1234567890123456789",
	    "0.00000000000000000000001", "0x1p3", "0X10", "inf", "-INF", "nan", "-nan",
	    "2.2250738585072014e-308", "4.9e-324", "1.7976931348623157e308", "1e400",
	    "-1e-400", "0.1", "0.30000000000000004", "\"4.25\"", " 7.5", "1e-0"};
	/* clang-format on */
	static char text[ROWS * COLS * 40 + 256], field[ROWS][COLS][40];
	char err[256], path[128];
	unsigned long seed = 12345;
	struct runcsv csv;
	size_t len = 0, n_edges = sizeof(edges) / sizeof(edges[0]);
	int bad = 0;

	len += (size_t)sprintf(text + len, "a,b,c,d,e,f,g,h\n");
	for (int r = 0; r < ROWS; r++) {
		for (int c = 0; c < COLS; c++) {
			char *f = field[r][c];

			seed = seed * 6364136223846793005UL + 1442695040888963407UL;
			unsigned long u = seed >> 11;
			if (r * COLS + c < (int)n_edges) {
				snprintf(f, 40, "%s", edges[r * COLS + c]);
			} else if (c < 6) {
				/* a double of any sign and magnitude, in one of the formats */
				double v =
				    ldexp((double)(u & 0xfffffffffffffUL) + 4503599627370496.0,
					  (int)((seed >> 3) % 120) - 110);
				format_as(f, 40, (r + c) % 8, (u & 1) ? -v : v);
			} else {
				/* random digits, a point somewhere, an exponent */
				int nd = 1 + (int)(u % 21), pt = (int)((u >> 5) % (nd + 1)), k = 0;
				unsigned long d = seed;

				for (int i = 0; i < nd; i++) {
					if (i == pt)
						f[k++] = '.';
					d = d * 6364136223846793005UL + 1442695040888963407UL;
					f[k++] = (char)('0' + (d >> 33) % 10);
				}
				snprintf(f + k, 40 - (size_t)k, "e%d", (int)((u >> 9) % 61) - 30);
			}
			len += (size_t)sprintf(text + len, "%s%s", c ? "," : "", f);
		}
		text[len++] = '\n';
	}
	text[len] = '\0';
	CHECK_MSG(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == 0, "%s", err);
	CHECK(csv.rows == ROWS && csv.cols == COLS);
	for (int r = 0; r < ROWS && csv.rows == ROWS; r++)
		for (int c = 0; c < COLS; c++) {
			const char *f = field[r][c];
			double got = runcsv_get(&csv, (size_t)r, (size_t)c);
			double want = strtod(f + (f[0] == '"'), NULL);

			if (memcmp(&got, &want, sizeof(got)) && bad++ < 5)
				CHECK_MSG(0, "'%s': read %.17g, strtod %.17g", f, got, want);
		}
	CHECK_MSG(bad == 0, "%d numbers differ from strtod's", bad);
	runcsv_free(&csv);
}

TEST(runcsv_short_last_line_is_dropped)
{
	char text[512], err[256], path[128];
	struct runcsv csv;

	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001,0.25\n2,0.002\n", csv_head);
	CHECK_MSG(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == 0, "%s", err);
	CHECK(csv.rows == 2);
	CHECK(csv.torn_line == 8);
	runcsv_free(&csv);
}

TEST(runcsv_bad_row_is_an_error_with_its_line)
{
	char text[512], err[256], path[128], want[192];
	struct runcsv csv;

	/* line 7 (five header lines, then rows): short, but not the last line */
	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001\n2,0.002,0.1\n", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == -EINVAL);
	snprintf(want, sizeof(want), "%s:7: 2 fields, the header has 3", path);
	CHECK_MSG(!strcmp(err, want), "err '%s'", err);
	CHECK(csv.rows == 0 && csv.data == NULL && csv.names == NULL);

	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.001,abc\n2,0.002,0.1\n", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == -EINVAL);
	snprintf(want, sizeof(want), "%s:7: field 3 (theta1_rad) is not a number", path);
	CHECK_MSG(!strcmp(err, want), "err '%s'", err);

	snprintf(text, sizeof(text), "%s0,0.000,0.5,9\n1,0.001,0.2\n", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == -EINVAL);
	snprintf(want, sizeof(want), "%s:6: more fields than the header's 3", path);
	CHECK_MSG(!strcmp(err, want), "err '%s'", err);

	/* a bad number on the last line that is complete is still an error */
	snprintf(text, sizeof(text), "%s0,0.000,0.5\n1,0.0x1,0.2\n", csv_head);
	CHECK(load_text(text, &csv, err, sizeof(err), path, sizeof(path)) == -EINVAL);

	/* only comments: no column-name line */
	CHECK(load_text("# flexrig run log\n", &csv, err, sizeof(err), path, sizeof(path)) ==
	      -EINVAL);
	CHECK(strstr(err, "no column-name line") != NULL);

	CHECK(runcsv_load("/nonexistent/run.csv", &csv, err, sizeof(err)) == -ENOENT);
	CHECK(strstr(err, "/nonexistent/run.csv") != NULL);
}

TEST(runcsv_reads_plain_csv_from_other_systems)
{
	char err[256], path[128];
	struct runcsv csv;

	/* BOM, quoted names, CRLF, spaces, no comment lines */
	CHECK_MSG(load_text("\xEF\xBB\xBF\"time_s\", \"volts\"\r\n"
			    "0, 1.5\r\n"
			    "0.01,-2.25e-1\r\n"
			    "\r\n"
			    "0.02,\"3\"\r\n",
			    &csv, err, sizeof(err), path, sizeof(path)) == 0,
		  "%s", err);
	CHECK(csv.cols == 2);
	CHECK(csv.rows == 3);
	CHECK(csv.cols == 2 && !strcmp(csv.names[0], "time_s") && !strcmp(csv.names[1], "volts"));
	CHECK(csv.config_hash == 0 && csv.name[0] == '\0');
	if (csv.rows == 3) {
		CHECK(runcsv_get(&csv, 0, 1) == 1.5);
		CHECK(runcsv_get(&csv, 1, 1) == -0.225);
		CHECK(runcsv_get(&csv, 2, 0) == 0.02);
		CHECK(runcsv_get(&csv, 2, 1) == 3.0);
	}
	runcsv_free(&csv);

	/* header only */
	CHECK(load_text("a,b,c\n", &csv, err, sizeof(err), path, sizeof(path)) == 0);
	CHECK(csv.rows == 0 && csv.cols == 3);
	runcsv_free(&csv);
}

TEST(runcsv_grows_past_initial_capacity)
{
	char tmp[64], path[128], err[256];
	struct runcsv csv;
	FILE *f;
	const int n = 10000;

	make_tmpdir(tmp, sizeof(tmp));
	snprintf(path, sizeof(path), "%s/big.csv", tmp);
	f = fopen(path, "w");
	CHECK(f != NULL);
	if (!f)
		return;
	fprintf(f, "i,sq\n");
	for (int i = 0; i < n; i++)
		fprintf(f, "%d,%d\n", i, i * i);
	fclose(f);
	CHECK_MSG(runcsv_load(path, &csv, err, sizeof(err)) == 0, "%s", err);
	CHECK(csv.rows == (size_t)n);
	if (csv.rows == (size_t)n)
		CHECK(runcsv_get(&csv, 9999, 1) == 9999.0 * 9999.0);
	runcsv_free(&csv);
	rm_rf(tmp);
}
