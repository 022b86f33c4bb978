/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cfg.c - the experiment file loader's pipeline: defaults -> the file,
 * read once -> the pre-scan (prescan.c) -> the YAML document (libyaml
 * document API), walked key by key against the table (keys.c), each value
 * applied (apply.c) -> `--set` overrides (override.c) -> validation
 * (check.c) -> a struct the caller keeps const.  Every value's origin is
 * kept (cfgerr.c), so that errors read FILE:LINE:COL: KEY: message, or
 * name the --set.  No I/O after cfg_load returns.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <yaml.h>

#include "config/errmsg.h"
#include "config/internal.h"
#include "config/openfile.h"

/* ---------------------------------------------------------------------- */
/* The document walk                                                      */
/* ---------------------------------------------------------------------- */

static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath);

static int walk_seq(struct ctx *x, yaml_node_t *seq, int k, const char *ipath)
{
	char g[64], child[KEYPATH_MAX];
	struct origin o = mark_origin(seq->start_mark, k, 0);
	int n;

	if (seq->type != YAML_SEQUENCE_NODE)
		return cfg_report(x, &o, ipath,
				  "expected a sequence of %d mappings (joint 1 first), got %s",
				  CFG_JOINTS, cfg_node_desc(seq, g, sizeof(g)));
	n = seq_len(seq);
	if (n != CFG_JOINTS) {
		if (n > CFG_JOINTS)
			o = mark_origin(seq_item(x, seq, CFG_JOINTS)->start_mark, k, 0);
		return cfg_report(x, &o, ipath,
				  "expected exactly %d entries (joint 1 first), got %d", CFG_JOINTS,
				  n);
	}
	for (int i = 0; i < n; i++) {
		int ret;

		if (snprintf(child, sizeof(child), "%s[%d]", ipath, i) >= (int)sizeof(child))
			return cfg_report(x, &o, ipath, "key path too long");
		ret = walk_map(x, seq_item(x, seq, i), k, i, child);
		if (ret)
			return ret;
	}
	return 0;
}

/* Mapping @map for group key @gk (-1 = the document), instance @idx. */
static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath)
{
	char prefix[KEYPATH_MAX], child[KEYPATH_MAX], g[64];
	struct origin o = mark_origin(map->start_mark, gk, idx);
	const char *here = *ipath ? ipath : "(root)";
	yaml_node_pair_t *pairs, *p;

	if (map->type != YAML_MAPPING_NODE)
		return cfg_report(x, &o, here, "expected a mapping, got %s",
				  cfg_node_desc(map, g, sizeof(g)));
	if (gk < 0)
		x->root = o;
	else
		x->org[gk][idx] = o;
	cfg_group_prefix(gk, prefix, sizeof(prefix));

	pairs = map->data.mapping.pairs.start;
	for (p = pairs; p < map->data.mapping.pairs.top; p++) {
		yaml_node_t *kn = yaml_document_get_node(x->doc, p->key);
		yaml_node_t *vn = yaml_document_get_node(x->doc, p->value);
		struct origin ko = mark_origin(kn->start_mark, gk, idx);
		const char *name;
		int k, ret;

		if (kn->type != YAML_SCALAR_NODE)
			return cfg_report(x, &ko, here, "keys must be plain names, got %s",
					  cfg_node_desc(kn, g, sizeof(g)));
		name = (const char *)kn->data.scalar.value;
		snprintf(child, sizeof(child), "%s%s%s", ipath, gk < 0 ? "" : ".", name);
		for (yaml_node_pair_t *q = pairs; q < p; q++) {
			yaml_node_t *qn = yaml_document_get_node(x->doc, q->key);

			if (qn->type == YAML_SCALAR_NODE &&
			    !strcmp((char *)qn->data.scalar.value, name))
				return cfg_report(x, &ko, child, "duplicate key (first at %d:%d)",
						  (int)qn->start_mark.line + 1,
						  (int)qn->start_mark.column + 1);
		}
		k = cfg_key_lookup(prefix, gk < 0, name);
		if (k < 0)
			return cfg_unknown_key(x, &ko, prefix, here, child, name);
		if (cfg_keys[k].type == K_MAP)
			ret = walk_map(x, vn, k, 0, child);
		else if (cfg_keys[k].type == K_SEQ)
			ret = walk_seq(x, vn, k, child);
		else {
			struct origin vo = mark_origin(vn->start_mark, k, idx);

			ret = cfg_apply_node(x, k, per_joint(&cfg_keys[k]) ? idx : 0, vn, &vo);
		}
		if (ret)
			return ret;
	}
	return 0;
}

/* ---------------------------------------------------------------------- */
/* Paths                                                                  */
/* ---------------------------------------------------------------------- */

