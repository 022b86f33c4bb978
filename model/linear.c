/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * linear.c - the model linearised about rest, and the coupled
 * eigenfrequencies with the hubs free.  At rest the velocity-product
 * terms and their first derivatives vanish, so the linear model is
 * M0 acc + (D + D_drive) vel + K pos = G volts, with M0 = M(pose).
 * Init-time only (GSL's eigensolver allocates).
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include <gsl/gsl_complex.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_sort.h>

#include "model/model.h"

/* Hub damping of the drive linearised at zero rate: viscous, back-EMF, Coulomb. */
static double drive_damping(const struct model *m, int j)
{
	const struct model_drive *d = &m->drive[j];
	return d->viscous_Nms_per_rad + d->gain_Nm_per_V * d->back_emf_Vs_per_rad +
	       d->coulomb_Nm / m->coulomb_smoothing_rad_per_s;
}

int model_linearise(const struct model *m, double theta2_rad, double *a, double *b)
{
	int n = m->n, nx = 2 * n;
	double pos[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX], col[MODEL_N_MAX];

	pos[1] = theta2_rad;
	memset(a, 0, sizeof(double) * (size_t)(nx * nx));
	memset(b, 0, sizeof(double) * (size_t)(nx * 2));
	for (int i = 0; i < n; i++)
		a[i * nx + n + i] = 1.0;
	/* columns of M0^-1 K and M0^-1 D, one solve each */
	for (int j = 0; j < nx + 2; j++) {
		for (int i = 0; i < n; i++) {
			if (j < n)
				col[i] = -m->kmat[i][j];
			else if (j < nx)
				col[i] = -m->dmat[i][j - n] -
					 (i == j - n && i < 2 ? drive_damping(m, i) : 0);
			else
				col[i] = (i == j - nx) ? m->drive[i].gain_Nm_per_V : 0;
		}
		model_mass(m, pos, mm);
		if (model_spd_solve(n, mm, col))
			return -EDOM;
		for (int i = 0; i < n; i++) {
			if (j < nx)
				a[(n + i) * nx + j] = col[i];
			else
				b[(n + i) * 2 + (j - nx)] = col[i];
		}
	}
	return 0;
}

int model_coupled_modes(const struct model *m, double theta2_rad, double *lam, double *vec,
			double *mm0)
{
	int n = m->n, ret = 0;
	double pos[MODEL_N_MAX] = {0};
	/*
	 * Nothing here is allocated: the matrices are views of arrays on the
	 * stack and the workspace is GSL's public struct over more of them.
	 * gsl_matrix_alloc and gsl_eigen_symmv_alloc leak what they had got
	 * when a later allocation of theirs fails (tests/fault/fault-init.sh
	 * under LeakSanitizer found both), and GSL's default error handler
	 * abort()s on any failure; it stays off here all the same.
	 */
	double kb[MODEL_N_MAX * MODEL_N_MAX], mb[MODEL_N_MAX * MODEL_N_MAX];
	double vb[MODEL_N_MAX * MODEL_N_MAX], eb[MODEL_N_MAX];
	gsl_matrix_view kv = gsl_matrix_view_array(kb, (size_t)n, (size_t)n);
	gsl_matrix_view mv = gsl_matrix_view_array(mb, (size_t)n, (size_t)n);
	gsl_matrix_view vv = gsl_matrix_view_array(vb, (size_t)n, (size_t)n);
	gsl_vector_view evv = gsl_vector_view_array(eb, (size_t)n);
	gsl_matrix *km = &kv.matrix, *mmat = &mv.matrix, *ev = &vv.matrix;
	gsl_vector *eval = &evv.vector;
	double wd[MODEL_N_MAX], wsd[MODEL_N_MAX], wgc[MODEL_N_MAX], wgs[MODEL_N_MAX];
	gsl_eigen_symmv_workspace sw = {.size = (size_t)n, .d = wd, .sd = wsd, .gc = wgc, .gs = wgs};
	gsl_eigen_gensymmv_workspace gw = {.size = (size_t)n, .symmv_workspace_p = &sw}, *w = &gw;
	gsl_error_handler_t *old = gsl_set_error_handler_off();

	pos[1] = theta2_rad;
	model_mass(m, pos, mm0);
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			gsl_matrix_set(km, (size_t)i, (size_t)j, m->kmat[i][j]);
			gsl_matrix_set(mmat, (size_t)i, (size_t)j, mm0[i * n + j]);
		}
	if (gsl_eigen_gensymmv(km, mmat, eval, ev, w) ||
	    gsl_eigen_gensymmv_sort(eval, ev, GSL_EIGEN_SORT_VAL_ASC)) {
		ret = -EDOM;
		goto out;
	}
	for (int k = 0; k < n; k++) {
		double vmv = 0;
		lam[k] = gsl_vector_get(eval, (size_t)k);
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++)
				vmv += gsl_matrix_get(ev, (size_t)i, (size_t)k) * mm0[i * n + j] *
				       gsl_matrix_get(ev, (size_t)j, (size_t)k);
		for (int i = 0; i < n; i++)
			vec[i * n + k] = gsl_matrix_get(ev, (size_t)i, (size_t)k) / sqrt(vmv);
	}
out:
	gsl_set_error_handler(old);
	return ret;
}

