/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * report.h - one run directory read back and characterised: run.csv and
 * config.yaml in, metrics.json and a self-contained report.html out.
 * `flexrig report` is a thin command around it; `flexrig sweep` uses it
 * for each of its runs.  report.c loads and computes, reportjson.c makes
 * metrics.json, reportpage.c report.html (its figures: reportfigs.c).
 */
#ifndef FLEXRIG_REPORT_H
#define FLEXRIG_REPORT_H

#include <stdbool.h>

#include "analysis/paper.h"
#include "analysis/runmetrics.h"
#include "analysis/runrec.h"
#include "analysis/tracking.h"
#include "config/cfg.h"
#include "hal/runcsv.h"
#include "model/lqgdesign.h"
#include "model/metrics.h"
#include "model/shaping.h"

/*
 * The observer replayed over the record with both kinematics (fit_replay):
 * as it ran, and with model.foreshortening the other way (docs/model.md).
 */
struct report_kinematics {
	bool ok;	   /* both replays ran; else the section is left out */
	bool obs_fs;	   /* the run's observer had foreshortening */
	int plant_fs;	   /* the sim plant's: 1, 0; -1 = not the sim backend */
	bool replay_ok;	   /* the replay as run is run.csv's observer to round-off */
	double move_end_s; /* the move: up to the last change of either command */
	/* rig - model RMS: [as run, other][theta1, theta2 (rad), defl1, defl2 (m)] */
	double rms[2][4];
	/* max |as run - other|: during the move, and over the record */
	double diff_move[4], diff_all[4];
};

struct report_run {
	char dir[CFG_PATH_MAX];
	struct runcsv csv;
	struct runrec rec; /* run.csv against summary.json: partial, and why */
	struct cfg cfg;
	bool cfg_ok; /* config.yaml loaded; else cfg_err says why */
	char cfg_err[CFG_ERR_MAX];
	struct runmetrics m;
	const struct paper_case *paper; /* the paper case this run reproduces, or NULL */
	struct tracking trk;		/* closed-loop runs: setpoint tracking (trk.ok) */
	struct metrics_estimation est;	/* the Kalman filter's statistics, the truth's (sim) */
	struct lqg_margins margins; /* the LQR's, designed from config.yaml (valid false: none) */
	/* residual vibration after the move (docs/shaping.md) */
	struct shaping shaping;		/* designed from config.yaml; type none without it */
	int target_mode;		/* 1-based: the shaper's, else the baseline's, else 1 */
	struct runmetrics_residual res; /* ok false if it could not be computed */
	bool have_base;			/* report_set_baseline was called */
	char base_dir[CFG_PATH_MAX];
	struct shaping base_shaping;
	struct runmetrics_residual base_res; /* the baseline's, over the same window as res */
	struct report_kinematics kin;
};

/*
 * report_load - read DIR/run.csv (required; checked against summary.json
 * by runrec_load: a partial record is flagged in @r->rec, and said so on
 * the page and in metrics.json) and DIR/config.yaml (without it the page
 * says so and has no paper tables), and compute the metrics.  Running out
 * of memory on the way fails it (-ENOMEM, @err "FILE: out of memory"):
 * a section left out for want of memory would not say so.
 * Context: init.  Return: 0, or -errno with @err set.
 */
int report_load(struct report_run *r, const char *dir, char *err, size_t errlen);

/*
 * report_set_baseline - compare @r's residual vibration with run @b's
 * (unshaped, say): both over the same window, from the later of the two
 * moves' ends to the end of @r's record, in the bands of @r's model modes.
 * Context: init.  Return: 0 or -errno with @err set.
 */
int report_set_baseline(struct report_run *r, const struct report_run *b, char *err, size_t errlen);

/* report_json - the whole metrics.json object.  Context: init.  Return: new ref or NULL. */
json_t *report_json(const struct report_run *r);

/*
 * report_metrics_text - metrics.json's text (report_json, indented) into
 * *@text / *@len, for report_write_metrics_text; the caller frees *@text.
 * Context: init.  Return: 0, or -ENOMEM with @err "DIR/metrics.json: out
 * of memory" (then there is no text: nothing of it was lost unsaid).
 */
int report_metrics_text(const struct report_run *r, char **text, size_t *len, char *err,
			size_t errlen);

/*
 * report_write_metrics_text - @text as DIR/metrics.json, atomically
 * (outfile_write).  Context: init.  Return: 0 or -errno with @err set.
 */
int report_write_metrics_text(const struct report_run *r, const char *text, size_t len, char *err,
			      size_t errlen);

/* report_write_metrics - both of the above.  Context: init.  Return: 0 or -errno. */
int report_write_metrics(const struct report_run *r, char *err, size_t errlen);

/*
 * report_page_text - report.html's text into *@html / *@len (the caller
 * frees *@html), figures by gnuplot, embedded; with @keep_figures each
 * figure is also written as DIR/figure-NAME.svg.  If gnuplot cannot run,
 * the page is made all the same, without figures.  Out of memory anywhere
 * on the way (the page, a table, the gnuplot script) makes no page.
 * Context: init.
 * Return: 0; PAGE_NO_FIGURES (gnuplot's error in @err) or the -errno of a
 * figure's copy, with the page made; or -ENOMEM with @err "out of memory"
 * and *@html NULL.
 */
int report_page_text(const struct report_run *r, bool keep_figures, char **html, size_t *len,
		     char *err, size_t errlen);

/*
 * report_write_page_text - @html as DIR/report.html, atomically
 * (outfile_write).  Context: init.  Return: 0 or -errno with @err set.
 */
int report_write_page_text(const struct report_run *r, const char *html, size_t len, char *err,
			   size_t errlen);

/* report_rig_label - "rig (simulated)" for the sim backend, else "rig".  Context: any. */
const char *report_rig_label(const struct report_run *r);

void report_free(struct report_run *r);

/*
 * report_margins_section - @mg as a page's "Stability margins" section: a
 * table of each plant input's gain, phase, delay and disk margins and the
 * disk margin of both at once (report.html, commission.html).
 */
void report_margins_section(FILE *f, const struct lqg_margins *mg);

#endif
