/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * rig_fixture.h - the paper's rig (Table 1, with the physically consistent
 * EI of docs/model.md) as plain structs, for tests that must not depend on
 * the YAML loader.
 */
#ifndef FLEXRIG_RIG_FIXTURE_H
#define FLEXRIG_RIG_FIXTURE_H

#include <string.h>

#include "config/cfg.h"

static inline void fixture_paper_rig(struct cfg_rig *r, struct cfg_model *mc, double payload_kg)
{
	memset(r, 0, sizeof(*r));
	memset(mc, 0, sizeof(*mc));
	r->links[0] = (struct cfg_link){0.5, 0.08, 1.40, 1.46e-3, 0.10, 2.0e-3};
	r->links[1] = (struct cfg_link){0.5, 0.05, 0.482, 0.60e-3, 0.10, 1.49e-3};
	r->hub2_mass_kg = 0.155;
	r->payload_mass_kg = payload_kg;
	r->payload_inertia_kgm2 = payload_kg * 5e-3;
	r->drive[0].gain_Nm_per_V = 1.0;
	r->drive[1].gain_Nm_per_V = 1.0;
	mc->modes_per_link = 2;
	mc->stiffness = CFG_STIFFNESS_CONSISTENT;
	mc->damping = CFG_DAMPING_MODAL;
	mc->damping_ratio = 0.02;
	mc->substeps = 5;
	mc->coulomb_smoothing_rad_per_s = 0.01;
}

#endif
