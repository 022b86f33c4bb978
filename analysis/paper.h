/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * paper.h - the published results of Khairudin et al. (2013) that
 * flexrig's reports compare against: Tables 2, 3 and 4 and the steady
 * states of §4, and which runs are the paper's experiment.
 */
#ifndef FLEXRIG_PAPER_H
#define FLEXRIG_PAPER_H

#include "config/cfg.h"

#define PAPER_CASES 3 /* payloads 0, 0.05, 0.1 kg */

/* One payload case; [link][0] = simulation, [link][1] = experiment. */
struct paper_case {
	double payload_kg;
	double steady_state_rad[2][2];	/* §4.1 and §4.2 (the text gives one value for both) */
	double settling_time_s[2][2];	/* Table 2 */
	double overshoot_pct[2][2];	/* Table 2 */
	double mode_hz[2][2][2];	/* Table 3: [link][mode][sim, exp] */
	double max_deflection_mm[2][2]; /* Table 4 */
};

extern const struct paper_case paper_cases[PAPER_CASES];

/*
 * paper_match - the paper case that run config @c reproduces, or NULL:
 * Table 1's masses, lengths and hub inertias, a payload of 0, 0.05 or
 * 0.1 kg, bang-bang inputs of 0.15 V and 0.03 V on joints 1 and 2, 10 ms
 * for 5 s.  EI, drive and model options are free (they are what a
 * reproduction varies).  Context: any.
 */
const struct paper_case *paper_match(const struct cfg *c);

/* paper_case_for_payload - the case at @payload_kg (within 1e-6 kg), or NULL.  Context: any. */
const struct paper_case *paper_case_for_payload(double payload_kg);

/* paper_diff_pct - (ours - paper) / |paper| in per cent.  Context: any. */
double paper_diff_pct(double ours, double paper);

#endif
