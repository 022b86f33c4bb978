/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_model.c - the AMM model against textbook values, closed forms and
 * its own invariants: roots of the frequency equation, tip conditions,
 * mass-matrix properties, the rigid limit, energy, the linearisation, the
 * convergence of the coupled frequencies, a brute-force Lagrangian of
 * both kinematics, the rotating cantilever and the step's convergence.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_eigen.h>
#include <gsl/gsl_integration.h>

#include "model/model.h"
#include "test.h"
#include "tests/unit/rig_fixture.h"

/* Uniform random in [lo, hi) from a fixed-seed LCG, so failures repeat. */
static double urand(unsigned long *s, double lo, double hi)
{
	*s = *s * 6364136223846793005UL + 1442695040888963407UL;
	return lo + (hi - lo) * (double)(*s >> 11) / 9007199254740992.0;
}

static int init_paper(struct model *m, int modes, double payload_kg, double period_s,
		      int substeps)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	char err[256];

	fixture_paper_rig(&rig, &mc, payload_kg);
	mc.modes_per_link = modes;
	mc.substeps = substeps;
	return model_init(m, &rig, &mc, period_s, err, sizeof(err));
}

/* The paper rig with the payload's inertia of the presets, automatic step. */
static int init_paper_fs(struct model *m, int modes, double payload_kg, bool fs)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	char err[256];

	fixture_paper_rig(&rig, &mc, payload_kg);
	rig.payload_inertia_kgm2 = payload_kg * 5e-3;
	mc.modes_per_link = modes;
	mc.substeps = 0;
	mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
	return model_init(m, &rig, &mc, 0.01, err, sizeof(err));
}

TEST(model_freq_eq_clamped_free_roots)
{
	struct model_link lk;

	/* no tip load: beta l = 1.8751, 4.6941, 7.8548, 10.9955 */
	CHECK(model_link_modes(&lk, 4, 1.0, 1.0, 1.0, 0, 0, 0.1, 1e-3) == 0);
	CHECK_NEAR(lk.beta_per_m[0], 1.87510, 5e-5);
	CHECK_NEAR(lk.beta_per_m[1], 4.69409, 5e-5);
	CHECK_NEAR(lk.beta_per_m[2], 7.85476, 5e-5);
	CHECK_NEAR(lk.beta_per_m[3], 10.99554, 5e-5);
	/* eq. (23): omega = beta^2 sqrt(EI/rho) */
	CHECK_NEAR(lk.clamped_hz[0], 1.87510 * 1.87510 / (2 * M_PI), 1e-4);
}

TEST(model_freq_eq_tip_mass_root)
{
	struct model_link lk;

	/* M / (rho l) = 1, no rotary inertia: beta l = 1.2479 */
	CHECK(model_link_modes(&lk, 2, 0.5, 0.08, 1.4, 0.08, 0, 0.1, 2e-3) == 0);
	CHECK_NEAR(lk.beta_per_m[0] * 0.5, 1.2479, 5e-5);
	/* the second root with the same ratio is 4.0311 */
	CHECK_NEAR(lk.beta_per_m[1] * 0.5, 4.0311, 5e-4);
}

TEST(model_freq_eq_is_corrected_eq22)
{
	unsigned long seed = 7;

	for (int i = 0; i < 200; i++) {
		double s = urand(&seed, 0.1, 8), mu = urand(&seed, 0, 3), j = urand(&seed, 0, 0.5);
		double c = cos(s), sn = sin(s), ch = cosh(s), sh = sinh(s);
		double eq22 = 1 + ch * c - mu * s * (sn * ch - c * sh) -
			      j * s * s * s * (sn * ch + c * sh) + mu * j * pow(s, 4) * (1 - c * ch);
		double got = model_freq_eq(s, mu, j);
		CHECK_NEAR(got, eq22, 1e-9 * (1 + fabs(eq22)));
	}
}

TEST(model_shapes_meet_boundary_conditions)
{
	struct model_link lk;
	double l = 0.5, rho = 0.16, ei = 1.4, ml = 0.26, jl = 0.0089;

	CHECK(model_link_modes(&lk, 4, l, rho * l, ei, ml, jl, 0.1, 2e-3) == 0);
	for (int k = 0; k < 4; k++) {
		double w2 = pow(2 * M_PI * lk.clamped_hz[k], 2);
		double scale = fabs(model_shape(&lk, k, l, 3)) + 1;
		CHECK_NEAR(model_shape(&lk, k, 0, 0), 0, 1e-12);
		CHECK_NEAR(model_shape(&lk, k, 0, 1), 0, 1e-12);
		/* moment: EI phi'' = w^2 J_L phi'; shear: EI phi''' = -w^2 M_L phi */
		CHECK_NEAR(ei * model_shape(&lk, k, l, 2) - w2 * jl * model_shape(&lk, k, l, 1), 0,
			   1e-8 * ei * scale);
		CHECK_NEAR(ei * model_shape(&lk, k, l, 3) + w2 * ml * model_shape(&lk, k, l, 0), 0,
			   1e-8 * ei * scale);
		/* normalisation (1/l) int phi^2 = 1 */
		CHECK_NEAR(lk.mphi[k][k] / l, 1.0, 1e-10);
		/* consistent stiffness: EI int phi''^2 = w^2 * modal mass with tip loads */
		CHECK_NEAR(lk.kphi[k][k], w2 * lk.modal_mass_kg[k], 1e-7 * lk.kphi[k][k]);
		for (int j = 0; j < k; j++) {
			/* orthogonality with respect to the loaded beam's mass */
			double mo = rho * lk.mphi[k][j] + ml * lk.phi_tip[k] * lk.phi_tip[j] +
				    jl * lk.dphi_tip[k] * lk.dphi_tip[j];
			CHECK_NEAR(mo, 0, 1e-9);
			CHECK_NEAR(lk.kphi[k][j], 0, 1e-7 * lk.kphi[k][k]);
		}
	}
}