/* "config/paper-0.05.yaml" -> "paper-0.05" */
static void base_name(const char *path, char *out, size_t len)
{
	const char *b = strrchr(path, '/');
	const char *dot;
	size_t n;

	memset(out, 0, len);
	b = b ? b + 1 : path;
	dot = strrchr(b, '.');
	n = dot && dot != b ? (size_t)(dot - b) : strlen(b);
	if (n >= len)
		n = len - 1;
	memcpy(out, b, n);
	out[n] = '\0';
}

/* The directory of @path, absolute when realpath() can tell. */
static void dir_of(const char *path, char *out, size_t len)
{
	char d[CFG_PATH_MAX], *abs;
	const char *slash = strrchr(path, '/');

	if (!slash)
		snprintf(d, sizeof(d), ".");
	else if (slash == path)
		snprintf(d, sizeof(d), "/");
	else
		snprintf(d, sizeof(d), "%.*s", (int)(slash - path), path);
	abs = realpath(d, NULL);
	snprintf(out, len, "%s", abs ? abs : d);
	free(abs);
}

/* ---------------------------------------------------------------------- */
/* Reading the file                                                       */
/* ---------------------------------------------------------------------- */

/*
 * The whole of @fd, the file @path, into @buf: at most CFG_FILE_MAX
 * bytes, from its start (pread: a descriptor a client passed keeps its
 * offset).  Return: 0 or -errno with the message in @x's buffer.
 */
static int read_fd(struct ctx *x, int fd, const char *path, unsigned char **buf, size_t *len)
{
	size_t n = 0;
	int ret = 0;

	*buf = malloc(CFG_FILE_MAX + 1);
	if (!*buf) {
		errmsg(x->err, x->errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	for (;;) {
		ssize_t r = pread(fd, *buf + n, CFG_FILE_MAX + 1 - n, (off_t)n);

		if (r < 0 && errno == EINTR)
			continue;
		if (r < 0) {
			ret = -errno;
			errmsg(x->err, x->errlen, "%s: cannot read: %s", path, strerror(errno));
			break;
		}
		if (r == 0)
			break;
		n += (size_t)r;
		if (n > CFG_FILE_MAX) { /* a file that grew, or one of /proc that says 0 bytes */
			ret = -EFBIG;
			errmsg(x->err, x->errlen,
			       "%s: more than the %d bytes an experiment file may have", path,
			       CFG_FILE_MAX);
			break;
		}
	}
	if (ret) {
		free(*buf);
		*buf = NULL;
		return ret;
	}
	*len = n;
	return 0;
}

/*
 * The whole file into @buf (at most CFG_FILE_MAX bytes, read through the
 * one opener of user-named files: a FIFO or a device is refused at once,
 * never waited on).  Return: 0 or -errno with the message in @x's buffer.
 */
static int read_text(struct ctx *x, const char *path, unsigned char **buf, size_t *len)
{
	int fd = openfile_fd(path, CFG_FILE_MAX, x->err, x->errlen), ret;

	if (fd < 0)
		return fd;
	ret = read_fd(x, fd, path, buf, len);
	close(fd);
	return ret;
}

/* ---------------------------------------------------------------------- */
/* The pipeline                                                           */
/* ---------------------------------------------------------------------- */

/* A load's context: @c at its defaults, its source and name, the directories of relative paths. */
static struct ctx *load_begin(const char *path, const struct cfg_override *over, int n_over,
			      struct cfg *c, char *err, size_t errlen)
{
	struct ctx *x;

	cfg_defaults(c);
	x = cfg_ctx_new(c, path, err, errlen);
	if (!x)
		return NULL;
	x->over = over;
	x->n_over = n_over;
	snprintf(c->source, sizeof(c->source), "%s", path);
	base_name(path, c->name, sizeof(c->name));
	dir_of(path, x->dir, sizeof(x->dir));
	dir_of("./x", x->cwd, sizeof(x->cwd)); /* the current directory, for --set file= */
	return x;
}

/* Document @doc walked into the config; a second document in @parser refused. */
static int walk_document(struct ctx *x, yaml_parser_t *parser, yaml_document_t *doc)
{
	yaml_node_t *root = yaml_document_get_root_node(doc);
	yaml_document_t extra;
	int ret;

	if (!root) {
		struct origin o = {.seen = true, .line = 1, .col = 1, .over = -1};

		return cfg_report(x, &o, "(root)", "expected a mapping, got an empty document");
	}
	ret = walk_map(x, root, -1, 0, "");
	if (ret)
		return ret;
	/* a second document would be silently ignored: refuse it */
	if (!yaml_parser_load(parser, &extra))
		return cfg_report_syntax(x, parser);
	if (yaml_document_get_root_node(&extra)) {
		struct origin o = mark_origin(extra.start_mark, -1, 0);

		ret = cfg_report(x, &o, "(root)", "only one YAML document is allowed");
	}
	yaml_document_delete(&extra);
	return ret;
}

/* The model-level @check of cfg_load_checked, reported at its key's place. */
static int deep_check(struct ctx *x, const struct cfg *c,
		      int (*check)(const struct cfg *c, const char **key, char *msg, size_t len))
{
	char msg[CFG_ERR_MAX];
	const char *key = NULL;
	int k;

	msg[0] = '\0';
	if (!check || !check(c, &key, msg, sizeof(msg)))
		return 0;
	k = key ? cfg_key_find(key) : -1;
	if (k < 0 || per_joint(&cfg_keys[k]))
		return cfg_report(x, NULL, key ? key : "(root)", "%s", msg);
	return cfg_report_key(x, NULL, k, 0, NULL, "%s", msg);
}

/* The overrides over the file's values, then presence, bounds, cross-key and @check. */
static int override_and_check(struct ctx *x, int (*check)(const struct cfg *c, const char **key,
							  char *msg, size_t len))
{
	int ret;

	for (int i = 0; i < x->n_over; i++) {
		ret = cfg_apply_override(x, i);
		if (ret)
			return ret;
	}
	ret = cfg_check_presence(x);
	if (ret)
		return ret;
	ret = cfg_check(x, x->c);
	if (!ret)
		ret = deep_check(x, x->c, check);
	return ret;
}

/* The context's text parsed and walked, then overridden and checked, while its document lives. */
static int load_text(struct ctx *x,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len))
{
	yaml_parser_t parser;
	yaml_document_t doc;
	int ret;

	if (!yaml_parser_initialize(&parser))
		return cfg_report_oom(x, NULL, "(root)");
	yaml_parser_set_input_string(&parser, x->text, x->text_len);
	if (!yaml_parser_load(&parser, &doc)) {
		ret = cfg_report_syntax(x, &parser);
	} else {
		x->doc = &doc;
		ret = walk_document(x, &parser, &doc);
		if (!ret)
			ret = override_and_check(x, check);
		yaml_document_delete(&doc);
		x->doc = NULL;
	}
	yaml_parser_delete(&parser);
	return ret;
}

int cfg_load(const char *path, const struct cfg_override *over, int n_over, struct cfg *c,
	     char *err, size_t errlen)
{
	return cfg_load_checked(path, over, n_over, NULL, c, err, errlen);
}

/* The text of @x parsed, walked, overridden and checked; @text freed. */
static int load_read(struct ctx *x, unsigned char *text,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len))
{
	int ret;

	x->text = text;
	ret = cfg_prescan(x);
	if (!ret)
		ret = load_text(x, check);
	free(text);
	return ret;
}

