/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_fit.c - the fit engine on a record its own model made: with no
 * structural error the true values come back to solver precision, the
 * bounds hold, and a parameter the record does not move is refused.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "analysis/fit.h"
#include "test.h"

/* A run directory: paper.yaml as config.yaml, and a run.csv of @n ticks
 * with the preset's bang-bang commands (joint 2 idle if !@drive2). */
static int make_run(char *dir, size_t len, int n, bool drive2)
{
	static struct cfg c;
	char path[512], err[CFG_ERR_MAX];
	FILE *f;

	snprintf(dir, len, "/tmp/flexrig-unit-fit-XXXXXX");
	if (!mkdtemp(dir) || cfg_load("config/paper.yaml", NULL, 0, &c, err, sizeof(err)))
		return -1;
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	if (!(f = fopen(path, "w")))
		return -1;
	cfg_print(&c, f);
	fclose(f);
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	if (!(f = fopen(path, "w")))
		return -1;
	fprintf(f, "# name: unit\ntick,cmd1_V,cmd2_V,theta1_rad,theta2_rad,defl1_m,defl2_m\n");
	for (int k = 0; k < n; k++) {
		double t = k * 0.01, u = t < 0.42 ? 1 : t < 0.84 ? -1 : 0;

		fprintf(f, "%d,%.17g,%.17g,0,0,0,0\n", k, -0.15 * u, drive2 ? -0.03 * u : 0.0);
	}
	fclose(f);
	return 0;
}

static void remove_run(const char *dir)
{
	char path[512];
	const char *names[] = {"config.yaml", "run.csv", "fit.json", "fit.yaml", "fit.html"};

	for (size_t i = 0; i < sizeof(names) / sizeof(names[0]); i++) {
		snprintf(path, sizeof(path), "%s/%s", dir, names[i]);
		unlink(path);
	}
	rmdir(dir);
}

/* The record becomes the model's own outputs at @truth. */
static void synthesise(struct fit *f, const double *truth)
{
	CHECK(fit_replay(f, truth, f->rec.meas) == 0);
}

TEST(fit_recovers_its_own_model)
{
	static struct fit f;
	struct fit_opts o = {.max_iter = 100, .max_corr = 0.99, .max_rel_sigma = 0.1};
	const double truth[3] = {1.5, 0.7, 0.03};
	char dir[64], err[2048];

	CHECK(make_run(dir, sizeof(dir), 300, true) == 0);
	CHECK_MSG(fit_load(&f, dir, NULL, 0, err, sizeof(err)) == 0, "%s", err);
	CHECK(fit_add_param(&f, "rig.drive.0.gain_Nm_per_V", err, sizeof(err)) == 0);
	CHECK(fit_add_param(&f, "rig.drive[1].gain_Nm_per_V", err, sizeof(err)) == 0);
	CHECK(fit_add_param(&f, "rig.payload.mass_kg=0:0.2", err, sizeof(err)) == 0);
	CHECK(f.p[2].lo == 0 && f.p[2].hi == 0.2 && f.p[0].hi == 1000);
	synthesise(&f, truth);
	CHECK_MSG(fit_run(&f, &o, err, sizeof(err)) == 0, "%s", err);
	CHECK(!strcmp(f.status, "converged"));
	for (int j = 0; j < 3; j++) {
		CHECK_NEAR(f.p[j].x, truth[j], 1e-6 * truth[j]);
		CHECK(f.p[j].x >= f.p[j].lo && f.p[j].x <= f.p[j].hi);
		CHECK(isfinite(f.p[j].sigma) && !f.p[j].at_bound);
	}
	CHECK(f.cost_after < 1e-6 * f.cost_before);
	CHECK(f.corr[0][1] == f.corr[1][0] && f.corr[2][2] == 1);
	/* the outputs after are the truth's */
	CHECK_NEAR(f.out_after[299 * FIT_SIGNALS], f.rec.meas[299 * FIT_SIGNALS], 1e-8);
	fit_free(&f);
	remove_run(dir);
}

