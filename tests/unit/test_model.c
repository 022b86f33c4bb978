/*
 * test_model.c - the AMM model against textbook values, closed forms and
 * its own invariants: roots of the frequency equation, tip conditions,
 * mass-matrix properties, the rigid limit, energy, the linearisation and
 * the convergence of the coupled frequencies.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_eigen.h>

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
	struct model m;
	unsigned long seed = 11;

	for (int modes = 1; modes <= 4; modes++) {
		CHECK(init_paper(&m, modes, 0.1, 0.01, 0) == 0);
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
	struct model m;
	char err[256];
	double zero[2] = {0, 0};

	fixture_paper_rig(&rig, &mc, 0.1);
	rig.payload_inertia_kgm2 = 0.5e-3;
	mc.damping_ratio = 0;
	mc.substeps = 40; /* 0.25 ms */
	CHECK(model_init(&m, &rig, &mc, 0.01, err, sizeof(err)) == 0);
	model_reset(&m, 0.4);
	m.x[m.n + 0] = 1.5; /* rad/s */
	m.x[m.n + 1] = -2.0;
	m.x[2] = 0.004;
	m.x[2 + m.n_modes] = -0.003;
	m.x[3] = 0.0005;
	double e0 = model_energy(&m, m.x), emax = 0;
	for (int step = 0; step < 500; step++) { /* 5 s */
		CHECK(model_step(&m, zero) == 0);
		emax = fmax(emax, fabs(model_energy(&m, m.x) - e0) / e0);
	}
	CHECK_MSG(emax < 1e-6, "relative energy drift %.3g", emax);
	/* and the motion is not trivial: the hubs turned, the links bent */
	CHECK(fabs(m.x[0]) > 0.5);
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
	struct model m;
	char err[256];
	double a[MODEL_X_MAX * MODEL_X_MAX], b[MODEL_X_MAX * 2];

	fixture_paper_rig(&rig, &mc, 0.05);
	rig.drive[0].viscous_Nms_per_rad = 0.01;
	rig.drive[1].back_emf_Vs_per_rad = 0.02;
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
 * Kinetic energy by brute force: place every point of the arm in the
 * inertial frame from the kinematics of eqs. (1)-(5) (the elastic
 * rotation of eq. 2 taken as a rotation by the tip slope), difference the
 * positions along the velocity, and integrate 1/2 rho |v|^2 along both
 * links by Simpson's rule.  Independent of how model_mass is assembled.
 */
struct pt {
	double x, y;
};

static void arm_points(const struct model *m, const double *pos, int npts, struct pt *p1,
		       struct pt *p2, struct pt *hub2, struct pt *tip, double *ang)
{
	const struct model_link *l1 = &m->link[0], *l2 = &m->link[1];
	int nm = m->n_modes;
	double th1 = pos[0], e1 = 0, s1 = 0, e2 = 0, s2 = 0;

	for (int k = 0; k < nm; k++) {
		e1 += l1->phi_tip[k] * pos[2 + k];
		s1 += l1->dphi_tip[k] * pos[2 + k];
		e2 += l2->phi_tip[k] * pos[2 + nm + k];
		s2 += l2->dphi_tip[k] * pos[2 + nm + k];
	}
	for (int i = 0; i < npts; i++) {
		double x = l1->l_m * i / (npts - 1), w = 0;
		for (int k = 0; k < nm; k++)
			w += model_shape(l1, k, x, 0) * pos[2 + k];
		p1[i].x = cos(th1) * x - sin(th1) * w;
		p1[i].y = sin(th1) * x + cos(th1) * w;
	}
	hub2->x = cos(th1) * l1->l_m - sin(th1) * e1;
	hub2->y = sin(th1) * l1->l_m + cos(th1) * e1;
	double al = th1 + pos[1] + s1;
	for (int i = 0; i < npts; i++) {
		double x = l2->l_m * i / (npts - 1), w = 0;
		for (int k = 0; k < nm; k++)
			w += model_shape(l2, k, x, 0) * pos[2 + nm + k];
		p2[i].x = hub2->x + cos(al) * x - sin(al) * w;
		p2[i].y = hub2->y + sin(al) * x + cos(al) * w;
	}
	tip->x = hub2->x + cos(al) * l2->l_m - sin(al) * e2;
	tip->y = hub2->y + sin(al) * l2->l_m + cos(al) * e2;
	ang[0] = th1;
	ang[1] = al;      /* hub-2 rotor: link 2's absolute angle */
	ang[2] = al + s2; /* payload */
}

