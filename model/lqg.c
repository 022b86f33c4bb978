/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqg.c - matrix exponential, zero-order hold, DARE (SLICOT SB02OD), LQR
 * and Kalman gains, eigenvalue radii (lqg.h).  Dense row-major matrices
 * of at most LQG_CL_MAX rows; SLICOT is Fortran, so its matrices are
 * passed transposed (column-major) and its errors come back as INFO.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_complex.h>
#include <gsl/gsl_complex_math.h>
#include <gsl/gsl_eigen.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_permutation.h>

#include "config/errmsg.h"
#include "model/lqg.h"

/* SLICOT's DARE solver (Fortran 77: every argument by reference, string lengths last). */
extern void sb02od_(const char *dico, const char *jobb, const char *fact, const char *uplo,
		    const char *jobl, const char *sort, const int *n, const int *m, const int *p,
		    const double *a, const int *lda, const double *b, const int *ldb,
		    const double *q, const int *ldq, const double *r, const int *ldr,
		    const double *l, const int *ldl, double *rcond, double *x, const int *ldx,
		    double *alfar, double *alfai, double *beta, double *s, const int *lds,
		    double *t, const int *ldt, double *u, const int *ldu, const double *tol,
		    int *iwork, double *dwork, const int *ldwork, int *bwork, int *info, size_t,
		    size_t, size_t, size_t, size_t, size_t);

/*
 * LAPACK and SLICOT report a bad argument through XERBLA, whose reference
 * version prints through Fortran's I/O library and stops the program.
 * This one does neither (the caller sees INFO < 0), and it keeps the
 * Fortran I/O runtime out of the link.
 */
void xerbla_(const char *srname, const int *info, size_t len);
void xerbla_(const char *srname, const int *info, size_t len)
{
}

/*
 * The one routine of gfortran's runtime that SLICOT's string handling
 * calls (Fortran's // operator): @s1 then @s2 into @dest, cut or padded
 * with blanks to @destlen.  Defined here, so that libgfortran stays out
 * of the link: its start-up code allocates before main() and, when that
 * fails, exits with a message of its own.
 */
void _gfortran_concat_string(size_t destlen, char *dest, size_t len1, const char *s1, size_t len2,
			     const char *s2);
void _gfortran_concat_string(size_t destlen, char *dest, size_t len1, const char *s1, size_t len2,
			     const char *s2)
{
	size_t a = len1 < destlen ? len1 : destlen;
	size_t b = len2 < destlen - a ? len2 : destlen - a;

	memmove(dest, s1, a);
	memmove(dest + a, s2, b);
	memset(dest + a + b, ' ', destlen - a - b);
}

#define PADE_Q 6

void lqg_matmul(int n, int k, int m, const double *a, const double *b, double *c)
{
	for (int i = 0; i < n; i++)
		for (int j = 0; j < m; j++) {
			double s = 0;
			for (int t = 0; t < k; t++)
				s += a[i * k + t] * b[t * m + j];
			c[i * m + j] = s;
		}
}

/* C = A' (n x m -> m x n) */
static void transpose(int n, int m, const double *a, double *c)
{
	for (int i = 0; i < n; i++)
		for (int j = 0; j < m; j++)
			c[j * n + i] = a[i * m + j];
}

/* Solve A X = B in place (A n x n destroyed, B n x m becomes X).  Return 0 or -EDOM. */
static int lu_solve(int n, int m, double *a, double *b)
{
	gsl_matrix_view av = gsl_matrix_view_array(a, (size_t)n, (size_t)n);
	size_t pdata[LQG_CL_MAX];
	gsl_permutation perm = {.size = (size_t)n, .data = pdata};
	double col[LQG_CL_MAX];
	gsl_error_handler_t *old = gsl_set_error_handler_off();
	int sign, ret = 0;

	if (gsl_linalg_LU_decomp(&av.matrix, &perm, &sign)) {
		ret = -EDOM;
		goto out;
	}
	for (int i = 0; i < n; i++)
		if (!(fabs(a[i * n + i]) > 0) || !isfinite(a[i * n + i])) {
			ret = -EDOM;
			goto out;
		}
	for (int j = 0; j < m; j++) {
		gsl_vector_view cv = gsl_vector_view_array(col, (size_t)n);
		for (int i = 0; i < n; i++)
			col[i] = b[i * m + j];
		if (gsl_linalg_LU_svx(&av.matrix, &perm, &cv.vector)) {
			ret = -EDOM;
			goto out;
		}
		for (int i = 0; i < n; i++)
			b[i * m + j] = col[i];
	}
out:
	gsl_set_error_handler(old);
	return ret;
}