TEST(model_mass_matrix_symmetric_positive_definite)
{
	static struct model m;
	unsigned long seed = 11;

	for (int modes = 1; modes <= 8; modes++) {
		/* 5..8: the same with foreshortening */
		CHECK(init_paper_fs(&m, (modes - 1) % 4 + 1, 0.1, modes > 4) == 0);
		for (int trial = 0; trial < 200; trial++) {
			double pos[MODEL_N_MAX], mm[MODEL_N_MAX * MODEL_N_MAX], b[MODEL_N_MAX];
			int n = m.n;

			pos[0] = urand(&seed, -M_PI, M_PI);
			pos[1] = urand(&seed, -M_PI, M_PI);
			for (int i = 2; i < n; i++)
				pos[i] = urand(&seed, -0.02, 0.02);
			model_mass(&m, pos, mm);
			for (int i = 0; i < n; i++)
				for (int j = 0; j < i; j++)
					CHECK_NEAR(mm[i * n + j], mm[j * n + i], 1e-15);
			for (int i = 0; i < n; i++)
				b[i] = 1.0;
			CHECK_MSG(model_spd_solve(n, mm, b) == 0, "M not SPD at trial %d", trial);
		}
	}
}

/* The rigid two-link arm in closed form. */
struct rigid {
	double a1, i2, s2l1; /* M11 = a1 + 2 s2l1 cos, M12 = i2 + s2l1 cos, M22 = i2 */
};

static void rigid_of(const struct cfg_rig *r, struct rigid *g)
{
	double l1 = r->links[0].length_m, l2 = r->links[1].length_m;
	double m1 = r->links[0].mass_kg, m2 = r->links[1].mass_kg, mp = r->payload_mass_kg;
	double mh = r->hub2_mass_kg + m2 + mp;

	g->i2 = m2 * l2 * l2 / 3 + mp * l2 * l2 + r->links[1].hub_inertia_kgm2 +
		r->payload_inertia_kgm2;
	g->s2l1 = (m2 * l2 / 2 + mp * l2) * l1;
	g->a1 = r->links[0].hub_inertia_kgm2 + m1 * l1 * l1 / 3 + mh * l1 * l1 + g->i2;
}

static void rigid_accel(const struct rigid *g, const double *x, const double *tau, double *acc)
{
	double c = cos(x[1]), s = sin(x[1]), h = g->s2l1 * s;
	double m11 = g->a1 + 2 * g->s2l1 * c, m12 = g->i2 + g->s2l1 * c, m22 = g->i2;
	double r1 = tau[0] + h * (2 * x[2] * x[3] + x[3] * x[3]), r2 = tau[1] - h * x[2] * x[2];
	double det = m11 * m22 - m12 * m12;

	acc[0] = (m22 * r1 - m12 * r2) / det;
	acc[1] = (m11 * r2 - m12 * r1) / det;
}

TEST(model_rigid_limit_matches_closed_form)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	struct rigid g;
	struct model m;
	char err[256];
	unsigned long seed = 3;

	fixture_paper_rig(&rig, &mc, 0.05);
	rig.payload_inertia_kgm2 = 0.2e-3;
	rigid_of(&rig, &g);
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	/* at q = 0 the hub block of M and the bias are the rigid arm's */
	for (int trial = 0; trial < 50; trial++) {
		double pos[MODEL_N_MAX] = {0}, vel[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX],
		       c[MODEL_N_MAX];
		int n = m.n;

		pos[0] = urand(&seed, -3, 3);
		pos[1] = urand(&seed, -3, 3);
		vel[0] = urand(&seed, -5, 5);
		vel[1] = urand(&seed, -5, 5);
		model_mass(&m, pos, mm);
		model_bias(&m, pos, vel, c);
		double cs = cos(pos[1]), h = g.s2l1 * sin(pos[1]);
		CHECK_NEAR(mm[0], g.a1 + 2 * g.s2l1 * cs, 1e-12);
		CHECK_NEAR(mm[1], g.i2 + g.s2l1 * cs, 1e-12);
		CHECK_NEAR(mm[n + 1], g.i2, 1e-12);
		CHECK_NEAR(c[0], -h * (2 * vel[0] * vel[1] + vel[1] * vel[1]), 1e-12);
		CHECK_NEAR(c[1], h * vel[0] * vel[0], 1e-12);
	}

	/* a stiff arm (EI x 1e4) follows the rigid arm's trajectory */
	rig.links[0].flexural_rigidity_Nm2 *= 1e4;
	rig.links[1].flexural_rigidity_Nm2 *= 1e4;
	mc.damping_ratio = 0.05;
	mc.substeps = 400;
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	double xr[4] = {0, 0.3, 0, 0}, volts[2] = {0.2, -0.05}, tau[2];
	tau[0] = volts[0] * rig.drive[0].gain_Nm_per_V;
	tau[1] = volts[1] * rig.drive[1].gain_Nm_per_V;
	model_reset(&m, 0.3);
	double hr = 1e-4;
	for (int step = 0; step < 100; step++) { /* 1 s */
		CHECK(model_step(&m, volts) == 0);
		for (int s = 0; s < 100; s++) { /* RK4 on the rigid arm */
			double k[4][4], t[4];
			for (int st = 0; st < 4; st++) {
				const double f = st == 0 ? 0 : (st == 3 ? 1 : 0.5);
				for (int i = 0; i < 4; i++)
					t[i] = xr[i] + (st ? f * hr * k[st - 1][i] : 0);
				k[st][0] = t[2];
				k[st][1] = t[3];
				rigid_accel(&g, t, tau, &k[st][2]);
			}
			for (int i = 0; i < 4; i++)
				xr[i] += hr / 6 * (k[0][i] + 2 * k[1][i] + 2 * k[2][i] + k[3][i]);
		}
	}
	CHECK(fabs(xr[0]) > 0.5); /* it did move */
	CHECK_NEAR(m.x[0], xr[0], 1e-3 * fabs(xr[0]));
	CHECK_NEAR(m.x[1], xr[1], 1e-3 * fabs(xr[1]) + 1e-4);
}

