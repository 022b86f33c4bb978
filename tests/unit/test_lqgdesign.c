/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_lqgdesign.c - the estimator and the LQR designed on the paper rig
 * (model/lqgdesign.c): the discretised plant against the linearised model
 * integrated finely, the gauge rows against the bridge's static
 * calibration, the filter's gain against its own Riccati recursion, the
 * modal truncation, the quasi-static reference, and the refusal of a
 * closed loop too close to the unit circle.
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include "config/cfg.h"
#include "model/lqgdesign.h"
#include "test.h"

static struct cfg c;
static struct model m;
static struct lqg_est k;
static struct lqg_ctl g;

static int setup(const struct cfg_override *over, int n)
{
	char err[CFG_ERR_MAX];

	if (cfg_load("config/paper.yaml", over, n, &c, err, sizeof(err)) ||
	    lqg_design_model_init(&m, &c, c.loop.period_ms * 1e-3, err, sizeof(err)) ||
	    lqg_est_design(&k, &m, &c, err, sizeof(err))) {
		test_fail(__FILE__, __LINE__, "setup: %s", err);
		return -1;
	}
	return 0;
}

TEST(lqgdesign_plant_matches_fine_integration)
{
	double a[MODEL_X_MAX * MODEL_X_MAX], b[MODEL_X_MAX * 2], x[MODEL_X_MAX] = {0};
	double dx[4][MODEL_X_MAX], t[MODEL_X_MAX], want[MODEL_X_MAX], u[2] = {0.3, -0.1};
	const int steps = 4000;

	if (setup(NULL, 0))
		return;
	CHECK(model_linearise(&m, 0, a, b) == 0);
	/* one period of xdot = A x + B u from x0 by RK4 in 4000 steps, against phi x0 + gam u */
	for (int i = 0; i < k.p.n; i++)
		x[i] = 1e-3 * (i % 3 == 0 ? 1 : -0.5);
	for (int i = 0; i < k.p.n; i++) {
		want[i] = k.p.gam[i * 2] * u[0] + k.p.gam[i * 2 + 1] * u[1];
		for (int j = 0; j < k.p.n; j++)
			want[i] += k.p.phi[i * k.p.n + j] * x[j];
	}
	for (int s = 0; s < steps; s++) {
		double h = m.period_s / steps;
		for (int st = 0; st < 4; st++) {
			for (int i = 0; i < k.p.n; i++)
				t[i] = x[i] + (st == 0 ? 0 : st == 3 ? h : h / 2) * (st ? dx[st - 1][i] : 0);
			for (int i = 0; i < k.p.n; i++) {
				dx[st][i] = b[i * 2] * u[0] + b[i * 2 + 1] * u[1];
				for (int j = 0; j < k.p.n; j++)
					dx[st][i] += a[i * k.p.n + j] * t[j];
			}
		}
		for (int i = 0; i < k.p.n; i++)
			x[i] += h / 6 * (dx[0][i] + 2 * dx[1][i] + 2 * dx[2][i] + dx[3][i]);
	}
	for (int i = 0; i < k.p.n; i++)
		CHECK_NEAR(x[i], want[i], 1e-9 * fmax(1, fabs(want[i])));
}

TEST(lqgdesign_gauge_rows_read_curvature_through_the_static_calibration)
{
	if (setup(NULL, 0))
		return;
	for (int j = 0; j < 2; j++) {
		const struct model_link *lk = &m.link[j];
		double xg = lk->gauge_x_m, l = lk->l_m;
		double cal = xg * xg * (3 * l - xg) / (6 * (l - xg));
		int q0 = 2 + j * m.n_modes;

		CHECK_NEAR(k.p.c[j * k.p.n + j], 1, 0);
		for (int q = 0; q < m.n_modes; q++)
			CHECK_NEAR(k.p.c[(2 + j) * k.p.n + q0 + q], cal * lk->ddphi_gauge[q], 1e-15);
		/* the first mode reads nearly its deflection (a static-like shape), the second not
		 * (0.62 and 0.12 of it on the paper rig) */
		CHECK_MSG(fabs(cal * lk->ddphi_gauge[0] / lk->phi_gauge[0] - 1) < 0.2,
			  "link %d mode 1: %.4g", j + 1, cal * lk->ddphi_gauge[0] / lk->phi_gauge[0]);
		CHECK_MSG(fabs(cal * lk->ddphi_gauge[1] / lk->phi_gauge[1] - 1) > 0.3,
			  "link %d mode 2: %.4g", j + 1, cal * lk->ddphi_gauge[1] / lk->phi_gauge[1]);
	}
}

TEST(lqgdesign_noise_defaults)
{
	double v[4];

	if (setup(NULL, 0))
		return;
	lqg_noise_defaults(&c, v);
	/* one count of 2000 / rev over sqrt(12); 1 mV and a 16-bit step over +/-10 V, times m_per_V */
	CHECK_NEAR(v[0], 2 * M_PI / 2000 / sqrt(12), 1e-12);
	CHECK_NEAR(v[2], sqrt(1e-6 + pow(20.0 / 65536, 2) / 12) * 4.444e-3, 1e-12);
	CHECK_NEAR(v[3], sqrt(1e-6 + pow(20.0 / 65536, 2) / 12) * 5.966e-3, 1e-12);
	CHECK_NEAR(k.v_sd[1], v[1], 0);
}

