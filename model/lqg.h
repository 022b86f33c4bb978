/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * lqg.h - the linear-quadratic maths of the estimator and the state
 * feedback: matrix exponential, exact zero-order-hold discretisation,
 * the discrete algebraic Riccati equation (SLICOT's SB02OD), the LQR and
 * steady-state Kalman gains, and eigenvalue radii.  Pure maths on dense
 * row-major matrices: no model, no I/O.  Init-time only (docs/closed-loop.md).
 */
#ifndef FLEXRIG_LQG_H
#define FLEXRIG_LQG_H

#include <stddef.h>

#include "model/model.h"

#define LQG_NU 2 /* inputs: the two drives' volts */
#define LQG_NY 4 /* measurements: two encoder angles, two gauge deflections */
/* the largest state: the observer's, plus the design's integrals and previous volts */
#define LQG_N_MAX (MODEL_X_MAX + 2 * LQG_NU)
/* the largest closed loop checked: plant, estimate, integrals and previous volts */
#define LQG_CL_MAX (2 * MODEL_X_MAX + 2 * LQG_NU)

/* lqg_matmul - C = A B, @a n x k times @b k x m into @c (n x m), row-major.  Context: init. */
void lqg_matmul(int n, int k, int m, const double *a, const double *b, double *c);

/*
 * lqg_expm - e^A of the n x n @a into @e, by scaling and squaring of the
 * [6/6] Pade approximant (Moler and Van Loan's method 3, with ||A/2^s||
 * <= 1/2).  Context: init.  Return: 0, -EINVAL (n out of range or A not
 * finite), -EDOM (singular denominator).
 */
int lqg_expm(int n, const double *a, double *e);

/*
 * lqg_c2d - exact zero-order-hold discretisation of xdot = A x + B u
 * over @t_s: Phi = e^{A t}, Gamma = integral_0^t e^{A s} ds B, both from
 * one exponential of [A B; 0 0] t (Van Loan).  @a is nx x nx, @b nx x nu;
 * @phi nx x nx, @gam nx x nu.  Context: init.  Return: as lqg_expm.
 */
int lqg_c2d(int nx, int nu, const double *a, const double *b, double t_s, double *phi, double *gam);

/*
 * lqg_dare - the stabilising solution X (n x n) of the discrete algebraic
 * Riccati equation
 *   X = A'XA - (L + A'XB)(R + B'XB)^-1 (L + A'XB)' + Q,
 * the cost sum x'Qx + 2x'Lu + u'Ru, by SLICOT's SB02OD (van Dooren's
 * deflating subspaces of the extended symplectic pencil: no inverse of A,
 * which the previous-volts state makes singular).  @l may be NULL (L = 0).
 * @rcond, if not NULL, gets SB02OD's reciprocal condition estimate.
 * @why gets the reason of a failure.  Context: init (allocates).
 * Return: 0, -EINVAL (sizes), -ENOMEM, -EDOM (no stabilising solution).
 */
int lqg_dare(int n, int m, const double *a, const double *b, const double *q, const double *r,
	     const double *l, double *x, double *rcond, char *why, size_t whylen);

/*
 * lqg_dare_residual - ||X - rhs(X)||_F / max(1, ||X||_F) of the equation
 * above: how well @x solves it.  Context: init.
 */
double lqg_dare_residual(int n, int m, const double *a, const double *b, const double *q,
			 const double *r, const double *l, const double *x);

/*
 * lqg_dlqr - the discrete LQR gain K (m x n), u = -K x, minimising
 * sum x'Qx + 2x'Lu + u'Ru: K = (R + B'XB)^-1 (B'XA + L') with X from
 * lqg_dare (returned in @x if not NULL).  Context: init.  Return: as lqg_dare.
 */
int lqg_dlqr(int n, int m, const double *a, const double *b, const double *q, const double *r,
	     const double *l, double *k, double *x, char *why, size_t whylen);

/*
 * lqg_kalman - the steady-state Kalman filter of x+ = A x + w, y = C x + v
 * with cov(w) = @w (n x n), cov(v) = @v (p x p): the a-priori covariance
 * P (n x n) of the filter's Riccati equation (the dual of lqg_dare), the
 * innovation covariance S = C P C' + V (p x p) and the gain M = P C' S^-1
 * (n x p) of the update x(k|k) = x(k|k-1) + M (y - C x(k|k-1)).
 * Context: init.  Return: as lqg_dare.
 */
int lqg_kalman(int n, int p, const double *a, const double *c, const double *w, const double *v,
	       double *pmat, double *s, double *mgain, char *why, size_t whylen);

/*
 * lqg_radii - the moduli of the eigenvalues of the n x n @a, largest
 * first, into @radii (n).  Context: init (GSL's eigensolver allocates).
 * Return: 0, -ENOMEM, -EDOM.
 */
int lqg_radii(int n, const double *a, double *radii);

/*
 * lqg_inv - the inverse of the n x n @a (LU with partial pivoting) into
 * @ai.  Context: init.  Return: 0 or -EDOM (singular).
 */
int lqg_inv(int n, const double *a, double *ai);

#endif
