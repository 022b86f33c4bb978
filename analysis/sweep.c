/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sweep.c - a sweep's data: its axes (--payload, --param KEY=, each a
 * list of values as typed), the grid of runs over them (label, directory,
 * overrides of each), the check that every run's config loads, and
 * sweep.json, the record of the runs and their metrics.  Running them is
 * sweeprun.c; the page, sweeppage.c.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/page.h"
#include "analysis/report.h"
#include "analysis/sweep.h"
#include "analysis/sweep_internal.h"
#include "config/exitcode.h"

/* "a,b,c" into @ax.  Return: 0 or -EINVAL with a message on stderr. */
static int parse_list(struct sweep_axis *ax, const char *key, const char *list)
{
	const char *p = list;

	snprintf(ax->key, sizeof(ax->key), "%s", key);
	ax->n = 0;
	ax->numeric = true;
	while (*p) {
		const char *comma = strchr(p, ',');
		size_t len = comma ? (size_t)(comma - p) : strlen(p);
		char *end;

		if (ax->n == SWEEP_VALUES_MAX || len == 0 || len >= SWEEP_VALUE_LEN) {
			fprintf(stderr,
				"flexrig: sweep: %s: bad value list '%s' (at most %d values, "
				"none empty)\n",
				key, list, SWEEP_VALUES_MAX);
			return -EINVAL;
		}
		memcpy(ax->val[ax->n], p, len);
		ax->val[ax->n][len] = '\0';
		ax->num[ax->n] = strtod(ax->val[ax->n], &end);
		if (*end || end == ax->val[ax->n] || !isfinite(ax->num[ax->n])) {
			ax->num[ax->n] = NAN;
			ax->numeric = false;
		}
		ax->n++;
		p = comma ? comma + 1 : p + len;
	}
	if (ax->n == 0) {
		fprintf(stderr, "flexrig: sweep: %s: no values\n", key);
		return -EINVAL;
	}
	return 0;
}

int sweep_set_payload(struct sweep *s, const char *list)
{
	if (parse_list(&s->pay, "payload", list))
		return -EINVAL;
	for (int i = 0; i < s->pay.n; i++) {
		if (!isfinite(s->pay.num[i]) || s->pay.num[i] < 0) {
			fprintf(stderr, "flexrig: sweep: payload '%s' is not a mass in kg\n",
				s->pay.val[i]);
			return -EINVAL;
		}
	}
	s->has_pay = true;
	return 0;
}

int sweep_set_param(struct sweep *s, const char *key, const char *list)
{
	if (parse_list(&s->par, key, list))
		return -EINVAL;
	s->has_par = true;
	return 0;
}

int sweep_run_overrides(const struct sweep *s, const struct sweep_run *r,
			char kv[][2][SWEEP_KV_LEN])
{
	int n = 0;

	for (int i = 0; i < s->n_sets; i++) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "%s", s->sets[i].key);
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->sets[i].value);
		n++;
	}
	if (r->pi >= 0) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "rig.payload.mass_kg");
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->pay.val[r->pi]);
		n++;
		snprintf(kv[n][0], sizeof(kv[n][0]), "rig.payload.inertia_kgm2");
		snprintf(kv[n][1], sizeof(kv[n][1]), "%.17g",
			 SWEEP_PAYLOAD_INERTIA_PER_KG * s->pay.num[r->pi]);
		n++;
	}
	if (r->qi >= 0) {
		snprintf(kv[n][0], sizeof(kv[n][0]), "%s", s->par.key);
		snprintf(kv[n][1], sizeof(kv[n][1]), "%s", s->par.val[r->qi]);
		n++;
	}
	/* a sweep never drives hardware, and never waits for the wall clock */
	snprintf(kv[n][0], sizeof(kv[n][0]), "backend.type");
	snprintf(kv[n][1], sizeof(kv[n][1]), "sim");
	n++;
	snprintf(kv[n][0], sizeof(kv[n][0]), "loop.clock");
	snprintf(kv[n][1], sizeof(kv[n][1]), "virtual");
	n++;
	return n;
}

