/*
 * export.c - flexrig export: a run directory into one HDF5 file.  run.csv
 * comes through hal/runcsv, config.yaml through config/tree, summary.json
 * and metrics.json through jansson; everything is read and checked before
 * the file is created, and a failed write unwinds to a removed temporary
 * file.  The layout is docs/hdf5.md.
 */
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <hdf5.h>
#include <jansson.h>

#include "analysis/export.h"
#include "config/errmsg.h"
#include "config/tree.h"
#include "hal/runcols.h"
#include "hal/runcsv.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

#define LAYOUT_VERSION 1		  /* docs/hdf5.md's layout; bumped when it changes */
#define TEXT_MAX       (16 << 20)	  /* config.yaml, summary.json, metrics.json at most */
#define EXACT_INT_MAX  9007199254740992.0 /* 2^53: every integer up to here is a double */

/* ---------------------------------------------------------------------- */
/* Inputs                                                                 */
/* ---------------------------------------------------------------------- */

/* What a run directory holds, read and checked before anything is written. */
struct run_in {
	struct runcsv csv;
	char *yaml;			   /* config.yaml's text */
	struct cfg_node *config;	   /* and its tree */
	char *summary_text, *metrics_text; /* NULL when absent */
	json_t *summary, *metrics;
};

/*
 * The whole of @path into *@text (NUL-terminated).  Return: 0, -ENOENT
 * quietly when @quiet_enoent and the file is not there, else -errno with
 * @err set.
 */
static int read_text(const char *path, char **text, bool quiet_enoent, char *err, size_t errlen)
{
	struct stat sb;
	char *buf;
	size_t len = 0;
	int fd, ret;

	*text = NULL;
	fd = open(path, O_RDONLY | O_CLOEXEC);
	if (fd < 0) {
		ret = -errno;
		if (!(quiet_enoent && ret == -ENOENT))
			errmsg(err, errlen, "%s: %s", path, strerror(-ret));
		return ret;
	}
	if (fstat(fd, &sb)) {
		ret = -errno;
		errmsg(err, errlen, "%s: %s", path, strerror(-ret));
	} else if (!S_ISREG(sb.st_mode)) {
		ret = -EINVAL;
		errmsg(err, errlen, "%s: not a regular file", path);
	} else if (sb.st_size > TEXT_MAX) {
		ret = -EFBIG;
		errmsg(err, errlen, "%s: larger than 16 MiB", path);
	} else {
		ret = 0;
	}
	if (ret) {
		close(fd);
		return ret;
	}
	buf = malloc((size_t)sb.st_size + 1);
	if (!buf) {
		errmsg(err, errlen, "%s: out of memory", path);
		close(fd);
		return -ENOMEM;
	}
	while (len < (size_t)sb.st_size) {
		ssize_t n = read(fd, buf + len, (size_t)sb.st_size - len);

		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			break;
		len += (size_t)n;
	}
	close(fd);
	if (len != (size_t)sb.st_size) {
		errmsg(err, errlen, "%s: read error", path);
		free(buf);
		return -EIO;
	}
	buf[len] = '\0';
	*text = buf;
	return 0;
}

/* summary.json or metrics.json, if there.  Return: 0 (absent or read) or -errno. */
static int read_json(const char *dir, const char *name, char **text, json_t **j, char *err,
		     size_t errlen)
{
	char path[1024];
	json_error_t je;
	int ret;

	*j = NULL;
	snprintf(path, sizeof(path), "%s/%s", dir, name);
	ret = read_text(path, text, true, err, errlen);
	if (ret == -ENOENT)
		return 0;
	if (ret)
		return ret;
	*j = json_loads(*text, 0, &je);
	if (!*j || !json_is_object(*j)) {
		if (*j)
			errmsg(err, errlen, "%s: not a JSON object", path);
		else
			errmsg(err, errlen, "%s:%d:%d: %s", path, je.line, je.column, je.text);
		json_decref(*j);
		*j = NULL;
		free(*text);
		*text = NULL;
		return -EINVAL;
	}
	return 0;
}

static void run_in_free(struct run_in *in)
{
	runcsv_free(&in->csv);
	free(in->yaml);
	cfg_tree_free(in->config);
	free(in->summary_text);
	free(in->metrics_text);
	json_decref(in->summary);
	json_decref(in->metrics);
	memset(in, 0, sizeof(*in));
}