TEST(model_energy_conserved_without_damping)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	static struct model m;
	char err[256];
	static double th2[2][2][500];
	double zero[2] = {0, 0};

	/* first-order and foreshortening kinematics; then the same arm spun
	 * harder and bent to 6 % of its length at the tips */
	for (int hard = 0; hard < 2; hard++)
		for (int fs = 0; fs < 2; fs++) {
			fixture_paper_rig(&rig, &mc, 0.1);
			rig.payload_inertia_kgm2 = 0.5e-3;
			mc.damping_ratio = 0;
			mc.substeps = 40; /* 0.25 ms */
			mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
			CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
			model_reset(&m, 0.4);
			m.x[m.n + 0] = hard ? 6.0 : 1.5; /* rad/s */
			m.x[m.n + 1] = hard ? -8.0 : -2.0;
			m.x[2] = hard ? 0.015 : 0.004;
			m.x[2 + m.n_modes] = hard ? -0.012 : -0.003;
			m.x[3] = 0.0005;
			double e0 = model_energy(&m, m.x), emax = 0;
			for (int step = 0; step < 500; step++) { /* 5 s */
				CHECK(model_step(&m, zero) == 0);
				emax = fmax(emax, fabs(model_energy(&m, m.x) - e0) / e0);
				th2[hard][fs][step] = m.x[1];
			}
			CHECK_MSG(emax < 1e-6,
				  "foreshortening %d, hard %d: relative energy drift %.3g", fs,
				  hard, emax);
			/* and the motion is not trivial: the hubs turned, the links bent */
			CHECK(fabs(m.x[0]) > 0.5);
		}
	/* foreshortening is not a rounding: it moves the hubs */
	for (int hard = 0; hard < 2; hard++) {
		double d = 0;
		for (int step = 0; step < 500; step++)
			d = fmax(d, fabs(th2[hard][1][step] - th2[hard][0][step]));
		CHECK_MSG(d > (hard ? 0.1 : 0.01), "hard %d: theta2 moved by %.3g rad at most",
			  hard, d);
	}
}

TEST(model_energy_check_can_fail)
{
	/* The energy test above must be able to fail: the same motion with a
	 * drive that pumps power in (negative friction) drifts visibly. */
	struct cfg_rig rig;
	struct cfg_model mc;
	struct model m;
	char err[256];
	double zero[2] = {0, 0};

	fixture_paper_rig(&rig, &mc, 0.1);
	mc.damping_ratio = 0;
	mc.substeps = 40;
	rig.drive[0].viscous_Nms_per_rad = -1e-4;
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	model_reset(&m, 0.4);
	m.x[m.n + 0] = 1.5;
	m.x[m.n + 1] = -2.0;
	m.x[2] = 0.004;
	double e0 = model_energy(&m, m.x);
	for (int step = 0; step < 100; step++)
		CHECK(model_step(&m, zero) == 0);
	CHECK(fabs(model_energy(&m, m.x) - e0) / e0 > 1e-4);
}

TEST(model_linearisation_matches_finite_differences)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	static struct model m;
	char err[256];
	double a[MODEL_X_MAX * MODEL_X_MAX], b[MODEL_X_MAX * 2];

	/* with foreshortening too: its terms are second order in the state,
	 * so the nonlinear model's slope at rest must still be model_linearise's */
	for (int fs = 0; fs < 2; fs++) {
		fixture_paper_rig(&rig, &mc, 0.05);
		rig.drive[0].viscous_Nms_per_rad = 0.01;
		rig.drive[1].back_emf_Vs_per_rad = 0.02;
		mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
		CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		double th2 = 0.7;
		CHECK(model_linearise(&m, th2, a, b) == 0);
		int nx = 2 * m.n;
		for (int j = 0; j < nx + 2; j++) {
			double xp[MODEL_X_MAX] = {0}, xm[MODEL_X_MAX] = {0}, fp[MODEL_X_MAX],
			       fm[MODEL_X_MAX], vp[2] = {0, 0}, vm[2] = {0, 0};
			double h = j < nx ? 1e-6 : 1e-4;

			xp[1] = xm[1] = th2;
			if (j < nx) {
				xp[j] += h;
				xm[j] -= h;
			} else {
				vp[j - nx] = h;
				vm[j - nx] = -h;
			}
			CHECK(model_deriv(&m, xp, vp, fp) == 0);
			CHECK(model_deriv(&m, xm, vm, fm) == 0);
			for (int i = 0; i < nx; i++) {
				double fd = (fp[i] - fm[i]) / (2 * h);
				double an = j < nx ? a[i * nx + j] : b[i * 2 + j - nx];
				CHECK_NEAR(fd, an, 1e-5 * (1 + fabs(an)));
			}
		}
	}
}

TEST(model_foreshortening_leaves_the_modes_at_rest)
{
	static struct model m0, m1;
	double hz0[2 * MODEL_MODES_MAX], hz1[2 * MODEL_MODES_MAX];
	struct model_mode d0[2 * MODEL_MODES_MAX], d1[2 * MODEL_MODES_MAX];

	for (int modes = 1; modes <= 4; modes++)
		for (int k = 0; k < 3; k++) {
			double payload = 0.05 * k, th2 = -1.0 + k;

			CHECK(init_paper_fs(&m0, modes, payload, false) == 0);
			CHECK(init_paper_fs(&m1, modes, payload, true) == 0);
			CHECK(m1.substeps == m0.substeps);
			CHECK(model_coupled_hz(&m0, th2, hz0) == 2 * modes);
			CHECK(model_coupled_hz(&m1, th2, hz1) == 2 * modes);
			CHECK(model_damped_modes(&m0, th2, d0) == 2 * modes);
			CHECK(model_damped_modes(&m1, th2, d1) == 2 * modes);
			for (int i = 0; i < 2 * modes; i++) {
				CHECK_NEAR(hz1[i], hz0[i], 1e-12 * hz0[i]);
				CHECK_NEAR(d1[i].natural_hz, d0[i].natural_hz, 1e-9 * hz0[i]);
				CHECK_NEAR(d1[i].damping_ratio, d0[i].damping_ratio, 1e-9);
			}
		}
}

