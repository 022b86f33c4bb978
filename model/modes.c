/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * modes.c - assumed mode shapes of one link: a beam clamped at its hub
 * with a tip mass and tip rotary inertia (paper eqs. 20-25, corrected as
 * docs/model.md says), and the integrals of the shapes that the
 * Lagrangian needs, axial foreshortening's too.  Everything here runs
 * once, at init.
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_integration.h>
#include <gsl/gsl_roots.h>

#include "model/model.h"

/*
 * The clamped shape basis, u = beta*x (eq. 20 with its bracket fixed):
 *   phi = A(u) + gamma B(u), A = cos u - cosh u, B = sin u - sinh u.
 * Every derivative combines the same four functions of u, so they are
 * taken once (struct trig), and ab() combines them into A and B
 * differentiated @order times with respect to u.
 */
struct trig {
	double c, s, ch, sh; /* cos u, sin u, cosh u, sinh u */
};

static void trig_of(double u, struct trig *t)
{
	t->c = cos(u);
	t->s = sin(u);
	t->ch = cosh(u);
	t->sh = sinh(u);
}

static void ab(const struct trig *t, int order, double *a, double *b)
{
	double c = t->c, s = t->s, ch = t->ch, sh = t->sh;

	switch (order & 3) {
	case 0:
		*a = c - ch;
		*b = s - sh;
		break;
	case 1:
		*a = -s - sh;
		*b = c - ch;
		break;
	case 2:
		*a = -c - ch;
		*b = -s - sh;
		break;
	default:
		*a = s - sh;
		*b = -c - ch;
		break;
	}
}

/*
 * Tip conditions at x = l for harmonic motion, omega^2 = beta^4 EI / rho:
 *   moment: EI phi''(l) = omega^2 J_L phi'(l)   ->  phi'' - j s^3 phi' = 0
 *   shear:  EI phi'''(l) = -omega^2 M_L phi(l)  ->  phi''' + mu s phi = 0
 * (in u-derivatives, mu = M_L/(rho l), j = J_L/(rho l^3), s = beta l, @t
 * the functions of s).  Each row is (coefficient of A, coefficient of gamma B).
 */
static void tip_rows(const struct trig *t, double s, double mu, double j, double r1[2],
		     double r2[2])
{
	double a0, b0, a1, b1, a2, b2, a3, b3;

	ab(t, 0, &a0, &b0);
	ab(t, 1, &a1, &b1);
	ab(t, 2, &a2, &b2);
	ab(t, 3, &a3, &b3);
	r1[0] = a2 - j * s * s * s * a1;
	r1[1] = b2 - j * s * s * s * b1;
	r2[0] = a3 + mu * s * a0;
	r2[1] = b3 + mu * s * b0;
}

/* The determinant of the tip conditions, halved, @t the functions of s. */
static double freq_eq(const struct trig *t, double s, double mu, double j)
{
	double r1[2], r2[2];

	tip_rows(t, s, mu, j, r1, r2);
	return 0.5 * (r1[0] * r2[1] - r1[1] * r2[0]);
}

/*
 * The frequency equation: the determinant of the tip conditions, halved.
 * It equals the corrected eq. (22),
 *   1 + cos s cosh s - mu s (sin s cosh s - cos s sinh s)
 *     - j s^3 (sin s cosh s + cos s sinh s) + mu j s^4 (1 - cos s cosh s),
 * which a unit test checks term by term.
 */
double model_freq_eq(double s, double mu, double j)
{
	struct trig t;

	trig_of(s, &t);
	return freq_eq(&t, s, mu, j);
}

struct feq_args {
	double mu, j;
};

static double feq_gsl(double s, void *p)
{
	const struct feq_args *a = p;
	struct trig t;

	/* divided by cosh s so the scan does not overflow for high modes */
	trig_of(s, &t);
	return freq_eq(&t, s, a->mu, a->j) / t.ch;
}

/* Brent on [lo, hi], which brackets a sign change. */
static int brent(double lo, double hi, struct feq_args *args, double *root)
{
	gsl_function f = {.function = feq_gsl, .params = args};
	gsl_root_fsolver *sv = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
	int status, iter = 0;

	if (!sv)
		return -ENOMEM;
	gsl_root_fsolver_set(sv, &f, lo, hi);
	do {
		iter++;
		status = gsl_root_fsolver_iterate(sv);
		if (status)
			break;
		lo = gsl_root_fsolver_x_lower(sv);
		hi = gsl_root_fsolver_x_upper(sv);
		status = gsl_root_test_interval(lo, hi, 0, 1e-14);
	} while (status == GSL_CONTINUE && iter < 200);
	*root = gsl_root_fsolver_root(sv);
	gsl_root_fsolver_free(sv);
	return status == GSL_SUCCESS ? 0 : -EDOM;
}

