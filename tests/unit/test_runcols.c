/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_runcols.c - the one table of run.csv's columns (hal/runcols.c)
 * against its users: the column line the run log's writer puts in
 * run.csv, the Python package's generated columns.py and docs/hdf5.md's
 * generated table (tools/gen-columns.sh regenerates both), and the units
 * it gives a column outside the table.
 */
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/cfg.h"
#include "daemon/ring.h"
#include "daemon/runlog.h"
#include "hal/runcols.h"
#include "hal/runcsv.h"
#include "test.h"

/* The whole of @path (NUL-terminated; the caller frees it), or NULL. */
static char *slurp(const char *path)
{
	FILE *f = fopen(path, "rb");
	char *buf = NULL;
	size_t len = 0;
	FILE *m;
	int c;

	if (!f)
		return NULL;
	m = open_memstream(&buf, &len);
	while (m && (c = getc(f)) != EOF)
		fputc(c, m);
	if (m)
		fclose(m);
	fclose(f);
	return buf;
}

/* runcols_print(@form) as a string (the caller frees it). */
static char *printed(enum runcols_form form)
{
	char *buf = NULL;
	size_t len = 0;
	FILE *m = open_memstream(&buf, &len);

	if (m) {
		runcols_print(m, form);
		fclose(m);
	}
	return buf;
}

/* The table's names joined by commas, and a newline: run.csv's column line. */
static void names_line(char *line, size_t size)
{
	size_t n = 0;

	line[0] = '\0';
	for (size_t i = 0; i < RUNCOLS_N && n < size; i++)
		n += (size_t)snprintf(line + n, size - n, "%s%s", i ? "," : "", runcols[i].name);
	if (n < size)
		snprintf(line + n, size - n, "\n");
}

TEST(runcols_table_is_whole)
{
	for (size_t i = 0; i < RUNCOLS_N; i++) {
		const char *us = strrchr(runcols[i].name, '_');

		CHECK_MSG(runcols[i].unit[0] && runcols[i].description[0], "%s", runcols[i].name);
		/* the unit is the name's suffix, or "1" for a count or a code */
		CHECK_MSG(!strcmp(runcols[i].unit, "1") || (us && !strcmp(us + 1, runcols[i].unit)),
			  "%s: unit %s", runcols[i].name, runcols[i].unit);
		for (size_t k = 0; k < i; k++)
			CHECK_MSG(strcmp(runcols[k].name, runcols[i].name), "%s twice",
				  runcols[i].name);
		CHECK(runcols_find(runcols[i].name) == &runcols[i]);
	}
	CHECK(runcols_find("nope") == NULL);
}

TEST(runcols_meta_outside_the_table)
{
	const char *unit, *desc;

	runcols_meta("theta1_rad", &unit, &desc);
	CHECK(!strcmp(unit, "rad") && !strcmp(desc, "measured hub angle of joint 1"));
	runcols_meta("nis", &unit, &desc);
	CHECK(!strcmp(unit, "1") && desc[0]);
	runcols_meta("pos_m", &unit, &desc); /* another system's CSV: the suffix, if a unit */
	CHECK(!strcmp(unit, "m") && !strcmp(desc, ""));
	runcols_meta("mass_kg", &unit, &desc);
	CHECK(!strcmp(unit, "") && !strcmp(desc, ""));
	runcols_meta("faults2", &unit, &desc); /* "1" is a table column's, not a suffix */
	CHECK(!strcmp(unit, ""));
	runcols_meta("x_1", &unit, &desc);
	CHECK(!strcmp(unit, ""));
}

/*
 * The run log's writer, run for one record: the column line of its
 * run.csv is the table's names in order, and its row has as many fields.
 */
TEST(runcols_are_the_writers_columns)
{
	char dir[128], path[192], err[CFG_ERR_MAX], want[2048];
	struct tick_record rec = {.tick = 0};
	struct run_stats st = {
	    .ticks = 1, .period_ns = 1000000, .clock = "virtual", .end_reason = "completed"};
	struct runcsv csv;
	struct ring ring;
	struct runlog w;
	struct cfg c;
	char *text, *line;

	CHECK(RUNLOG_NCOLS == RUNCOLS_N);
	test_tmpdir(dir, sizeof(dir));
	CHECK(dir[0]);
	cfg_defaults(&c);
	snprintf(c.name, sizeof(c.name), "runcols");
	snprintf(path, sizeof(path), "%s/run", dir);
	CHECK(ring_init(&ring, 16) == 0);
	CHECK_MSG(runlog_open(&w, &c, path, &ring, NULL, err, sizeof(err)) == 0, "%s", err);
	CHECK(ring_push(&ring, &rec));
	CHECK_MSG(runlog_close(&w, &st, err, sizeof(err)) == 0, "%s", err);
	ring_free(&ring);

	snprintf(path, sizeof(path), "%s/run/run.csv", dir);
	text = slurp(path);
	CHECK(text != NULL);
	names_line(want, sizeof(want));
	/* the first line that is not a comment */
	line = text;
	while (line && *line == '#') {
		line = strchr(line, '\n');
		if (line)
			line++;
	}
	CHECK_MSG(line && !strncmp(line, want, strlen(want)), "column line: %.200s",
		  line ? line : "(none)");
	CHECK_MSG(runcsv_load(path, &csv, err, sizeof(err)) == 0, "%s", err);
	CHECK(csv.rows == 1 && csv.cols == RUNCOLS_N && !csv.torn_line);
	runcsv_free(&csv);
	free(text);
	test_rm_rf(dir);
}

/* python/flexrig/columns.py is `flexrig --columns python`, byte for byte. */
TEST(runcols_python_is_generated)
{
	char *file = slurp("python/flexrig/columns.py"), *gen = printed(RUNCOLS_PYTHON);

	CHECK(file && gen);
	if (file && gen)
		CHECK_MSG(!strcmp(file, gen), "python/flexrig/columns.py differs from "
					      "hal/runcols.c's table: run tools/gen-columns.sh");
	free(file);
	free(gen);
}

/* docs/hdf5.md carries `flexrig --columns markdown` verbatim between its markers. */
TEST(runcols_docs_are_generated)
{
	static const char begin[] = "<!-- BEGIN runcols_print -->\n";
	static const char end[] = "<!-- END runcols_print -->";
	char *doc = slurp("docs/hdf5.md"), *gen = printed(RUNCOLS_MARKDOWN), *b, *e;

	b = doc ? strstr(doc, begin) : NULL;
	e = b ? strstr(b, end) : NULL;
	CHECK(gen && b && e);
	if (gen && b && e) {
		b += strlen(begin);
		*e = '\0';
		CHECK_MSG(!strcmp(b, gen), "docs/hdf5.md's column table differs from "
					   "hal/runcols.c's: run tools/gen-columns.sh");
		CHECK(strstr(gen, "| `innov_defl1_m` | m | ") != NULL);
	}
	free(doc);
	free(gen);
}