/* Column names that cannot be HDF5 names, or appear twice. */
static int check_names(const struct runcsv *csv, const char *path, char *err, size_t errlen)
{
	for (size_t i = 0; i < csv->cols; i++) {
		const char *n = csv->names[i];

		if (!n[0] || strchr(n, '/') || !strcmp(n, ".")) {
			errmsg(err, errlen,
			       "%s: column %zu's name '%s' cannot name an HDF5 dataset", path,
			       i + 1, n);
			return -EINVAL;
		}
		for (size_t k = 0; k < i; k++)
			if (!strcmp(csv->names[k], n)) {
				errmsg(err, errlen,
				       "%s: column '%s' appears twice (columns %zu and %zu)", path,
				       n, k + 1, i + 1);
				return -EINVAL;
			}
	}
	return 0;
}

/* What a failure to read an input means: unreadable, not a run, or no memory. */
static enum export_fail read_fail(int ret)
{
	return ret == -EINVAL ? EXPORT_BAD_RUN : ret == -ENOMEM ? EXPORT_WRITE : EXPORT_NO_RUN;
}

/* Everything of @dir into @in, checked.  Return: 0 or -errno with @err and @why set. */
static int run_in_load(struct run_in *in, const char *dir, enum export_fail *why, char *err,
		       size_t errlen)
{
	char path[1024];
	struct stat sb;
	json_t *rw;
	int ret;

	memset(in, 0, sizeof(*in));
	*why = EXPORT_NO_RUN;
	if (stat(dir, &sb)) {
		ret = -errno;
		errmsg(err, errlen, "%s: %s", dir, strerror(-ret));
		return ret;
	}
	if (!S_ISDIR(sb.st_mode)) {
		errmsg(err, errlen, "%s: not a directory (flexrig export takes a run directory)",
		       dir);
		return -ENOTDIR;
	}
	snprintf(path, sizeof(path), "%s/run.csv", dir);
	if (stat(path, &sb)) {
		ret = -errno;
		errmsg(err, errlen, "%s: %s%s", path, strerror(-ret),
		       ret == -ENOENT ? " (not a run directory?)" : "");
		return ret;
	}
	ret = runcsv_load(path, &in->csv, err, errlen);
	if (ret) {
		*why = read_fail(ret);
		return ret;
	}
	if (in->csv.torn_line) {
		errmsg(err, errlen,
		       "%s:%zu: the last line is torn (the run did not end cleanly: a crash, or a "
		       "full disk); run.h5 holds whole runs only: to export the %zu whole rows "
		       "before it, delete that line first",
		       path, in->csv.torn_line, in->csv.rows);
		ret = -EINVAL;
		goto err_free;
	}
	ret = check_names(&in->csv, path, err, errlen); /* -EINVAL */
	if (ret)
		goto err_free;

	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	ret = read_text(path, &in->yaml, false, err, errlen);
	if (!ret)
		ret = cfg_tree_load(path, &in->config, err, errlen);
	if (!ret && in->config->kind != CFG_NODE_MAP) {
		errmsg(err, errlen, "%s: not a mapping of keys", path);
		ret = -EINVAL;
	}
	if (ret)
		goto err_free;

	ret = read_json(dir, "summary.json", &in->summary_text, &in->summary, err, errlen);
	if (!ret)
		ret = read_json(dir, "metrics.json", &in->metrics_text, &in->metrics, err, errlen);
	if (ret)
		goto err_free;
	/* a run.csv cut at a line boundary after the run ended is as torn */
	rw = in->summary ? json_object_get(in->summary, "rows_written") : NULL;
	if (json_is_integer(rw) && (json_int_t)in->csv.rows != json_integer_value(rw)) {
		errmsg(err, errlen,
		       "%s/run.csv has %zu rows, but summary.json says %lld were written: "
		       "run.csv was cut or changed after the run",
		       dir, in->csv.rows, (long long)json_integer_value(rw));
		ret = -EINVAL;
		goto err_free;
	}
	*why = EXPORT_OK;
	return 0;

err_free:
	*why = read_fail(ret);
	run_in_free(in);
	return ret;
}

/* ---------------------------------------------------------------------- */
/* HDF5 output                                                            */
/* ---------------------------------------------------------------------- */

struct h5 {
	hid_t file;
	hid_t str;	       /* variable-length UTF-8 strings */
	hid_t lcpl;	       /* links: UTF-8 names, intermediate groups not created */
	hid_t gcpl;	       /* groups: members kept in creation order, no timestamps */
	hid_t acpl;	       /* attributes: UTF-8 names */
	const char *path;      /* the file's final name, for messages */
	const char *yaml_path; /* config.yaml's, for messages about it */
	int ret;	       /* first failure */
	enum export_fail why;
	char *err;
	size_t errlen;
};

struct h5_reason {
	char first[256]; /* the innermost error's description */
	char os[128];	 /* the operating system's words, when a system call failed */
};