int lqg_inv(int n, const double *a, double *ai)
{
	double *w = malloc(sizeof(double) * (size_t)(n * n));
	int ret;

	if (!w)
		return -ENOMEM;
	memcpy(w, a, sizeof(double) * (size_t)(n * n));
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++)
			ai[i * n + j] = i == j;
	ret = lu_solve(n, n, w, ai);
	free(w);
	return ret;
}

int lqg_expm(int n, const double *a, double *e)
{
	int nn = n * n, s = 0, ret = -ENOMEM;
	double norm = 0, c = 1, scale;
	double *as, *p, *num, *den, *tmp;

	if (n < 1 || n > LQG_CL_MAX)
		return -EINVAL;
	for (int i = 0; i < n; i++) {
		double row = 0;
		for (int j = 0; j < n; j++)
			row += fabs(a[i * n + j]);
		if (!isfinite(row))
			return -EINVAL;
		norm = fmax(norm, row);
	}
	as = malloc(sizeof(double) * (size_t)nn * 5);
	if (!as)
		return -ENOMEM;
	p = as + nn, num = p + nn, den = num + nn, tmp = den + nn;
	if (norm > 0.5)
		s = (int)ceil(log2(norm / 0.5));
	scale = ldexp(1.0, -s);
	for (int i = 0; i < nn; i++)
		as[i] = a[i] * scale;
	/* N = sum c_k A^k, D = sum (-1)^k c_k A^k, c_k = c_{k-1} (q-k+1) / (k (2q-k+1)) */
	for (int i = 0; i < nn; i++)
		num[i] = den[i] = p[i] = (i % (n + 1) == 0);
	for (int k = 1; k <= PADE_Q; k++) {
		c *= (double)(PADE_Q - k + 1) / (double)(k * (2 * PADE_Q - k + 1));
		lqg_matmul(n, n, n, p, as, tmp);
		memcpy(p, tmp, sizeof(double) * (size_t)nn);
		for (int i = 0; i < nn; i++) {
			num[i] += c * p[i];
			den[i] += (k & 1 ? -c : c) * p[i];
		}
	}
	ret = lu_solve(n, n, den, num); /* num = D^-1 N */
	if (ret)
		goto out;
	for (int k = 0; k < s; k++) {
		lqg_matmul(n, n, n, num, num, tmp);
		memcpy(num, tmp, sizeof(double) * (size_t)nn);
	}
	memcpy(e, num, sizeof(double) * (size_t)nn);
out:
	free(as);
	return ret;
}

int lqg_c2d(int nx, int nu, const double *a, const double *b, double t_s, double *phi, double *gam)
{
	int n = nx + nu, ret;
	double *m, *e;

	if (nx < 1 || nu < 0 || n > LQG_CL_MAX || !(t_s > 0))
		return -EINVAL;
	m = calloc((size_t)(2 * n * n), sizeof(double));
	if (!m)
		return -ENOMEM;
	e = m + n * n;
	for (int i = 0; i < nx; i++) {
		for (int j = 0; j < nx; j++)
			m[i * n + j] = a[i * nx + j] * t_s;
		for (int j = 0; j < nu; j++)
			m[i * n + nx + j] = b[i * nu + j] * t_s;
	}
	ret = lqg_expm(n, m, e);
	if (!ret)
		for (int i = 0; i < nx; i++) {
			for (int j = 0; j < nx; j++)
				phi[i * nx + j] = e[i * n + j];
			for (int j = 0; j < nu; j++)
				gam[i * nu + j] = e[i * n + nx + j];
		}
	free(m);
	return ret;
}

static const char *sb02od_reason(int info)
{
	switch (info) {
	case 1:
		return "the extended symplectic pencil is singular";
	case 2:
		return "the QZ algorithm failed";
	case 3:
		return "reordering the generalized eigenvalues failed";
	case 4:
		return "rounding moved eigenvalues across the unit circle after reordering";
	case 5:
		return "the stable deflating subspace does not have the state's dimension "
		       "(eigenvalues on the unit circle: a mode neither stabilisable nor "
		       "detectable through the weights)";
	case 6:
		return "the solution's linear system is singular";
	default:
		return "an argument was refused";
	}
}

