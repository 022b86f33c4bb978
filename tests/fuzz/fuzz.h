/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz.h - shared by the libFuzzer harnesses of tests/fuzz/: a private
 * scratch file for parsers that read a path (each harness process has
 * its own), rewritten with every input.
 */
#ifndef FLEXRIG_FUZZ_H
#define FLEXRIG_FUZZ_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* @data into a file of this process's own (same path every call); its path. */
static inline const char *fuzz_file(const char *tag, const uint8_t *data, size_t size)
{
	static char path[128];
	FILE *f;

	if (!path[0])
		snprintf(path, sizeof(path), "/tmp/flexrig-fuzz-%s-%d.%s", tag, (int)getpid(),
			 tag);
	f = fopen(path, "wb");
	if (!f)
		abort(); /* the harness, not the code under test, is broken */
	if (size && fwrite(data, 1, size, f) != size)
		abort();
	fclose(f);
	return path;
}

#endif
