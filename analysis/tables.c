/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tables.c - characterisation and comparison tables.  Every comparison
 * row is (value, link, quantity): flexrig's model beside the paper's
 * simulation, flexrig's rig beside the paper's experiment, each with
 * (ours - paper) / |paper| in per cent.
 */
#include <math.h>
#include <string.h>

#include "analysis/tables.h"

/* What a comparison row shows. */
enum qty { Q_STEADY, Q_SETTLING, Q_OVERSHOOT, Q_MODE1, Q_MODE2, Q_MAXDEFL };

static const struct {
	const char *name;
	int fmt;  /* decimals of ours */
	int pfmt; /* of the paper's, at its own precision */
} qtys[] = {
    [Q_STEADY] = {"steady state (rad)", 3, 2}, [Q_SETTLING] = {"settling time (s)", 3, 2},
    [Q_OVERSHOOT] = {"overshoot (%)", 2, 2},   [Q_MODE1] = {"mode 1 (Hz)", 2, 1},
    [Q_MODE2] = {"mode 2 (Hz)", 2, 1},	       [Q_MAXDEFL] = {"max deflection (mm)", 2, 1},
};

static double ours(const struct runmetrics *m, int side, int link, enum qty q)
{
	const struct runmetrics_link *lk = &m->link[side][link];

	switch (q) {
	case Q_STEADY:
		return lk->step.steady_state;
	case Q_SETTLING:
		return lk->step.settling_time_s;
	case Q_OVERSHOOT:
		return lk->step.overshoot_pct;
	case Q_MODE1:
		return lk->resonance_hz[0];
	case Q_MODE2:
		return lk->resonance_hz[1];
	case Q_MAXDEFL:
		return lk->max_deflection_mm;
	}
	return NAN;
}

/* @which: 0 = simulation, 1 = experiment */
static double theirs(const struct paper_case *p, int link, enum qty q, int which)
{
	if (!p)
		return NAN;
	switch (q) {
	case Q_STEADY:
		return p->steady_state_rad[link][which];
	case Q_SETTLING:
		return p->settling_time_s[link][which];
	case Q_OVERSHOOT:
		return p->overshoot_pct[link][which];
	case Q_MODE1:
		return p->mode_hz[link][0][which];
	case Q_MODE2:
		return p->mode_hz[link][1][which];
	case Q_MAXDEFL:
		return p->max_deflection_mm[link][which];
	}
	return NAN;
}

/* The hub angle is still outside its band at the end of the record. */
static bool unsettled(const struct runmetrics *m, int side, int link)
{
	const struct runmetrics_link *lk = &m->link[side][link];

	return lk->step_ok && !lk->step.settled;
}

static void num(struct table *t, int r, int c, int decimals, double v)
{
	if (isfinite(v))
		table_set(t, r, c, "%.*f", decimals, v);
	else
		table_set(t, r, c, "—");
}

static void diff(struct table *t, int r, int c, double a, double b)
{
	double d = paper_diff_pct(a, b);

	if (isfinite(d))
		table_set(t, r, c, "%+.*f %%", fabs(d) < 9.95 ? 1 : 0, d);
	else
		table_set(t, r, c, "—");
}

static void compare(struct table *t, const char *title, const struct tables_entry *e, int n,
		    const char *value_head, const enum qty *q, int nq)
{
	bool has_paper = false;
	int c0 = value_head ? 1 : 0, nc;

	for (int i = 0; i < n; i++)
		has_paper |= e[i].paper != NULL;
	nc = c0 + 2 + (has_paper ? 6 : 2);
	table_init(t, title, nc);
	if (value_head)
		table_head(t, 0, value_head);
	table_head(t, c0, "link");
	table_head(t, c0 + 1, "quantity");
	if (has_paper) {
		table_head(t, c0 + 2, "flexrig model");
		table_head(t, c0 + 3, "paper sim");
		table_head(t, c0 + 4, "Δ");
		table_head(t, c0 + 5, "flexrig rig");
		table_head(t, c0 + 6, "paper exp");
		table_head(t, c0 + 7, "Δ");
	} else {
		table_head(t, c0 + 2, "flexrig model");
		table_head(t, c0 + 3, "flexrig rig");
	}
	for (int i = 0; i < n; i++) {
		for (int j = 0; j < 2; j++) {
			for (int k = 0; k < nq; k++) {
				int r = table_row(t);
				double mo = ours(e[i].m, RM_MODEL, j, q[k]);
				double ri = ours(e[i].m, RM_RIG, j, q[k]);

				if (r < 0)
					return;
				if (value_head)
					table_set(t, r, 0, "%s",
						  j == 0 && k == 0 ? e[i].label : "");
				table_set(t, r, c0, "%s",
					  k == 0 ? (j == 0 ? "link 1" : "link 2") : "");
				table_set(t, r, c0 + 1, "%s", qtys[q[k]].name);
				/* a response that never settles has no settling time to compare */
				if (q[k] == Q_SETTLING && unsettled(e[i].m, RM_MODEL, j))
					mo = NAN;
				if (q[k] == Q_SETTLING && unsettled(e[i].m, RM_RIG, j))
					ri = NAN;
				if (has_paper) {
					double ps = theirs(e[i].paper, j, q[k], 0);
					double pe = theirs(e[i].paper, j, q[k], 1);

					num(t, r, c0 + 2, qtys[q[k]].fmt, mo);
					num(t, r, c0 + 3, qtys[q[k]].pfmt, ps);
					diff(t, r, c0 + 4, mo, ps);
					num(t, r, c0 + 5, qtys[q[k]].fmt, ri);
					num(t, r, c0 + 6, qtys[q[k]].pfmt, pe);
					diff(t, r, c0 + 7, ri, pe);
				} else {
					num(t, r, c0 + 2, qtys[q[k]].fmt, mo);
					num(t, r, c0 + 3, qtys[q[k]].fmt, ri);
				}
				if (q[k] == Q_SETTLING) {
					if (unsettled(e[i].m, RM_MODEL, j))
						table_set(t, r, c0 + 2, "not settled");
					if (unsettled(e[i].m, RM_RIG, j))
						table_set(t, r, c0 + (has_paper ? 5 : 3),
							  "not settled");
				}
			}
		}
	}
	if (has_paper)
		snprintf(
		    t->note, sizeof(t->note),
		    "Δ = (flexrig - paper) / |paper|.  flexrig's model is compared with the "
		    "paper's simulation, flexrig's rig with the paper's experiment.  A large Δ "
		    "measures the paper against itself (its Table 1 contradicts itself, its rig "
		    "has friction it does not give: docs/paper-errata.md, docs/reproduction.md); "
		    "flexrig's own accuracy is model against rig.  — : not found (a resonance) "
		    "or not settled within the record.");
}

