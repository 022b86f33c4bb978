/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz_cfg.c - libFuzzer harness of the experiment-file loader: any bytes
 * as a YAML file through cfg_load (defaults, libyaml, the key table,
 * validation).  A file that loads is printed, hashed and loaded back
 * from its own print, which must give the identical config: the loader's
 * round-trip promise (docs/config.md), on inputs nobody wrote by hand.
 */
#include <string.h>

#include "config/cfg.h"
#include "tests/fuzz/fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct cfg c, back;
	char err[CFG_ERR_MAX], path2[160];
	const char *path = fuzz_file("yaml", data, size);
	FILE *f;

	if (cfg_load(path, NULL, 0, &c, err, sizeof(err)))
		return 0;
	(void)cfg_hash(&c);
	snprintf(path2, sizeof(path2), "%s.print.yaml", path);
	f = fopen(path2, "w");
	if (!f)
		abort();
	cfg_print(&c, f);
	fclose(f);
	if (cfg_load(path2, NULL, 0, &back, err, sizeof(err))) {
		fprintf(stderr, "fuzz_cfg: the printed config does not load back: %s\n", err);
		abort();
	}
	/* name and source follow the file name; everything else must round-trip */
	memcpy(back.name, c.name, sizeof(c.name));
	memcpy(back.source, c.source, sizeof(c.source));
	if (cfg_hash(&back) != cfg_hash(&c)) {
		fprintf(stderr, "fuzz_cfg: print -> load changed the config\n");
		abort();
	}
	return 0;
}
