/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * metrics.c - step-response metrics (steady state, settling time,
 * overshoot) and error statistics on sampled arrays.  Pure maths: no I/O,
 * no allocation, so the same numbers come out of summary.json,
 * `flexrig report` and the tests.
 */
#include <errno.h>
#include <math.h>
#include <string.h>
#include <stdlib.h>

#include "model/metrics.h"

/* Below this |steady state| (or 2 % of the peak |y|) the steady state counts as zero. */
#define METRICS_ZERO_STEADY 1e-9

/*
 * metrics_step - step metrics of @y sampled at @t.
 *
 * steady_state: mean of the last ceil(10 % of n) samples (at least one).
 *
 * Everything else is judged on the move, y - y[0]: an experiment is
 * judged against where it started, so that an arm that was still turning
 * when it started (or had been left far from 0) is not "settled" because
 * 2 % of a large angle is a wide band.
 *
 * settling_time_s: the band is +/-2 % of the move |steady state - y[0]|
 * about the steady state.  When the move is ~0 - below 1e-9, or below 2 %
 * of the peak |y - y[0]|, i.e. inside the band the peak would give - the
 * response returns to where it started (a deflection, a move back) and a
 * band of 2 % of ~0 would be pure noise: the band is then +/-2 % of the
 * peak |y - y[0]| about the steady state.  The time is measured from t[0]
 * to the moment the response enters the band for the last time, linearly
 * interpolated between the last sample outside the band and the next one,
 * so it is accurate to well within one sample.  A response that never
 * leaves the band has settling time 0; one whose last sample is outside
 * has settled = false and settling time t[n-1] - t[0].
 *
 * overshoot_pct: the largest excursion beyond the steady state in the
 * direction of travel (from y[0] towards the steady state), as a
 * percentage of the move; 0 if there is none, and 0 when the move is ~0
 * (as above), where a percentage means nothing.  For a response that
 * starts at 0, as in the paper, the move is the steady state itself.
 *
 * Context: any.  Return: 0, or -EINVAL if n < 2 or an array is NULL.
 */
int metrics_step(const double *t, const double *y, size_t n, struct step_metrics *out)
{
	size_t k, last_out = n;
	double ss = 0, band, dir, move, peak = 0, ymax = 0;
	bool zero_ss;

	if (!t || !y || !out || n < 2)
		return -EINVAL;

	k = (size_t)ceil((double)n * METRICS_STEADY_FRACTION);
	if (k < 1)
		k = 1;
	for (size_t i = n - k; i < n; i++)
		ss += y[i];
	ss /= (double)k;

	move = ss - y[0];
	for (size_t i = 0; i < n; i++)
		if (fabs(y[i] - y[0]) > ymax)
			ymax = fabs(y[i] - y[0]);
	zero_ss = fabs(move) < METRICS_ZERO_STEADY || fabs(move) < METRICS_SETTLING_BAND * ymax;
	band = METRICS_SETTLING_BAND * (zero_ss ? ymax : fabs(move));

	for (size_t i = n; i-- > 0;) {
		if (fabs(y[i] - ss) > band) {
			last_out = i;
			break;
		}
	}

	out->steady_state = ss;
	out->settled = true;
	if (last_out == n) {
		out->settling_time_s = 0;
	} else if (last_out == n - 1) {
		out->settled = false;
		out->settling_time_s = t[n - 1] - t[0];
	} else {
		/* excess over the band: > 0 at last_out, <= 0 at the next sample */
		double e0 = fabs(y[last_out] - ss) - band;
		double e1 = fabs(y[last_out + 1] - ss) - band;
		double f = e0 / (e0 - e1);

		out->settling_time_s = t[last_out] + f * (t[last_out + 1] - t[last_out]) - t[0];
	}

	out->overshoot_pct = 0;
	if (zero_ss)
		return 0;
	dir = move;
	for (size_t i = 0; i < n; i++) {
		double beyond = dir > 0 ? y[i] - ss : ss - y[i];

		if (beyond > peak)
			peak = beyond;
	}
	out->overshoot_pct = peak / fabs(move) * 100.0;
	return 0;
}

/* metrics_max_abs - max |y|, 0 when n == 0.  Context: any. */
double metrics_max_abs(const double *y, size_t n)
{
	double m = 0;

	for (size_t i = 0; i < n; i++)
		if (fabs(y[i]) > m)
			m = fabs(y[i]);
	return m;
}

/* metrics_rms - sqrt(mean(y^2)), 0 when n == 0.  Context: any. */
double metrics_rms(const double *y, size_t n)
{
	double s = 0;

	if (n == 0)
		return 0;
	for (size_t i = 0; i < n; i++)
		s += y[i] * y[i];
	return sqrt(s / (double)n);
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/*
 * metrics_percentile - nearest rank: element ceil(p/100 * n) of the sorted
 * samples (1-based), clamped to [1, n].  Sorts @y in place.
 * Context: any.  Return: the value, or 0 when n == 0.
 */
double metrics_percentile(double *y, size_t n, double p)
{
	double r;
	size_t rank;

	if (n == 0)
		return 0;
	qsort(y, n, sizeof(*y), cmp_double);
	r = ceil(p * (double)n / 100.0); /* p * n first: exact for integer p, n */
	rank = r < 1 ? 1 : r > (double)n ? n : (size_t)r;
	return y[rank - 1];
}

const char *const metrics_estimation_columns[METRICS_EST_COLS] = {
    "innov_theta1_rad", "innov_theta2_rad", "innov_defl1_m",    "innov_defl2_m",
    "nis",              "true_tip1_rad",    "true_tip2_rad",    "est_tip1_rad",
    "est_tip2_rad",     "tip1_rad",         "tip2_rad",         "theta1_rad",
    "theta2_rad",       "model_theta1_rad", "model_theta2_rad",
};

/* RMS of a - b - c + d over the rows where it is a number (b, c, d may be NULL). */
static double rms4(const double *a, const double *b, const double *c, const double *d, size_t n,
		   size_t *used)
{
	double s = 0;
	size_t k = 0;

	for (size_t i = 0; a && i < n; i++) {
		double v = a[i] - (b ? b[i] : 0) - (c ? c[i] : 0) + (d ? d[i] : 0);
		if (isfinite(v))
			s += v * v, k++;
	}
	*used = k;
	return k ? sqrt(s / (double)k) : NAN;
}

void metrics_estimation(const double *const cols[METRICS_EST_COLS], size_t n,
			struct metrics_estimation *o)
{
	size_t used, k = 0;
	double nis = 0;

	memset(o, 0, sizeof(*o));
	for (int i = 0; i < 4; i++) {
		o->innov_rms[i] = rms4(cols[i], NULL, NULL, NULL, n, &used);
		o->have_estimate |= used > 0;
	}
	for (size_t i = 0; cols[4] && i < n; i++)
		if (isfinite(cols[4][i]))
			nis += cols[4][i], k++;
	o->nis_mean = k ? nis / (double)k : NAN;
	for (int j = 0; j < 2; j++) {
		const double *truth = cols[5 + j], *est = cols[7 + j], *tip = cols[9 + j];
		const double *hub = cols[11 + j], *mhub = cols[13 + j];

		o->tip_rms_rad[j] = rms4(est, truth, NULL, NULL, n, &used);
		o->obs_tip_rms_rad[j] = rms4(tip, truth, NULL, NULL, n, &used);
		o->have_truth |= used > 0;
		/* the copy's own tip: its hub angle plus its deflection, tip - hub */
		o->own_tip_rms_rad[j] =
		    tip && hub && mhub ? rms4(mhub, truth, hub, tip, n, &used) : NAN;
	}
}
