/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_runmetrics.c - one run's characterisation from a synthetic run.csv
 * with known answers: the spectrum is taken over the free decay after the
 * last command change (where the bang-bang's own harmonics are gone) and
 * finds the two modes put there; the step metrics are metrics_step's; the
 * observer's RMS over time is per window.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/runmetrics.h"
#include "hal/runcsv.h"
#include "test.h"

#define ROWS 500
#define DT   0.01

static const double F1 = 11.37, F2 = 33.81, T_STOP = 0.70;

static double theta_of(double t)
{
	/* a second-order step to -0.5 rad */
	double z = 0.5, wn = 2 * M_PI * 1.5, wd = wn * sqrt(1 - z * z);

	return -0.5 * (1 - exp(-z * wn * t) / sqrt(1 - z * z) * sin(wd * t + acos(z)));
}

static double defl_of(double t)
{
	/* during the move: a square wave (the bang-bang's harmonics); after: two free modes */
	if (t < T_STOP)
		return t < T_STOP / 2 ? 1e-3 : -1e-3;
	t -= T_STOP;
	return 2e-3 * exp(-0.02 * 2 * M_PI * F1 * t) * sin(2 * M_PI * F1 * t) +
	       6e-4 * exp(-0.02 * 2 * M_PI * F2 * t) * sin(2 * M_PI * F2 * t + 0.5);
}

/* Write a run.csv into @path; with_cmd = false leaves out the command columns. */
static void write_csv(const char *path, bool with_cmd)
{
	FILE *f = fopen(path, "w");

	fprintf(f, "# name: synthetic\n");
	fprintf(f,
		"t_s,%stheta1_rad,theta2_rad,defl1_m,defl2_m,model_theta1_rad,model_theta2_rad,"
		"model_defl1_m,model_defl2_m,err_theta1_rad,err_theta2_rad,err_defl1_m,"
		"err_defl2_m\n",
		with_cmd ? "cmd1_V,cmd2_V," : "");
	for (int i = 0; i < ROWS; i++) {
		double t = i * DT, th = theta_of(t), d = defl_of(t);

		fprintf(f, "%.9f,", t);
		if (with_cmd)
			fprintf(f, "%g,%g,",
				t < T_STOP - 1e-9 ? (t < T_STOP / 2 ? -0.15 : 0.15) : 0.0,
				t < T_STOP - 1e-9 ? -0.03 : 0.0);
		/* the model: the same, scaled; the error: a constant per window */
		fprintf(f,
			"%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n",
			th, -th, d, d, 0.9 * th, -0.9 * th, 0.5 * d, 0.5 * d,
			1e-3 * (1 + floor(t / 0.5)), 0.0, 1e-5, -2e-5);
	}
	fclose(f);
}

static int load(const char *path, struct runcsv *csv, struct runmetrics *m)
{
	char err[256];

	if (runcsv_load(path, csv, err, sizeof(err))) {
		printf("    %s\n", err);
		return -1;
	}
	if (runmetrics_compute(csv, m, err, sizeof(err))) {
		printf("    %s\n", err);
		runcsv_free(csv);
		return -1;
	}
	return 0;
}

TEST(runmetrics_free_decay_spectrum_finds_the_modes)
{
	char path[] = "/tmp/flexrig-rm-XXXXXX";
	int fd = mkstemp(path);
	struct runcsv csv;
	struct runmetrics m;

	CHECK(fd >= 0);
	close(fd);
	write_csv(path, true);
	if (load(path, &csv, &m) == 0) {
		const struct runmetrics_link *rig = &m.link[RM_RIG][0];
		const struct runmetrics_link *mod = &m.link[RM_MODEL][1];

		CHECK(m.free_decay);
		CHECK_NEAR(m.seg_t0_s, T_STOP, 1e-9);
		CHECK(m.seg_n == ROWS - 70);
		CHECK(m.sopts.window == SPECTRUM_RECT);
		CHECK_NEAR(m.dt_s, DT, 1e-12);
		CHECK_MSG(rig->n_res == 2, "%d resonances", rig->n_res);
		CHECK_NEAR(rig->resonance_hz[0], F1, rig->spec.df_hz);
		/* the weaker mode sits on the stronger one's tail: within the record's bin */
		CHECK_NEAR(rig->resonance_hz[1], F2, rig->spec.resolution_hz);
		/* the amplitude scales with the signal */
		CHECK_NEAR(mod->resonance_amp_mm[0], 0.5 * rig->resonance_amp_mm[0], 1e-9);
		CHECK_NEAR(mod->resonance_hz[0], F1, mod->spec.df_hz);
		{
			double peak = 0;

			for (int i = 0; i < ROWS; i++)
				peak = fmax(peak, fabs(defl_of(i * DT)));
			CHECK_NEAR(rig->max_deflection_mm, 1e3 * peak, 1e-8);
		}
		runmetrics_free(&m);
		runcsv_free(&csv);
	}
	unlink(path);
}

TEST(runmetrics_step_metrics_are_metrics_step)
{
	char path[] = "/tmp/flexrig-rm-XXXXXX";
	int fd = mkstemp(path);
	static double t[ROWS], y[ROWS];
	struct step_metrics ref;
	struct runcsv csv;
	struct runmetrics m;

	CHECK(fd >= 0);
	close(fd);
	write_csv(path, true);
	for (int i = 0; i < ROWS; i++) {
		t[i] = i * DT;
		y[i] = theta_of(t[i]);
	}
	CHECK(metrics_step(t, y, ROWS, &ref) == 0);
	if (load(path, &csv, &m) == 0) {
		const struct runmetrics_link *lk = &m.link[RM_RIG][0];

		CHECK(lk->step_ok);
		/* the CSV holds 12 digits: the same to that */
		CHECK_NEAR(lk->step.steady_state, ref.steady_state, 1e-10);
		CHECK_NEAR(lk->step.settling_time_s, ref.settling_time_s, 1e-8);
		CHECK_NEAR(lk->step.overshoot_pct, ref.overshoot_pct, 1e-7);
		CHECK_NEAR(m.link[RM_MODEL][0].step.steady_state, 0.9 * ref.steady_state, 1e-10);
		/* observer: RMS over the record and per 0.5 s window */
		CHECK(m.n_windows == 10);
		CHECK_NEAR(m.win_t_s[0], 0.25, 1e-12);
		for (int w = 0; w < m.n_windows; w++)
			CHECK_NEAR(m.win_rms[RM_ERR_THETA1][w], 1e-3 * (w + 1), 1e-12);
		CHECK_NEAR(m.err_max[RM_ERR_THETA1], 1e-2, 1e-12);
		CHECK_NEAR(m.err_rms[RM_ERR_DEFL2], 2e-5, 1e-15);
		CHECK(m.err_rms[RM_ERR_THETA2] == 0);
		runmetrics_free(&m);
		runcsv_free(&csv);
	}
	unlink(path);
}

TEST(runmetrics_without_commands_uses_the_whole_record)
{
	char path[] = "/tmp/flexrig-rm-XXXXXX";
	int fd = mkstemp(path);
	struct runcsv csv;
	struct runmetrics m;

	CHECK(fd >= 0);
	close(fd);
	write_csv(path, false);
	if (load(path, &csv, &m) == 0) {
		json_t *j = runmetrics_json(&m);

		CHECK(!m.free_decay);
		CHECK(m.seg_n == ROWS);
		CHECK(m.sopts.window == SPECTRUM_HANN);
		CHECK(j != NULL);
		if (j) {
			json_t *hz = json_object_get(
			    json_array_get(json_object_get(json_object_get(j, "rig"), "links"), 0),
			    "resonance_hz");

			CHECK(json_array_size(hz) == 2);
			CHECK(!strcmp(json_string_value(json_object_get(
					  json_object_get(json_object_get(j, "method"), "spectrum"),
					  "window")),
				      "Hann"));
			json_decref(j);
		}
		runmetrics_free(&m);
		runcsv_free(&csv);
	}
	unlink(path);
}

TEST(runmetrics_rejects_a_record_without_time)
{
	char path[] = "/tmp/flexrig-rm-XXXXXX", err[256] = "";
	int fd = mkstemp(path);
	struct runcsv csv;
	struct runmetrics m;
	FILE *f;

	CHECK(fd >= 0);
	close(fd);
	f = fopen(path, "w");
	fprintf(f, "theta1_rad\n1\n2\n");
	fclose(f);
	CHECK(runcsv_load(path, &csv, err, sizeof(err)) == 0);
	CHECK(runmetrics_compute(&csv, &m, err, sizeof(err)) < 0);
	CHECK(strstr(err, "t_s") != NULL);
	runmetrics_free(&m); /* compute left it zeroed */
	runcsv_free(&csv);
	unlink(path);
}