#define KE_PTS 801

static double brute_kinetic(const struct model *m, const double *pos, const double *vel)
{
	static struct pt a1[KE_PTS], a2[KE_PTS], b1[KE_PTS], b2[KE_PTS];
	struct pt ha, hb, ta, tb;
	double pa[MODEL_N_MAX], pb[MODEL_N_MAX], anga[3], angb[3], eps = 1e-6, ke = 0;

	for (int i = 0; i < m->n; i++) {
		pa[i] = pos[i] + eps * vel[i];
		pb[i] = pos[i] - eps * vel[i];
	}
	arm_points(m, pa, KE_PTS, a1, a2, &ha, &ta, anga);
	arm_points(m, pb, KE_PTS, b1, b2, &hb, &tb, angb);
#define V2(a, b) (pow(((a).x - (b).x) / (2 * eps), 2) + pow(((a).y - (b).y) / (2 * eps), 2))
	for (int j = 0; j < 2; j++) {
		const struct pt *pa_ = j ? a2 : a1, *pb_ = j ? b2 : b1;
		double h = m->link[j].l_m / (KE_PTS - 1), s = 0;
		for (int i = 0; i < KE_PTS; i++) {
			double w = (i == 0 || i == KE_PTS - 1) ? 1 : (i % 2 ? 4 : 2);
			s += w * V2(pa_[i], pb_[i]);
		}
		ke += 0.5 * m->link[j].rho_kg_m * s * h / 3;
	}
	ke += 0.5 * m->hub2_mass_kg * V2(ha, hb) + 0.5 * m->payload_mass_kg * V2(ta, tb);
	double w0 = (anga[0] - angb[0]) / (2 * eps), w1 = (anga[1] - angb[1]) / (2 * eps),
	       w2 = (anga[2] - angb[2]) / (2 * eps);
	ke += 0.5 * m->hub_inertia_kgm2[0] * w0 * w0 + 0.5 * m->hub_inertia_kgm2[1] * w1 * w1 +
	      0.5 * m->payload_inertia_kgm2 * w2 * w2;
#undef V2
	return ke;
}

TEST(model_mass_matrix_matches_brute_force_kinetic_energy)
{
	struct model m;
	unsigned long seed = 19;

	for (int modes = 1; modes <= 3; modes++) {
		CHECK(init_paper(&m, modes, 0.1, 0.01, 0) == 0);
		for (int trial = 0; trial < 20; trial++) {
			double pos[MODEL_N_MAX], vel[MODEL_N_MAX], mm[MODEL_N_MAX * MODEL_N_MAX];
			double ke = 0;
			int n = m.n;

			for (int i = 0; i < n; i++) {
				pos[i] = i < 2 ? urand(&seed, -3, 3) : urand(&seed, -0.02, 0.02);
				vel[i] = i < 2 ? urand(&seed, -4, 4) : urand(&seed, -0.5, 0.5);
			}
			model_mass(&m, pos, mm);
			for (int i = 0; i < n; i++)
				for (int j = 0; j < n; j++)
					ke += 0.5 * vel[i] * mm[i * n + j] * vel[j];
			double bf = brute_kinetic(&m, pos, vel);
			CHECK_NEAR(ke, bf, 1e-7 * bf);
		}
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