/* @out = A X A' (n x n) */
static void mul3(int n, const double *a, const double *x, double *out)
{
	static double ax[MODEL_X_MAX * MODEL_X_MAX];

	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			ax[i * n + j] = 0;
			for (int t = 0; t < n; t++)
				ax[i * n + j] += a[i * n + t] * x[t * n + j];
		}
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			out[i * n + j] = 0;
			for (int t = 0; t < n; t++)
				out[i * n + j] += ax[i * n + t] * a[j * n + t];
		}
}

TEST(lqgdesign_kalman_gain_is_the_fixed_point_of_the_filter)
{
	/* the filter's own recursion from P = 0, P <- Phi (P - P C' S^-1 C P) Phi' + W, run to rest */
	static double p[MODEL_X_MAX * MODEL_X_MAX], t[MODEL_X_MAX * MODEL_X_MAX];
	static double ikc[MODEL_X_MAX * MODEL_X_MAX];
	double mg[MODEL_X_MAX * 4], big = 0, worst = 0;
	int n;

	if (setup(NULL, 0))
		return;
	n = k.p.n;
	memset(p, 0, sizeof(p));
	for (int it = 0; it < 20000; it++) {
		double pc[MODEL_X_MAX * 4], s[16], si[16];
		/* P C', S = C P C' + V */
		for (int i = 0; i < n; i++)
			for (int a = 0; a < 4; a++) {
				pc[i * 4 + a] = 0;
				for (int j = 0; j < n; j++)
					pc[i * 4 + a] += p[i * n + j] * k.p.c[a * n + j];
			}
		for (int a = 0; a < 4; a++)
			for (int b = 0; b < 4; b++) {
				s[a * 4 + b] = a == b ? k.v_sd[a] * k.v_sd[a] : 0;
				for (int j = 0; j < n; j++)
					s[a * 4 + b] += k.p.c[a * n + j] * pc[j * 4 + b];
			}
		if (lqg_inv(4, s, si)) {
			test_fail(__FILE__, __LINE__, "S singular at iteration %d", it);
			return;
		}
		/* M = P C' S^-1; P+ = (P - M C P) */
		for (int i = 0; i < n; i++)
			for (int a = 0; a < 4; a++) {
				mg[i * 4 + a] = 0;
				for (int b = 0; b < 4; b++)
					mg[i * 4 + a] += pc[i * 4 + b] * si[b * 4 + a];
			}
		/* Joseph's form, T = (I - M C) P (I - M C)' + M V M', keeps P positive */
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++) {
				ikc[i * n + j] = i == j;
				for (int a = 0; a < 4; a++)
					ikc[i * n + j] -= mg[i * 4 + a] * k.p.c[a * n + j];
			}
		mul3(n, ikc, p, t);
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++)
				for (int a = 0; a < 4; a++)
					t[i * n + j] += mg[i * 4 + a] * k.v_sd[a] * k.v_sd[a] * mg[j * 4 + a];
		/* P = Phi T Phi' + W */
		mul3(n, k.p.phi, t, p);
		for (int i = 0; i < n * n; i++)
			p[i] += k.w[i];
		if (it > 100 && it % 1000 == 0) { /* stop once it has settled to rounding */
			double d = 0, pb = 0;
			for (int i = 0; i < n * n; i++)
				d = fmax(d, fabs(p[i] - k.p_prior[i])), pb = fmax(pb, fabs(p[i]));
			if (d < 1e-12 * pb)
				break;
		}
	}
	for (int i = 0; i < n * 4; i++) {
		big = fmax(big, fabs(k.m[i]));
		worst = fmax(worst, fabs(mg[i] - k.m[i]));
	}
	CHECK_MSG(worst < 1e-7 * big, "gain vs the recursion: %.3g of %.3g", worst, big);
	/* the filter's poles are inside the unit circle, and S exceeds V (the model is uncertain) */
	CHECK_MSG(k.radii[0] < 1, "filter radius %.6g", k.radii[0]);
	for (int i = 0; i < 4; i++)
		CHECK(k.s[i * 4 + i] > k.v_sd[i] * k.v_sd[i]);
}

