/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runmetrics.h - the characterisation of one run, from its run.csv: per
 * link, for the rig and for the model, the paper's §4 measures (steady
 * state, settling time, overshoot, peak gauge deflection, the first two
 * resonances of the deflection spectrum), and the observer's error.  The
 * maths is model/metrics.c and model/spectrum.c, the same code that
 * writes summary.json; this file only picks columns and the segment.
 * Shared by `flexrig report` and `flexrig sweep`.
 */
#ifndef FLEXRIG_RUNMETRICS_H
#define FLEXRIG_RUNMETRICS_H

#include <stdbool.h>
#include <stddef.h>

#include <jansson.h>

#include "hal/runcsv.h"
#include "model/metrics.h"
#include "model/spectrum.h"

#define RUNMETRICS_RES_MAX	2   /* resonances reported per link */
#define RUNMETRICS_FREE_MIN_S	1.0 /* shortest free decay the spectrum is taken over */
#define RUNMETRICS_ERR_WINDOW_S 0.5 /* observer error RMS over time, per window */
#define RUNMETRICS_WINDOWS_MAX	4096

enum { RM_RIG, RM_MODEL, RM_SIDES };
enum { RM_ERR_THETA1, RM_ERR_THETA2, RM_ERR_DEFL1, RM_ERR_DEFL2, RM_ERRS };

struct runmetrics_link {
	bool step_ok;		  /* the hub-angle column was there */
	struct step_metrics step; /* rad, s, % */
	double max_deflection_mm; /* NAN without a deflection column */
	int n_res;		  /* resonances found, 0..2 */
	double resonance_hz[RUNMETRICS_RES_MAX];
	double resonance_amp_mm[RUNMETRICS_RES_MAX];
	struct spectrum spec; /* of the gauge deflection, in m; owned */
};

struct runmetrics {
	size_t rows;
	double dt_s;   /* sample interval (median of t steps) */
	double t_s[2]; /* first and last sample */
	/* the spectrum's segment: the free decay after the last command change,
	 * or the whole record when that is shorter than RUNMETRICS_FREE_MIN_S */
	bool free_decay;
	double seg_t0_s;
	size_t seg_i0, seg_n;
	struct spectrum_opts sopts;
	struct runmetrics_link link[RM_SIDES][2];
	/* observer: rig - model, per signal: theta1, theta2 (rad), defl1, defl2 (m) */
	bool err_ok[RM_ERRS];
	double err_rms[RM_ERRS], err_max[RM_ERRS];
	int n_windows;
	double window_s;
	double *win_t_s;	  /* window centres, n_windows */
	double *win_rms[RM_ERRS]; /* RMS in each window */
};

#define RUNMETRICS_MODES_MAX 8	  /* coupled modes whose residual bands are reported */
#define RUNMETRICS_BAND_REL  0.15 /* a mode's band reaches at most this far from it, relative */

/*
 * The residual vibration after the move (docs/shaping.md): each rig
 * gauge's deflection over [t0_s, t1_s], from the first sample at which
 * both commands hold their final values (the end of the shaped move) to
 * the end of the record; its RMS about its mean, and the RMS of its part
 * in each coupled mode's band (spectrum_band_rms: Parseval on one
 * unwindowed FFT of the window).  Mode k's band runs from half way to
 * mode k-1 to half way to mode k+1, and at most RUNMETRICS_BAND_REL of
 * f_k either side.
 */
struct runmetrics_residual {
	bool ok;
	double t0_s, t1_s;
	size_t i0, n; /* rows of the window */
	int n_modes;
	double mode_hz[RUNMETRICS_MODES_MAX];
	double band_hz[RUNMETRICS_MODES_MAX][2];
	double rms_m[2]; /* per gauge, link 1 first */
	double mode_rms_m[2][RUNMETRICS_MODES_MAX];
};

/*
 * runmetrics_move_end_s - the time of the first row from which both
 * commands keep their last values; NAN without command columns.
 * Context: init.
 */
double runmetrics_move_end_s(const struct runcsv *csv);

/*
 * runmetrics_residual - @r over the window from @t0_s (NAN = the run's own
 * move end) to the end of @csv, in the bands of the @n_modes coupled modes
 * @mode_hz (ascending).  Context: init (allocates).
 * Return: 0, or -EINVAL (no gauge or time column, fewer than 16 rows in
 * the window) / -ENOMEM, with @err set.
 */
int runmetrics_residual(const struct runcsv *csv, const double *mode_hz, int n_modes, double t0_s,
			struct runmetrics_residual *r, char *err, size_t errlen);

/*
 * runmetrics_residual_json - the "residual" object of metrics.json (null
 * without a residual).  Context: init.
 * Return: a new reference, or NULL (out of memory).
 */
json_t *runmetrics_residual_json(const struct runmetrics_residual *r);

/*
 * runmetrics_compute - everything above from @csv (a loaded run.csv).
 * Columns that are missing leave their metrics NAN (step_ok false).
 * Context: init (allocates).  Return: 0, or -EINVAL (no t_s column,
 * fewer than 8 rows) / -ENOMEM, with @err set.
 */
int runmetrics_compute(const struct runcsv *csv, struct runmetrics *m, char *err, size_t errlen);

/*
 * runmetrics_json - the metrics.json object: {"rig": {"links": [...]},
 * "model": {...}, "observer": {...}, "method": {...}}.  Context: init.
 * Return: a new reference, or NULL (out of memory).
 */
json_t *runmetrics_json(const struct runmetrics *m);

/* runmetrics_free - release what compute allocated; safe on a zeroed struct.  Context: init. */
void runmetrics_free(struct runmetrics *m);

#endif
