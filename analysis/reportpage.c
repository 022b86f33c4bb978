/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * reportpage.c - a characterised run as report.html: the record's state,
 * the run's facts, the result tables (and the paper's, for its
 * experiment), the residual vibration, the figures, tracking, the
 * estimator, how the spectrum is read, the observer's error and the
 * kinematics, in one self-contained page (page.c).
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "analysis/page.h"
#include "analysis/report_internal.h"
#include "analysis/tables.h"
#include "config/errmsg.h"
#include "config/outfile.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

/* The closed loop's table: how each joint followed its setpoint. */
static void tracking_section(FILE *f, const struct report_run *r, const char *fig)
{
	static const char *const heads[] = {"joint",
					    "target (rad)",
					    "overshoot (%)",
					    "settling 2 % (s)",
					    "final error (mrad)",
					    "hub error RMS / max (mrad)",
					    "tip error RMS / max (mrad)"};
	struct table t;

	fputs("<h2>Closed loop: setpoint tracking</h2>\n", f);
	fputs("<p>", f);
	page_printf(f,
		    "Control: %s on the %s, from control: in config.yaml. Errors are "
		    "setpoint minus the hub angle, and minus the tip estimate (hub angle plus "
		    "the observer's tip deflection over the link length). Settling: from the "
		    "start of the setpoint's move to the last exit from ±2 %% of the move "
		    "about the target.",
		    r->cfg.control.type == CFG_CONTROL_LQR	? "LQR on the Kalman estimate"
		    : r->cfg.control.type == CFG_CONTROL_PLUGIN ? "a control plugin"
								: "PID per joint",
		    r->cfg.control.feedback == CFG_FEEDBACK_TIP ? "tip estimate" : "hub angle");
	fputs("</p>\n", f);
	table_init(&t, "Setpoint tracking", 7);
	table_heads(&t, heads);
	for (int j = 0; j < 2; j++) {
		const struct tracking_joint *q = &r->trk.j[j];
		int row = table_row(&t);

		table_set(&t, row, 0, "%d", j + 1);
		table_set(&t, row, 1, "%+.4f", q->target_rad);
		if (q->moved) {
			table_set(&t, row, 2, "%.2f", q->overshoot_pct);
			table_set(&t, row, 3, q->settled ? "%.3f" : "not settled (%.3f)",
				  q->settling_time_s);
		} else {
			table_set(&t, row, 2, "—");
			table_set(&t, row, 3, "— (held)");
		}
		table_set(&t, row, 4, "%.2f", 1e3 * q->final_error_rad);
		table_set(&t, row, 5, "%.2f / %.2f", 1e3 * q->hub_rms_rad, 1e3 * q->hub_max_rad);
		table_set(&t, row, 6, "%.2f / %.2f", 1e3 * q->tip_rms_rad, 1e3 * q->tip_max_rad);
	}
	table_html(&t, f);
	table_free(&t);
	if (fig)
		page_figure(f, fig, "setpoint tracking", "Setpoints, hub angles and tip estimates");
}

/* The Kalman filter: its innovation, and its tip angles against the sim's truth. */
static void estimator_section(FILE *f, const struct report_run *r)
{
	static const char *const heads[] = {"joint",
					    "innovation RMS, encoder (mrad)",
					    "innovation RMS, gauge (um)",
					    "tip angle error RMS: estimate (mrad)",
					    "open-loop tip estimate (mrad)",
					    "open-loop observer's own tip (mrad)"};
	const struct metrics_estimation *e = &r->est;
	struct table t;

	fputs("<h2>Estimator</h2>\n", f);
	if (e->have_estimate) {
		fputs("<p>", f);
		page_printf(
		    f,
		    "Steady-state Kalman filter on the observer model (estimator: in "
		    "config.yaml). Its normalised innovation squared averages %.3g against "
		    "an expected 4 (the measurements): below 4 the noise it assumes is larger "
		    "than the innovations show, above it smaller.",
		    e->nis_mean);
		fputs("</p>\n", f);
	}
	if (e->have_truth) {
		fputs("<p>", f);
		page_printf(f, "Tip angles against the simulated rig's own (which no sensor "
			       "sees): the estimate's, the open-loop tip estimate's (measured hub "
			       "angle plus the observer's deflection) and the open-loop observer's "
			       "own (its hub angle plus its deflection).");
		fputs("</p>\n", f);
	}
	table_init(&t, "Estimator", 6);
	table_heads(&t, heads);
	for (int j = 0; j < 2; j++) {
		int row = table_row(&t);

		table_set(&t, row, 0, "%d", j + 1);
		table_set(&t, row, 1, e->have_estimate ? "%.3f" : "—", 1e3 * e->innov_rms[j]);
		table_set(&t, row, 2, e->have_estimate ? "%.1f" : "—", 1e6 * e->innov_rms[2 + j]);
		table_set(&t, row, 3, e->have_estimate && e->have_truth ? "%.3f" : "—",
			  1e3 * e->tip_rms_rad[j]);
		table_set(&t, row, 4, e->have_truth ? "%.3f" : "—", 1e3 * e->obs_tip_rms_rad[j]);
		table_set(&t, row, 5, e->have_truth ? "%.3f" : "—", 1e3 * e->own_tip_rms_rad[j]);
	}
	table_html(&t, f);
	table_free(&t);
}