static herr_t reason_cb(unsigned n, const H5E_error2_t *e, void *data)
{
	struct h5_reason *r = data;
	const char *m = e->desc ? strstr(e->desc, "error message = '") : NULL;

	if (n == 0 && e->desc)
		snprintf(r->first, sizeof(r->first), "%s", e->desc);
	if (m && !r->os[0]) {
		const char *s = m + strlen("error message = '"), *q = strchr(s, '\'');
		int len = q ? (int)(q - s) : (int)strlen(s);

		snprintf(r->os, sizeof(r->os), "%.*s", len, s);
	}
	return 0;
}

/* Remember the first failure: "FILE: what: HDF5's (or the system's) reason". */
static int h5_fail(struct h5 *h, hid_t loc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int h5_fail(struct h5 *h, hid_t loc, const char *fmt, ...)
{
	struct h5_reason r = {"", ""};
	char what[512], where[256] = "";
	va_list ap;

	H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, reason_cb, &r);
	H5Eclear2(H5E_DEFAULT);
	if (h->ret)
		return h->ret;
	va_start(ap, fmt);
	vsnprintf(what, sizeof(what), fmt, ap);
	va_end(ap);
	if (loc >= 0 && H5Iget_name(loc, where, sizeof(where)) <= 0)
		where[0] = '\0';
	errmsg(h->err, h->errlen, "%s: %s%s%s: %s", h->path, where, where[0] ? ": " : "", what,
	       r.os[0]	    ? r.os
	       : r.first[0] ? r.first
			    : "HDF5 gave no reason");
	h->ret = -EIO;
	h->why = EXPORT_WRITE;
	return h->ret;
}

static int attr(struct h5 *h, hid_t loc, const char *name, hid_t ftype, hid_t mtype, int rank,
		const hsize_t *dims, const void *buf)
{
	hid_t space = rank ? H5Screate_simple(rank, dims, NULL) : H5Screate(H5S_SCALAR), a;
	herr_t r;

	if (h->ret)
		return h->ret;
	if (space < 0)
		return h5_fail(h, loc, "attribute %s: dataspace", name);
	a = H5Acreate2(loc, name, ftype, space, h->acpl, H5P_DEFAULT);
	H5Sclose(space);
	if (a < 0)
		return h5_fail(h, loc, "attribute %s", name);
	r = H5Awrite(a, mtype, buf);
	if (H5Aclose(a) < 0 || r < 0)
		return h5_fail(h, loc, "attribute %s", name);
	return 0;
}

static int attr_str(struct h5 *h, hid_t loc, const char *name, const char *s)
{
	return attr(h, loc, name, h->str, h->str, 0, NULL, &s);
}

static int attr_strs(struct h5 *h, hid_t loc, const char *name, const char *const *v, size_t n)
{
	hsize_t dims[1] = {n};

	return attr(h, loc, name, h->str, h->str, 1, dims, v);
}

static int attr_f64(struct h5 *h, hid_t loc, const char *name, double v)
{
	return attr(h, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 0, NULL, &v);
}

static int attr_f64s(struct h5 *h, hid_t loc, const char *name, const double *v, size_t rows,
		     size_t cols)
{
	hsize_t dims[2] = {rows, cols};
	double none = 0; /* an empty array is written from a valid pointer too */

	return attr(h, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, cols ? 2 : 1, dims,
		    rows ? v : &none);
}

static int attr_i64(struct h5 *h, hid_t loc, const char *name, int64_t v)
{
	return attr(h, loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, 0, NULL, &v);
}

static int attr_u64(struct h5 *h, hid_t loc, const char *name, uint64_t v)
{
	return attr(h, loc, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, 0, NULL, &v);
}

static int attr_i8(struct h5 *h, hid_t loc, const char *name, int8_t v)
{
	return attr(h, loc, name, H5T_STD_I8LE, H5T_NATIVE_INT8, 0, NULL, &v);
}

/* A new group in @loc; close it with H5Gclose.  Return: its id, or -1 with h->ret set. */
static hid_t group(struct h5 *h, hid_t loc, const char *name)
{
	hid_t g;

	if (h->ret)
		return -1;
	g = H5Gcreate2(loc, name, h->lcpl, h->gcpl, H5P_DEFAULT);
	if (g < 0)
		h5_fail(h, loc, "group %s", name);
	return g;
}

static int close_group(struct h5 *h, hid_t g)
{
	if (g >= 0 && H5Gclose(g) < 0)
		return h5_fail(h, -1, "closing a group");
	return h->ret;
}

/* A dataset creation property list without timestamps (two exports are the same bytes). */
static hid_t dcpl_new(struct h5 *h)
{
	hid_t p = H5Pcreate(H5P_DATASET_CREATE);

	if (p < 0 || H5Pset_obj_track_times(p, 0) < 0) {
		if (p >= 0)
			H5Pclose(p);
		h5_fail(h, -1, "dataset properties");
		return -1;
	}
	return p;
}