TEST(fit_refuses_what_the_record_does_not_move)
{
	static struct fit f;
	struct fit_opts o = {.max_iter = 100, .max_corr = 0.99, .max_rel_sigma = 0.1};
	const double truth[2] = {1.5, 0.7};
	char dir[64], err[2048];

	CHECK(make_run(dir, sizeof(dir), 200, false) == 0);
	CHECK_MSG(fit_load(&f, dir, NULL, 0, err, sizeof(err)) == 0, "%s", err);
	CHECK(fit_add_param(&f, "rig.drive.0.gain_Nm_per_V", err, sizeof(err)) == 0);
	CHECK(fit_add_param(&f, "rig.drive.1.gain_Nm_per_V", err, sizeof(err)) == 0);
	synthesise(&f, truth);
	CHECK(fit_run(&f, &o, err, sizeof(err)) == FIT_NOT_IDENTIFIABLE);
	CHECK_MSG(strstr(err, "rig.drive[1].gain_Nm_per_V is not identifiable") &&
		      strstr(err, "joint 2 is never driven"),
		  "%s", err);
	CHECK(!strcmp(f.status, "not identifiable"));
	/* bad specs */
	CHECK(fit_add_param(&f, "rig.drive.0.gain_Nm_per_V", err, sizeof(err)) == -EINVAL);
	CHECK(fit_add_param(&f, "rig.payload.mass_kg=1:0", err, sizeof(err)) == -EINVAL);
	CHECK(fit_add_param(&f, "rig.links.0.length_m=0:20", err, sizeof(err)) == -EINVAL);
	CHECK(fit_add_param(&f, "loop.period_ms", err, sizeof(err)) == -EINVAL);
	fit_free(&f);
	remove_run(dir);
}

/*
 * Two runs fitted together (fit_append): the first never drives joint 2,
 * so alone it cannot give joint 2's gain; with the second it does, and
 * the replay starts each run at rest at its own first hub angles.
 */
TEST(fit_append_fits_runs_together)
{
	static struct fit f;
	struct fit_opts o = {.max_iter = 100, .max_corr = 0.99, .max_rel_sigma = 0.1};
	const double truth[2] = {1.5, 0.7};
	char d1[64], d2[64], err[2048];

	CHECK(make_run(d1, sizeof(d1), 200, false) == 0);
	CHECK(make_run(d2, sizeof(d2), 300, true) == 0);
	CHECK_MSG(fit_load(&f, d1, NULL, 0, err, sizeof(err)) == 0, "%s", err);
	CHECK_MSG(fit_append(&f, d2, err, sizeof(err)) == 0, "%s", err);
	CHECK(f.rec.n == 500 && f.rec.nseg == 2 && f.rec.seg_start[1] == 200);
	CHECK(f.rec.cmd_V[200 * 2 + 1] != 0 && f.rec.cmd_V[199 * 2 + 1] == 0);
	/* a run that is not there leaves the fit as it was */
	CHECK(fit_append(&f, "/nonexistent-flexrig-run", err, sizeof(err)) < 0);
	CHECK(f.rec.n == 500 && f.rec.nseg == 2);
	CHECK(fit_add_param(&f, "rig.drive.0.gain_Nm_per_V", err, sizeof(err)) == 0);
	CHECK(fit_add_param(&f, "rig.drive.1.gain_Nm_per_V", err, sizeof(err)) == 0);
	synthesise(&f, truth);
	/* the second run starts again at rest: its first outputs are the start's */
	CHECK_NEAR(f.rec.meas[200 * FIT_SIGNALS], 0, 1e-12);
	CHECK_NEAR(f.rec.meas[200 * FIT_SIGNALS + 2], 0, 1e-12);
	CHECK(fabs(f.rec.meas[199 * FIT_SIGNALS]) > 1e-3);
	CHECK_MSG(fit_run(&f, &o, err, sizeof(err)) == 0, "%s", err);
	for (int j = 0; j < 2; j++)
		CHECK_NEAR(f.p[j].x, truth[j], 1e-6 * truth[j]);
	fit_free(&f);
	remove_run(d1);
	remove_run(d2);
}