TEST(model_coupled_frequencies_converge)
{
	struct model m;
	double hz[5][2 * MODEL_MODES_MAX];

	for (int n = 1; n <= 4; n++) {
		CHECK(init_paper(&m, n, 0.0, 0.01, 0) == 0);
		CHECK(model_coupled_hz(&m, 0.0, hz[n]) == 2 * n);
		for (int k = 1; k < 2 * n; k++)
			CHECK(hz[n][k] >= hz[n][k - 1]);
	}
	/* Rayleigh-Ritz: more assumed modes never raise a frequency */
	for (int n = 2; n <= 4; n++)
		for (int k = 0; k < 2 * (n - 1); k++)
			CHECK_MSG(hz[n][k] <= hz[n - 1][k] * (1 + 1e-9),
				  "mode %d: %d modes %.4f Hz > %d modes %.4f Hz", k, n, hz[n][k],
				  n - 1, hz[n - 1][k]);
	/* the first two coupled modes have converged to 1 % by 3 modes per link */
	for (int k = 0; k < 2; k++)
		CHECK_NEAR(hz[3][k], hz[4][k], 0.01 * hz[4][k]);
	/* payload lowers the first coupled frequency */
	double hzp[2 * MODEL_MODES_MAX];
	CHECK(init_paper(&m, 2, 0.1, 0.01, 5) == 0);
	CHECK(model_coupled_hz(&m, 0.0, hzp) == 4);
	CHECK(hzp[0] < hz[2][0]);
}

/*
 * The arm by brute force: every point placed in the inertial frame from
 * the kinematics of eqs. (1)-(5) (the elastic rotation of eq. 2 taken as a
 * rotation by the tip slope), with or without each link's axial
 * foreshortening u(x) = -1/2 int_0^x w'^2, integrated along the link as
 * it stands.  Velocities and Jacobians by complex step (exact to
 * rounding), the links by composite Gauss-Legendre quadrature.  Nothing
 * here uses how dynamics.c assembles M or c, only the mode shapes.
 */
#define BF_SUB	 24 /* subintervals per link */
#define BF_G	 6  /* Gauss points in each, and in each node's inner integral */
#define BF_NODES (BF_SUB * BF_G)

struct bf {
	const struct model *m;
	bool fs;
	double x[2][BF_NODES], w[2][BF_NODES];
	double phi[2][MODEL_MODES_MAX][BF_NODES], dphi[2][MODEL_MODES_MAX][BF_NODES];
	/* u at node k: the whole subintervals before it, then its own part */
	double win[2][BF_NODES][BF_G], dphi_in[2][MODEL_MODES_MAX][BF_NODES][BF_G];
};

static void bf_init(struct bf *b, const struct model *m, bool fs)
{
	gsl_integration_glfixed_table *gl = gsl_integration_glfixed_table_alloc(BF_G);

	b->m = m;
	b->fs = fs;
	for (int j = 0; j < 2; j++) {
		const struct model_link *lk = &m->link[j];
		double h = lk->l_m / BF_SUB;

		for (int s = 0; s < BF_SUB; s++)
			for (int g = 0; g < BF_G; g++) {
				int k = s * BF_G + g;
				double xk, wk;

				gsl_integration_glfixed_point(s * h, (s + 1) * h, (size_t)g, &xk,
							      &wk, gl);
				b->x[j][k] = xk;
				b->w[j][k] = wk;
				for (int i = 0; i < m->n_modes; i++) {
					b->phi[j][i][k] = model_shape(lk, i, xk, 0);
					b->dphi[j][i][k] = model_shape(lk, i, xk, 1);
				}
				for (int r = 0; r < BF_G; r++) {
					double xi, wi;
					gsl_integration_glfixed_point(s * h, xk, (size_t)r, &xi,
								      &wi, gl);
					b->win[j][k][r] = wi;
					for (int i = 0; i < m->n_modes; i++)
						b->dphi_in[j][i][k][r] = model_shape(lk, i, xi, 1);
				}
			}
	}
	gsl_integration_glfixed_table_free(gl);
}

/* Every mass of the arm at (complex) coordinates @pos: positions, and the rotors' angles. */
struct bf_arm {
	double complex p[2][BF_NODES][2]; /* link points */
	double complex hub[2], tip[2];	  /* hub 2 (m_h2), the payload */
	double complex ang[3];		  /* hub-1 rotor, hub-2 rotor, payload */
};

static void bf_place(const struct bf *b, const double complex *pos, struct bf_arm *a)
{
	const struct model *m = b->m;
	int nm = m->n_modes;
	double complex tipu[2] = {0, 0}, tipw[2] = {0, 0}, tips[2] = {0, 0}, rel[2][BF_NODES][2];

	for (int j = 0; j < 2; j++) {
		const double complex *q = pos + 2 + j * nm;
		double complex before = 0;

		for (int i = 0; i < nm; i++) {
			tipw[j] += m->link[j].phi_tip[i] * q[i];
			tips[j] += m->link[j].dphi_tip[i] * q[i];
		}
		for (int s = 0; s < BF_SUB; s++) {
			double complex whole = 0;
			for (int g = 0; g < BF_G; g++) {
				int k = s * BF_G + g;
				double complex w = 0, d = 0, part = 0;

				for (int i = 0; i < nm; i++) {
					w += b->phi[j][i][k] * q[i];
					d += b->dphi[j][i][k] * q[i];
				}
				whole += b->w[j][k] * d * d;
				for (int r = 0; r < BF_G; r++) {
					double complex dr = 0;
					for (int i = 0; i < nm; i++)
						dr += b->dphi_in[j][i][k][r] * q[i];
					part += b->win[j][k][r] * dr * dr;
				}
				rel[j][k][0] = b->x[j][k] + (b->fs ? -0.5 * (before + part) : 0);
				rel[j][k][1] = w;
			}
			before += whole;
		}
		tipu[j] = b->fs ? -0.5 * before : 0;
	}
	double complex c1 = ccos(pos[0]), s1 = csin(pos[0]);
	double complex al = pos[0] + pos[1] + tips[0], c2 = ccos(al), s2 = csin(al);
	double complex hx = m->link[0].l_m + tipu[0], hy = tipw[0];

	for (int k = 0; k < BF_NODES; k++) {
		a->p[0][k][0] = c1 * rel[0][k][0] - s1 * rel[0][k][1];
		a->p[0][k][1] = s1 * rel[0][k][0] + c1 * rel[0][k][1];
	}
	a->hub[0] = c1 * hx - s1 * hy;
	a->hub[1] = s1 * hx + c1 * hy;
	for (int k = 0; k < BF_NODES; k++) {
		a->p[1][k][0] = a->hub[0] + c2 * rel[1][k][0] - s2 * rel[1][k][1];
		a->p[1][k][1] = a->hub[1] + s2 * rel[1][k][0] + c2 * rel[1][k][1];
	}
	hx = m->link[1].l_m + tipu[1];
	hy = tipw[1];
	a->tip[0] = a->hub[0] + c2 * hx - s2 * hy;
	a->tip[1] = a->hub[1] + s2 * hx + c2 * hy;
	a->ang[0] = pos[0];
	a->ang[1] = al;
	a->ang[2] = al + tips[1];
}