/* @text as a scalar string dataset @name in @loc. */
static int text_dataset(struct h5 *h, hid_t loc, const char *name, const char *text)
{
	hid_t space, dcpl, d;
	herr_t r;

	if (h->ret)
		return h->ret;
	dcpl = dcpl_new(h);
	if (dcpl < 0)
		return h->ret;
	space = H5Screate(H5S_SCALAR);
	d = space < 0 ? -1 : H5Dcreate2(loc, name, h->str, space, h->lcpl, dcpl, H5P_DEFAULT);
	H5Pclose(dcpl);
	if (space >= 0)
		H5Sclose(space);
	if (d < 0)
		return h5_fail(h, loc, "dataset %s", name);
	r = H5Dwrite(d, h->str, H5S_ALL, H5S_ALL, H5P_DEFAULT, &text);
	if (H5Dclose(d) < 0 || r < 0)
		return h5_fail(h, loc, "writing dataset %s", name);
	return 0;
}

/* Column @c of the run as /data/NAME: chunked, shuffled, deflated, with its unit. */
static int write_column(struct h5 *h, hid_t data, const struct runcsv *csv, size_t c, double *buf)
{
	const char *name = csv->names[c], *unit, *desc;
	hsize_t dims[1] = {csv->rows}, chunk[1];
	hid_t space, dcpl, d;
	herr_t r = 0;

	dcpl = dcpl_new(h);
	if (dcpl < 0)
		return h->ret;
	if (csv->rows) {
		chunk[0] = csv->rows < EXPORT_CHUNK_ROWS ? csv->rows : EXPORT_CHUNK_ROWS;
		if (H5Pset_chunk(dcpl, 1, chunk) < 0 || H5Pset_shuffle(dcpl) < 0 ||
		    H5Pset_deflate(dcpl, EXPORT_DEFLATE) < 0) {
			H5Pclose(dcpl);
			return h5_fail(h, data, "dataset %s: chunking and deflate", name);
		}
	}
	space = H5Screate_simple(1, dims, NULL);
	d = space < 0 ? -1
		      : H5Dcreate2(data, name, H5T_IEEE_F64LE, space, h->lcpl, dcpl, H5P_DEFAULT);
	H5Pclose(dcpl);
	if (space >= 0)
		H5Sclose(space);
	if (d < 0)
		return h5_fail(h, data, "dataset %s", name);
	for (size_t i = 0; i < csv->rows; i++)
		buf[i] = runcsv_get(csv, i, (int)c);
	if (csv->rows)
		r = H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf);
	if (r < 0) {
		H5Dclose(d);
		return h5_fail(h, data, "writing dataset %s", name);
	}
	runcols_meta(name, &unit, &desc);
	attr_str(h, d, "units", unit);
	attr_str(h, d, "description", desc);
	attr_i64(h, d, "column", (int64_t)c);
	if (H5Dclose(d) < 0)
		return h5_fail(h, data, "closing dataset %s", name);
	return h->ret;
}

/* ---- config.yaml as groups and attributes ---- */

enum num_kind { NUM_NO, NUM_F64, NUM_I64, NUM_U64 };

/*
 * A plain scalar that reads as a number: a double, or a 64-bit integer
 * when it is a whole number a double cannot hold exactly (seeds).
 */
static enum num_kind scalar_number(const struct cfg_node *n, double *d, int64_t *i, uint64_t *u)
{
	const char *v = n->value, *digits;
	char *end;

	if (n->kind != CFG_NODE_SCALAR || n->quoted || n->null || !v[0] ||
	    strspn(v, "0123456789+-.eE") != strlen(v))
		return NUM_NO;
	*d = strtod(v, &end);
	if (*end || end == v || !isfinite(*d))
		return NUM_NO;
	digits = v + (v[0] == '-' || v[0] == '+');
	if (!digits[0] || strspn(digits, "0123456789") != strlen(digits) ||
	    fabs(*d) <= EXACT_INT_MAX)
		return NUM_F64;
	errno = 0;
	if (v[0] == '-') {
		*i = strtoll(v, &end, 10);
		return errno ? NUM_F64 : NUM_I64;
	}
	*u = strtoull(v, &end, 10);
	return errno ? NUM_F64 : NUM_U64;
}

static int put_yaml(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key);

static int yaml_fail(struct h5 *h, const struct cfg_node *n, const char *key, const char *what)
{
	if (!h->ret) {
		errmsg(h->err, h->errlen, "%s:%d:%d: %s: %s", h->yaml_path, n->line, n->col, key,
		       what);
		h->ret = -EINVAL;
		h->why = EXPORT_BAD_RUN;
	}
	return h->ret;
}

