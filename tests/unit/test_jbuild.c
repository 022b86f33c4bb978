/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_jbuild.c - the JSON builder (config/jbuild.h): a tree built whole
 * is its text with a final newline, a value lost on the way fails the
 * builder, and a string that is not UTF-8 is left out as jansson leaves
 * it.  tests/cli/fault-report.sh and fault-init.sh break real allocations.
 */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "config/jbuild.h"
#include "test.h"

TEST(jbuild_text_is_the_tree_with_a_newline)
{
	struct jb b;
	json_t *o;
	char *text = (char *)1;
	size_t len = 7;
	const double v[3] = {1.5, NAN, -2};

	jb_begin(&b);
	o = json_object();
	jb_set(&b, o, "n", jb_int(-3));
	jb_set(&b, o, "pair", jb_pair(&b, 0.25, INFINITY));
	jb_set(&b, o, "vec", jb_vec(&b, v, 3, 10));
	jb_set_str(&b, o, "s", "caf\xc3\xa9");
	CHECK(!jb_failed(&b));
	CHECK(jb_text(o, 12, &text, &len) == 0);
	CHECK_MSG(text &&
		      !strcmp(text, "{\n  \"n\": -3,\n  \"pair\": [\n    0.25,\n    null\n  ],\n"
				    "  \"vec\": [\n    15.0,\n    null,\n    -20.0\n  ],\n"
				    "  \"s\": \"caf\xc3\xa9\"\n}\n"),
		  "%s", text ? text : "(null)");
	CHECK(text && len == strlen(text));
	free(text);
	json_decref(o);
}

TEST(jbuild_a_lost_value_fails_the_builder)
{
	struct jb b;
	json_t *o = json_object();

	jb_begin(&b);
	jb_set(&b, o, "a", json_integer(1));
	CHECK(!jb_failed(&b));
	jb_set(&b, o, "b", NULL); /* what a value jansson could not make is */
	CHECK(jb_failed(&b));
	jb_begin(&b);
	jb_push(&b, NULL, json_integer(2)); /* an array that could not be made */
	CHECK(jb_failed(&b));
	jb_begin(&b);
	jb_lost(); /* what jb_watch's allocator does when malloc fails */
	CHECK(jb_failed(&b));
	json_decref(o);
}

TEST(jbuild_a_string_not_utf8_is_left_out)
{
	static const char *const bad[] = {"\xff",	  "a\x80",	  "\xc0\xaf",
					  "\xe0\x80\xaf", "\xed\xa0\x80", "\xf4\x90\x80\x80",
					  "\xc3"};
	struct jb b;
	json_t *o = json_object();

	jb_begin(&b);
	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++)
		jb_set_str(&b, o, "bad", bad[i]);
	CHECK(!jb_failed(&b) && json_object_size(o) == 0);
	jb_set_str(&b, o, "ok", "\xf0\x9f\x99\x82 \xe2\x82\xac");
	CHECK(!jb_failed(&b) && json_object_size(o) == 1);
	json_decref(o);
}

TEST(jbuild_text_of_nothing_is_out_of_memory)
{
	char *text = (char *)1;
	size_t len = 7;

	CHECK(jb_text(NULL, 12, &text, &len) == -ENOMEM);
	CHECK(text == NULL && len == 0);
}