int sweep_plan(struct sweep *s)
{
	int np = s->has_pay ? s->pay.n : 1, nq = s->has_par ? s->par.n : 1;

	if (np * nq > SWEEP_RUNS_MAX) {
		fprintf(stderr, "flexrig: sweep: %d runs, at most %d\n", np * nq, SWEEP_RUNS_MAX);
		return EXIT_USAGE;
	}
	for (int i = 0; i < np; i++) {
		for (int k = 0; k < nq; k++) {
			struct sweep_run *r = &s->runs[s->n_runs];
			char tag[2 * SWEEP_VALUE_LEN + 8];

			r->pi = s->has_pay ? i : -1;
			r->qi = s->has_par ? k : -1;
			r->status = -1;
			if (s->has_pay && s->has_par)
				snprintf(r->label, sizeof(r->label), "%s, %s", s->pay.val[i],
					 s->par.val[k]);
			else
				snprintf(r->label, sizeof(r->label), "%s",
					 s->has_pay ? s->pay.val[i] : s->par.val[k]);
			snprintf(tag, sizeof(tag), "%s%s%s", s->has_pay ? s->pay.val[i] : "",
				 s->has_pay && s->has_par ? "-" : "",
				 s->has_par ? s->par.val[k] : "");
			for (char *c = tag; *c; c++)
				if (*c == '/' || *c == ' ' || *c == ',')
					*c = '_';
			if (snprintf(r->dir, sizeof(r->dir), "%s/%02d-%s", s->out, s->n_runs,
				     tag) >= (int)sizeof(r->dir)) {
				fprintf(stderr, "flexrig: sweep: directory name too long\n");
				return EXIT_USAGE;
			}
			s->n_runs++;
		}
	}
	return 0;
}

int sweep_check_configs(struct sweep *s)
{
	static struct cfg c;
	char kv[SWEEP_OVERRIDES_MAX][2][SWEEP_KV_LEN], err[CFG_ERR_MAX];

	for (int i = 0; i < s->n_runs; i++) {
		struct cfg_override ov[SWEEP_OVERRIDES_MAX];
		int n = sweep_run_overrides(s, &s->runs[i], kv);

		for (int k = 0; k < n; k++) {
			ov[k].key = kv[k][0];
			ov[k].value = kv[k][1];
		}
		if (cfg_load(s->file, ov, n, &c, err, sizeof(err))) {
			fprintf(stderr, "flexrig: sweep %s: %s\n", s->runs[i].label, err);
			return EXIT_CONFIG;
		}
		if (i == 0 && s->has_pay && c.backend.sim.payload_mass_kg >= 0)
			fprintf(
			    stderr,
			    "flexrig: sweep: note: %s pins backend.sim.payload_mass_kg = %g kg; "
			    "the simulated plant keeps that payload while the rig's (the model's) "
			    "is swept\n",
			    s->file, c.backend.sim.payload_mass_kg);
	}
	return 0;
}

int sweep_write_json(const struct sweep *s)
{
	unsigned long mark = page_mark();
	json_t *o = json_object(), *runs = json_array();
	char path[CFG_PATH_MAX + 32], *text;
	int ret;

	json_object_set_new(o, "file", json_string(s->file));
	json_object_set_new(o, "payload_inertia_kgm2_per_kg",
			    json_real(SWEEP_PAYLOAD_INERTIA_PER_KG));
	json_object_set_new(o, "jobs", json_integer(s->jobs));
	json_object_set_new(o, "wall_s", json_real(s->wall_s));
	for (int i = 0; i < s->n_runs; i++) {
		const struct sweep_run *r = &s->runs[i];
		json_t *ro = json_object();

		json_object_set_new(ro, "label", json_string(r->label));
		json_object_set_new(ro, "dir", json_string(r->dir));
		if (r->pi >= 0)
			json_object_set_new(ro, "payload_kg", json_real(s->pay.num[r->pi]));
		if (r->qi >= 0) {
			json_t *pv = json_object();

			json_object_set_new(pv, s->par.key, json_string(s->par.val[r->qi]));
			json_object_set_new(ro, "param", pv);
		}
		json_object_set_new(ro, "exit", json_integer(r->status));
		json_object_set_new(ro, "wall_s", json_real(r->wall_s));
		json_object_set_new(ro, "metrics", r->rep ? report_json(r->rep) : json_null());
		json_array_append_new(runs, ro);
	}
	json_object_set_new(o, "runs", runs);
	text = json_dumps(o, JSON_INDENT(2) | JSON_REAL_PRECISION(12));
	json_decref(o);
	if (!text || page_lost_since(mark)) { /* a value lost on the way: no file */
		free(text);
		return -ENOMEM;
	}
	snprintf(path, sizeof(path), "%s/sweep.json", s->out);
	ret = page_write_file(path, text, strlen(text));
	free(text);
	return ret;
}

void sweep_free(struct sweep *s)
{
	for (int i = 0; i < s->n_runs; i++) {
		if (s->runs[i].rep)
			report_free(s->runs[i].rep);
		free(s->runs[i].rep);
	}
}
