/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_lqg.c - the linear-quadratic maths of model/lqg.c against what
 * defines them: e^A against its Taylor series and closed forms, the
 * zero-order hold against its series and the double integrator, the
 * DARE's residual and its fixed-point iteration, the Kalman gain against
 * the iterated Riccati recursion of the filter, eigenvalue radii.
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include "model/lqg.h"
#include "test.h"

static unsigned long long lcg = 12345;

static double urand(void)
{
	lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
	return (double)(lcg >> 11) / 9007199254740992.0 * 2 - 1;
}

/* e^A by its Taylor series in long double (for moderate ||A|| only). */
static void expm_series(int n, const double *a, double *e)
{
	long double term[64], next[64], sum[64];

	for (int i = 0; i < n * n; i++)
		term[i] = sum[i] = (i % (n + 1) == 0);
	for (int k = 1; k < 120; k++) {
		for (int i = 0; i < n; i++)
			for (int j = 0; j < n; j++) {
				long double s = 0;
				for (int t = 0; t < n; t++)
					s += term[i * n + t] * a[t * n + j];
				next[i * n + j] = s / k;
			}
		for (int i = 0; i < n * n; i++) {
			term[i] = next[i];
			sum[i] += term[i];
		}
	}
	for (int i = 0; i < n * n; i++)
		e[i] = (double)sum[i];
}

static double max_diff(int n, const double *a, const double *b)
{
	double d = 0;

	for (int i = 0; i < n; i++)
		d = fmax(d, fabs(a[i] - b[i]));
	return d;
}

TEST(lqg_expm_matches_series_and_rotation)
{
	double a[64], e[64], s[64];
	double w = 2 * M_PI * 42.0, t = 0.01;
	double rot[4] = {0, w * t, -w * t, 0};

	/* random 8 x 8 of norm about 4: needs scaling and squaring */
	for (int i = 0; i < 64; i++)
		a[i] = urand();
	CHECK(lqg_expm(8, a, e) == 0);
	expm_series(8, a, s);
	CHECK_MSG(max_diff(64, e, s) < 1e-12, "expm vs series: %.3g", max_diff(64, e, s));
	/* a 42 Hz rotation over one 10 ms period: [cos sin; -sin cos] */
	CHECK(lqg_expm(2, rot, e) == 0);
	CHECK_NEAR(e[0], cos(w * t), 1e-14);
	CHECK_NEAR(e[1], sin(w * t), 1e-14);
	CHECK_NEAR(e[2], -sin(w * t), 1e-14);
	CHECK_NEAR(e[3], cos(w * t), 1e-14);
	a[5] = NAN;
	CHECK(lqg_expm(8, a, e) == -EINVAL);
}

TEST(lqg_c2d_double_integrator_and_series)
{
	/* double integrator: Phi = [1 T; 0 1], Gamma = [T^2/2; T] */
	double a[4] = {0, 1, 0, 0}, b[2] = {0, 1}, phi[4], gam[2], t = 0.01;
	/* damped oscillator, 11 Hz, zeta 0.02, two inputs */
	double w = 2 * M_PI * 11, z = 0.02;
	double a2[4] = {0, 1, -w * w, -2 * z * w}, b2[4] = {0, 0, 3, -1}, phi2[4], gam2[4];
	double term[4], g[4] = {0}, sum[4];

	CHECK(lqg_c2d(2, 1, a, b, t, phi, gam) == 0);
	CHECK_NEAR(phi[0], 1, 1e-15);
	CHECK_NEAR(phi[1], t, 1e-15);
	CHECK_NEAR(phi[2], 0, 1e-15);
	CHECK_NEAR(phi[3], 1, 1e-15);
	CHECK_NEAR(gam[0], t * t / 2, 1e-17);
	CHECK_NEAR(gam[1], t, 1e-15);
	/* Gamma = sum_k A^k t^(k+1) / (k+1)! B, Phi = sum A^k t^k / k! */
	CHECK(lqg_c2d(2, 2, a2, b2, t, phi2, gam2) == 0);
	memcpy(term, (double[]){1, 0, 0, 1}, sizeof(term));
	memcpy(sum, term, sizeof(sum));
	for (int k = 0; k < 60; k++) {
		double next[4], c = t / (k + 1);
		/* g += term * t / (k+1) (term holds A^k t^k / k!) */
		for (int i = 0; i < 4; i++)
			g[i] += term[i] * c;
		for (int i = 0; i < 2; i++)
			for (int j = 0; j < 2; j++)
				next[i * 2 + j] =
				    (term[i * 2] * a2[j] + term[i * 2 + 1] * a2[2 + j]) * c;
		memcpy(term, next, sizeof(term));
		for (int i = 0; i < 4; i++)
			sum[i] += term[i];
	}
	for (int i = 0; i < 2; i++)
		for (int j = 0; j < 2; j++) {
			double gb = g[i * 2] * b2[j] + g[i * 2 + 1] * b2[2 + j];
			CHECK_NEAR(gam2[i * 2 + j], gb, 1e-12 * fmax(1, fabs(gb)));
			CHECK_NEAR(phi2[i * 2 + j], sum[i * 2 + j], 1e-12);
		}
}