int model_modal_damping(struct model *m, double zeta, double theta2_rad)
{
	int n = m->n, ret;
	double lam[MODEL_N_MAX], vec[MODEL_N_MAX * MODEL_N_MAX], mm0[MODEL_N_MAX * MODEL_N_MAX];

	ret = model_coupled_modes(m, theta2_rad, lam, vec, mm0);
	if (ret)
		return ret;
	memset(m->dmat, 0, sizeof(m->dmat));
	/* D = M0 (sum over the flexible modes of 2 zeta w v v') M0: each coupled
	 * mode gets ratio zeta, and rigid motion (v_rigid' M0 v = 0) none */
	for (int k = 2; k < n; k++) {
		double w = sqrt(fmax(lam[k], 0)), mv[MODEL_N_MAX];
		for (int i = 0; i < n; i++) {
			mv[i] = 0;
			for (int j = 0; j < n; j++)
				mv[i] += mm0[i * n + j] * vec[j * n + k];
		}
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++)
				m->dmat[i][j] += 2 * zeta * w * mv[i] * mv[j];
	}
	return 0;
}

int model_coupled_hz(const struct model *m, double theta2_rad, double *hz)
{
	int n = m->n, ret = 0, k = 0;
	double pos[MODEL_N_MAX] = {0}, mm[MODEL_N_MAX * MODEL_N_MAX], lam[MODEL_N_MAX];
	/* nothing allocated, as in model_coupled_modes */
	double kb[MODEL_N_MAX * MODEL_N_MAX], mb[MODEL_N_MAX * MODEL_N_MAX], eb[MODEL_N_MAX];
	gsl_matrix_view kv = gsl_matrix_view_array(kb, (size_t)n, (size_t)n);
	gsl_matrix_view mv = gsl_matrix_view_array(mb, (size_t)n, (size_t)n);
	gsl_vector_view evv = gsl_vector_view_array(eb, (size_t)n);
	gsl_matrix *km = &kv.matrix, *mmat = &mv.matrix;
	gsl_vector *ev = &evv.vector;
	double wd[MODEL_N_MAX], wsd[MODEL_N_MAX];
	gsl_eigen_symm_workspace sw = {.size = (size_t)n, .d = wd, .sd = wsd};
	gsl_eigen_gensymm_workspace gw = {.size = (size_t)n, .symm_workspace_p = &sw}, *w = &gw;
	gsl_error_handler_t *old = gsl_set_error_handler_off();

	pos[1] = theta2_rad;
	model_mass(m, pos, mm);
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			gsl_matrix_set(km, (size_t)i, (size_t)j, m->kmat[i][j]);
			/* symmetrise against rounding */
			gsl_matrix_set(mmat, (size_t)i, (size_t)j,
				       0.5 * (mm[i * n + j] + mm[j * n + i]));
		}
	if (gsl_eigen_gensymm(km, mmat, ev, w)) {
		ret = -EDOM;
		goto out;
	}
	for (int i = 0; i < n; i++)
		lam[i] = gsl_vector_get(ev, (size_t)i);
	gsl_sort(lam, 1, (size_t)n);
	/* the two smallest are the hubs' rigid-body modes */
	for (int i = 2; i < n; i++)
		hz[k++] = sqrt(fmax(lam[i], 0.0)) / (2 * M_PI);
	ret = k;
out:
	gsl_set_error_handler(old);
	return ret;
}

int model_damped_modes(const struct model *m, double theta2_rad, struct model_mode *modes)
{
	int nx = 2 * m->n, k = 0, ret;
	double a[MODEL_X_MAX * MODEL_X_MAX], b[MODEL_X_MAX * 2];
	double evb[2 * MODEL_X_MAX], big = 0;
	gsl_matrix_view av;
	gsl_vector_complex_view evv;
	gsl_eigen_nonsymm_workspace *w;
	gsl_error_handler_t *old;

	ret = model_linearise(m, theta2_rad, a, b);
	if (ret)
		return ret;
	av = gsl_matrix_view_array(a, (size_t)nx, (size_t)nx);
	evv = gsl_vector_complex_view_array(evb, (size_t)nx);
	old = gsl_set_error_handler_off();
	w = gsl_eigen_nonsymm_alloc((size_t)nx);
	if (!w) {
		ret = -ENOMEM;
		goto out;
	}
	if (gsl_eigen_nonsymm(&av.matrix, &evv.vector, w)) {
		ret = -EDOM;
		goto err_free_ws;
	}
	for (int i = 0; i < nx; i++)
		big = fmax(big, gsl_complex_abs(gsl_vector_complex_get(&evv.vector, (size_t)i)));
	for (int i = 0; i < nx; i++) {
		gsl_complex z = gsl_vector_complex_get(&evv.vector, (size_t)i);
		double re = GSL_REAL(z), im = GSL_IMAG(z), mag = hypot(re, im);
		int j;

		/* one of each conjugate pair; a real pole (rigid or overdamped) has
		 * none, and undamped hubs give a double pole at 0 that rounding can
		 * split into a pair of about 1e-12 Hz */
		if (!(im > 1e-9 * mag) || mag < 1e-6 * big || k == 2 * m->n_modes)
			continue;
		/* insertion by natural frequency */
		for (j = k; j > 0 && modes[j - 1].natural_hz > mag / (2 * M_PI); j--)
			modes[j] = modes[j - 1];
		modes[j].natural_hz = mag / (2 * M_PI);
		modes[j].damping_ratio = -re / mag;
		modes[j].damped_hz = im / (2 * M_PI);
		k++;
	}
	ret = k;
err_free_ws:
	gsl_eigen_nonsymm_free(w);
out:
	gsl_set_error_handler(old);
	return ret;
}