/* A sequence: of mappings -> groups "0", "1", ...; of numbers -> a vector;
 * of equal-length number sequences -> a matrix; of strings -> a string vector. */
static int put_yaml_seq(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key)
{
	size_t maps = 0, nums = 0, scalars = 0, rows = 0, cols = 0, k = 0;
	const struct cfg_node *c;
	double *v;
	int64_t i64;
	uint64_t u64;
	double d;

	for (c = n->first; c; c = c->next) {
		maps += c->kind == CFG_NODE_MAP;
		scalars += c->kind == CFG_NODE_SCALAR && !c->null;
		nums += scalar_number(c, &d, &i64, &u64) != NUM_NO;
		if (c->kind == CFG_NODE_SEQ) {
			size_t m = 0;
			for (const struct cfg_node *e = c->first; e; e = e->next)
				m += scalar_number(e, &d, &i64, &u64) != NUM_NO;
			if (m == c->n && m > 0 && (rows == 0 || m == cols)) {
				cols = m;
				rows++;
			}
		}
	}
	if (n->n == 0)
		return attr_f64s(h, loc, key, NULL, 0, 0);
	if (maps == n->n) {
		hid_t g = group(h, loc, key);
		char idx[24];

		for (c = n->first; c && !h->ret; c = c->next, k++) {
			snprintf(idx, sizeof(idx), "%zu", k); /* 0-based, as --set rig.links.1 */
			put_yaml(h, g, c, idx);
		}
		return close_group(h, g);
	}
	if (nums != n->n && rows != n->n && scalars != n->n)
		return yaml_fail(h, n, key, "a sequence of mixed kinds, which run.h5 cannot hold");
	if (scalars == n->n && nums != n->n) {
		const char **s = calloc(n->n, sizeof(*s));

		if (!s)
			return yaml_fail(h, n, key, "out of memory");
		for (c = n->first; c; c = c->next)
			s[k++] = c->value;
		attr_strs(h, loc, key, s, n->n);
		free(s);
		return h->ret;
	}
	v = malloc(n->n * (rows == n->n ? cols : 1) * sizeof(*v));
	if (!v)
		return yaml_fail(h, n, key, "out of memory");
	for (c = n->first; c; c = c->next)
		if (rows == n->n)
			for (const struct cfg_node *e = c->first; e; e = e->next)
				scalar_number(e, &v[k++], &i64, &u64);
		else
			scalar_number(c, &v[k++], &i64, &u64);
	attr_f64s(h, loc, key, v, n->n, rows == n->n ? cols : 0);
	free(v);
	return h->ret;
}

/* One YAML node named @key into @loc: a mapping as a group, a scalar as an attribute. */
static int put_yaml(struct h5 *h, hid_t loc, const struct cfg_node *n, const char *key)
{
	int64_t i64 = 0;
	uint64_t u64 = 0;
	double d = 0;
	hid_t g;

	if (h->ret)
		return h->ret;
	if (!key[0] || strchr(key, '/') || !strcmp(key, "."))
		return yaml_fail(h, n, key, "a key that cannot name an HDF5 object");
	switch (n->kind) {
	case CFG_NODE_MAP:
		g = group(h, loc, key);
		for (const struct cfg_node *c = n->first; c && !h->ret; c = c->next)
			put_yaml(h, g, c, c->key);
		return close_group(h, g);
	case CFG_NODE_SEQ:
		return put_yaml_seq(h, loc, n, key);
	case CFG_NODE_SCALAR:
		if (n->null)
			return 0; /* no value: no attribute */
		/* YAML's core schema: true and false are booleans, int8 1 and 0 as in the JSON */
		if (!n->quoted && (!strcmp(n->value, "true") || !strcmp(n->value, "false")))
			return attr_i8(h, loc, key, n->value[0] == 't');
		switch (scalar_number(n, &d, &i64, &u64)) {
		case NUM_F64:
			return attr_f64(h, loc, key, d);
		case NUM_I64:
			return attr_i64(h, loc, key, i64);
		case NUM_U64:
			return attr_u64(h, loc, key, u64);
		case NUM_NO:
			break;
		}
		return attr_str(h, loc, key, n->value);
	}
	return 0;
}

/* ---- summary.json and metrics.json as groups and attributes ---- */

static int put_json(struct h5 *h, hid_t loc, const char *key, json_t *v);

/* HDF5 names cannot hold '/'; JSON keys could. */
static void safe_name(const char *key, char *out, size_t len)
{
	snprintf(out, len, "%s", key[0] && strcmp(key, ".") ? key : "_");
	for (char *p = out; *p; p++)
		if (*p == '/')
			*p = '_';
}

