/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fit.h - model parameters fitted to a recorded run: the observer replayed
 * over the whole record with candidate values of chosen config keys (and
 * the bridges' scales, which rescale the recorded deflections), the
 * weighted model-versus-rig error minimised by GSL's multifit_nlinear
 * (bounded through a logistic map), uncertainties from the Jacobian, and
 * a refusal when the record does not determine a parameter.
 * `flexrig fit` is a thin command around it (cli/cmd_fit.c); docs/fit.md.
 */
#ifndef FLEXRIG_FIT_H
#define FLEXRIG_FIT_H

#include <stdbool.h>
#include <stddef.h>

#include <jansson.h>

#include "analysis/runrec.h"
#include "config/cfg.h"
#include "model/model.h"

#define FIT_PARAMS_MAX 12
#define FIT_SIGNALS    4  /* theta1, theta2 (rad), defl1, defl2 (m) */
#define FIT_SEGS_MAX   16 /* runs fitted together (fit_append) */
/* the replay is the run's observer if it agrees to this, relative to each signal's peak */
#define FIT_REPLAY_REL_TOL 1e-8

/* fit_run's answer when the record does not determine the parameters */
#define FIT_NOT_IDENTIFIABLE 1

/* The signals compared, in residual order, as run.csv names them. */
extern const char *const fit_signal_names[FIT_SIGNALS];

struct fit_param {
	struct cfg_param key;
	char given[256]; /* as typed in --params */
	double lo, hi;	 /* bounds used: the key table's, or LO:HI */
	double x0;	 /* the run's value */
	double guess;	 /* a better start than x0, or NaN (fit_add_param: NaN) */
	double start;	 /* where the search starts: guess or x0, moved inside the bounds */
	double z0;	 /* the start's z (fit.c: the solver works on offsets from it) */
	double x;	 /* fitted */
	double sigma;	 /* 1 sigma, from the Jacobian at x; NaN on a bound */
	double col_norm; /* |d residuals / d ln x| at the start, RMS-normalised */
	bool at_bound;
	/* a quantity that may be absent (a friction): ending on a lower bound
	 * of 0, or within 2 sigma of it, is an answer (none resolved), not a
	 * reason to refuse (fit_add_param: false) */
	bool zero_ok;
	/* a bridge's scale (backend.bridges[i].m_per_V): the signal whose
	 * recorded deflection it rescales (fit_rig_gains), else -1 */
	int gauge;
};

/* The run as the fit reads it: one row per tick. */
struct fit_record {
	size_t n;		       /* ticks */
	double *cmd_V;		       /* n x 2, the volts the observer was stepped with */
	double *meas;		       /* n x FIT_SIGNALS, the rig's */
	double *model_csv;	       /* n x FIT_SIGNALS, run.csv's model columns (NaN: absent) */
	double theta0_rad[CFG_JOINTS]; /* the observer's start */
	double period_s;
	/* runs fitted together: segment i starts at tick seg_start[i], the
	 * observer put back at rest at seg_theta0[i] there (fit_append) */
	int nseg;
	size_t seg_start[FIT_SEGS_MAX];
	double seg_theta0[FIT_SEGS_MAX][CFG_JOINTS];
};

struct fit_opts {
	int max_iter;	      /* solver iterations, at most */
	double max_corr;      /* |correlation| above this: not identifiable */
	double max_rel_sigma; /* 1 sigma / scale above this: not identifiable */
	/* only the search weighted by the signals' RMS on the rig, not the one
	 * from the hub angles alone: the start is placed by other means
	 * (`flexrig commission`'s spectra) */
	bool one_search;
	/* called after each iteration with the mean squared weighted residual */
	void (*progress)(void *arg, int iter, double cost);
	void *arg;
};

struct fit {
	char dir[CFG_PATH_MAX];
	char name[CFG_NAME_MAX];
	struct cfg base; /* config.yaml (+ --set), with model.substeps fixed */
	struct fit_record rec;
	struct runrec recinfo; /* run.csv against summary.json: partial, and why */
	int np;
	struct fit_param p[FIT_PARAMS_MAX];
	double scale[FIT_SIGNALS]; /* residual divisors: the final weights (fit.c, reweight) */
	double rms_before[FIT_SIGNALS], rms_after[FIT_SIGNALS]; /* model - rig, SI */
	double cost_before, cost_after;				/* mean squared weighted residual */
	double replay_diff[FIT_SIGNALS]; /* max |replayed - run.csv's model|, SI */
	bool replay_ok;			 /* the replay is the run's observer to round-off */
	double corr[FIT_PARAMS_MAX][FIT_PARAMS_MAX];
	int iterations, evaluations, passes;
	double wall_s;
	char status[64];		/* "converged", "not identifiable", ... */
	char reason[1024];		/* why not identifiable, or the solver's complaint */
	double *out_before, *out_after; /* n x FIT_SIGNALS model outputs */
	struct model *m;		/* scratch for replays */
	struct cfg *trial;		/* scratch: base with candidate values */
};

/*
 * fit_load - DIR/config.yaml (with @n_over overrides) and DIR/run.csv,
 * checked against DIR/summary.json (runrec_load: a partial record is
 * fitted over what it holds, and f->recinfo says so).
 * Context: init.  Return: 0; -ENOENT / -errno: the run cannot be read;
 * -EINVAL: config.yaml does not load; -ENODATA: the record is empty,
 * lacks a column, skips ticks or holds a non-finite value.  @err says which.
 * On failure nothing stays allocated.
 */
int fit_load(struct fit *f, const char *dir, const struct cfg_override *over, int n_over, char *err,
	     size_t errlen);

/*
 * fit_append - another run of the same rig, DIR/run.csv, fitted together
 * with those loaded: its ticks follow theirs, and at its first tick the
 * replay puts the observer back at rest at its measured hub angles.  The
 * parameters are the first run's config's (DIR/config.yaml is not read:
 * a run of another file with the same rig is the caller's to ensure).
 * Call before fit_add_param.  Context: init.  Return: as fit_load; on
 * failure @f is as it was.
 */
int fit_append(struct fit *f, const char *dir, char *err, size_t errlen);

/*
 * fit_add_param - one parameter, "KEY" or "KEY=LO:HI" (bounds within the
 * key table's).  Context: init.  Return: 0, or -EINVAL with @err set.
 */
int fit_add_param(struct fit *f, const char *spec, char *err, size_t errlen);

/*
 * fit_param_vanished - @p may be absent (zero_ok) and the fit found none:
 * on its lower bound of 0, or within 2 sigma of it.  Context: any.
 */
bool fit_param_vanished(const struct fit_param *p);

/*
 * fit_rig_gains - the factor on each recorded signal at values @x (NULL:
 * the run's, all 1).  run.csv holds each gauge's volts times the run's
 * backend.bridges[i].m_per_V; a fitted m_per_V reads the same volts, so
 * gauge i's recorded deflection is scaled by x / the run's m_per_V before
 * it is compared with the model, whose outputs do not depend on it.
 * Every other signal's factor is 1.  Context: any.
 */
void fit_rig_gains(const struct fit *f, const double *x, double g[FIT_SIGNALS]);

/*
 * fit_misfit - each signal's sum of squares of @out (the model's, per
 * tick and signal) minus the record as fit_rig_gains at @x reads it, into
 * @ss, and its RMS over the record's ticks into @rms.  Context: any.
 */
void fit_misfit(const struct fit *f, const double *out, const double *x, double ss[FIT_SIGNALS],
		double rms[FIT_SIGNALS]);

/*
 * fit_replay - the observer over the record with parameter values @x
 * (NULL: the run's), exactly as daemon/loop.c steps it: started at the
 * measured hub angles at tick 0, rates and modes 0, stepped each tick
 * with that tick's commanded volts; outputs per tick into @out
 * (n x FIT_SIGNALS).  Context: init.  Return: 0, or -EDOM / -EINVAL
 * (the model refused the values, or diverged).
 */
int fit_replay(struct fit *f, const double *x, double *out);

/*
 * fit_run - fit, then judge identifiability and the uncertainties.
 * Context: init.  Return: 0 fitted; FIT_NOT_IDENTIFIABLE with the reason
 * in @err (and f->reason); -errno when the fit could not run.
 */
int fit_run(struct fit *f, const struct fit_opts *o, char *err, size_t errlen);

/* fit_json - fit.json's object.  Context: init.  Return: a new reference, or NULL (no memory). */
json_t *fit_json(const struct fit *f);

/*
 * fit_write - fit.json always; fit.yaml and fit.html (gnuplot) once
 * fitted, into @outdir.  Context: init.  Return: 0, -errno with @err set
 * when a file could not be written, or PAGE_NO_FIGURES (analysis/page.h:
 * gnuplot failed, fit.html has no figures; its error in @err).
 */
int fit_write(const struct fit *f, const char *outdir, char *err, size_t errlen);

void fit_free(struct fit *f);

/*
 * fit_corr_table - the estimates' correlation matrix as an HTML table on @h,
 * @digits decimals (fit.html, commission.html); nothing for fewer than two
 * parameters or more than a table's columns.  Context: init.
 */
void fit_corr_table(const struct fit *f, const char *title, int digits, FILE *h);

#endif
