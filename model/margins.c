/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * margins.c - the stability margins of a discrete loop at its plant
 * inputs (lqgdesign.h, lqg_margins_of): the loop broken at one input with
 * the other closed, its gain margins by the closed loop's eigenvalues, its
 * phase and delay margins and its disk margin from the frequency response
 * on the unit circle; and the disk margin of both inputs perturbed at
 * once.  Init only.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/jnum.h"
#include "model/lqgdesign.h"

#define MG_N	  LQG_CL_MAX
#define MG_POINTS 2400	 /* frequencies, log-spaced from MG_F0 to Nyquist */
#define MG_F0_HZ  1e-3	 /* the lowest */
#define MG_K_MAX  1000.0 /* gain margins beyond a factor of this are infinite */
#define MG_K_STEP 1.04	 /* the gain scan's step, before bisection */
#define MG_BISECT 40

/* The loop opened at the plant inputs: s+ = a s + b u_p, u_c = c s (no feedthrough). */
struct mg_sys {
	int n;
	double a[MG_N * MG_N], b[MG_N * LQG_NU], c[LQG_NU * MG_N];
};

/* x = (a)^-1 rhs for complex n x n @a (destroyed) and @m right-hand sides; 0 or -EDOM. */
static int csolve(int n, double complex *a, double complex *rhs, int m)
{
	for (int k = 0; k < n; k++) {
		int p = k;
		for (int i = k + 1; i < n; i++)
			if (cabs(a[i * n + k]) > cabs(a[p * n + k]))
				p = i;
		if (!(cabs(a[p * n + k]) > 0))
			return -EDOM;
		if (p != k) {
			for (int j = 0; j < n; j++) {
				double complex t = a[k * n + j];
				a[k * n + j] = a[p * n + j], a[p * n + j] = t;
			}
			for (int j = 0; j < m; j++) {
				double complex t = rhs[k * m + j];
				rhs[k * m + j] = rhs[p * m + j], rhs[p * m + j] = t;
			}
		}
		for (int i = k + 1; i < n; i++) {
			double complex f = a[i * n + k] / a[k * n + k];
			if (f == 0)
				continue;
			for (int j = k; j < n; j++)
				a[i * n + j] -= f * a[k * n + j];
			for (int j = 0; j < m; j++)
				rhs[i * m + j] -= f * rhs[k * m + j];
		}
	}
	for (int k = n - 1; k >= 0; k--)
		for (int j = 0; j < m; j++) {
			double complex s = rhs[k * m + j];
			for (int t = k + 1; t < n; t++)
				s -= a[k * n + t] * rhs[t * m + j];
			rhs[k * m + j] = s / a[k * n + k];
		}
	return 0;
}

/* G(z) = c (zI - a)^-1 b, 2 x 2, at z = e^{j w}, w in rad per tick. */
static int freq_resp(const struct mg_sys *s, double w, double complex g[4])
{
	static _Thread_local double complex za[MG_N * MG_N], x[MG_N * LQG_NU];
	double complex z = cexp(I * w);
	int n = s->n;

	for (int i = 0; i < n; i++) {
		for (int j = 0; j < n; j++)
			za[i * n + j] = (i == j ? z : 0) - s->a[i * n + j];
		for (int j = 0; j < LQG_NU; j++)
			x[i * LQG_NU + j] = s->b[i * LQG_NU + j];
	}
	if (csolve(n, za, x, LQG_NU))
		return -EDOM;
	for (int i = 0; i < LQG_NU; i++)
		for (int j = 0; j < LQG_NU; j++) {
			double complex v = 0;
			for (int t = 0; t < n; t++)
				v += s->c[i * n + t] * x[t * LQG_NU + j];
			g[i * LQG_NU + j] = v;
		}
	return 0;
}

/* Loop @i's gain, the loop broken at input i, the other closed: L = -(g_ii + g_ij g_ji / (1 -
 * g_jj)). */
static double complex loop_at(const double complex g[4], int i)
{
	int j = 1 - i;

	return -(g[i * 2 + i] + g[i * 2 + j] * g[j * 2 + i] / (1 - g[j * 2 + j]));
}

/* The largest pole radius of the loop closed with input @i scaled by @k. */
static int radius_with(const struct mg_sys *s, int i, double k, double *r)
{
	static _Thread_local double cl[MG_N * MG_N], radii[MG_N];
	int n = s->n, ret;

	for (int a = 0; a < n; a++)
		for (int b = 0; b < n; b++) {
			double v = s->a[a * n + b];
			for (int u = 0; u < LQG_NU; u++)
				v += s->b[a * LQG_NU + u] * (u == i ? k : 1) * s->c[u * n + b];
			cl[a * n + b] = v;
		}
	ret = lqg_radii(n, cl, radii);
	*r = radii[0];
	return ret;
}