#define BF_H 1e-30 /* complex step */

/* The derivative of every position along @dir at @pos: a complex step. */
static void bf_rates(const struct bf *b, const double *pos, const double *dir, struct bf_arm *d)
{
	double complex z[MODEL_N_MAX];

	for (int i = 0; i < b->m->n; i++)
		z[i] = pos[i] + I * BF_H * dir[i];
	bf_place(b, z, d);
}

/* sum of m u.v over the arm, u and v two bf_rates() results */
static double bf_dot(const struct bf *b, const struct bf_arm *u, const struct bf_arm *v)
{
	const struct model *m = b->m;
	double s = 0;
#define IM(z) (cimag(z) / BF_H)
	for (int j = 0; j < 2; j++) {
		double t = 0;
		for (int k = 0; k < BF_NODES; k++)
			t += b->w[j][k] * (IM(u->p[j][k][0]) * IM(v->p[j][k][0]) +
					   IM(u->p[j][k][1]) * IM(v->p[j][k][1]));
		s += m->link[j].rho_kg_m * t;
	}
	s += m->hub2_mass_kg * (IM(u->hub[0]) * IM(v->hub[0]) + IM(u->hub[1]) * IM(v->hub[1]));
	s += m->payload_mass_kg * (IM(u->tip[0]) * IM(v->tip[0]) + IM(u->tip[1]) * IM(v->tip[1]));
	s += m->hub_inertia_kgm2[0] * IM(u->ang[0]) * IM(v->ang[0]) +
	     m->hub_inertia_kgm2[1] * IM(u->ang[1]) * IM(v->ang[1]) +
	     m->payload_inertia_kgm2 * IM(u->ang[2]) * IM(v->ang[2]);
#undef IM
	return s;
}

static struct bf_arm bf_col[MODEL_N_MAX], bf_v;

/* M[i][j] = sum m (dr/dx_i).(dr/dx_j) */
static void bf_mass(const struct bf *b, const double *pos, double *mm)
{
	int n = b->m->n;

	for (int i = 0; i < n; i++) {
		double e[MODEL_N_MAX] = {0};
		e[i] = 1;
		bf_rates(b, pos, e, &bf_col[i]);
	}
	for (int i = 0; i < n; i++)
		for (int j = 0; j <= i; j++)
			mm[i * n + j] = mm[j * n + i] = bf_dot(b, &bf_col[i], &bf_col[j]);
}

static double bf_kinetic(const struct bf *b, const double *pos, const double *vel)
{
	bf_rates(b, pos, vel, &bf_v);
	return 0.5 * bf_dot(b, &bf_v, &bf_v);
}

/*
 * The velocity-product forces from Lagrange's equations with the
 * accelerations zero: c = (dM/dt) vel - dT/dpos, both by central
 * differences of the brute-force M and T.
 */
static void bf_bias(const struct bf *b, const double *pos, const double *vel, double *c)
{
	int n = b->m->n;
	double mp[MODEL_N_MAX * MODEL_N_MAX], mmn[MODEL_N_MAX * MODEL_N_MAX],
	    xp[MODEL_N_MAX] = {0}, xm[MODEL_N_MAX] = {0}, h = 1e-5;

	for (int i = 0; i < n; i++) {
		xp[i] = pos[i] + h * vel[i];
		xm[i] = pos[i] - h * vel[i];
	}
	bf_mass(b, xp, mp);
	bf_mass(b, xm, mmn);
	for (int i = 0; i < n; i++) {
		double md = 0, hi = i < 2 ? 1e-5 : 1e-7;
		for (int j = 0; j < n; j++)
			md += (mp[i * n + j] - mmn[i * n + j]) / (2 * h) * vel[j];
		memcpy(xp, pos, sizeof(double) * (size_t)n);
		memcpy(xm, pos, sizeof(double) * (size_t)n);
		xp[i] += hi;
		xm[i] -= hi;
		c[i] = md - (bf_kinetic(b, xp, vel) - bf_kinetic(b, xm, vel)) / (2 * hi);
	}
}

/* A random state: hub angles anywhere, the links bent up to a tenth of their length. */
static void random_state(const struct model *m, unsigned long *seed, double *pos, double *vel)
{
	for (int i = 0; i < m->n; i++) {
		pos[i] = i < 2 ? urand(seed, -3, 3) : urand(seed, -0.025, 0.025);
		vel[i] = i < 2 ? urand(seed, -5, 5) : urand(seed, -0.5, 0.5);
	}
}

TEST(model_mass_matrix_matches_brute_force_kinetic_energy)
{
	static struct model m;
	static struct bf b;
	unsigned long seed = 19;

	for (int fs = 0; fs < 2; fs++)
		for (int modes = 1; modes <= 4; modes++) {
			CHECK(init_paper_fs(&m, modes, 0.1, fs) == 0);
			bf_init(&b, &m, fs);
			for (int trial = 0; trial < 10; trial++) {
				double pos[MODEL_N_MAX], vel[MODEL_N_MAX],
				    mm[MODEL_N_MAX * MODEL_N_MAX], mb[MODEL_N_MAX * MODEL_N_MAX],
				    ke = 0, big = 0;
				int n = m.n;

				random_state(&m, &seed, pos, vel);
				model_mass(&m, pos, mm);
				bf_mass(&b, pos, mb);
				for (int i = 0; i < n * n; i++)
					big = fmax(big, fabs(mb[i]));
				for (int i = 0; i < n * n; i++)
					CHECK_MSG(
					    fabs(mm[i] - mb[i]) <= 1e-12 * big,
					    "foreshortening %d, %d modes: M[%d][%d] = %.15g, brute "
					    "force %.15g",
					    fs, modes, i / n, i % n, mm[i], mb[i]);
				for (int i = 0; i < n; i++)
					for (int j = 0; j < n; j++)
						ke += 0.5 * vel[i] * mm[i * n + j] * vel[j];
				double bk = bf_kinetic(&b, pos, vel);
				CHECK_NEAR(ke, bk, 1e-12 * bk);
			}
		}
}