static int put_json_array(struct h5 *h, hid_t loc, const char *key, json_t *a)
{
	size_t n = json_array_size(a), objs = 0, nums = 0, strs = 0, rows = 0, cols = 0, i, k = 0;
	json_t *e;
	double *v;

	json_array_foreach(a, i, e)
	{
		objs += json_is_object(e);
		nums += json_is_number(e) || json_is_null(e);
		strs += json_is_string(e);
		if (json_is_array(e) && json_array_size(e) > 0 &&
		    (rows == 0 || json_array_size(e) == cols)) {
			size_t m = 0, j;
			json_t *x;
			json_array_foreach(e, j, x)
			{
				m += json_is_number(x) || json_is_null(x);
			}
			if (m == json_array_size(e)) {
				cols = m;
				rows++;
			}
		}
	}
	if (n == 0)
		return attr_f64s(h, loc, key, NULL, 0, 0);
	if (objs == n) {
		hid_t g = group(h, loc, key);
		char idx[24];

		json_array_foreach(a, i, e)
		{
			snprintf(idx, sizeof(idx), "%zu", i); /* 0-based, as in the JSON */
			put_json(h, g, idx, e);
		}
		return close_group(h, g);
	}
	if (strs == n) {
		const char **s = calloc(n, sizeof(*s));

		if (!s)
			return h5_fail(h, loc, "%s: out of memory", key);
		json_array_foreach(a, i, e)
		{
			s[i] = json_string_value(e);
		}
		attr_strs(h, loc, key, s, n);
		free(s);
		return h->ret;
	}
	if (nums != n && rows != n) {
		/* mixed: kept as its JSON text */
		char *t = json_dumps(a, JSON_COMPACT | JSON_REAL_PRECISION(17));

		if (!t)
			return h5_fail(h, loc, "%s: out of memory", key);
		attr_str(h, loc, key, t);
		free(t);
		return h->ret;
	}
	v = malloc(n * (rows == n ? cols : 1) * sizeof(*v));
	if (!v)
		return h5_fail(h, loc, "%s: out of memory", key);
	json_array_foreach(a, i, e)
	{
		if (rows == n) {
			size_t j;
			json_t *x;
			json_array_foreach(e, j, x)
			{
				v[k++] = json_is_number(x) ? json_number_value(x) : NAN;
			}
		} else {
			v[k++] = json_is_number(e) ? json_number_value(e) : NAN;
		}
	}
	attr_f64s(h, loc, key, v, n, rows == n ? cols : 0);
	free(v);
	return h->ret;
}

/* One JSON value named @key into @loc: an object as a group, anything else as an attribute. */
static int put_json(struct h5 *h, hid_t loc, const char *key, json_t *v)
{
	char name[256];
	const char *k;
	json_t *m;
	hid_t g;

	if (h->ret)
		return h->ret;
	safe_name(key, name, sizeof(name));
	switch (json_typeof(v)) {
	case JSON_OBJECT:
		g = group(h, loc, name);
		json_object_foreach(v, k, m)
		{
			put_json(h, g, k, m);
		}
		return close_group(h, g);
	case JSON_ARRAY:
		return put_json_array(h, loc, name, v);
	case JSON_STRING:
		return attr_str(h, loc, name, json_string_value(v));
	case JSON_INTEGER:
		return attr_i64(h, loc, name, (int64_t)json_integer_value(v));
	case JSON_REAL:
		return attr_f64(h, loc, name, json_real_value(v));
	case JSON_TRUE:
	case JSON_FALSE:
		return attr_i8(h, loc, name, json_is_true(v) ? 1 : 0);
	case JSON_NULL:
		return 0; /* not known: no attribute (the JSON text keeps the null) */
	}
	return 0;
}

/* /NAME: the JSON file's text as dataset "json", its members as groups and attributes. */
static int put_json_file(struct h5 *h, const char *name, const char *text, json_t *o)
{
	const char *k;
	json_t *m;
	hid_t g = group(h, h->file, name);

	text_dataset(h, g, "json", text);
	json_object_foreach(o, k, m)
	{
		if (!strcmp(k, "json"))
			continue; /* the text's own name; the text holds it */
		put_json(h, g, k, m);
	}
	return close_group(h, g);
}

/* ---- the file ---- */