/* One step of the Riccati recursion X <- A'XA - (L+A'XB)(R+B'XB)^-1(L+A'XB)' + Q. */
static void riccati_step(int n, int m, const double *a, const double *b, const double *q,
			 const double *r, const double *l, double *x)
{
	double k[2 * 16], nx[256];

	/* with K from X, X+ = Q + A'XA - (L + A'XB) K */
	double g[4], h[2 * 16];
	for (int i = 0; i < m; i++) {
		for (int j = 0; j < m; j++) {
			double s = r[i * m + j];
			for (int p = 0; p < n; p++)
				for (int t = 0; t < n; t++)
					s += b[p * m + i] * x[p * n + t] * b[t * m + j];
			g[i * m + j] = s;
		}
		for (int j = 0; j < n; j++) {
			double s = l ? l[j * m + i] : 0;
			for (int p = 0; p < n; p++)
				for (int t = 0; t < n; t++)
					s += b[p * m + i] * x[p * n + t] * a[t * n + j];
			h[i * n + j] = s;
		}
	}
	{
		double gi[4];
		if (m == 1) {
			gi[0] = 1 / g[0];
		} else {
			double det = g[0] * g[3] - g[1] * g[2];
			gi[0] = g[3] / det, gi[1] = -g[1] / det, gi[2] = -g[2] / det, gi[3] = g[0] / det;
		}
		for (int i = 0; i < m; i++)
			for (int j = 0; j < n; j++) {
				k[i * n + j] = 0;
				for (int t = 0; t < m; t++)
					k[i * n + j] += gi[i * m + t] * h[t * n + j];
			}
	}
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++) {
			double s = q[i * n + j];
			for (int p = 0; p < n; p++)
				for (int t = 0; t < n; t++)
					s += a[p * n + i] * x[p * n + t] * a[t * n + j];
			for (int p = 0; p < m; p++)
				s -= h[p * n + i] * k[p * n + j];
			nx[i * n + j] = s;
		}
	memcpy(x, nx, sizeof(double) * (size_t)(n * n));
}

TEST(lqg_dare_scalar_and_residual)
{
	/* a = b = q = r = 1: x = x - x^2 / (1 + x) + 1, x = (1 + sqrt 5) / 2 */
	double one = 1, x, k;
	char why[256];

	CHECK(lqg_dare(1, 1, &one, &one, &one, &one, NULL, &x, NULL, why, sizeof(why)) == 0);
	CHECK_NEAR(x, (1 + sqrt(5)) / 2, 1e-13);
	CHECK(lqg_dlqr(1, 1, &one, &one, &one, &one, NULL, &k, NULL, why, sizeof(why)) == 0);
	CHECK_NEAR(k, x / (1 + x), 1e-13);
}

TEST(lqg_dare_random_matches_iteration)
{
	enum { N = 6, M = 2 };
	double a[N * N], b[N * M], q[N * N] = {0}, r[M * M] = {2, 0.3, 0.3, 1}, l[N * M];
	double x[N * N], xi[N * N] = {0}, k[M * N], acl[N * N], rad[N];
	char why[256];

	for (int i = 0; i < N * N; i++)
		a[i] = 0.6 * urand();
	a[0] = 1.2; /* an unstable direction for the feedback to find */
	for (int i = 0; i < N * M; i++)
		b[i] = urand();
	for (int i = 0; i < N; i++)
		for (int j = 0; j < N; j++)
			for (int t = 0; t < N; t++)
				q[i * N + j] += a[t * N + i] * a[t * N + j] * 0.1; /* SPD */
	for (int i = 0; i < N; i++)
		q[i * N + i] += 1;
	for (int i = 0; i < N * M; i++)
		l[i] = 0.05 * urand();
	CHECK(lqg_dlqr(N, M, a, b, q, r, l, k, x, why, sizeof(why)) == 0);
	CHECK_MSG(lqg_dare_residual(N, M, a, b, q, r, l, x) < 1e-12, "residual %.3g",
		  lqg_dare_residual(N, M, a, b, q, r, l, x));
	for (int it = 0; it < 3000; it++)
		riccati_step(N, M, a, b, q, r, l, xi);
	CHECK_MSG(max_diff(N * N, x, xi) < 1e-9 * fmax(1, fabs(x[0])), "X vs iteration: %.3g",
		  max_diff(N * N, x, xi));
	/* the closed loop A - BK is stable */
	for (int i = 0; i < N; i++)
		for (int j = 0; j < N; j++) {
			acl[i * N + j] = a[i * N + j];
			for (int t = 0; t < M; t++)
				acl[i * N + j] -= b[i * M + t] * k[t * N + j];
		}
	CHECK(lqg_radii(N, acl, rad) == 0);
	CHECK_MSG(rad[0] < 1, "closed-loop radius %.6g", rad[0]);
	/* the residual sees a wrong X */
	x[3] *= 1.01;
	CHECK(lqg_dare_residual(N, M, a, b, q, r, l, x) > 1e-5);
}