/* The nearest gain factor from 1 towards @dir (> 1 up, < 1 down) at which the loop loses stability.
 */
static int gain_margin(const struct mg_sys *s, int i, int up, double *km)
{
	double lo = 1, hi = 0, r;
	int ret;

	for (double k = up ? MG_K_STEP : 1 / MG_K_STEP; up ? k <= MG_K_MAX : k >= 1 / MG_K_MAX;
	     k = up ? k * MG_K_STEP : k / MG_K_STEP) {
		ret = radius_with(s, i, k, &r);
		if (ret)
			return ret;
		if (!(r < 1)) {
			hi = k;
			break;
		}
		lo = k;
	}
	if (hi == 0) {
		*km = up ? INFINITY : 0;
		return 0;
	}
	for (int it = 0; it < MG_BISECT; it++) {
		double mid = sqrt(lo * hi);
		ret = radius_with(s, i, mid, &r);
		if (ret)
			return ret;
		if (r < 1)
			lo = mid;
		else
			hi = mid;
	}
	*km = sqrt(lo * hi);
	return 0;
}

/* The symmetric disk margin alpha's gain range and phase. */
static void disk_of(double alpha, double *lo, double *hi, double *deg)
{
	*lo = alpha < 2 ? (2 - alpha) / (2 + alpha) : 0;
	*hi = alpha < 2 ? (2 + alpha) / (2 - alpha) : INFINITY;
	*deg = 2 * atan(alpha / 2) * 180 / M_PI;
}

/* The largest singular value of the 2 x 2 complex @m. */
static double sigma_max(const double complex m[4])
{
	/* the eigenvalues of M^H M: a, b on its diagonal, c off it */
	double a = creal(conj(m[0]) * m[0] + conj(m[2]) * m[2]);
	double b = creal(conj(m[1]) * m[1] + conj(m[3]) * m[3]);
	double complex c = conj(m[0]) * m[1] + conj(m[2]) * m[3];
	double d = sqrt(fmax((a - b) * (a - b) / 4 + creal(c * conj(c)), 0));

	return sqrt(fmax((a + b) / 2 + d, 0));
}