/* Mode @k's shape differentiated @order times, @t the functions of beta_k x. */
static double shape(const struct model_link *lk, int k, const struct trig *t, int order)
{
	double beta = lk->beta_per_m[k], a, b, f = 1.0;

	ab(t, order, &a, &b);
	for (int i = 0; i < order; i++)
		f *= beta;
	return lk->scale[k] * f * (a + lk->gamma[k] * b);
}

double model_shape(const struct model_link *lk, int k, double x_m, int order)
{
	struct trig t;

	trig_of(lk->beta_per_m[k] * x_m, &t);
	return shape(lk, k, &t, order);
}

#define GL_POINTS 96

int model_link_modes(struct model_link *lk, int n, double l_m, double mass_kg, double ei_Nm2,
		     double tip_mass_kg, double tip_inertia_kgm2, double gauge_x_m,
		     double thickness_m)
{
	struct feq_args args;
	/* the functions of beta_k x at the tip and at each quadrature node */
	struct trig tip[MODEL_MODES_MAX], node[MODEL_MODES_MAX][GL_POINTS];
	gsl_integration_glfixed_table *gl;
	gsl_error_handler_t *old;
	int found = 0, ret = 0;

	if (n < 1 || n > MODEL_MODES_MAX || !(l_m > 0) || !(mass_kg > 0) || !(ei_Nm2 > 0) ||
	    tip_mass_kg < 0 || tip_inertia_kgm2 < 0)
		return -EINVAL;
	memset(lk, 0, sizeof(*lk));
	lk->n = n;
	lk->l_m = l_m;
	lk->rho_kg_m = mass_kg / l_m;
	lk->ei_Nm2 = ei_Nm2;
	lk->tip_mass_kg = tip_mass_kg;
	lk->tip_inertia_kgm2 = tip_inertia_kgm2;
	lk->gauge_x_m = gauge_x_m;
	lk->half_thickness_m = 0.5 * thickness_m;
	args.mu = tip_mass_kg / (lk->rho_kg_m * l_m);
	args.j = tip_inertia_kgm2 / (lk->rho_kg_m * l_m * l_m * l_m);

	old = gsl_set_error_handler_off();
	/* Bracket: scan s = beta l in small steps; roots are spaced ~pi apart. */
	double step = 0.005, s0 = 1e-6, f0 = feq_gsl(s0, &args);
	for (double s1 = step; found < n && s1 < 20.0 * n + 40.0; s1 += step) {
		double f1 = feq_gsl(s1, &args), root;

		if (f0 == 0.0 || (f0 < 0) != (f1 < 0)) {
			ret = brent(s0, s1, &args, &root);
			if (ret)
				goto out;
			lk->beta_per_m[found++] = root / l_m;
		}
		s0 = s1;
		f0 = f1;
	}
	if (found < n) {
		ret = -EDOM;
		goto out;
	}

	gl = gsl_integration_glfixed_table_alloc(GL_POINTS);
	if (!gl) {
		ret = -ENOMEM;
		goto out;
	}
	for (int k = 0; k < n; k++) {
		double s = lk->beta_per_m[k] * l_m, r1[2], r2[2], sq = 0;

		/* gamma from the better-conditioned tip row (eq. 21 is r2, the shear row) */
		trig_of(s, &tip[k]);
		tip_rows(&tip[k], s, args.mu, args.j, r1, r2);
		lk->gamma[k] = fabs(r1[1]) > fabs(r2[1]) ? -r1[0] / r1[1] : -r2[0] / r2[1];
		lk->scale[k] = 1.0;
		for (int p = 0; p < GL_POINTS; p++) {
			double xi, wi, v;

			gsl_integration_glfixed_point(0, l_m, p, &xi, &wi, gl);
			trig_of(lk->beta_per_m[k] * xi, &node[k][p]);
			v = shape(lk, k, &node[k][p], 0);
			sq += wi * v * v;
		}
		/* normalise: (1/l) int phi^2 = 1, and phi(l) > 0 */
		lk->scale[k] = sqrt(l_m / sq);
		if (shape(lk, k, &tip[k], 0) < 0)
			lk->scale[k] = -lk->scale[k];
		lk->clamped_hz[k] = lk->beta_per_m[k] * lk->beta_per_m[k] *
				    sqrt(ei_Nm2 / lk->rho_kg_m) / (2 * M_PI); /* eq. (23) */
	}
	for (int p = 0; p < GL_POINTS; p++) {
		double xi, wi, v[MODEL_MODES_MAX], dd[MODEL_MODES_MAX];

		gsl_integration_glfixed_point(0, l_m, p, &xi, &wi, gl);
		for (int k = 0; k < n; k++) {
			v[k] = shape(lk, k, &node[k][p], 0);
			dd[k] = shape(lk, k, &node[k][p], 2);
		}
		for (int a = 0; a < n; a++) {
			lk->int_phi[a] += wi * v[a];
			lk->int_xphi[a] += wi * xi * v[a];
			for (int b = 0; b < n; b++) {
				lk->mphi[a][b] += wi * v[a] * v[b];
				lk->kphi[a][b] += wi * ei_Nm2 * dd[a] * dd[b];
			}
		}
	}
	gsl_integration_glfixed_table_free(gl);
	for (int k = 0; k < n; k++) {
		struct trig gauge;

		trig_of(lk->beta_per_m[k] * gauge_x_m, &gauge);
		lk->phi_tip[k] = shape(lk, k, &tip[k], 0);
		lk->dphi_tip[k] = shape(lk, k, &tip[k], 1);
		lk->phi_gauge[k] = shape(lk, k, &gauge, 0);
		lk->ddphi_gauge[k] = shape(lk, k, &gauge, 2);
		lk->modal_mass_kg[k] = lk->rho_kg_m * lk->mphi[k][k] +
				       tip_mass_kg * lk->phi_tip[k] * lk->phi_tip[k] +
				       tip_inertia_kgm2 * lk->dphi_tip[k] * lk->dphi_tip[k];
	}
out:
	gsl_set_error_handler(old);
	return ret;
}