TEST(lqg_dare_refuses_unstabilisable)
{
	/* the unstable mode (2) is not reached by the input */
	double a[4] = {2, 0, 0, 0.5}, b[2] = {0, 1}, q[4] = {1, 0, 0, 1}, r = 1, x[4];
	char why[256] = "";

	CHECK(lqg_dare(2, 1, a, b, q, &r, NULL, x, NULL, why, sizeof(why)) == -EDOM);
	CHECK_MSG(strstr(why, "SB02OD") != NULL, "why: %s", why);
}

TEST(lqg_kalman_matches_iterated_filter)
{
	enum { N = 4, P = 2 };
	/* two 11 and 34 Hz oscillators at 10 ms, one position measured each, plus a blend */
	double a[N * N] = {0}, c[P * N] = {1, 0, 0.2, 0, 0, 0, 1, 0};
	double w[N * N] = {0}, v[P * P] = {1e-6, 0, 0, 4e-6};
	double pm[N * N], s[P * P], mg[N * P], pi[N * N] = {0}, at[N * N], ct[N * P];
	double hz[2] = {11, 34};
	char why[256];

	for (int o = 0; o < 2; o++) {
		double wn = 2 * M_PI * hz[o], z = 0.02, t = 0.01, wd = wn * sqrt(1 - z * z);
		double ex = exp(-z * wn * t), cs = cos(wd * t), sn = sin(wd * t);
		int i = 2 * o;
		a[i * N + i] = ex * (cs + z * wn / wd * sn);
		a[i * N + i + 1] = ex * sn / wd;
		a[(i + 1) * N + i] = -ex * wn * wn / wd * sn;
		a[(i + 1) * N + i + 1] = ex * (cs - z * wn / wd * sn);
		w[(i + 1) * N + i + 1] = 1e-2;
		w[i * N + i] = 1e-8;
	}
	CHECK(lqg_kalman(N, P, a, c, w, v, pm, s, mg, why, sizeof(why)) == 0);
	/* the filter's own recursion, P <- A P A' - A P C' (C P C' + V)^-1 C P A' + W */
	for (int i = 0; i < N; i++)
		for (int j = 0; j < N; j++)
			at[i * N + j] = a[j * N + i];
	for (int i = 0; i < P; i++)
		for (int j = 0; j < N; j++)
			ct[j * P + i] = c[i * N + j];
	for (int it = 0; it < 20000; it++)
		riccati_step(N, P, at, ct, w, v, NULL, pi);
	{
		double big = 0;
		for (int i = 0; i < N * N; i++)
			big = fmax(big, fabs(pi[i]));
		CHECK_MSG(max_diff(N * N, pm, pi) < 1e-9 * big, "P vs iteration: %.3g of %.3g",
			  max_diff(N * N, pm, pi), big);
	}
	/* S = C P C' + V and M = P C' S^-1 from the iterated P */
	for (int i = 0; i < N; i++)
		for (int j = 0; j < P; j++) {
			double pc[P], sv[P * P], det, m = 0;
			for (int q = 0; q < P; q++) {
				pc[q] = 0;
				for (int t = 0; t < N; t++)
					pc[q] += pi[i * N + t] * c[q * N + t];
			}
			for (int p1 = 0; p1 < P; p1++)
				for (int p2 = 0; p2 < P; p2++) {
					sv[p1 * P + p2] = v[p1 * P + p2];
					for (int t = 0; t < N; t++)
						for (int u = 0; u < N; u++)
							sv[p1 * P + p2] += c[p1 * N + t] *
									   pi[t * N + u] *
									   c[p2 * N + u];
				}
			det = sv[0] * sv[3] - sv[1] * sv[2];
			m = j == 0 ? (pc[0] * sv[3] - pc[1] * sv[2]) / det
				   : (-pc[0] * sv[1] + pc[1] * sv[0]) / det;
			CHECK_NEAR(mg[i * P + j], m, 1e-8 * fmax(1, fabs(m)));
			if (i < P)
				CHECK_NEAR(s[i * P + j], sv[i * P + j], 1e-9 * sv[0]);
		}
}

TEST(lqg_radii_known)
{
	/* a rotation by 0.3 scaled by 0.9, and a real 0.5 */
	double a[9] = {0.9 * cos(0.3), -0.9 * sin(0.3), 0, 0.9 * sin(0.3), 0.9 * cos(0.3), 0,
		       0, 0, 0.5};
	double r[3];

	CHECK(lqg_radii(3, a, r) == 0);
	CHECK_NEAR(r[0], 0.9, 1e-14);
	CHECK_NEAR(r[1], 0.9, 1e-14);
	CHECK_NEAR(r[2], 0.5, 1e-14);
}