TEST(model_velocity_terms_match_brute_force_lagrangian)
{
	static struct model m, m0;
	static struct bf b, b0;
	unsigned long seed = 23;
	double worst = 0, worst_d = 0;

	for (int modes = 1; modes <= 4; modes++) {
		CHECK(init_paper_fs(&m, modes, 0.1, true) == 0);
		CHECK(init_paper_fs(&m0, modes, 0.1, false) == 0);
		bf_init(&b, &m, true);
		bf_init(&b0, &m0, false);
		for (int trial = 0; trial < 6; trial++) {
			double pos[MODEL_N_MAX], vel[MODEL_N_MAX], c[MODEL_N_MAX], cb[MODEL_N_MAX],
			    c0[MODEL_N_MAX], cb0[MODEL_N_MAX], big = 0, bigd = 0;
			int n = m.n;

			random_state(&m, &seed, pos, vel);
			model_bias(&m, pos, vel, c);
			model_bias(&m0, pos, vel, c0);
			bf_bias(&b, pos, vel, cb);
			bf_bias(&b0, pos, vel, cb0);
			for (int i = 0; i < n; i++) {
				big = fmax(big, fabs(cb[i]));
				bigd = fmax(bigd, fabs(cb[i] - cb0[i]));
			}
			for (int i = 0; i < n; i++) {
				/* both models, and what foreshortening adds */
				worst = fmax(worst, fabs(c[i] - cb[i]) / big);
				worst = fmax(worst, fabs(c0[i] - cb0[i]) / big);
				worst_d =
				    fmax(worst_d, fabs((c[i] - c0[i]) - (cb[i] - cb0[i])) / bigd);
				CHECK_MSG(fabs(c[i] - cb[i]) <= 1e-8 * big,
					  "%d modes: c[%d] = %.12g, brute force %.12g", modes, i,
					  c[i], cb[i]);
				CHECK_MSG(fabs(c0[i] - cb0[i]) <= 1e-8 * big,
					  "first order, %d modes: c[%d] = %.12g, brute force %.12g",
					  modes, i, c0[i], cb0[i]);
				CHECK_MSG(
				    fabs((c[i] - c0[i]) - (cb[i] - cb0[i])) <= 1e-6 * bigd,
				    "%d modes: foreshortening's c[%d] = %.12g, brute force %.12g",
				    modes, i, c[i] - c0[i], cb[i] - cb0[i]);
			}
		}
	}
	printf("    worst |c - brute force| / max|c| = %.2g, of foreshortening's part %.2g\n",
	       worst, worst_d);
}

/*
 * A link spun about its hub at a constant rate: its modes' stiffness gains
 * the rate squared times the tension of the mass outboard, int (rho/2)
 * (l^2 - x^2) phi'^2 (geometric stiffening), and loses the rate squared
 * times its modal mass (the rotating frame's centrifugal softening, which
 * the first-order model keeps alone).  For a uniform cantilever the first's
 * share is Southwell's coefficient, 1.1933 for the first mode and 6.4782
 * for the second, so in the arm's plane the frequencies go as
 * w^2 = w0^2 + (alpha - 1) W^2.  The arm is made a bare link 1: link 2
 * weighs 1e-9 kg (its EI scaled with it), no hub-2 mass or payload.
 */
TEST(model_rotating_cantilever_stiffens_with_southwell_coefficient)
{
	static const double alpha[2] = {1.193336, 6.478225};
	struct cfg_rig rig;
	struct cfg_model mc;
	static struct model m;
	char err[256];

	for (int fs = 0; fs < 2; fs++) {
		fixture_paper_rig(&rig, &mc, 0.0);
		rig.links[1].mass_kg = 1e-9;
		rig.links[1].flexural_rigidity_Nm2 *= 1e-9 / 0.05;
		rig.links[1].hub_inertia_kgm2 = 0;
		rig.hub2_mass_kg = 0;
		mc.modes_per_link = 4;
		mc.substeps = 1000;
		mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
		CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		int n = m.n, nm = m.n_modes;
		double w0 = 2 * M_PI * m.link[0].clamped_hz[0], rate[2] = {0.05 * w0, 0.1 * w0};
		double keff[2][MODEL_MODES_MAX][MODEL_MODES_MAX], mm[MODEL_N_MAX * MODEL_N_MAX],
		    zero[MODEL_N_MAX] = {0};

		model_mass(&m, zero, mm);
		for (int r = 0; r < 2; r++) {
			double vel[MODEL_N_MAX] = {0};
			vel[0] = rate[r];
			/* K + d(c_q)/dq at q = 0: the stiffness the spinning link feels */
			for (int k = 0; k < nm; k++) {
				double pp[MODEL_N_MAX] = {0}, pm[MODEL_N_MAX] = {0},
				       cp[MODEL_N_MAX], cm[MODEL_N_MAX], d = 1e-6;
				pp[2 + k] = d;
				pm[2 + k] = -d;
				model_bias(&m, pp, vel, cp);
				model_bias(&m, pm, vel, cm);
				for (int j = 0; j < nm; j++)
					keff[r][j][k] = m.kmat[2 + j][2 + k] +
							(cp[2 + j] - cm[2 + j]) / (2 * d);
			}
		}
		for (int mode = 0; mode < 2; mode++) {
			double mq = mm[(2 + mode) * n + 2 + mode], k0 = m.kmat[2 + mode][2 + mode];
			double d1 = keff[0][mode][mode] - k0, d2 = keff[1][mode][mode] - k0;
			double south = d1 / (rate[0] * rate[0] * mq) + 1;

			/* quadratic in the rate, rising with it or falling */
			CHECK_NEAR(d2 / d1, 4.0, 1e-5);
			CHECK(fs ? d1 > 0 : d1 < 0);
			CHECK_MSG(fabs(south - (fs ? alpha[mode] : 0)) < 2e-4,
				  "foreshortening %d, mode %d: coefficient %.6f", fs, mode + 1,
				  south);
		}
		/* the spinning link's lowest frequency, all four modes coupled */
		for (int r = 0; r < 2; r++) {
			double kb[16], mb[16], evb[4];
			gsl_matrix_view kv = gsl_matrix_view_array(kb, 4, 4),
					mv = gsl_matrix_view_array(mb, 4, 4);
			gsl_vector_view ev = gsl_vector_view_array(evb, 4);
			gsl_eigen_gensymm_workspace *w = gsl_eigen_gensymm_alloc(4);

			for (int i = 0; i < 4; i++)
				for (int j = 0; j < 4; j++) {
					kb[i * 4 + j] = 0.5 * (keff[r][i][j] + keff[r][j][i]);
					mb[i * 4 + j] = mm[(2 + i) * n + 2 + j];
				}
			CHECK(gsl_eigen_gensymm(&kv.matrix, &mv.matrix, &ev.vector, w) == 0);
			gsl_eigen_gensymm_free(w);
			double lo = fmin(fmin(evb[0], evb[1]), fmin(evb[2], evb[3]));
			double coef = (lo - w0 * w0) / (rate[r] * rate[r]);
			CHECK_MSG(fabs(coef - (fs ? alpha[0] - 1 : -1)) < 5e-4,
				  "foreshortening %d, rate %.3g: w^2 = w0^2 %+.4f W^2", fs, rate[r],
				  coef);
		}
	}
}