TEST(lqgdesign_lqr_truncates_and_is_stable)
{
	static const struct cfg_override lqr[] = {
		{"control.type", "lqr"},
		{"estimator.type", "kalman"},
		{"control.design_modes", "2"},
		{"profile.joints.0.type", "step"},
		{"profile.joints.0.target_rad", "-0.5"},
		{"profile.joints.1.type", "step"},
		{"profile.joints.1.target_rad", "0.35"},
	};
	static struct model om;
	char err[CFG_ERR_MAX];
	double lam[MODEL_N_MAX], vec[MODEL_N_MAX * MODEL_N_MAX], mm0[MODEL_N_MAX * MODEL_N_MAX];

	if (setup(lqr, 7))
		return;
	om = m;
	CHECK_MSG(lqg_ctl_design(&g, &k, &m, &om, &c, err, sizeof(err)) == 0, "%s", err);
	CHECK(g.modes == 2 && g.nr == 8 && g.n_dropped == 2);
	CHECK_NEAR(g.kept_hz[0], 11.12, 0.01);
	CHECK_NEAR(g.dropped_hz[1], 42.06, 0.01);
	CHECK(g.dare_residual < 1e-9);
	CHECK(g.design_radii[0] < 1 && g.obs_radii[0] < 1);
	/* the gain sees nothing of the left-out modes: kx v = 0 for their shapes */
	CHECK(model_coupled_modes(&m, 0, lam, vec, mm0) == 0);
	for (int u = 0; u < 2; u++)
		for (int mode = 4; mode < m.n; mode++) {
			double pos = 0, rate = 0, scale = 0;
			for (int i = 0; i < m.n; i++) {
				pos += g.kx[u][i] * vec[i * m.n + mode];
				rate += g.kx[u][m.n + i] * vec[i * m.n + mode];
				scale += fabs(g.kx[u][i] * vec[i * m.n + mode]);
			}
			CHECK_MSG(fabs(pos) < 1e-9 * fmax(scale, 1) && fabs(rate) < 1e-9 * fmax(scale, 1),
				  "joint %d mode %d: %.3g %.3g", u + 1, mode, pos, rate);
		}
	/* the reference: a hub acceleration bends the links statically, K q = -M_fh acc */
	{
		double pos[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX];
		model_mass(&m, pos, mm);
		for (int j = 0; j < 2; j++)
			for (int a = 2; a < m.n; a++) {
				double f = mm[a * m.n + j];
				for (int b = 2; b < m.n; b++)
					f += m.kmat[a][b] * g.fq[b][j];
				CHECK_NEAR(f, 0, 1e-9);
			}
		/* and its torque is the rigid arm's, M_hh acc, over the drive gains */
		CHECK_NEAR(g.fu[0][0], mm[0] / c.rig.drive[0].gain_Nm_per_V, 1e-12);
		CHECK_NEAR(g.fu[1][0], mm[m.n] / c.rig.drive[1].gain_Nm_per_V, 1e-12);
	}
	/* a loop held to a pole radius below its slowest is refused, and says why */
	c.control.lqr.max_pole_radius = 0.5;
	CHECK(lqg_ctl_design(&g, &k, &m, &om, &c, err, sizeof(err)) == -EDOM);
	CHECK_MSG(strstr(err, "too close to the unit circle") != NULL, "%s", err);
}

/*
 * The margins of two decoupled discrete integrators, x+ = x + u, under
 * u = -k x (k 0.5 and 1), whose loops L = k / (z - 1) have them in closed
 * form: stable for 0 < gain k < 2, so the gain margin is 2 / k up and
 * none down; |L| = 1 at w = 2 asin(k / 2), where the phase margin is
 * pi / 2 - w / 2; |S - 1/2| peaks at Nyquist, alpha = 2 (2 - k) / (2 + k),
 * whose disk reaches the gain margin exactly.
 */
TEST(lqgdesign_margins_of_an_integrator_loop)
{
	/* [x1, x2, v1, v2]: x+ = x + u_c, v+ = u_c = -k x */
	const double kk[2] = {0.5, 1.0};
	double cl[16] = {0}, gam[4] = {1, 0, 0, 1};
	struct lqg_margins mg;

	for (int i = 0; i < 2; i++) {
		cl[i * 4 + i] = 1 - kk[i];
		cl[(2 + i) * 4 + i] = -kk[i];
	}
	CHECK(lqg_margins_of(&mg, cl, 4, 2, 0.01, gam) == 0);
	CHECK(mg.valid);
	for (int i = 0; i < 2; i++) {
		double wc = 2 * asin(kk[i] / 2), pm = M_PI / 2 - wc / 2;
		double alpha = 2 * (2 - kk[i]) / (2 + kk[i]);

		CHECK_NEAR(mg.in[i].gm_up, 2 / kk[i], 1e-6);
		CHECK(mg.in[i].gm_down == 0);
		CHECK_NEAR(mg.in[i].pm_deg, pm * 180 / M_PI, 1e-6);
		CHECK_NEAR(mg.in[i].pm_hz, wc / (2 * M_PI * 0.01), 1e-6);
		CHECK_NEAR(mg.in[i].delay_ticks, pm / wc, 1e-6);
		CHECK_NEAR(mg.in[i].disk_alpha, alpha, 1e-6);
		CHECK_NEAR(mg.in[i].disk_gain_hi, 2 / kk[i], 1e-5);
	}
	/* decoupled: both at once is the worse of the two */
	CHECK_NEAR(mg.all.disk_alpha, 2.0 / 3, 1e-6);
}