static int write_root(struct h5 *h, const struct run_in *in, const char *const *sources,
		      size_t n_sources)
{
	char hash[32];
	hid_t root = H5Gopen2(h->file, "/", H5P_DEFAULT);

	if (root < 0)
		return h5_fail(h, -1, "opening /");
	snprintf(hash, sizeof(hash), "%016" PRIx64, in->csv.config_hash);
	attr_str(h, root, "flexrig_version", FLEXRIG_VERSION);
	attr_i64(h, root, "layout_version", LAYOUT_VERSION);
	attr_str(h, root, "name", in->csv.name);
	attr_str(h, root, "config_hash", hash);
	attr_str(h, root, "start_time", in->csv.start_time);
	attr_i64(h, root, "rows", (int64_t)in->csv.rows);
	attr_strs(h, root, "columns", (const char *const *)in->csv.names, in->csv.cols);
	attr_strs(h, root, "sources", sources, n_sources);
	if (H5Gclose(root) < 0)
		h5_fail(h, -1, "closing /");
	return h->ret;
}

static int write_all(struct h5 *h, const struct run_in *in)
{
	const char *sources[4] = {"run.csv", "config.yaml"};
	size_t n_sources = 2;
	double *buf;
	hid_t g;

	if (in->summary)
		sources[n_sources++] = "summary.json";
	if (in->metrics)
		sources[n_sources++] = "metrics.json";
	write_root(h, in, sources, n_sources);

	buf = malloc((in->csv.rows ? in->csv.rows : 1) * sizeof(*buf));
	if (!buf)
		return h5_fail(h, -1, "out of memory");
	g = group(h, h->file, "data");
	for (size_t c = 0; c < in->csv.cols && !h->ret; c++)
		write_column(h, g, &in->csv, c, buf);
	close_group(h, g);
	free(buf);

	g = group(h, h->file, "config");
	text_dataset(h, g, "yaml", in->yaml);
	for (const struct cfg_node *c = in->config->first; c && !h->ret; c = c->next) {
		if (!strcmp(c->key, "yaml"))
			yaml_fail(h, c, c->key,
				  "a key that would hide the config's text (/config/yaml)");
		put_yaml(h, g, c, c->key);
	}
	close_group(h, g);

	if (in->summary)
		put_json_file(h, "summary", in->summary_text, in->summary);
	if (in->metrics)
		put_json_file(h, "metrics", in->metrics_text, in->metrics);
	return h->ret;
}

/* Property lists and the string type, shared by every object written. */
static int h5_open(struct h5 *h, const char *tmp)
{
	hid_t fapl, fcpl;

	h->file = h->str = h->lcpl = h->gcpl = h->acpl = -1;
	if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0 || H5Zfilter_avail(H5Z_FILTER_SHUFFLE) <= 0)
		return h5_fail(h, -1, "this libhdf5 has no deflate or shuffle filter");
	h->str = H5Tcopy(H5T_C_S1);
	if (h->str < 0 || H5Tset_size(h->str, H5T_VARIABLE) < 0 ||
	    H5Tset_cset(h->str, H5T_CSET_UTF8) < 0)
		return h5_fail(h, -1, "string type");
	h->lcpl = H5Pcreate(H5P_LINK_CREATE);
	if (h->lcpl < 0 || H5Pset_char_encoding(h->lcpl, H5T_CSET_UTF8) < 0)
		return h5_fail(h, -1, "link properties");
	h->acpl = H5Pcreate(H5P_ATTRIBUTE_CREATE);
	if (h->acpl < 0 || H5Pset_char_encoding(h->acpl, H5T_CSET_UTF8) < 0)
		return h5_fail(h, -1, "attribute properties");
	h->gcpl = H5Pcreate(H5P_GROUP_CREATE);
	if (h->gcpl < 0 || H5Pset_link_creation_order(h->gcpl, H5P_CRT_ORDER_TRACKED) < 0 ||
	    H5Pset_attr_creation_order(h->gcpl, H5P_CRT_ORDER_TRACKED) < 0 ||
	    H5Pset_obj_track_times(h->gcpl, 0) < 0)
		return h5_fail(h, -1, "group properties");
	/* closing the file closes whatever an error path left open in it */
	fapl = H5Pcreate(H5P_FILE_ACCESS);
	if (fapl < 0 || H5Pset_fclose_degree(fapl, H5F_CLOSE_STRONG) < 0 ||
	    H5Pset_libver_bounds(fapl, H5F_LIBVER_V18, H5F_LIBVER_V18) < 0) {
		if (fapl >= 0)
			H5Pclose(fapl);
		return h5_fail(h, -1, "file access properties");
	}
	/* the root group as the others (in order, no times); a chunk index node
	 * of 8 entries, not 64: most columns have one chunk, and an hour at
	 * 1 kHz 55 of them; saves 1.8 KiB per column */
	fcpl = H5Pcreate(H5P_FILE_CREATE);
	if (fcpl < 0 || H5Pset_istore_k(fcpl, 4) < 0 || H5Pset_obj_track_times(fcpl, 0) < 0 ||
	    H5Pset_attr_creation_order(fcpl, H5P_CRT_ORDER_TRACKED) < 0 ||
	    H5Pset_link_creation_order(fcpl, H5P_CRT_ORDER_TRACKED) < 0) {
		if (fcpl >= 0)
			H5Pclose(fcpl);
		H5Pclose(fapl);
		return h5_fail(h, -1, "file creation properties");
	}
	h->file = H5Fcreate(tmp, H5F_ACC_TRUNC, fcpl, fapl);
	H5Pclose(fcpl);
	H5Pclose(fapl);
	if (h->file < 0)
		return h5_fail(h, -1, "creating %s", tmp);
	return 0;
}