int lqg_dare(int n, int m, const double *a, const double *b, const double *q, const double *r,
	     const double *l, double *x, double *rcond, char *why, size_t whylen)
{
	int n2 = 2 * n, lds = 2 * n + m, ldw, info = 0, p = 0;
	int ldl = l ? n : 1;
	double tol = 0, rc = 0;
	double *at, *bt, *qt, *rt, *lt, *xt, *alfar, *alfai, *beta, *s, *t, *u, *dwork;
	int *iwork, *bwork;
	size_t nd;

	if (n < 1 || m < 1 || n > LQG_CL_MAX) {
		errmsg(why, whylen, "bad sizes %d x %d", n, m);
		return -EINVAL;
	}
	ldw = 7 * (2 * n + 1) + 16;
	ldw = ldw > 16 * n ? ldw : 16 * n;
	ldw = ldw > 2 * n + m ? ldw : 2 * n + m;
	ldw = ldw > 3 * m ? ldw : 3 * m;
	ldw *= 4; /* more than the minimum: SB02OD's blocked QZ runs faster with room */
	nd = (size_t)(3 * n * n + 2 * n * m + m * m + 3 * n2 + 2 * lds * lds + n2 * n2 + ldw);
	at = calloc(nd, sizeof(double));
	iwork = calloc((size_t)(lds + n2), sizeof(int));
	bwork = calloc((size_t)n2, sizeof(int));
	if (!at || !iwork || !bwork) {
		free(at);
		free(iwork);
		free(bwork);
		errmsg(why, whylen, "out of memory");
		return -ENOMEM;
	}
	bt = at + n * n, qt = bt + n * m, rt = qt + n * n, lt = rt + m * m;
	xt = lt + n * m, alfar = xt + n * n, alfai = alfar + n2, beta = alfai + n2;
	s = beta + n2, t = s + lds * lds, u = t + lds * lds, dwork = u + n2 * n2;
	transpose(n, n, a, at);
	transpose(n, m, b, bt);
	transpose(n, n, q, qt);
	transpose(m, m, r, rt);
	if (l)
		transpose(n, m, l, lt);
	sb02od_("D", "B", "N", "U", l ? "N" : "Z", "S", &n, &m, &p, at, &n, bt, &n, qt, &n, rt, &m,
		lt, &ldl, &rc, xt, &n, alfar, alfai, beta, s, &lds, t, &lds, u, &n2, &tol, iwork,
		dwork, &ldw, bwork, &info, 1, 1, 1, 1, 1, 1);
	if (info == 0)
		for (int i = 0; i < n * n; i++)
			if (!isfinite(xt[i]))
				info = 6;
	if (info) {
		errmsg(why, whylen, "SB02OD: %s (INFO %d)", sb02od_reason(info), info);
	} else {
		transpose(n, n, xt, x);
		for (int i = 0; i < n; i++) /* symmetric to rounding: make it exactly so */
			for (int j = 0; j < i; j++)
				x[i * n + j] = x[j * n + i] = 0.5 * (x[i * n + j] + x[j * n + i]);
		if (rcond)
			*rcond = rc;
	}
	free(at);
	free(iwork);
	free(bwork);
	if (info < 0)
		return -EINVAL;
	return info ? -EDOM : 0;
}

/* G = R + B'XB (m x m), H = B'XA + L' (m x n). */
static void gain_parts(int n, int m, const double *a, const double *b, const double *r,
		       const double *l, const double *x, double *g, double *h)
{
	for (int i = 0; i < m; i++) {
		for (int j = 0; j < m; j++) {
			double sum = r[i * m + j];
			for (int p = 0; p < n; p++)
				for (int q = 0; q < n; q++)
					sum += b[p * m + i] * x[p * n + q] * b[q * m + j];
			g[i * m + j] = sum;
		}
		for (int j = 0; j < n; j++) {
			double sum = l ? l[j * m + i] : 0;
			for (int p = 0; p < n; p++)
				for (int q = 0; q < n; q++)
					sum += b[p * m + i] * x[p * n + q] * a[q * n + j];
			h[i * n + j] = sum;
		}
	}
}

double lqg_dare_residual(int n, int m, const double *a, const double *b, const double *q,
			 const double *r, const double *l, const double *x)
{
	double g[LQG_NU * LQG_NU * 4], h[LQG_NU * 2 * LQG_CL_MAX], k[LQG_NU * 2 * LQG_CL_MAX];
	double res = 0, xn = 0;

	if (m > 2 * LQG_NU)
		return NAN;
	gain_parts(n, m, a, b, r, l, x, g, h);
	memcpy(k, h, sizeof(double) * (size_t)(m * n));
	if (lu_solve(m, n, g, k)) /* K = G^-1 H */
		return INFINITY;
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			/* A'XA - H'G^-1 H + Q - X */
			double v = q[i * n + j] - x[i * n + j];
			for (int p = 0; p < n; p++)
				for (int s = 0; s < n; s++)
					v += a[p * n + i] * x[p * n + s] * a[s * n + j];
			for (int p = 0; p < m; p++)
				v -= h[p * n + i] * k[p * n + j];
			res += v * v;
			xn += x[i * n + j] * x[i * n + j];
		}
	return sqrt(res) / fmax(1, sqrt(xn));
}

