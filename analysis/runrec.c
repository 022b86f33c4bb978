/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runrec.c - see runrec.h.  summary.json is written last, atomically, by
 * the run log (daemon/summary.c) with the count of rows it wrote: the
 * record is whole when run.csv reads back exactly that many whole rows.
 */
#include <errno.h>
#include <inttypes.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "analysis/page.h"
#include "analysis/runrec.h"
#include "config/errmsg.h"
#include "config/cfg.h"
#include "config/jbuild.h"
#include "config/openfile.h"

/* One more reason the record is partial, after the others. */
static void __attribute__((format(printf, 2, 3))) add_why(struct runrec *rec, const char *fmt, ...)
{
	size_t n = strlen(rec->why);
	va_list ap;

	rec->partial = true;
	if (n && n + 2 < sizeof(rec->why)) {
		memcpy(rec->why + n, "; ", 3);
		n += 2;
	}
	va_start(ap, fmt);
	vsnprintf(rec->why + n, sizeof(rec->why) - n, fmt, ap);
	va_end(ap);
}

static int64_t jint(json_t *o, const char *key)
{
	json_t *v = json_object_get(o, key);

	return json_is_integer(v) && json_integer_value(v) >= 0 ? (int64_t)json_integer_value(v)
								  : -1;
}

/*
 * summary.json into *@o (the caller frees it), or *@o NULL with @why.
 * Return: 0, or -ENOMEM: a summary.json not read for want of memory is no
 * reason to call the record partial.
 */
static int read_summary(const char *path, json_t **o, char *why, size_t whylen, bool *missing)
{
	char err[CFG_PATH_MAX + 128];
	unsigned long mark;
	json_error_t je;
	FILE *f;
	int ret;

	*o = NULL;
	*missing = false;
	ret = openfile_stream(path, RUNREC_SUMMARY_MAX, &f, err, sizeof(err));
	if (ret == -ENOMEM)
		return ret;
	if (ret) {
		*missing = ret == -ENOENT;
		errmsg(why, whylen, "%s", err);
		return 0;
	}
	mark = page_mark(); /* jansson may call it a syntax error */
	*o = json_loadf(f, JSON_REJECT_DUPLICATES, &je);
	fclose(f);
	if (page_lost_since(mark)) {
		json_decref(*o);
		*o = NULL;
		return -ENOMEM;
	}
	if (!*o) {
		errmsg(why, whylen, "%s:%d: not JSON: %s", path, je.line, je.text);
		return 0;
	}
	if (!json_is_object(*o)) {
		json_decref(*o);
		*o = NULL;
		errmsg(why, whylen, "%s: not a JSON object", path);
	}
	return 0;
}

int runrec_load(const char *dir, struct runcsv *csv, struct runrec *rec, char *err,
		size_t errlen)
{
	char path[CFG_PATH_MAX + 32], why[CFG_PATH_MAX + 192];
	const char *s;
	bool missing;
	json_t *o;
	int ret;

	memset(rec, 0, sizeof(*rec));
	rec->ticks = rec->rows_written = rec->rows_lost = -1;
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	ret = runcsv_load(path, csv, err, errlen);
	if (ret)
		return ret;
	rec->rows = csv->rows;
	rec->torn = csv->torn_line != 0;

	snprintf(path, sizeof(path), "%s/summary.json", dir);
	ret = read_summary(path, &o, why, sizeof(why), &missing);
	if (ret) {
		errmsg(err, errlen, "%s: out of memory", path);
		runcsv_free(csv);
		return ret;
	}
	if (!o) {
		if (missing)
			add_why(rec, "no summary.json: the run never ended (a crash or a kill?), "
				     "so the record may stop short of it");
		else
			add_why(rec, "%s: the record cannot be checked", why);
		if (rec->torn)
			add_why(rec, "run.csv's last line is torn");
		return 0;
	}
	rec->summary_ok = true;
	rec->ticks = jint(o, "ticks");
	rec->rows_written = jint(o, "rows_written");
	rec->rows_lost = jint(o, "rows_lost");
	s = json_string_value(json_object_get(o, "end_reason"));
	snprintf(rec->end_reason, sizeof(rec->end_reason), "%s", s ? s : "");
	s = json_string_value(json_object_get(o, "config_hash"));
	if (s && csv->config_hash && strtoull(s, NULL, 16) != csv->config_hash)
		add_why(rec, "summary.json is of another run (config_hash %s, run.csv's %016" PRIx64 ")",
			s, csv->config_hash);
	if (rec->rows_written < 0)
		add_why(rec, "summary.json has no rows_written to check the record against");
	else if ((int64_t)rec->rows < rec->rows_written)
		add_why(rec, "run.csv holds %zu whole rows of the %" PRId64 " summary.json counts%s",
			rec->rows, rec->rows_written,
			rec->torn ? ", and its last line is torn" : "");
	else if ((int64_t)rec->rows > rec->rows_written)
		add_why(rec, "run.csv holds %zu rows, more than the %" PRId64
			     " summary.json counts: the files are of different runs",
			rec->rows, rec->rows_written);
	else if (rec->torn)
		add_why(rec, "run.csv's last line is torn");
	if (rec->rows_lost > 0)
		add_why(rec, "the run log lost %" PRId64 " rows (%s)", rec->rows_lost,
			json_string_value(json_object_get(o, "io_error"))
			    ? json_string_value(json_object_get(o, "io_error"))
			    : "a write error");
	json_decref(o);
	return 0;
}

void runrec_check_config(struct runrec *rec, const struct runcsv *csv, uint64_t yaml_hash)
{
	if (csv->config_hash && yaml_hash != csv->config_hash)
		add_why(rec,
			"config.yaml is of another run (its config hash %016" PRIx64
			", run.csv's and summary.json's %016" PRIx64 ")",
			yaml_hash, csv->config_hash);
}

json_t *runrec_json(const struct runrec *rec)
{
	struct jb b;
	json_t *o;

	jb_begin(&b);
	o = json_object();
	jb_set(&b, o, "partial", json_boolean(rec->partial));
	jb_set(&b, o, "rows", jb_int((int64_t)rec->rows));
	jb_set(&b, o, "ticks", rec->ticks >= 0 ? jb_int(rec->ticks) : json_null());
	jb_set(&b, o, "rows_written",
	       rec->rows_written >= 0 ? jb_int(rec->rows_written) : json_null());
	jb_set(&b, o, "torn", json_boolean(rec->torn));
	if (rec->partial)
		jb_set_str(&b, o, "why", rec->why);
	else
		jb_set(&b, o, "why", json_null());
	if (jb_failed(&b)) {
		json_decref(o);
		return NULL;
	}
	return o;
}

void runrec_page(FILE *f, const struct runrec *rec)
{
	if (!rec->partial)
		return;
	fputs("<p class=\"warn\">Partial record: ", f);
	page_text(f, rec->why);
	fputs(". Everything below is of the part recorded, not of the whole run.</p>\n", f);
}

void runrec_warn(FILE *f, const char *dir, const struct runrec *rec)
{
	if (rec->partial)
		fprintf(f, "flexrig: warning: %s: partial record: %s; the results are of the part "
			   "recorded\n",
			dir, rec->why);
}
