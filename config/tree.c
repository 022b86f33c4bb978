/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * tree.c - a YAML file as a tree of mappings, sequences and scalar texts
 * (libyaml's document API, copied out so that nothing of libyaml's
 * escapes config/).  No schema and no validation: see cfg.c for that.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <yaml.h>

#include "config/errmsg.h"
#include "config/cfg.h"
#include "config/openfile.h"
#include "config/tree.h"

#define TREE_DEPTH_MAX 32
#define TREE_NODES_MAX 100000 /* a config.yaml has some 300; aliases could multiply them */

struct build {
	const char *path;
	yaml_document_t *doc;
	size_t nodes;
	int ret; /* the first failure: -ENOMEM or -EINVAL, with err set */
	char *err;
	size_t errlen;
};

/* Remember the first failure only; its message stays. */
static void fail(struct build *b, int ret, const yaml_node_t *yn, const char *what)
{
	if (b->ret)
		return;
	b->ret = ret;
	if (ret == -ENOMEM || !yn)
		errmsg(b->err, b->errlen, "%s: %s", b->path, what);
	else
		errmsg(b->err, b->errlen, "%s:%d:%d: %s", b->path, (int)yn->start_mark.line + 1,
		       (int)yn->start_mark.column + 1, what);
}

static struct cfg_node *node_new(struct build *b, enum cfg_node_kind kind, const yaml_node_t *yn)
{
	struct cfg_node *n;

	if (++b->nodes > TREE_NODES_MAX) {
		fail(b, -EINVAL, yn, "more than 100000 nodes (aliases of aliases?)");
		return NULL;
	}
	n = calloc(1, sizeof(*n));
	if (!n) {
		fail(b, -ENOMEM, yn, "out of memory");
		return NULL;
	}
	n->kind = kind;
	n->line = (int)yn->start_mark.line + 1;
	n->col = (int)yn->start_mark.column + 1;
	return n;
}

static void append(struct cfg_node *parent, struct cfg_node **tail, struct cfg_node *child)
{
	if (*tail)
		(*tail)->next = child;
	else
		parent->first = child;
	*tail = child;
	parent->n++;
}

static struct cfg_node *copy(struct build *b, int id, int depth);

static struct cfg_node *copy_scalar(struct build *b, const yaml_node_t *yn)
{
	const char *v = (const char *)yn->data.scalar.value;
	size_t len = yn->data.scalar.length;
	struct cfg_node *n = node_new(b, CFG_NODE_SCALAR, yn);

	if (!n)
		return NULL;
	n->quoted = yn->data.scalar.style == YAML_SINGLE_QUOTED_SCALAR_STYLE ||
		    yn->data.scalar.style == YAML_DOUBLE_QUOTED_SCALAR_STYLE;
	n->null = !n->quoted && (len == 0 || !strcmp(v, "~") || !strcmp(v, "null") ||
				 !strcmp(v, "Null") || !strcmp(v, "NULL"));
	n->value = malloc(len + 1);
	if (!n->value) {
		fail(b, -ENOMEM, yn, "out of memory");
		cfg_tree_free(n);
		return NULL;
	}
	memcpy(n->value, v, len);
	n->value[len] = '\0';
	return n;
}

static struct cfg_node *copy_seq(struct build *b, const yaml_node_t *yn, int depth)
{
	struct cfg_node *n = node_new(b, CFG_NODE_SEQ, yn), *tail = NULL;

	if (!n)
		return NULL;
	for (yaml_node_item_t *it = yn->data.sequence.items.start; it < yn->data.sequence.items.top;
	     it++) {
		struct cfg_node *c = copy(b, *it, depth + 1);

		if (!c)
			goto err_free;
		append(n, &tail, c);
	}
	return n;

err_free:
	cfg_tree_free(n);
	return NULL;
}

static struct cfg_node *copy_map(struct build *b, const yaml_node_t *yn, int depth)
{
	struct cfg_node *n = node_new(b, CFG_NODE_MAP, yn), *tail = NULL;