int lqg_dlqr(int n, int m, const double *a, const double *b, const double *q, const double *r,
	     const double *l, double *k, double *x, char *why, size_t whylen)
{
	double g[LQG_NU * LQG_NU * 4];
	double *xs = x ? x : malloc(sizeof(double) * (size_t)(n * n));
	int ret;

	if (!xs) {
		errmsg(why, whylen, "out of memory");
		return -ENOMEM;
	}
	if (m > 2 * LQG_NU) {
		ret = -EINVAL;
		errmsg(why, whylen, "at most %d inputs", 2 * LQG_NU);
		goto out;
	}
	ret = lqg_dare(n, m, a, b, q, r, l, xs, NULL, why, whylen);
	if (ret)
		goto out;
	gain_parts(n, m, a, b, r, l, xs, g, k);
	ret = lu_solve(m, n, g, k);
	if (ret)
		errmsg(why, whylen, "R + B'XB is singular");
out:
	if (!x)
		free(xs);
	return ret;
}

int lqg_kalman(int n, int p, const double *a, const double *c, const double *w, const double *v,
	       double *pmat, double *s, double *mgain, char *why, size_t whylen)
{
	double *at = malloc(sizeof(double) * (size_t)(n * n + n * p + n * p));
	double *ct, *pc;
	int ret;

	if (!at) {
		errmsg(why, whylen, "out of memory");
		return -ENOMEM;
	}
	ct = at + n * n, pc = ct + n * p;
	/* the filter's equation is the control one of (A', C') */
	transpose(n, n, a, at);
	transpose(p, n, c, ct);
	ret = lqg_dare(n, p, at, ct, w, v, NULL, pmat, NULL, why, whylen);
	if (ret)
		goto out;
	lqg_matmul(n, n, p, pmat, ct, pc); /* P C' */
	lqg_matmul(p, n, p, c, pc, s);	   /* C P C' */
	for (int i = 0; i < p * p; i++)
		s[i] += v[i];
	/* M = P C' S^-1: solve S M' = (P C')' */
	{
		double st[LQG_NY * LQG_NY * 4], mt[LQG_NY * 4 * LQG_CL_MAX];

		if (p > 2 * LQG_NY) {
			ret = -EINVAL;
			goto out;
		}
		memcpy(st, s, sizeof(double) * (size_t)(p * p));
		transpose(n, p, pc, mt);
		ret = lu_solve(p, n, st, mt);
		if (ret) {
			errmsg(why, whylen, "the innovation covariance is singular");
			goto out;
		}
		transpose(p, n, mt, mgain);
	}
out:
	free(at);
	return ret;
}

int lqg_radii(int n, const double *a, double *radii)
{
	double *w = malloc(sizeof(double) * (size_t)(n * n + 2 * n));
	gsl_eigen_nonsymm_workspace *ws;
	gsl_error_handler_t *old;
	int ret = 0;

	if (!w)
		return -ENOMEM;
	memcpy(w, a, sizeof(double) * (size_t)(n * n));
	old = gsl_set_error_handler_off();
	ws = gsl_eigen_nonsymm_alloc((size_t)n);
	if (!ws) {
		ret = -ENOMEM;
		goto out;
	}
	{
		gsl_matrix_view av = gsl_matrix_view_array(w, (size_t)n, (size_t)n);
		gsl_vector_complex_view ev = gsl_vector_complex_view_array(w + n * n, (size_t)n);

		if (gsl_eigen_nonsymm(&av.matrix, &ev.vector, ws)) {
			ret = -EDOM;
		} else {
			for (int i = 0; i < n; i++)
				radii[i] =
				    gsl_complex_abs(gsl_vector_complex_get(&ev.vector, (size_t)i));
			/* largest first */
			for (int i = 1; i < n; i++)
				for (int j = i; j > 0 && radii[j] > radii[j - 1]; j--) {
					double tmp = radii[j];
					radii[j] = radii[j - 1];
					radii[j - 1] = tmp;
				}
		}
	}
	gsl_eigen_nonsymm_free(ws);
out:
	gsl_set_error_handler(old);
	free(w);
	return ret;
}
