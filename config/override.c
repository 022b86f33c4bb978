/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * override.c - the `--set KEY=VALUE` overrides: the argument split, the key
 * as typed resolved in the table, and the value applied over the file's.
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include <yaml.h>

#include "config/internal.h"

/* "KEY=VALUE" split in place at the first '='. */
int cfg_override_parse(char *arg, struct cfg_override *o)
{
	char *eq = strchr(arg, '=');

	if (!eq || eq == arg)
		return -EINVAL;
	*eq = '\0';
	o->key = arg;
	o->value = eq + 1;
	return 0;
}

/* A --set value for a K_PAIR or K_POINTS key is a YAML flow sequence, a K_KV's a flow mapping. */
static int apply_yaml_value(struct ctx *x, int k, int idx, const char *value,
			    const struct origin *o)
{
	yaml_parser_t p;
	yaml_document_t doc;
	yaml_document_t *saved = x->doc;
	yaml_node_t *root;
	int ret;

	if (!yaml_parser_initialize(&p))
		return cfg_report_oom(x, o, NULL);
	yaml_parser_set_input_string(&p, (const unsigned char *)value, strlen(value));
	if (!yaml_parser_load(&p, &doc)) {
		ret = cfg_report(x, o, NULL, "syntax error at column %d: %s",
				 (int)p.problem_mark.column + 1, p.problem ? p.problem : "?");
		goto err_parser;
	}
	x->doc = &doc;
	root = yaml_document_get_root_node(&doc);
	if (!root)
		ret = cfg_report_key(x, o, k, idx, NULL, "expected a sequence, got an empty value");
	else
		ret = cfg_apply_node(x, k, idx, root, o);
	x->doc = saved;
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&p);
	return ret;
}

/* Apply --set number @i: "rig.links.1.mass_kg" or "rig.links[1].mass_kg". */
int cfg_apply_override(struct ctx *x, int i)
{
	const struct cfg_override *ov = &x->over[i];
	struct origin o = {.seen = true, .over = i};
	char shown[KEYPATH_MAX], msg[2 * KEYPATH_MAX + 64];
	int k, idx, elem, ret;

	if (!ov->key || !ov->value)
		return cfg_report(x, &o, NULL, "missing key or value");
	if (cfg_resolve_key(ov->key, &k, &idx, &elem, shown, sizeof(shown), msg, sizeof(msg)))
		return cfg_report(x, &o, NULL, "%s", msg);
	o.key = k;
	o.idx = idx;
	if (cfg_keys[k].type == K_PAIR && elem >= 0) {
		double *dst = field(x->c, &cfg_keys[k], 0);
		char sub[16];

		snprintf(sub, sizeof(sub), "[%d]", elem);
		ret = cfg_apply_number(x, k, 0, sub, ov->value, true, &o, &dst[elem]);
		if (!ret)
			cfg_mark_present(x, k, 0, &o);
		return ret;
	}
	if (cfg_keys[k].type == K_PAIR || cfg_keys[k].type == K_POINTS || cfg_keys[k].type == K_KV)
		return apply_yaml_value(x, k, idx, ov->value, &o);
	ret = cfg_apply_scalar(x, k, idx, ov->value, true, &o);
	if (!ret)
		cfg_mark_present(x, k, idx, &o);
	return ret;
}