/* A gain factor and its dB, or "none" (none found within a factor of 1000). */
static void gain_cell(struct table *t, int row, int col, double k)
{
	if (k == 0 || isinf(k))
		table_set(t, row, col, "none");
	else
		table_set(t, row, col, "x%.3g (%+.2f dB)", k, 20 * log10(k));
}

/* The LQG's stability margins at the plant inputs, as designed (docs/closed-loop.md). */
void report_margins_section(FILE *f, const struct lqg_margins *mg)
{
	static const char *const heads[] = {"input",	    "gain down to", "gain up to",
					    "phase margin", "delay margin", "disk margin"};
	struct table t;

	fputs("<h2>Stability margins</h2>\n<p>", f);
	page_printf(f, "The whole LQG (Kalman filter and LQR) on the observer model, the loop "
		       "broken at one plant input (the DAC) with the other closed; the last row "
		       "perturbs both inputs at once (a disk margin bound).");
	fputs("</p>\n", f);
	table_init(&t, "Stability margins", 6);
	table_heads(&t, heads);
	for (int i = 0; i < LQG_NU; i++) {
		const struct lqg_margin *m = &mg->in[i];
		int row = table_row(&t);

		table_set(&t, row, 0, "joint %d", i + 1);
		gain_cell(&t, row, 1, m->gm_down);
		gain_cell(&t, row, 2, m->gm_up);
		if (isinf(m->pm_deg)) {
			table_set(&t, row, 3, "no crossover");
			table_set(&t, row, 4, "—");
		} else {
			table_set(&t, row, 3, "%.1f deg at %.2f Hz", m->pm_deg, m->pm_hz);
			table_set(&t, row, 4, "%.2f ticks", m->delay_ticks);
		}
		table_set(&t, row, 5, "%.3f (x%.3g to x%.3g, +/-%.1f deg)", m->disk_alpha,
			  m->disk_gain_lo, m->disk_gain_hi, m->disk_phase_deg);
	}
	{
		int row = table_row(&t);
		table_set(&t, row, 0, "both at once");
		for (int c = 1; c < 5; c++)
			table_set(&t, row, c, "—");
		table_set(&t, row, 5, "%.3f (x%.3g to x%.3g, +/-%.1f deg)", mg->all.disk_alpha,
			  mg->all.disk_gain_lo, mg->all.disk_gain_hi, mg->all.disk_phase_deg);
	}
	table_html(&t, f);
	table_free(&t);
}

