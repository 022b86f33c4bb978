/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_tree.c - config/tree.c: a resolved config.yaml (cfg_print of a
 * preset) read back as a tree has the shape flexrig export relies on;
 * quoted, empty and null scalars are told apart; syntax errors name
 * FILE:LINE:COL; an alias bomb and deep nesting are refused.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config/cfg.h"
#include "config/tree.h"
#include "test.h"

/* @text into a fresh temp file; its path into @path. */
static void write_tmp(const char *text, char *path, size_t len)
{
	int fd;

	snprintf(path, len, "/tmp/flexrig-test-tree-XXXXXX");
	fd = mkstemp(path);
	if (fd < 0) {
		path[0] = '\0';
		return;
	}
	if (write(fd, text, strlen(text)) != (ssize_t)strlen(text))
		path[0] = '\0';
	close(fd);
}

/* the child at @key, which must exist and be of @kind */
static const struct cfg_node *get(const struct cfg_node *map, const char *key,
				  enum cfg_node_kind kind)
{
	const struct cfg_node *n = cfg_tree_get(map, key);

	CHECK_MSG(n && n->kind == kind, "%s: missing or of kind %d", key, n ? (int)n->kind : -1);
	return n && n->kind == kind ? n : NULL;
}

TEST(tree_reads_a_resolved_config)
{
	static struct cfg c;
	const struct cfg_node *links, *l2, *v, *pair, *pts;
	struct cfg_node *root = NULL;
	char err[CFG_ERR_MAX], path[64];
	FILE *f;

	CHECK_MSG(cfg_load("config/paper.yaml",
			   (const struct cfg_override[]){
			       {"profile.joints.1.type", "segments"},
			       {"profile.joints.1.points", "[[0, 0.5], [0.25, -0.5], [0.5, 0]]"}},
			   2, &c, err, sizeof(err)) == 0,
		  "%s", err);
	snprintf(path, sizeof(path), "/tmp/flexrig-test-tree-XXXXXX");
	int fd = mkstemp(path);
	CHECK(fd >= 0);
	f = fd >= 0 ? fdopen(fd, "w") : NULL;
	if (!f)
		return;
	cfg_print(&c, f);
	fclose(f);

	CHECK_MSG(cfg_tree_load(path, &root, err, sizeof(err)) == 0, "%s", err);
	unlink(path);
	if (!root)
		return;
	CHECK(root->kind == CFG_NODE_MAP && root->key == NULL);
	v = get(root, "name", CFG_NODE_SCALAR);
	CHECK(v && v->quoted && !strcmp(v->value, "paper"));
	/* name: is the first line after the header comment */
	CHECK(v && v->line == 2 && v->col == 7);
	links = get(get(root, "rig", CFG_NODE_MAP), "links", CFG_NODE_SEQ);
	CHECK(links && links->n == 2);
	l2 = links ? links->first->next : NULL;
	CHECK(l2 && l2->kind == CFG_NODE_MAP && l2->key == NULL);
	v = get(l2, "mass_kg", CFG_NODE_SCALAR);
	CHECK(v && !v->quoted && !v->null && strtod(v->value, NULL) == c.rig.links[1].mass_kg);
	/* an enum is a plain scalar, a [j1, j2] key a sequence of two */
	v = get(get(root, "backend", CFG_NODE_MAP), "type", CFG_NODE_SCALAR);
	CHECK(v && !v->quoted && !strcmp(v->value, "sim"));
	pair = get(get(root, "safety", CFG_NODE_MAP), "rate_limit_rad_per_s", CFG_NODE_SEQ);
	CHECK(pair && pair->n == 2 && pair->first->kind == CFG_NODE_SCALAR &&
	      strtod(pair->first->next->value, NULL) == c.safety.rate_limit_rad_per_s[1]);
	/* a segments profile's points: a sequence of [t, V] sequences */
	pts = get(get(get(root, "profile", CFG_NODE_MAP), "joints", CFG_NODE_SEQ)->first->next,
		  "points", CFG_NODE_SEQ);
	CHECK(pts && pts->n == 3);
	CHECK(pts && pts->first->next->kind == CFG_NODE_SEQ && pts->first->next->n == 2 &&
	      strtod(pts->first->next->first->next->value, NULL) == -0.5);
	CHECK(cfg_tree_get(root, "nope") == NULL);
	CHECK(cfg_tree_get(v, "x") == NULL); /* not a mapping */
	cfg_tree_free(root);
}

TEST(tree_tells_quoted_empty_and_null_apart)
{
	struct cfg_node *root = NULL;
	const struct cfg_node *v;
	char err[256], path[64];

	write_tmp("a: \"\"\nb:\nc: ~\nd: '12'\ne: 12\nf: null\n", path, sizeof(path));
	CHECK_MSG(cfg_tree_load(path, &root, err, sizeof(err)) == 0, "%s", err);
	unlink(path);
	CHECK(root && root->n == 6);
	v = cfg_tree_get(root, "a");
	CHECK(v && v->quoted && !v->null && v->value[0] == '\0');
	v = cfg_tree_get(root, "b");
	CHECK(v && !v->quoted && v->null);
	v = cfg_tree_get(root, "c");
	CHECK(v && v->null);
	v = cfg_tree_get(root, "d");
	CHECK(v && v->quoted && !strcmp(v->value, "12"));
	v = cfg_tree_get(root, "e");
	CHECK(v && !v->quoted && !v->null && !strcmp(v->value, "12"));
	v = cfg_tree_get(root, "f");
	CHECK(v && v->null);
	cfg_tree_free(root);
}

TEST(tree_errors_name_the_place)
{
	struct cfg_node *root = (struct cfg_node *)1;
	char err[256], path[64], want[128];

	CHECK(cfg_tree_load("/nonexistent/config.yaml", &root, err, sizeof(err)) == -ENOENT);
	CHECK(root == NULL);
	CHECK(!strcmp(err, "/nonexistent/config.yaml: cannot open: No such file or directory"));

	write_tmp("rig:\n  links: [1, 2\n", path, sizeof(path));
	CHECK(cfg_tree_load(path, &root, err, sizeof(err)) == -EINVAL);
	snprintf(want, sizeof(want), "%s:3:1: ", path);
	CHECK_MSG(!strncmp(err, want, strlen(want)), "err '%s'", err);
	unlink(path);

	write_tmp("# only a comment\n", path, sizeof(path));
	CHECK(cfg_tree_load(path, &root, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "no YAML document") != NULL, "err '%s'", err);
	unlink(path);

	/* ten levels of ten aliases each would be 10^10 nodes */
	write_tmp("a: &a [x, x, x, x, x, x, x, x, x, x]\n"
		  "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
		  "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
		  "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
		  "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
		  "f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n",
		  path, sizeof(path));
	CHECK(cfg_tree_load(path, &root, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "more than 100000 nodes") != NULL, "err '%s'", err);
	CHECK(root == NULL);
	unlink(path);

	char deep[256] = "";
	for (int i = 0; i < 40; i++)
		strcat(deep, "[");
	for (int i = 0; i < 40; i++)
		strcat(deep, "]");
	strcat(deep, "\n");
	write_tmp(deep, path, sizeof(path));
	CHECK(cfg_tree_load(path, &root, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "nested deeper than 32 levels") != NULL, "err '%s'", err);
	unlink(path);
}