int cfg_load_checked(const char *path, const struct cfg_override *over, int n_over,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
		     struct cfg *c, char *err, size_t errlen)
{
	struct ctx *x = load_begin(path, over, n_over, c, err, errlen);
	unsigned char *text = NULL;
	int ret;

	if (!x)
		return -ENOMEM;
	ret = read_text(x, path, &text, &x->text_len);
	if (!ret)
		ret = load_read(x, text, check);
	free(x);
	return ret;
}

int cfg_load_fd_checked(int fd, const char *name, const char *cwd, const struct cfg_override *over,
			int n_over,
			int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
			struct cfg *c, char *err, size_t errlen)
{
	const char *slash = strrchr(name, '/');
	unsigned char *text = NULL;
	struct ctx *x;
	int ret;

	if (name[0] != '/' || cwd[0] != '/' || strlen(cwd) >= CFG_PATH_MAX) {
		errmsg(err, errlen,
		       "%s: the file's name and the caller's directory must be "
		       "absolute paths",
		       name);
		return -EINVAL;
	}
	cfg_defaults(c);
	x = cfg_ctx_new(c, name, err, errlen);
	if (!x)
		return -ENOMEM;
	x->over = over;
	x->n_over = n_over;
	x->no_fs = true;
	snprintf(c->source, sizeof(c->source), "%s", name);
	base_name(name, c->name, sizeof(c->name));
	/* strings only: the names are the client's, never resolved here */
	snprintf(x->dir, sizeof(x->dir), "%.*s", slash == name ? 1 : (int)(slash - name), name);
	snprintf(x->cwd, sizeof(x->cwd), "%s", cwd);
	ret = openfile_check_fd(fd, name, CFG_FILE_MAX, err, errlen);
	if (!ret)
		ret = read_fd(x, fd, name, &text, &x->text_len);
	if (!ret)
		ret = load_read(x, text, check);
	free(x);
	return ret;
}