static void fact(FILE *f, const char *k, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void fact(FILE *f, const char *k, const char *fmt, ...)
{
	char buf[2048];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(buf, sizeof(buf), fmt, ap);
	va_end(ap);
	fputs("<dt>", f);
	page_text(f, k);
	fputs("</dt><dd>", f);
	page_text(f, buf);
	fputs("</dd>\n", f);
}

static void profile_text(const struct cfg_profile *p, char *out, size_t len)
{
	switch (p->kind) {
	case CFG_PROFILE_ZERO:
		snprintf(out, len, "zero");
		break;
	case CFG_PROFILE_BANGBANG:
		snprintf(out, len, "bang-bang %+g V from %g s, %+g V from %g s, 0 V from %g s",
			 p->amplitude_V, p->start_s, -p->amplitude_V, p->switch_s, p->stop_s);
		break;
	case CFG_PROFILE_SEGMENTS:
		snprintf(out, len, "segments, %d points", p->n_points);
		break;
	case CFG_PROFILE_CSV:
		snprintf(out, len, "CSV %s", p->csv_path);
		break;
	case CFG_PROFILE_STEP:
		snprintf(out, len, "setpoint step to %+g rad at %g s", p->target_rad, p->start_s);
		break;
	case CFG_PROFILE_TRAPEZOID:
		snprintf(out, len,
			 "setpoint trapezoid to %+g rad from %g s over %g s (%g accelerating)",
			 p->target_rad, p->start_s, p->move_s, p->accel_fraction);
		break;
	case CFG_PROFILE_MINJERK:
		snprintf(out, len, "setpoint minimum-jerk move to %+g rad from %g s over %g s",
			 p->target_rad, p->start_s, p->move_s);
		break;
	}
}

static void shaper_text(const struct shaping *sh, char *out, size_t len)
{
	int n;

	if (sh->type == CFG_SHAPER_NONE) {
		snprintf(out, len, "none");
		return;
	}
	n = snprintf(out, len, "%s on mode %d (%.3f Hz, damping ratio %.4f), impulses",
		     cfg_shaper_type_name(sh->type), sh->mode, sh->hz, sh->zeta);
	for (int i = 0; i < sh->disc.n && n > 0 && (size_t)n < len; i++)
		n += snprintf(out + n, len - (size_t)n, " %.4f at %.3f s", sh->disc.amp[i],
			      sh->disc.t_s[i]);
}

static void facts(FILE *f, const struct report_run *r)
{
	const struct cfg *c = &r->cfg;
	char buf[CFG_PATH_MAX + 64];

	fputs("<dl class=\"facts\">\n", f);
	fact(f, "run directory", "%s", r->dir);
	fact(f, "experiment", "%s", r->csv.name[0] ? r->csv.name : "(unnamed)");
	fact(f, "config hash", "%016" PRIx64, r->csv.config_hash);
	fact(f, "started", "%s", r->csv.start_time[0] ? r->csv.start_time : "(unknown)");
	fact(f, "record", "%zu samples every %g ms, %.2f s to %.2f s", r->m.rows, r->m.dt_s * 1e3,
	     r->m.t_s[0], r->m.t_s[1]);
	if (r->cfg_ok) {
		fact(f, "backend", "%s, %s clock", cfg_backend_name(c->backend.type),
		     c->loop.clock == CFG_CLOCK_REAL ? "real" : "virtual");
		fact(f, "payload", "%g kg, %g kg m^2", c->rig.payload_mass_kg,
		     c->rig.payload_inertia_kgm2);
		fact(f, "flexural rigidity EI", "%g, %g N m^2",
		     c->rig.links[0].flexural_rigidity_Nm2, c->rig.links[1].flexural_rigidity_Nm2);
		fact(f, "drive gain", "%g, %g N m/V (viscous %g, %g N m s/rad)",
		     c->rig.drive[0].gain_Nm_per_V, c->rig.drive[1].gain_Nm_per_V,
		     c->rig.drive[0].viscous_Nms_per_rad, c->rig.drive[1].viscous_Nms_per_rad);
		profile_text(&c->profile[0], buf, sizeof(buf));
		fact(f, "joint 1 command", "%s", buf);
		profile_text(&c->profile[1], buf, sizeof(buf));
		fact(f, "joint 2 command", "%s", buf);
		shaper_text(&r->shaping, buf, sizeof(buf));
		fact(f, "input shaper", "%s", buf);
		fact(f, "model", "%d modes per link, %s stiffness, %s damping (zeta %g), %s",
		     c->model.modes_per_link,
		     c->model.stiffness == CFG_STIFFNESS_PAPER ? "paper (29)" : "consistent",
		     c->model.damping == CFG_DAMPING_PAPER ? "paper (30)" : "modal",
		     c->model.damping_ratio,
		     c->model.foreshortening == CFG_TRUE ? "foreshortening"
							 : "first-order kinematics");
		if (c->backend.type == CFG_BACKEND_SIM)
			fact(f, "simulated plant", "%d modes per link, %s",
			     c->backend.sim.modes_per_link,
			     c->backend.sim.foreshortening == CFG_TRUE ? "foreshortening"
								       : "first-order kinematics");
	} else {
		fact(f, "config.yaml", "not read: %s", r->cfg_err);
	}
	fputs("</dl>\n", f);
}

/* One row of the residual table: @label, then total and per-mode values. */
static void residual_row(FILE *f, const char *label, double total, const double *mode, int n,
			 bool ratio, int target)
{
	double scale = ratio ? 1 : 1e6; /* ratios as they are, deflections in um */
	char buf[64];

	fputs("<tr><td>", f);
	page_text(f, label);
	fputs("</td>", f);
	snprintf(buf, sizeof(buf), ratio ? "%.1fx" : "%.2f", total * scale);
	fprintf(f, "<td>%s</td>", isfinite(total) ? buf : "-");
	for (int k = 0; k < n; k++) {
		snprintf(buf, sizeof(buf), ratio ? "%.1fx" : "%.2f", mode[k] * scale);
		fprintf(f, k + 1 == target ? "<td><b>%s</b></td>" : "<td>%s</td>",
			isfinite(mode[k]) ? buf : "-");
	}
	fputs("</tr>\n", f);
}

static void residual_section(FILE *f, const struct report_run *r)
{
	const struct runmetrics_residual *a = &r->res, *b = &r->base_res;
	bool base = r->have_base && b->ok;
	char buf[512];

	if (!a->ok)
		return;
	fputs("<h2>Residual vibration after the move</h2>\n<p class=\"note\">", f);
	shaper_text(&r->shaping, buf, sizeof(buf));
	fprintf(f,
		"Rig gauge deflection from %.3f s (both commands at their final values) to "
		"%.3f s: RMS about the mean, and RMS in each coupled mode's band (Parseval "
		"on one unwindowed FFT; mode k's band runs half way to its neighbours, at "
		"most %.0f %% either side). Shaper: ",
		a->t0_s, a->t1_s, RUNMETRICS_BAND_REL * 100);
	page_text(f, buf);
	if (base) {
		shaper_text(&r->base_shaping, buf, sizeof(buf));
		fputs(". Baseline ", f);
		page_text(f, r->base_dir);
		fputs(", over the same window, shaper: ", f);
		page_text(f, buf);
	}
	fprintf(f, ". The targeted mode, %d, is in bold.</p>\n<table>\n<tr><th></th><th>all</th>",
		r->target_mode);
	for (int k = 0; k < a->n_modes; k++)
		fprintf(f, "<th>mode %d, %.2f Hz<br>[%.2f, %.2f) Hz</th>", k + 1, a->mode_hz[k],
			a->band_hz[k][0], a->band_hz[k][1]);
	fputs("</tr>\n", f);
	for (int j = 0; j < 2; j++) {
		char label[64];
		double ratio[RUNMETRICS_MODES_MAX];

		snprintf(label, sizeof(label), "gauge %d, this run (um)", j + 1);
		residual_row(f, label, a->rms_m[j], a->mode_rms_m[j], a->n_modes, false,
			     r->target_mode);
		if (!base)
			continue;
		snprintf(label, sizeof(label), "gauge %d, baseline (um)", j + 1);
		residual_row(f, label, b->rms_m[j], b->mode_rms_m[j], a->n_modes, false,
			     r->target_mode);
		for (int k = 0; k < a->n_modes; k++)
			ratio[k] = a->mode_rms_m[j][k] > 0
				       ? b->mode_rms_m[j][k] / a->mode_rms_m[j][k]
				       : NAN;
		snprintf(label, sizeof(label), "gauge %d, baseline / this run", j + 1);
		residual_row(f, label, a->rms_m[j] > 0 ? b->rms_m[j] / a->rms_m[j] : NAN, ratio,
			     a->n_modes, true, r->target_mode);
	}
	fputs("</table>\n", f);
}

static void spectrum_method(FILE *f, const struct runmetrics *m)
{
	const struct spectrum *s = &m->link[RM_RIG][0].spec;

	if (!s->amp)
		s = &m->link[RM_MODEL][0].spec;
	fputs("<h2>Spectrum: how the resonances are read</h2>\n<p class=\"note\">", f);
	if (m->free_decay)
		page_printf(
		    f,
		    "Signal: the gauge deflection over the free decay, from t = %.2f s "
		    "(the last change of either command) to the end: %zu samples at %g ms. "
		    "A bang-bang move's own harmonics would dominate a whole-record spectrum; "
		    "after the input stops the gauges ring at the system's resonances only. "
		    "Window: rectangular (the decay ends inside the record, so it needs none). ",
		    m->seg_t0_s, m->seg_n, m->dt_s * 1e3);
	else
		page_printf(f,
			    "Signal: the gauge deflection over the whole record (%zu samples at %g "
			    "ms; the input never stays constant for %.1f s, so there is no free "
			    "decay to take). Window: Hann. ",
			    m->seg_n, m->dt_s * 1e3, RUNMETRICS_FREE_MIN_S);
	page_printf(
	    f,
	    "Mean removed; zero-padded to %zu points (%d x the next power of two), a grid "
	    "of %.4f Hz. The record's true resolution is 1 / (%zu x %g ms) = %.3f Hz: the "
	    "padding interpolates, it does not resolve modes closer than that. "
	    "Peaks: local maxima of the unpadded spectrum at or above %g Hz that reach "
	    "%g %% of the largest and %g x the noise floor (the median amplitude), and stand "
	    "%g x above the valley towards higher ground; each is placed on the padded grid "
	    "by a parabola through the log amplitudes (Gaussian interpolation). The first "
	    "two, by frequency, are reported. A damped mode's spectral peak lies slightly "
	    "below its frequency (by 0.5 %% at a damping ratio of 0.1).",
	    s->nfft, m->sopts.pad_factor, s->df_hz, m->seg_n, m->dt_s * 1e3, s->resolution_hz,
	    m->sopts.fmin_hz, 100 * m->sopts.rel_threshold, m->sopts.min_snr,
	    m->sopts.min_prominence);
	fputs("</p>\n", f);
}

static void observer_tables(FILE *f, const struct runmetrics *m)
{
	struct table t;
	static const double scale[RM_ERRS] = {1e3, 1e3, 1e3, 1e3};
	static const char *const heads[] = {"", "hub angle 1 (mrad)", "hub angle 2 (mrad)",
					    "deflection 1 (mm)", "deflection 2 (mm)"};
	static const char *const win_heads[] = {"window (s)", "hub angle 1 (mrad)",
						"hub angle 2 (mrad)", "deflection 1 (mm)",
						"deflection 2 (mm)"};

	fputs("<h2>Observer error</h2>\n", f);
	table_init(&t, "Observer error, rig - model, over the whole record", 5);
	table_heads(&t, heads);
	for (int row = 0; row < 2; row++) {
		int r = table_row(&t);

		table_set(&t, r, 0, row == 0 ? "RMS" : "max |error|");
		for (int k = 0; k < RM_ERRS; k++) {
			double v = scale[k] * (row == 0 ? m->err_rms[k] : m->err_max[k]);

			if (isfinite(v))
				table_set(&t, r, 1 + k, k < 2 ? "%.3f" : "%.4f", v);
			else
				table_set(&t, r, 1 + k, "—");
		}
	}
	table_html(&t, f);
	table_free(&t);

	table_init(&t, "", 5);
	snprintf(t.title, sizeof(t.title), "Observer error over time: RMS in %g s windows",
		 m->window_s);
	table_heads(&t, win_heads);
	for (int w = 0; w < m->n_windows; w++) {
		int r = table_row(&t);

		table_set(&t, r, 0, "%.1f-%.1f", m->win_t_s[w] - 0.5 * m->window_s,
			  m->win_t_s[w] + 0.5 * m->window_s);
		for (int k = 0; k < RM_ERRS; k++) {
			double v = scale[k] * m->win_rms[k][w];

			if (isfinite(v))
				table_set(&t, r, 1 + k, k < 2 ? "%.3f" : "%.4f", v);
			else
				table_set(&t, r, 1 + k, "—");
		}
	}
	table_html(&t, f);
	table_free(&t);
}

static void kinematics_section(FILE *f, const struct report_run *r)
{
	static const char *const heads[] = {"observer kinematics", "hub angle 1 (mrad)",
					    "hub angle 2 (mrad)", "deflection 1 (mm)",
					    "deflection 2 (mm)"};
	const struct report_kinematics *k = &r->kin;
	struct table t;

	if (!k->ok)
		return;
	fputs("<h2>Kinematics: axial foreshortening</h2>\n<p class=\"note\">", f);
	page_printf(f, "The observer ran with %s (model.foreshortening: %s)",
		    k->obs_fs ? "each link shortening along its axis as it bends"
			      : "first-order kinematics",
		    k->obs_fs ? "true" : "false");
	if (k->plant_fs >= 0)
		page_printf(f, ", the simulated rig's plant %s (backend.sim.foreshortening: %s)",
			    k->plant_fs ? "with it" : "without it", k->plant_fs ? "true" : "false");
	page_printf(f,
		    ". Replayed over the record with the run's commands%s, and again %s, the "
		    "two observers' hub angles differ by up to %.2f and %.2f mrad during the "
		    "move (to %.2f s) and %.2f and %.2f mrad over the record, their gauge "
		    "deflections by up to %.3f and %.3f mm during the move. Rig - model, "
		    "RMS over the record (docs/model.md):",
		    k->replay_ok ? " (the replay as run is the run's observer)"
				 : " (the replay as run differs from run.csv's observer)",
		    k->obs_fs ? "without foreshortening" : "with it", k->diff_move[0] * 1e3,
		    k->diff_move[1] * 1e3, k->move_end_s, k->diff_all[0] * 1e3,
		    k->diff_all[1] * 1e3, k->diff_move[2] * 1e3, k->diff_move[3] * 1e3);
	fputs("</p>\n", f);
	table_init(&t, "Observer error, rig - model, RMS, with either kinematics", 5);
	table_heads(&t, heads);
	for (int w = 0; w < 2; w++) { /* with foreshortening, then without */
		bool as_run = (w == 0) == k->obs_fs;
		const double *e = k->rms[as_run ? 0 : 1]; /* rms[0]: the run's own */
		int row = table_row(&t);

		table_set(&t, row, 0, "%s%s", w == 0 ? "foreshortening" : "first order",
			  as_run ? " (as run)" : "");
		for (int s = 0; s < 4; s++)
			table_set(&t, row, 1 + s, s < 2 ? "%.3f" : "%.4f", e[s] * 1e3);
	}
	table_html(&t, f);
	table_free(&t);
}

static void paper_section(FILE *f, const struct report_run *r)
{
	struct tables_entry e = {.label = "", .m = &r->m, .paper = r->paper};
	struct table t;

	fputs("<h2>Against the paper</h2>\n<p class=\"note\">", f);
	page_printf(f,
		    "This run is the paper's experiment with a %g kg payload (Khairudin et al. "
		    "2013, §4): Table 1's rig, bang-bang inputs of 0.15 V and 0.03 V, 5 s at "
		    "10 ms. The paper's values are as printed; its Table 3 frequencies sit on the "
		    "0.098 Hz grid of a 1024-point FFT of the 5 s record, whose true resolution is "
		    "0.2 Hz. docs/reproduction.md explains the differences.",
		    r->paper->payload_kg);
	fputs("</p>\n", f);
	tables_steady(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table2(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table3(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
	tables_table4(&t, &e, 1, NULL);
	table_html(&t, f);
	table_free(&t);
}

/* The paper's figure numbers for this payload: angles, deflections, spectra, error. */
static const int *paper_figs(const struct paper_case *p)
{
	static const int figs[PAPER_CASES][4] = {{5, 6, 7, 14}, {8, 10, 12, 15}, {9, 11, 13, 16}};

	return p ? figs[p - paper_cases] : NULL;
}

static void caption(char *out, size_t len, const int *figs, int which, const char *text)
{
	if (figs)
		snprintf(out, len, "%s (the paper's Fig. %d).", text, figs[which]);
	else
		snprintf(out, len, "%s.", text);
}

/* The figures of one page: drawn by gnuplot, or why not. */
struct drawn {
	struct plot p;
	int idx[FIG_N];	     /* report_figures' indices into p */
	int plot_ret;	     /* plot_begin's or plot_run's: 0 drawn */
	int keep_ret;	     /* plot_keep's with --figures: 0 kept (or not asked) */
	char plot_err[1024]; /* gnuplot's error, with plot_ret */
	char keep_err[CFG_PATH_MAX + 128];
};

/* The figures' script written and run, and with @keep the figures kept beside the run. */
static void draw(struct drawn *d, const struct report_run *r, bool keep)
{
	d->plot_ret = plot_begin(&d->p, d->plot_err, sizeof(d->plot_err));
	if (d->plot_ret)
		return;
	report_figures(&d->p, r, d->idx);
	d->plot_ret = plot_run(&d->p, d->plot_err, sizeof(d->plot_err));
	if (!d->plot_ret && keep)
		d->keep_ret = plot_keep(&d->p, r->dir, d->keep_err, sizeof(d->keep_err));
}

/* Figure @i's SVG file. */
static const char *fig_path(const struct drawn *d, enum report_fig i)
{
	return d->p.path[d->idx[i]];
}

/* "Figures": each figure embedded with its caption, or why there are none. */
static void figures_section(FILE *f, const struct report_run *r, const struct drawn *d)
{
	const int *figs = paper_figs(r->paper);
	char cap[512];

	fputs("<h2>Figures</h2>\n", f);
	if (d->plot_ret) {
		page_no_figures(f, d->plot_err);
		return;
	}
	page_figure(f, fig_path(d, FIG_INPUT), "motor commands",
		    "Motor commands, as run (the paper's Fig. 4 is not in its text)");
	caption(cap, sizeof(cap), figs, 0, "Hub angles, rig and model");
	page_figure(f, fig_path(d, FIG_ANGLES), "hub angles", cap);
	caption(cap, sizeof(cap), figs, 1, "Deflections at the strain gauges, rig and model");
	page_figure(f, fig_path(d, FIG_DEFL), "gauge deflections", cap);
	caption(cap, sizeof(cap), figs, 2,
		"Amplitude spectra of the gauge deflections, resonances marked");
	page_figure(f, fig_path(d, FIG_SPECTRA), "deflection spectra", cap);
	caption(cap, sizeof(cap), figs, 3, "Model minus rig");
	page_figure(f, fig_path(d, FIG_ERROR), "model minus rig", cap);
}

/* The page's sections, in order, between page_open and page_finish. */
static void sections(FILE *f, const struct report_run *r, const struct drawn *d)
{
	struct table t;

	runrec_page(f, &r->rec);
	facts(f, r);
	fputs("<h2>Results</h2>\n", f);
	tables_characterisation(&t, &r->m, report_rig_label(r));
	table_html(&t, f);
	table_free(&t);
	if (r->paper)
		paper_section(f, r);
	residual_section(f, r);
	figures_section(f, r, d);
	if (r->trk.ok)
		tracking_section(f, r, d->plot_ret ? NULL : fig_path(d, FIG_TRACK));
	if (r->est.have_estimate || r->est.have_truth)
		estimator_section(f, r);
	if (r->margins.valid)
		report_margins_section(f, &r->margins);
	spectrum_method(f, &r->m);
	observer_tables(f, &r->m);
	kinematics_section(f, r);
}

int report_page_text(const struct report_run *r, bool keep_figures, char **html, size_t *len,
		     char *err, size_t errlen)
{
	struct drawn d = {.keep_ret = 0};
	FILE *f;
	int ret;

	*html = NULL;
	*len = 0;
	draw(&d, r, keep_figures);
	if (d.plot_ret == -ENOMEM || d.keep_ret == -ENOMEM) { /* not "no figures": no page */
		plot_end(&d.p);
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	f = page_open(html, len, err, errlen, "flexrig report: %s",
		      r->csv.name[0] ? r->csv.name : r->dir);
	if (!f) {
		plot_end(&d.p);
		return -ENOMEM;
	}
	sections(f, r, &d);
	plot_end(&d.p);
	ret = page_finish(f, html, len,
			  "Written by flexrig report " FLEXRIG_VERSION
			  " from run.csv and config.yaml; the numbers are also in metrics.json.",
			  err, errlen);
	if (ret)
		return ret;
	if (d.keep_ret) {
		errmsg(err, errlen, "%s", d.keep_err);
		return d.keep_ret;
	}
	if (d.plot_ret) {
		errmsg(err, errlen, "%s", d.plot_err);
		return PAGE_NO_FIGURES;
	}
	return 0;
}

int report_write_page_text(const struct report_run *r, const char *html, size_t len, char *err,
			   size_t errlen)
{
	char path[CFG_PATH_MAX + 32];

	snprintf(path, sizeof(path), "%s/report.html", r->dir);
	return outfile_write(path, html, len, err, errlen);
}
