/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz_profile.c - libFuzzer harness of the CSV profile reader: any bytes
 * as joint 1's `time_s,volts` file through profile_init (both interp
 * modes, alternating), then the profile is evaluated across and beyond
 * its time range: every value must be finite and within the DAC range
 * that profile_init checked the rows against.
 */
#include <math.h>
#include <string.h>

#include "config/cfg.h"
#include "daemon/profile.h"
#include "tests/fuzz/fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct cfg c;
	static unsigned calls;
	struct profile p;
	char err[CFG_ERR_MAX];
	const char *path = fuzz_file("csv", data, size);

	cfg_defaults(&c);
	c.profile[0].kind = CFG_PROFILE_CSV;
	c.profile[0].interp = calls++ % 2 ? CFG_INTERP_HOLD : CFG_INTERP_LINEAR;
	snprintf(c.profile[0].csv_path, sizeof(c.profile[0].csv_path), "%s", path);
	memset(&p, 0, sizeof(p));
	if (profile_init(&p, &c, 0, err, sizeof(err))) {
		profile_free(&p);
		return 0;
	}
	double t0 = p.t_s[0], t1 = p.t_s[p.n - 1];
	for (int k = -2; k <= 66; k++) {
		double t = t0 + (t1 - t0) * k / 64.0, v = profile_volts(&p, t);
		if (!isfinite(v) || v < c.backend.dac[0].min_V || v > c.backend.dac[0].max_V)
			abort();
	}
	profile_free(&p);
	return 0;
}