void tables_steady(struct table *t, const struct tables_entry *e, int n, const char *value_head)
{
	static const enum qty q[] = {Q_STEADY};

	compare(t, "Steady-state hub angles (paper §4.1-§4.2)", e, n, value_head, q, 1);
}

void tables_table2(struct table *t, const struct tables_entry *e, int n, const char *value_head)
{
	static const enum qty q[] = {Q_SETTLING, Q_OVERSHOOT};

	compare(t, "Table 2: settling time (2 % band) and overshoot of the hub angles", e, n,
		value_head, q, 2);
}

void tables_table3(struct table *t, const struct tables_entry *e, int n, const char *value_head)
{
	static const enum qty q[] = {Q_MODE1, Q_MODE2};

	compare(t, "Table 3: resonance frequencies of the gauge deflections", e, n, value_head, q,
		2);
}

void tables_table4(struct table *t, const struct tables_entry *e, int n, const char *value_head)
{
	static const enum qty q[] = {Q_MAXDEFL};

	compare(t, "Table 4: maximum gauge deflection", e, n, value_head, q, 1);
}

void tables_characterisation(struct table *t, const struct runmetrics *m, const char *rig_label)
{
	static const enum qty q[] = {Q_STEADY,	Q_SETTLING, Q_OVERSHOOT,
				     Q_MAXDEFL, Q_MODE1,    Q_MODE2};
	char h[TABLE_CELL_MAX];

	table_init(t, "Characterisation, rig and model side by side", 5);
	table_head(t, 0, "quantity");
	snprintf(h, sizeof(h), "link 1 %s", rig_label);
	table_head(t, 1, h);
	table_head(t, 2, "link 1 model");
	snprintf(h, sizeof(h), "link 2 %s", rig_label);
	table_head(t, 3, h);
	table_head(t, 4, "link 2 model");
	for (size_t k = 0; k < sizeof(q) / sizeof(q[0]); k++) {
		int r = table_row(t);

		if (r < 0)
			return;
		table_set(t, r, 0, "%s", qtys[q[k]].name);
		for (int j = 0; j < 2; j++) {
			const struct runmetrics_link *rig = &m->link[RM_RIG][j];

			num(t, r, 1 + 2 * j, qtys[q[k]].fmt, ours(m, RM_RIG, j, q[k]));
			num(t, r, 2 + 2 * j, qtys[q[k]].fmt, ours(m, RM_MODEL, j, q[k]));
			if (q[k] == Q_SETTLING && rig->step_ok && !rig->step.settled)
				table_set(t, r, 1 + 2 * j, "not settled");
			if (q[k] == Q_SETTLING && m->link[RM_MODEL][j].step_ok &&
			    !m->link[RM_MODEL][j].step.settled)
				table_set(t, r, 2 + 2 * j, "not settled");
		}
	}
	snprintf(t->note, sizeof(t->note),
		 "Steady state: mean of the last 10 %% of the record.  Settling time: from t = 0 "
		 "to the last entry into a band of ±2 %% of |steady state| about it (interpolated "
		 "between samples).  Overshoot: the largest excursion beyond the steady state, in "
		 "%% of |steady state|.  Deflection: at the strain gauge.  Resonances: see "
		 "'Spectrum' below; — means no second peak met the criteria.");
}