/* The paper's bang-bang at @amp_V on joint 1 (a fifth of it on joint 2) for 2 s. */
static void bang_bang(struct model *m, double amp_V, double *th, double *gd, double *peak)
{
	struct model_out o;

	model_reset(m, 0);
	peak[0] = peak[1] = peak[2] = 0;
	for (int i = 0; i < 200; i++) {
		double t = i * 0.01, s = t < 0.42 ? 1 : t < 0.84 ? -1 : 0;
		double v[2] = {-amp_V * s, -0.2 * amp_V * s};

		CHECK(model_step(m, v) == 0);
		model_outputs(m, m->x, &o);
		for (int j = 0; j < 2; j++) {
			th[2 * i + j] = o.theta_rad[j];
			gd[2 * i + j] = o.gauge_defl_m[j];
			peak[j] = fmax(peak[j], fabs(o.gauge_defl_m[j]));
		}
		peak[2] = fmax(peak[2], fabs(o.omega_rad_s[0]));
	}
}

/*
 * The automatic step (model.substeps 0: omega_max h <= 1, 3 steps at
 * 10 ms) with foreshortening, against 400 steps: on the paper's
 * experiment (0.15 V, hub 1 at 4 rad/s) the hub angles within a tenth of
 * an encoder count (3.1 mrad) and the gauges within 1 % of their peak,
 * which 2 steps would not be; at the supervisor's rate limit (0.7 V, hub
 * 1 past 20 rad/s, tips bent 8 % of the links) within one count and 2 %.
 */
TEST(model_step_converged_with_foreshortening)
{
	static struct model m;
	static double th[2][400], gd[2][400];
	static const double amp[2] = {0.15, 0.7}, hub_tol[2] = {3.1e-4, 3.1e-3},
			    gauge_tol[2] = {0.01, 0.02};
	struct cfg_rig rig;
	struct cfg_model mc;
	char err[256];

	for (int k = 0; k < 2; k++) {
		double peak[3], pk[3], eh[3] = {0}, eg[3] = {0};

		fixture_paper_rig(&rig, &mc, 0.0);
		rig.drive[0].gain_Nm_per_V = 1.296; /* config/paper.yaml */
		rig.drive[1].gain_Nm_per_V = 0.652;
		mc.foreshortening = CFG_TRUE;
		mc.substeps = 400;
		CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		bang_bang(&m, amp[k], th[0], gd[0], peak);
		CHECK(peak[2] > (k ? 20 : 4));
		for (int sub = 0; sub <= 2; sub += 2) { /* 0 = automatic, then 2 */
			mc.substeps = sub;
			CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
			CHECK(sub || m.substeps == 3);
			bang_bang(&m, amp[k], th[1], gd[1], pk);
			for (int i = 0; i < 400; i++) {
				eh[sub] = fmax(eh[sub], fabs(th[1][i] - th[0][i]));
				eg[sub] = fmax(eg[sub], fabs(gd[1][i] - gd[0][i]) / peak[i % 2]);
			}
		}
		CHECK_MSG(eh[0] < hub_tol[k] && eg[0] < gauge_tol[k],
			  "%.2f V: hub %.2g rad, gauge %.2g of its peak", amp[k], eh[0], eg[0]);
		if (!k)
			CHECK_MSG(eh[2] > hub_tol[k] && eg[2] > gauge_tol[k],
				  "2 steps: hub %.2g rad, gauge %.2g of its peak", eh[2], eg[2]);
	}
}

TEST(model_refuses_unstable_step_and_chooses_one)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	struct model m;
	char err[256] = "";
	double hz[2 * MODEL_MODES_MAX];

	fixture_paper_rig(&rig, &mc, 0.0);
	mc.modes_per_link = 4; /* fastest coupled mode ~305 Hz */
	mc.substeps = 5;       /* 2 ms: omega h ~ 3.8 */
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "unstable") && strstr(err, "use at least 8"), "err: %s", err);
	mc.substeps = 0; /* auto: omega_max h <= 1 */
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	CHECK(model_coupled_hz(&m, 0.0, hz) == 8);
	CHECK(m.substeps == (int)ceil(2 * M_PI * hz[7] * 0.01));
	CHECK(2 * M_PI * hz[7] * m.h_s <= 1.0);
	CHECK(2 * M_PI * hz[7] * 0.01 / (m.substeps - 1) > 1.0);
}

/*
 * model_mass writes the n x n matrix it is asked for and not a double
 * more (its foreshortened assembly goes two columns at a time), for every
 * count of modes, odd ones too, at a bent and turning pose.
 */