	if (!n)
		return NULL;
	for (yaml_node_pair_t *p = yn->data.mapping.pairs.start; p < yn->data.mapping.pairs.top;
	     p++) {
		yaml_node_t *kn = yaml_document_get_node(b->doc, p->key);
		struct cfg_node *c;

		if (!kn || kn->type != YAML_SCALAR_NODE) {
			fail(b, -EINVAL, kn ? kn : yn, "a mapping key that is not a scalar");
			goto err_free;
		}
		c = copy(b, p->value, depth + 1);
		if (!c)
			goto err_free;
		c->key = strdup((const char *)kn->data.scalar.value);
		if (!c->key) {
			fail(b, -ENOMEM, kn, "out of memory");
			cfg_tree_free(c);
			goto err_free;
		}
		append(n, &tail, c);
	}
	return n;

err_free:
	cfg_tree_free(n);
	return NULL;
}

/* A copy of libyaml node @id and everything under it.  Return: the node, or NULL with b->ret set.
 */
static struct cfg_node *copy(struct build *b, int id, int depth)
{
	yaml_node_t *yn = yaml_document_get_node(b->doc, id);

	if (!yn) {
		fail(b, -EINVAL, NULL, "a node refers to nothing");
		return NULL;
	}
	if (depth > TREE_DEPTH_MAX) {
		fail(b, -EINVAL, yn, "nested deeper than 32 levels");
		return NULL;
	}
	switch (yn->type) {
	case YAML_SCALAR_NODE:
		return copy_scalar(b, yn);
	case YAML_SEQUENCE_NODE:
		return copy_seq(b, yn, depth);
	case YAML_MAPPING_NODE:
		return copy_map(b, yn, depth);
	case YAML_NO_NODE:
		break;
	}
	fail(b, -EINVAL, yn, "an empty node");
	return NULL;
}

/*
 * cfg_tree_load - parse @path into *@root (see tree.h).
 * Context: init.  Return: 0, -errno, -EINVAL or -ENOMEM with @err set.
 */
int cfg_tree_load(const char *path, struct cfg_node **root, char *err, size_t errlen)
{
	struct build b = {.path = path, .err = err, .errlen = errlen};
	yaml_parser_t parser;
	yaml_document_t doc;
	FILE *f;
	int ret = 0;

	*root = NULL;
	/* as the loader reads: a regular file of at most CFG_FILE_MAX bytes */
	ret = openfile_stream(path, CFG_FILE_MAX, &f, err, errlen);
	if (ret)
		return ret;
	if (!yaml_parser_initialize(&parser)) {
		errmsg(err, errlen, "%s: out of memory", path);
		ret = -ENOMEM;
		goto err_close;
	}
	yaml_parser_set_input_file(&parser, f);
	if (!yaml_parser_load(&parser, &doc)) {
		if (parser.error == YAML_MEMORY_ERROR) {
			errmsg(err, errlen, "%s: out of memory", path);
			ret = -ENOMEM;
		} else if (parser.error == YAML_READER_ERROR && ferror(f)) {
			errmsg(err, errlen, "%s: read error", path);
			ret = -EIO;
		} else {
			errmsg(err, errlen, "%s:%d:%d: %s", path, (int)parser.problem_mark.line + 1,
			       (int)parser.problem_mark.column + 1,
			       parser.problem ? parser.problem : "syntax error");
			ret = -EINVAL;
		}
		goto err_parser;
	}
	b.doc = &doc;
	if (!yaml_document_get_root_node(&doc)) {
		errmsg(err, errlen, "%s: no YAML document in it", path);
		ret = -EINVAL;
	} else {
		*root = copy(&b, 1, 0); /* libyaml numbers nodes from 1, the root first */
		ret = *root ? 0 : b.ret;
	}
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&parser);
err_close:
	fclose(f);
	return ret;
}

/* cfg_tree_get - the child of @map keyed @key, or NULL.  Context: any. */
const struct cfg_node *cfg_tree_get(const struct cfg_node *map, const char *key)
{
	if (!map || map->kind != CFG_NODE_MAP)
		return NULL;
	for (const struct cfg_node *c = map->first; c; c = c->next)
		if (c->key && !strcmp(c->key, key))
			return c;
	return NULL;
}

/* cfg_tree_free - release @root, its children and its siblings.  Context: init. */
void cfg_tree_free(struct cfg_node *root)
{
	while (root) {
		struct cfg_node *next = root->next;

		cfg_tree_free(root->first);
		free(root->key);
		free(root->value);
		free(root);
		root = next;
	}
}
