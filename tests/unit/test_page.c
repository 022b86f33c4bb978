/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_page.c - the page layer's memory streams and lost-output count
 * (analysis/page.h): what was written comes back whole, and a stream, a
 * page or a JSON text that lost anything on the way gives nothing.
 * tests/fault/fault-report.sh breaks real allocations under flexrig report.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/page.h"
#include "test.h"

TEST(page_stream_holds_all_that_was_written)
{
	char *buf = (char *)1, *want = malloc(200001);
	size_t len = 7;
	FILE *f = page_stream(&buf, &len);

	CHECK(f && !buf && len == 0);
	if (!f || !want) {
		free(want);
		return;
	}
	for (int i = 0; i < 200000; i++) /* past stdio's buffer and the stream's first block */
		want[i] = (char)('a' + i % 26);
	want[200000] = '\0';
	for (int i = 0; i < 200000; i += 1000)
		fprintf(f, "%.1000s", want + i);
	CHECK(fflush(f) == 0 && len == 200000 && buf && !memcmp(buf, want, len));
	fputs("tail", f);
	CHECK(fclose(f) == 0);
	CHECK(len == 200004 && buf && !memcmp(buf, want, 200000) && !strcmp(buf + 200000, "tail"));
	free(buf);
	free(want);
}

TEST(page_stream_with_nothing_written_is_empty)
{
	char *buf;
	size_t len;
	FILE *f = page_stream(&buf, &len);

	CHECK(f && fclose(f) == 0 && len == 0);
	free(buf);
}

TEST(page_stream_gives_nothing_once_output_was_lost)
{
	unsigned long mark = page_mark();
	char *buf, err[128] = "";
	size_t len;
	FILE *f = page_stream(&buf, &len);

	CHECK(!page_lost_since(mark));
	if (!f)
		return;
	fputs("<p>a table follows</p>\n", f);
	page_lost(); /* a row that could not be added, say */
	CHECK(page_lost_since(mark));
	fputs("<table></table>\n", f);
	CHECK(fclose(f) == EOF);
	CHECK(buf == NULL && len == 0);

	/* a page the same way, and a stream opened after the loss is not lost */
	f = page_open(&buf, &len, err, sizeof(err), "%s", "t");
	CHECK(f != NULL);
	if (!f)
		return;
	CHECK(page_finish(f, &buf, &len, "footer", err, sizeof(err)) == 0);
	CHECK(buf && strstr(buf, "<title>t</title>") && strstr(buf, "footer</p>"));
	free(buf);
	mark = page_mark();
	f = page_open(&buf, &len, err, sizeof(err), "%s", "t");
	if (!f)
		return;
	page_lost();
	CHECK(page_finish(f, &buf, &len, "footer", err, sizeof(err)) == -ENOMEM);
	CHECK(buf == NULL && !strcmp(err, "out of memory"));
}

TEST(page_json_text_refuses_an_object_that_lost_a_value)
{
	unsigned long mark = page_mark();
	json_t *o = json_pack("{s:i, s:[f, f]}", "n", 3, "v", 0.5, 1.5);
	char *text, err[128] = "";
	size_t len;

	CHECK(o != NULL);
	CHECK(page_json_text("x/metrics.json", o, 12, mark, &text, &len, err, sizeof(err)) == 0);
	CHECK(text && len == strlen(text) && text[len - 1] == '\n' && strstr(text, "\"n\": 3"));
	free(text);
	page_lost(); /* what json_set_alloc_funcs' counter does when jansson's malloc fails */
	CHECK(page_json_text("x/metrics.json", o, 12, mark, &text, &len, err, sizeof(err)) ==
	      -ENOMEM);
	CHECK(text == NULL && !strcmp(err, "x/metrics.json: out of memory"));
	CHECK(page_json_text("x/m.json", NULL, 12, page_mark(), &text, &len, err, sizeof(err)) ==
	      -ENOMEM);
	json_decref(o);
}
