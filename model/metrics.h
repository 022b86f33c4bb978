/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * metrics.h - the paper's time-domain characterisation of a response
 * (§4: steady state, settling time, overshoot, peak deflection) and
 * error statistics.  Pure maths on arrays; shared by summary.json,
 * `flexrig report` and the tests.
 */
#ifndef FLEXRIG_METRICS_H
#define FLEXRIG_METRICS_H

#include <stdbool.h>
#include <stddef.h>

#define METRICS_SETTLING_BAND 0.02   /* 2 % band */
#define METRICS_STEADY_FRACTION 0.1  /* last 10 % of the record is the steady state */

struct step_metrics {
	double steady_state;  /* mean of the last 10 % of the record */
	double settling_time_s; /* last time outside +/-2 % of |steady state| about it, from t[0] */
	double overshoot_pct; /* peak beyond the steady state, % of |steady state| */
	bool settled;         /* false: the last sample is outside the band (settling_time_s
			       * is then the whole record, t[n-1] - t[0]) */
};

/*
 * metrics_step - step metrics of @y sampled at @t (n samples, ascending).
 * The settling band is 2 % of |steady state| (or of the peak |y| when the
 * steady state is ~0: below 1e-9 or below 2 % of the peak |y|; overshoot
 * is then 0).  Context: any.  Return: 0 or -EINVAL (n < 2).
 */
int metrics_step(const double *t, const double *y, size_t n, struct step_metrics *out);

/* max |y|.  Context: any. */
double metrics_max_abs(const double *y, size_t n);

/* sqrt(mean(y^2)).  Context: any. */
double metrics_rms(const double *y, size_t n);

/*
 * The Kalman estimate's statistics from a run's columns, in the order of
 * metrics_estimation_columns (run.csv's names): innovation RMS and mean
 * NIS where the estimator ran, and where the rig knew its truth the tip
 * angles' RMS error of the estimate, of the open-loop observer's tip
 * estimate (measured hub + its deflection) and of the observer's own tip
 * (its hub + its deflection).  NaN rows are skipped.
 */
#define METRICS_EST_COLS 15
extern const char *const metrics_estimation_columns[METRICS_EST_COLS];

struct metrics_estimation {
	bool have_estimate, have_truth;
	double innov_rms[4];       /* rad, rad, m, m */
	double nis_mean;           /* expected: 4, the measurements */
	double tip_rms_rad[2];     /* estimate - truth */
	double obs_tip_rms_rad[2]; /* the observer's tip estimate - truth */
	double own_tip_rms_rad[2]; /* the observer's own tip - truth */
};

/* metrics_estimation - the above from @cols (NULL = absent), n rows each.  Context: any. */
void metrics_estimation(const double *const cols[METRICS_EST_COLS], size_t n,
			struct metrics_estimation *o);

/*
 * metrics_percentile - the nearest-rank @p-th percentile (0..100) of @y:
 * the smallest value with at least p % of the samples at or below it.
 * Sorts @y in place.  Context: any.  Return: the value, or 0 when n == 0.
 */
double metrics_percentile(double *y, size_t n, double p);

#endif
