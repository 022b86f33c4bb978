/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * paper.c - Tables 2, 3 and 4 of Khairudin, Mohamed, Husain and Mamat
 * (2013), as printed, and the steady states quoted in §4.1-§4.2.  Where the
 * paper is inconsistent (§5's 0.41 rad against §4.1's -0.50 rad) the value
 * of §4 is used; docs/reproduction.md discusses them.
 */
#include <math.h>
#include <stddef.h>

#include "analysis/paper.h"

const struct paper_case paper_cases[PAPER_CASES] = {
    {
	.payload_kg = 0.0,
	.steady_state_rad = {{-0.50, -0.50}, {0.35, 0.35}},
	.settling_time_s = {{0.85, 0.88}, {0.75, 0.63}},
	.overshoot_pct = {{2.05, 0.11}, {2.77, 0.13}},
	.mode_hz = {{{13.7, 13.7}, {33.3, 33.3}}, {{15.6, 15.6}, {33.3, 33.3}}},
	.max_deflection_mm = {{9.8, 10.3}, {5.2, 5.5}},
    },
    {
	.payload_kg = 0.05,
	.steady_state_rad = {{-0.46, -0.46}, {0.31, 0.31}},
	.settling_time_s = {{1.04, 0.95}, {0.85, 0.65}},
	.overshoot_pct = {{2.16, 0.13}, {2.89, 0.16}},
	.mode_hz = {{{8.1, 11.0}, {27.5, 29.4}}, {{12.0, 13.7}, {27.4, 25.5}}},
	.max_deflection_mm = {{11.8, 11.5}, {7.5, 8.0}},
    },
    {
	.payload_kg = 0.1,
	.steady_state_rad = {{-0.40, -0.40}, {0.28, 0.28}},
	.settling_time_s = {{1.08, 1.01}, {0.91, 0.67}},
	.overshoot_pct = {{2.37, 0.17}, {3.28, 0.22}},
	.mode_hz = {{{7.8, 7.8}, {27.1, 25.5}}, {{11.7, 11.7}, {27.1, 23.5}}},
	.max_deflection_mm = {{12.0, 12.2}, {9.5, 10.0}},
    },
};

static bool near(double a, double b)
{
	return fabs(a - b) <= 1e-9 * (fabs(b) > 1 ? fabs(b) : 1);
}

const struct paper_case *paper_case_for_payload(double payload_kg)
{
	for (int i = 0; i < PAPER_CASES; i++)
		if (fabs(payload_kg - paper_cases[i].payload_kg) <= 1e-6)
			return &paper_cases[i];
	return NULL;
}

const struct paper_case *paper_match(const struct cfg *c)
{
	static const double mass[2] = {0.08, 0.05}, hub[2] = {1.46e-3, 0.60e-3};
	static const double amp[2] = {0.15, 0.03};
	const struct cfg_rig *r = &c->rig;

	for (int j = 0; j < CFG_JOINTS; j++) {
		if (!near(r->links[j].length_m, 0.5) || !near(r->links[j].mass_kg, mass[j]) ||
		    !near(r->links[j].hub_inertia_kgm2, hub[j]))
			return NULL;
		if (c->profile[j].kind != CFG_PROFILE_BANGBANG ||
		    !near(fabs(c->profile[j].amplitude_V), amp[j]))
			return NULL;
	}
	/* a shaped command is not the paper's experiment */
	if (c->shaper.type != CFG_SHAPER_NONE)
		return NULL;
	if (!near(r->hub2_mass_kg, 0.155) || !near(c->loop.period_ms, 10) ||
	    !near(c->loop.duration_s, 5))
		return NULL;
	return paper_case_for_payload(r->payload_mass_kg);
}

double paper_diff_pct(double ours, double paper)
{
	if (!isfinite(ours) || !isfinite(paper) || paper == 0)
		return NAN;
	return (ours - paper) / fabs(paper) * 100.0;
}
