/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * protocol.c - the socket's wire format: a request line checked and parsed
 * into a struct proto_req, every refusal with its reason, and the JSON of
 * replies and telemetry records.  Pure: no socket, no state.
 */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "config/errmsg.h"
#include "config/jnum.h"
#include "daemon/loop.h"
#include "daemon/protocol.h"

static const struct {
	const char *name;
	enum proto_op op;
} ops[] = {
    {"status", PROTO_STATUS},	  {"start", PROTO_START}, {"stop", PROTO_STOP},
    {"safe", PROTO_SAFE},	  {"reset", PROTO_RESET}, {"subscribe", PROTO_SUBSCRIBE},
    {"shutdown", PROTO_SHUTDOWN},
};

bool proto_op_privileged(enum proto_op op)
{
	return op != PROTO_STATUS && op != PROTO_SUBSCRIBE;
}

const char *proto_op_name(enum proto_op op)
{
	return ops[op].name;
}

static bool key_allowed(enum proto_op op, const char *key)
{
	if (!strcmp(key, "cmd"))
		return true;
	if (op == PROTO_START)
		return !strcmp(key, "file") || !strcmp(key, "name") || !strcmp(key, "cwd") ||
		       !strcmp(key, "out") || !strcmp(key, "profiles") || !strcmp(key, "set");
	if (op == PROTO_SUBSCRIBE)
		return !strcmp(key, "decimation");
	return false;
}

static int copy_str(json_t *v, const char *what, char *dst, size_t len, char *err, size_t errlen)
{
	if (!json_is_string(v)) {
		errmsg(err, errlen, "'%s' must be a string", what);
		return -EINVAL;
	}
	if (json_string_length(v) >= len || strlen(json_string_value(v)) != json_string_length(v)) {
		errmsg(err, errlen, "'%s' is too long or holds a NUL byte", what);
		return -EINVAL;
	}
	memcpy(dst, json_string_value(v), json_string_length(v) + 1);
	return 0;
}