/*
 * H(x) = int_0^x phi' phi'^T at each of the outer rule's nodes, taken in
 * increasing x, by an inner rule on each gap between two nodes (the
 * integrand is smooth, so 8 points on a gap of l/96 or less are exact to
 * rounding); the tip's H(l) closes the last gap.  Then every integral of
 * struct model_fs by the outer rule, the tip mass as one more point.
 */
#define FS_GAP_POINTS 8

int model_link_foreshortening(const struct model_link *lk, double tip_mass_kg, struct model_fs *fs)
{
	gsl_integration_glfixed_table *gl, *gap;
	int n = lk->n, ord[GL_POINTS];
	double xs[GL_POINTS], ws[GL_POINTS], h[MODEL_MODES_MAX][MODEL_MODES_MAX] = {{0}}, x0 = 0;
	gsl_error_handler_t *old = gsl_set_error_handler_off();
	int ret = 0;

	memset(fs, 0, sizeof(*fs));
	gl = gsl_integration_glfixed_table_alloc(GL_POINTS);
	if (!gl) {
		ret = -ENOMEM;
		goto out;
	}
	gap = gsl_integration_glfixed_table_alloc(FS_GAP_POINTS);
	if (!gap) {
		ret = -ENOMEM;
		goto free_gl;
	}
	for (int p = 0; p < GL_POINTS; p++) {
		int i = p;

		gsl_integration_glfixed_point(0, lk->l_m, (size_t)p, &xs[p], &ws[p], gl);
		while (i > 0 && xs[ord[i - 1]] > xs[p]) {
			ord[i] = ord[i - 1];
			i--;
		}
		ord[i] = p;
	}
	for (int r = 0; r <= GL_POINTS; r++) {
		double x1 = r < GL_POINTS ? xs[ord[r]] : lk->l_m, v[MODEL_MODES_MAX], wt;

		for (int p = 0; p < FS_GAP_POINTS; p++) {
			double xi, wi, d[MODEL_MODES_MAX];

			gsl_integration_glfixed_point(x0, x1, (size_t)p, &xi, &wi, gap);
			for (int k = 0; k < n; k++)
				d[k] = model_shape(lk, k, xi, 1);
			for (int a = 0; a < n; a++)
				for (int b = 0; b < n; b++)
					h[a][b] += wi * d[a] * d[b];
		}
		x0 = x1;
		/* the node's mass: rho w at a quadrature node, the tip mass at the tip */
		if (r < GL_POINTS) {
			wt = lk->rho_kg_m * ws[ord[r]];
		} else {
			wt = tip_mass_kg;
			memcpy(fs->tip, h, sizeof(h));
		}
		for (int k = 0; k < n; k++)
			v[k] = model_shape(lk, k, x1, 0);
		for (int a = 0; a < n; a++)
			for (int b = 0; b < n; b++) {
				fs->bar[a][b] += wt * h[a][b];
				fs->g[a][b] += wt * x1 * h[a][b];
				for (int c = 0; c < n; c++) {
					fs->t3[c][a][b] += wt * v[c] * h[a][b];
					for (int d = 0; d < n; d++)
						fs->t4[a][b][c][d] += wt * h[a][b] * h[c][d];
				}
			}
	}
	for (int a = 0; a < n; a++)
		for (int b = 0; b < n; b++)
			for (int c = 0; c < n; c++) {
				fs->t3t[a][c][b] = fs->t3[a][b][c];
				for (int d = 0; d < n; d++)
					fs->t4t[a][b][d][c] = fs->t4[a][b][c][d];
			}
	gsl_integration_glfixed_table_free(gap);
free_gl:
	gsl_integration_glfixed_table_free(gl);
out:
	gsl_set_error_handler(old);
	return ret;
}
