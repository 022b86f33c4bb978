/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz_runcsv.c - libFuzzer harness of the run.csv / recording reader:
 * any bytes as a file through runcsv_load, and, when it loads, through
 * the replay backend's open (column mapping, time-column checks) and a
 * few of its reads.  Every cell a load returns is addressable.
 */
#include <string.h>

#include "config/cfg.h"
#include "hal/hal.h"
#include "hal/runcsv.h"
#include "tests/fuzz/fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct cfg c;
	struct runcsv r;
	char err[CFG_ERR_MAX];
	const char *path = fuzz_file("csv", data, size);
	volatile double sum = 0;
	void *priv;

	if (runcsv_load(path, &r, err, sizeof(err)))
		return 0;
	for (size_t i = 0; i < r.rows; i++)
		for (size_t j = 0; j < r.cols; j++)
			sum += runcsv_get(&r, i, (int)j);
	for (size_t j = 0; j < r.cols; j++)
		if (runcsv_col(&r, r.names[j]) < 0)
			abort();
	runcsv_free(&r);

	cfg_defaults(&c);
	c.backend.type = CFG_BACKEND_REPLAY;
	snprintf(c.backend.replay.file, sizeof(c.backend.replay.file), "%s", path);
	if (hal_replay_ops.open(&c, &priv, err, sizeof(err)) == 0) {
		struct hal_in in;
		struct hal_out out = {{0, 0}};
		for (int k = 0; k < 4; k++) {
			memset(&in, 0, sizeof(in));
			hal_replay_ops.read(priv, (int64_t)k * 10000000, &in);
			hal_replay_ops.write(priv, &out);
		}
		hal_replay_ops.safe(priv);
		hal_replay_ops.close(priv);
	}
	return 0;
}