/* Nothing but spaces, tabs and CRs. */
static bool blank(const char *line, size_t len)
{
	size_t i = 0;

	while (i < len && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r'))
		i++;
	return i == len;
}

/* The request's "cmd" into @req->op, and no key that command does not take. */
static int parse_cmd(json_t *o, struct proto_req *req, char *err, size_t errlen)
{
	json_t *v = json_object_get(o, "cmd");
	const char *key;
	size_t i;

	if (!json_is_string(v)) {
		errmsg(err, errlen,
		       "missing \"cmd\": one of status, start, stop, safe, reset, "
		       "subscribe, shutdown");
		return -EINVAL;
	}
	for (i = 0; i < sizeof(ops) / sizeof(ops[0]); i++)
		if (!strcmp(json_string_value(v), ops[i].name))
			break;
	if (i == sizeof(ops) / sizeof(ops[0])) {
		errmsg(err, errlen,
		       "unknown command '%.64s': one of status, start, stop, safe, reset, "
		       "subscribe, shutdown",
		       json_string_value(v));
		return -EINVAL;
	}
	req->op = ops[i].op;
	json_object_foreach(o, key, v)
	{
		if (!key_allowed(req->op, key)) {
			errmsg(err, errlen, "'%s' takes no key '%.64s'", ops[i].name, key);
			return -EINVAL;
		}
	}
	return 0;
}

/* A start's "set": KEY: "VALUE" overrides, at most PROTO_SET_MAX. */
static int parse_set(json_t *v, struct proto_req *req, char *err, size_t errlen)
{
	json_t *sv;
	const char *sk;

	if (!json_is_object(v)) {
		errmsg(err, errlen, "\"set\" is an object of KEY: \"VALUE\"");
		return -EINVAL;
	}
	json_object_foreach(v, sk, sv)
	{
		if (req->n_set == PROTO_SET_MAX) {
			errmsg(err, errlen, "at most %d overrides", PROTO_SET_MAX);
			return -EINVAL;
		}
		if (strlen(sk) >= sizeof(req->set_key[0])) {
			errmsg(err, errlen, "override key too long");
			return -EINVAL;
		}
		snprintf(req->set_key[req->n_set], sizeof(req->set_key[0]), "%s", sk);
		if (copy_str(sv, sk, req->set_val[req->n_set], sizeof(req->set_val[0]), err,
			     errlen))
			return -EINVAL;
		req->n_set++;
	}
	return 0;
}

/* An index into the descriptors passed with the line, or -EINVAL. */
static int fd_index(json_t *v, const char *what, char *err, size_t errlen)
{
	if (!json_is_integer(v) || json_integer_value(v) < 0 ||
	    json_integer_value(v) >= PROTO_FDS_MAX) {
		errmsg(err, errlen,
		       "\"%s\" is the index of a descriptor passed with the request "
		       "(SCM_RIGHTS), 0 to %d",
		       what, PROTO_FDS_MAX - 1);
		return -EINVAL;
	}
	return (int)json_integer_value(v);
}

/* An absolute path string @key of @o into @dst (required). */
static int abs_str(json_t *o, const char *key, char *dst, size_t len, char *err, size_t errlen)
{
	json_t *v = json_object_get(o, key);

	if (!v) {
		errmsg(err, errlen, "start needs \"%s\" (docs/socket.md, \"start\")", key);
		return -EINVAL;
	}
	if (copy_str(v, key, dst, len, err, errlen))
		return -EINVAL;
	if (dst[0] != '/') {
		errmsg(err, errlen, "\"%s\" must be an absolute path", key);
		return -EINVAL;
	}
	return 0;
}

/* A start's "profiles": [INDEX or null, INDEX or null], one per joint. */
static int parse_profiles(json_t *v, struct proto_req *req, char *err, size_t errlen)
{
	if (!json_is_array(v) || json_array_size(v) != CFG_JOINTS) {
		errmsg(err, errlen,
		       "\"profiles\" is [INDEX or null, INDEX or null], one per joint");
		return -EINVAL;
	}
	for (int j = 0; j < CFG_JOINTS; j++) {
		json_t *x = json_array_get(v, (size_t)j);

		if (json_is_null(x))
			continue;
		req->csv_fd[j] = fd_index(x, "profiles", err, errlen);
		if (req->csv_fd[j] < 0)
			return -EINVAL;
	}
	return 0;
}

/*
 * A start: "file", the index of the experiment file's descriptor; "name"
 * its absolute path and "cwd" the client's directory (strings the daemon
 * never resolves); "out", a run directory's descriptor; "profiles", the
 * CSV profiles' descriptors; "set".  A path in "file" is an old client's.
 */
static int parse_start(json_t *o, struct proto_req *req, char *err, size_t errlen)
{
	json_t *v = json_object_get(o, "file");

	if (json_is_string(v)) {
		errmsg(err, errlen,
		       "\"file\" is a path: this flexrigd opens no file a client names; it reads "
		       "the experiment file from a descriptor the client opened and passed "
		       "(SCM_RIGHTS, docs/socket.md): use a flexrig client of this version");
		return -EINVAL;
	}
	if (!v) {
		errmsg(err, errlen,
		       "start needs \"file\": the index of the experiment file's descriptor");
		return -EINVAL;
	}
	req->file_fd = fd_index(v, "file", err, errlen);
	if (req->file_fd < 0)
		return -EINVAL;
	if (abs_str(o, "name", req->file, sizeof(req->file), err, errlen) ||
	    abs_str(o, "cwd", req->cwd, sizeof(req->cwd), err, errlen))
		return -EINVAL;
	v = json_object_get(o, "out");
	if (v) {
		req->out_fd = fd_index(v, "out", err, errlen);
		if (req->out_fd < 0)
			return -EINVAL;
	}
	v = json_object_get(o, "profiles");
	if (v && parse_profiles(v, req, err, errlen))
		return -EINVAL;
	v = json_object_get(o, "set");
	return v ? parse_set(v, req, err, errlen) : 0;
}

/* A subscribe's "decimation", 1 if not given. */
static int parse_subscribe(json_t *o, struct proto_req *req, char *err, size_t errlen)
{
	json_t *v = json_object_get(o, "decimation");

	if (!v)
		return 0;
	if (!json_is_integer(v) || json_integer_value(v) < 1 || json_integer_value(v) > 100000) {
		errmsg(err, errlen, "\"decimation\" is an integer from 1 to 100000");
		return -EINVAL;
	}
	req->decimation = (int)json_integer_value(v);
	return 0;
}

int proto_parse(const char *line, size_t len, struct proto_req *req, char *err, size_t errlen)
{
	json_error_t je;
	json_t *o;
	int ret;

	memset(req, 0, sizeof(*req));
	req->decimation = 1;
	req->file_fd = req->out_fd = req->csv_fd[0] = req->csv_fd[1] = -1;
	if (blank(line, len)) {
		errmsg(err, errlen,
		       "an empty line: a request is a JSON object like "
		       "{\"cmd\": \"status\"}");
		return -EINVAL;
	}
	o = json_loadb(line, len, JSON_REJECT_DUPLICATES, &je);
	if (!o) {
		errmsg(err, errlen, "not JSON: %s at column %d", je.text, je.column);
		return -EINVAL;
	}
	if (!json_is_object(o)) {
		errmsg(err, errlen, "a request is a JSON object like {\"cmd\": \"status\"}");
		ret = -EINVAL;
	} else {
		ret = parse_cmd(o, req, err, errlen);
	}
	if (!ret && req->op == PROTO_START)
		ret = parse_start(o, req, err, errlen);
	if (!ret && req->op == PROTO_SUBSCRIBE)
		ret = parse_subscribe(o, req, err, errlen);
	json_decref(o);
	return ret;
}

/* ---- replies and records ---- */

json_t *proto_error(const char *msg)
{
	return json_pack("{s:b, s:s}", "ok", 0, "error", msg);
}

json_t *proto_config_error(const char *msg)
{
	return json_pack("{s:b, s:s, s:b}", "ok", 0, "error", msg, "config_error", 1);
}

json_t *proto_output_error(const char *msg)
{
	return json_pack("{s:b, s:s, s:b}", "ok", 0, "error", msg, "output_error", 1);
}

char *proto_line(json_t *o)
{
	char *s = json_dumps(o, JSON_COMPACT | JSON_REAL_PRECISION(10));

	json_decref(o);
	return s;
}

static json_t *pair(const double *v)
{
	return json_pack("[f, f]", v[0], v[1]);
}

/* [a, b] with null for what is not known (NaN: no estimator, no truth). */
static json_t *pair_or_null(double a, double b)
{
	return json_pack("[o, o]", jnum(a), jnum(b));
}

json_t *proto_record(const struct tick_record *r)
{
	double t = (double)r->t_ns * 1e-9;

	return json_pack(
	    "{s:I, s:I, s:f, s:s, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:o, s:I, s:I, "
	    "s:i, s:o, s:o, s:o, s:o, s:o, s:o}",
	    "tick", (json_int_t)r->tick, "loop_tick", (json_int_t)r->loop_tick, "t_s", t, "state",
	    loop_state_name((int)r->state), "cmd_V", pair(r->cmd_V), "theta_rad",
	    pair(r->theta_rad), "defl_m", pair(r->defl_m), "model_theta_rad",
	    pair(r->model_theta_rad), "model_defl_m", pair(r->model_defl_m), "err_theta_rad",
	    pair(r->err_theta_rad), "err_defl_m", pair(r->err_defl_m), "setpoint_rad",
	    pair(r->setpoint_rad), "tip_rad", pair(r->tip_rad), "latency_ns",
	    (json_int_t)r->latency_ns, "compute_ns", (json_int_t)r->compute_ns, "faults",
	    (int)r->faults, "est_tip_rad", pair_or_null(r->est_tip_rad[0], r->est_tip_rad[1]),
	    "innov_theta_rad", pair_or_null(r->innov[0], r->innov[1]), "innov_defl_m",
	    pair_or_null(r->innov[2], r->innov[3]), "nis", jnum(r->nis), "true_theta_rad",
	    pair_or_null(r->true_theta_rad[0], r->true_theta_rad[1]), "true_tip_rad",
	    pair_or_null(r->true_tip_rad[0], r->true_tip_rad[1]));
}