int lqg_margins_of(struct lqg_margins *mg, const double *cl, int n, int no, double period_s,
		   const double *gam_o)
{
	static _Thread_local struct mg_sys s;
	double w_lo = 2 * M_PI * MG_F0_HZ * period_s, w_hi = M_PI * (1 - 1e-9);
	double complex g[4];
	double lmag_prev[2] = {NAN, NAN}, w_prev = 0, worst_s[2] = {0, 0}, worst_all = 0;
	int ret;

	memset(mg, 0, sizeof(*mg));
	if (n > MG_N || no > n || n - no < LQG_NU)
		return -EINVAL;
	/*
	 * @cl is the closed loop [x; p; v] with u_p = u_c; the commanded volts
	 * u_c are v's update (the rows of v+ = u).  Opening the loop at the
	 * plant's inputs: the plant's rows lose u_c's part, Gam_o u_c, and get
	 * u_p through Gam_o instead.
	 */
	s.n = n;
	memcpy(s.a, cl, sizeof(double) * (size_t)(n * n));
	memset(s.b, 0, sizeof(s.b));
	for (int u = 0; u < LQG_NU; u++)
		for (int j = 0; j < n; j++)
			s.c[u * n + j] = cl[(n - LQG_NU + u) * n + j];
	for (int i = 0; i < no; i++) {
		for (int j = 0; j < n; j++)
			for (int u = 0; u < LQG_NU; u++)
				s.a[i * n + j] -= gam_o[i * LQG_NU + u] * s.c[u * n + j];
		for (int u = 0; u < LQG_NU; u++)
			s.b[i * LQG_NU + u] = gam_o[i * LQG_NU + u];
	}
	for (int i = 0; i < LQG_NU; i++) {
		mg->in[i].pm_deg = INFINITY;
		mg->in[i].pm_hz = NAN;
		mg->in[i].delay_ticks = INFINITY;
		ret = gain_margin(&s, i, 1, &mg->in[i].gm_up);
		if (!ret)
			ret = gain_margin(&s, i, 0, &mg->in[i].gm_down);
		if (ret)
			return ret;
	}
	for (int p = 0; p < MG_POINTS; p++) {
		double w = w_lo * pow(w_hi / w_lo, (double)p / (MG_POINTS - 1));
		double complex sm[4];

		ret = freq_resp(&s, w, g);
		if (ret)
			return ret;
		for (int i = 0; i < LQG_NU; i++) {
			double complex l = loop_at(g, i);
			double lm = log(cabs(l));

			/* disk margin: |S - 1/2| = |(1 - L) / (2 (1 + L))| */
			if (cabs((1 - l) / (2 * (1 + l))) > worst_s[i])
				worst_s[i] = cabs((1 - l) / (2 * (1 + l)));
			/* a gain crossover between the last frequency and this one: bisect it */
			if (p > 0 && (lmag_prev[i] > 0) != (lm > 0)) {
				double a = w_prev, b = w;
				for (int it = 0; it < MG_BISECT; it++) {
					double mid = sqrt(a * b);
					double complex gm[4];
					if (freq_resp(&s, mid, gm))
						return -EDOM;
					if ((log(cabs(loop_at(gm, i))) > 0) == (lmag_prev[i] > 0))
						a = mid;
					else
						b = mid;
				}
				double wc = sqrt(a * b);
				double complex gm[4];
				if (freq_resp(&s, wc, gm))
					return -EDOM;
				double pm = M_PI - fabs(carg(loop_at(gm, i)));
				if (pm * 180 / M_PI < mg->in[i].pm_deg) {
					mg->in[i].pm_deg = pm * 180 / M_PI;
					mg->in[i].pm_hz = wc / (2 * M_PI * period_s);
				}
				/* a delay of d ticks turns the phase by w d: each crossover's own
				 */
				if (pm / wc < mg->in[i].delay_ticks)
					mg->in[i].delay_ticks = pm / wc;
			}
			lmag_prev[i] = lm;
		}
		/* both inputs at once: S = (I - G)^-1, and sigma_max(S - I / 2) */
		{
			double complex d = (1 - g[0]) * (1 - g[3]) - g[1] * g[2];
			sm[0] = (1 - g[3]) / d - 0.5;
			sm[1] = g[1] / d;
			sm[2] = g[2] / d;
			sm[3] = (1 - g[0]) / d - 0.5;
			double sv = sigma_max(sm);
			if (sv > worst_all)
				worst_all = sv;
		}
		w_prev = w;
	}
	for (int i = 0; i < LQG_NU; i++) {
		struct lqg_margin *m = &mg->in[i];
		m->disk_alpha = worst_s[i] > 0 ? 1 / worst_s[i] : INFINITY;
		disk_of(m->disk_alpha, &m->disk_gain_lo, &m->disk_gain_hi, &m->disk_phase_deg);
	}
	mg->all.disk_alpha = worst_all > 0 ? 1 / worst_all : INFINITY;
	disk_of(mg->all.disk_alpha, &mg->all.disk_gain_lo, &mg->all.disk_gain_hi,
		&mg->all.disk_phase_deg);
	mg->valid = true;
	return 0;
}

static json_t *margin_json(const struct lqg_margin *m, bool disk_only)
{
	json_t *o = json_object();

	if (!disk_only) {
		json_object_set_new(o, "gain_down",
				    m->gm_down > 0 ? json_real(m->gm_down) : json_null());
		json_object_set_new(o, "gain_up", jnum(m->gm_up));
		json_object_set_new(o, "gain_down_dB",
				    m->gm_down > 0 ? json_real(-20 * log10(m->gm_down))
						   : json_null());
		json_object_set_new(o, "gain_up_dB", jnum(20 * log10(m->gm_up)));
		json_object_set_new(o, "phase_deg", jnum(m->pm_deg));
		json_object_set_new(o, "phase_hz", jnum(m->pm_hz));
		json_object_set_new(o, "delay_ticks", jnum(m->delay_ticks));
	}
	json_object_set_new(o, "disk", jnum(m->disk_alpha));
	json_object_set_new(o, "disk_gain",
			    json_pack("[o, o]", jnum(m->disk_gain_lo), jnum(m->disk_gain_hi)));
	json_object_set_new(o, "disk_phase_deg", jnum(m->disk_phase_deg));
	return o;
}

json_t *lqg_margins_json(const struct lqg_margins *mg)
{
	json_t *in;

	if (!mg->valid)
		return json_null();
	in = json_array();
	for (int i = 0; i < LQG_NU; i++)
		json_array_append_new(in, margin_json(&mg->in[i], false));
	return json_pack("{s:o, s:o}", "inputs", in, "both", margin_json(&mg->all, true));
}