TEST(model_mass_writes_n_by_n_only)
{
	static struct model m;
	/* -0: adding anything to it, even +0, leaves another bit pattern */
	const double canary = -0.0;

	for (int modes = 1; modes <= MODEL_MODES_MAX; modes++) {
		double buf[MODEL_N_MAX * MODEL_N_MAX + 4], pos[MODEL_N_MAX] = {0.3, -0.7};
		int n, spoiled = 0;

		CHECK(init_paper_fs(&m, modes, 0.05, true) == 0);
		n = m.n;
		for (int i = 2; i < n; i++)
			pos[i] = 0.01 * (i % 3 + 1);
		for (size_t k = 0; k < sizeof(buf) / sizeof(buf[0]); k++)
			buf[k] = canary;
		model_mass(&m, pos, buf);
		for (size_t k = (size_t)(n * n); k < sizeof(buf) / sizeof(buf[0]); k++)
			spoiled += memcmp(&buf[k], &canary, sizeof(canary)) != 0;
		CHECK_MSG(spoiled == 0, "%d modes: %d doubles written past the %d x %d matrix",
			  modes, spoiled, n, n);
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++)
				CHECK(buf[i * n + j] == buf[j * n + i] && isfinite(buf[i * n + j]));
	}
}

/*
 * model_set_substeps on an initialised model gives the very model that
 * model_init gives with those substeps (every byte: constants, step,
 * state), and refuses an unstable count as model_init does.  The sim
 * plant sets its step this way instead of initialising twice.
 */
TEST(model_set_substeps_is_model_init_with_them)
{
	static struct model a, b;
	struct cfg_rig rig;
	struct cfg_model mc;
	char err[256] = "";
	double v[2] = {0.3, -0.1};

	for (int fs = 0; fs < 2; fs++) {
		fixture_paper_rig(&rig, &mc, 0.05);
		mc.modes_per_link = 4;
		mc.foreshortening = fs ? CFG_TRUE : CFG_FALSE;
		mc.substeps = 0;
		CHECK(model_init(&a, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		CHECK(a.substeps != 13);
		model_step(&a, v); /* the state goes back to rest too */
		CHECK(model_set_substeps(&a, 13, err, sizeof(err)) == 0);
		mc.substeps = 13;
		CHECK(model_init(&b, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		CHECK(a.substeps == 13 && a.h_s == 0.01 / 13);
		CHECK_MSG(memcmp(&a, &b, sizeof(a)) == 0, "foreshortening %d: the models differ",
			  fs);
		for (int k = 0; k < 50; k++) {
			model_step(&a, v);
			model_step(&b, v);
		}
		CHECK(memcmp(a.x, b.x, sizeof(a.x)) == 0);
		/* 5 steps of 2 ms are unstable for its ~305 Hz mode: refused, as by model_init */
		CHECK(model_set_substeps(&a, 5, err, sizeof(err)) == -EINVAL);
		CHECK_MSG(strstr(err, "unstable") && strstr(err, "use at least 8"), "err: %s", err);
	}
}

TEST(model_modal_damping_gives_each_coupled_mode_its_ratio)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	struct model m;
	char err[256];
	double a[MODEL_X_MAX * MODEL_X_MAX], b[MODEL_X_MAX * 2];

	fixture_paper_rig(&rig, &mc, 0.1);
	mc.damping_ratio = 0.03;
	mc.substeps = 0;
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	CHECK(model_linearise(&m, 0.0, a, b) == 0);
	int nx = 2 * m.n, found = 0;
	gsl_matrix_view av = gsl_matrix_view_array(a, (size_t)nx, (size_t)nx);
	gsl_vector_complex *ev = gsl_vector_complex_alloc((size_t)nx);
	gsl_eigen_nonsymm_workspace *w = gsl_eigen_nonsymm_alloc((size_t)nx);
	CHECK(gsl_eigen_nonsymm(&av.matrix, ev, w) == 0);
	for (int i = 0; i < nx; i++) {
		gsl_complex z = gsl_vector_complex_get(ev, (size_t)i);
		double re = GSL_REAL(z), im = GSL_IMAG(z), mag = sqrt(re * re + im * im);
		if (im > 0 && mag > 2 * M_PI) { /* the flexible modes, not the hubs' */
			CHECK_NEAR(-re / mag, 0.03, 1e-6);
			found++;
		}
	}
	CHECK(found == 2 * m.n_modes);
	gsl_eigen_nonsymm_free(w);
	gsl_vector_complex_free(ev);
}

TEST(model_damped_modes_match_undamped_and_modal_ratio)
{
	struct cfg_rig rig;
	struct cfg_model mc;
	struct model m;
	struct model_mode md[2 * MODEL_MODES_MAX];
	char err[256];
	double hz[2 * MODEL_MODES_MAX];

	for (int n = 1; n <= 3; n++) {
		fixture_paper_rig(&rig, &mc, 0.05);
		mc.modes_per_link = n;
		mc.damping_ratio = 0.02;
		mc.substeps = 0;
		CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
		CHECK(model_coupled_hz(&m, 0.3, hz) == 2 * n);
		/* the same pose as the damping was built at, so each mode is exactly modal */
		CHECK(model_damped_modes(&m, 0.0, md) == 2 * n);
		CHECK(model_coupled_hz(&m, 0.0, hz) == 2 * n);
		for (int k = 0; k < 2 * n; k++) {
			CHECK_NEAR(md[k].natural_hz, hz[k], 1e-9 * hz[k]);
			CHECK_NEAR(md[k].damping_ratio, 0.02, 1e-9);
			CHECK_NEAR(md[k].damped_hz, hz[k] * sqrt(1 - 0.02 * 0.02), 1e-9 * hz[k]);
			if (k)
				CHECK(md[k].natural_hz >= md[k - 1].natural_hz);
		}
	}
	/* hub friction couples into the flexible modes: they move by a few per
	 * cent (towards the pinned-hub frequencies) and gain damping */
	rig.drive[0].viscous_Nms_per_rad = 0.01;
	rig.drive[1].viscous_Nms_per_rad = 0.01;
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	CHECK(model_damped_modes(&m, 0.0, md) == 2 * mc.modes_per_link);
	CHECK_NEAR(md[0].natural_hz, hz[0], 0.03 * hz[0]);
	CHECK(md[0].damping_ratio > 0.02);
	/* paper damping, eq. (30): heavily damped, but still pairs */
	fixture_paper_rig(&rig, &mc, 0.0);
	mc.damping = CFG_DAMPING_PAPER;
	mc.substeps = 0;
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	int n = model_damped_modes(&m, 0.0, md);
	CHECK(n >= 1 && n <= 4);
	for (int k = 0; k < n; k++)
		CHECK(md[k].damping_ratio > 0.1 && md[k].damping_ratio < 1);
}