/* Close everything; the file last, which writes its metadata.  Return: h->ret. */
static int h5_close(struct h5 *h)
{
	if (h->file >= 0 && H5Fclose(h->file) < 0)
		h5_fail(h, -1, "closing the file");
	if (h->gcpl >= 0)
		H5Pclose(h->gcpl);
	if (h->acpl >= 0)
		H5Pclose(h->acpl);
	if (h->lcpl >= 0)
		H5Pclose(h->lcpl);
	if (h->str >= 0)
		H5Tclose(h->str);
	h->file = -1;
	return h->ret;
}

/* fsync @path (a file, or a directory for a rename in it).  Return: 0 or -errno. */
static int sync_path(const char *path, bool dir)
{
	int fd = open(path, (dir ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC), ret = 0;

	if (fd < 0)
		return -errno;
	if (fsync(fd) && !(dir && errno == EINVAL))
		ret = -errno;
	close(fd);
	return ret;
}

int export_run_h5(const char *dir, const char *out, struct export_info *info, enum export_fail *why,
		  char *err, size_t errlen)
{
	struct h5 h = {.err = err, .errlen = errlen};
	enum export_fail dummy;
	struct run_in in;
	char path[1024], tmp[1100], outdir[1024], ypath[1100], *slash;
	mode_t mask;
	int fd, ret;

	if (!why)
		why = &dummy;
	if (info)
		memset(info, 0, sizeof(*info));
	/*
	 * HDF5 1.10 crashes in its exit handler after an H5Fclose that
	 * failed to write (a full disk): a process that exports keeps the
	 * library to the end instead (before any other call, or it is a no-op).
	 */
	H5dont_atexit();
	H5Eset_auto2(H5E_DEFAULT, NULL, NULL); /* errors are worded here, not printed by HDF5 */
	ret = run_in_load(&in, dir, why, err, errlen);
	if (ret)
		return ret;

	*why = EXPORT_WRITE;
	if (out)
		snprintf(path, sizeof(path), "%s", out);
	else
		snprintf(path, sizeof(path), "%s/run.h5", dir);
	snprintf(tmp, sizeof(tmp), "%s.tmp-XXXXXX", path);
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot create it: %s", path, strerror(-ret));
		goto err_free_in;
	}
	/* mkostemp makes it 0600; a run file is as readable as run.csv */
	mask = umask(0);
	umask(mask);
	if (fchmod(fd, 0666 & ~mask)) {
		ret = -errno;
		errmsg(err, errlen, "%s: chmod: %s", tmp, strerror(-ret));
		close(fd);
		goto err_unlink_tmp;
	}
	close(fd);

	h.path = path;
	snprintf(ypath, sizeof(ypath), "%s/config.yaml", dir);
	h.yaml_path = ypath;
	if (h5_open(&h, tmp) == 0)
		write_all(&h, &in);
	ret = h5_close(&h);
	if (ret) {
		*why = h.why;
		goto err_unlink_tmp;
	}
	ret = sync_path(tmp, false);
	if (ret) {
		errmsg(err, errlen, "%s: fsync: %s", tmp, strerror(-ret));
		goto err_unlink_tmp;
	}
	if (rename(tmp, path)) {
		ret = -errno;
		errmsg(err, errlen, "rename %s to %s: %s", tmp, path, strerror(-ret));
		goto err_unlink_tmp;
	}
	snprintf(outdir, sizeof(outdir), "%s", path);
	slash = strrchr(outdir, '/');
	if (slash)
		*(slash == outdir ? slash + 1 : slash) = '\0';
	sync_path(slash ? outdir : ".", true); /* best effort: the rename is done */
	if (info) {
		snprintf(info->path, sizeof(info->path), "%s", path);
		info->rows = in.csv.rows;
		info->cols = in.csv.cols;
		info->summary = in.summary != NULL;
		info->metrics = in.metrics != NULL;
	}
	run_in_free(&in);
	*why = EXPORT_OK;
	return 0;

err_unlink_tmp:
	unlink(tmp);
err_free_in:
	run_in_free(&in);
	return ret;
}
