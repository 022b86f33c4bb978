/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * exportin.c - the inputs of flexrig export: a run directory read and
 * checked before anything is written.  run.csv comes through hal/runcsv,
 * config.yaml through config/tree, summary.json and metrics.json through
 * jansson; each file is opened through config/openfile, so a FIFO, a
 * directory or a device in the run directory is refused at once, never
 * waited on.  A torn or cut run.csv is refused: run.h5 holds whole runs.
 */
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "analysis/export_internal.h"
#include "config/errmsg.h"
#include "config/openfile.h"

#define TEXT_MAX (16 << 20) /* config.yaml, summary.json, metrics.json at most */

/*
 * The whole of @path into *@text (NUL-terminated), opened by openfile_fd:
 * a regular file of at most TEXT_MAX bytes, anything else refused.
 * Return: 0, -ENOENT quietly (@err left empty) when @quiet_enoent and the
 * file is not there, else -errno with @err set.
 */
static int load_text(const char *path, char **text, bool quiet_enoent, char *err, size_t errlen)
{
	struct stat sb;
	char *buf;
	size_t len = 0;
	int fd;

	*text = NULL;
	fd = openfile_fd(path, TEXT_MAX, err, errlen);
	if (fd < 0) {
		if (quiet_enoent && fd == -ENOENT && errlen)
			err[0] = '\0';
		return fd;
	}
	if (fstat(fd, &sb)) {
		int ret = -errno;

		errmsg(err, errlen, "%s: %s", path, strerror(-ret));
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
	ret = load_text(path, text, true, err, errlen);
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

void run_in_free(struct run_in *in)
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

/* @dir is a directory with a run.csv.  Return: 0 or -errno with @err set. */
static int check_dir(const char *dir, char *err, size_t errlen)
{
	char path[1024];
	struct stat sb;
	int ret;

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
	return 0;
}

/* run.csv, whole (no torn last line) and with names HDF5 can hold.  Return: 0 or -errno. */
static int load_csv(struct run_in *in, const char *dir, char *err, size_t errlen)
{
	char path[1024];
	int ret;

	snprintf(path, sizeof(path), "%s/run.csv", dir);
	ret = runcsv_load(path, &in->csv, err, errlen);
	if (ret)
		return ret;
	if (in->csv.torn_line) {
		errmsg(err, errlen,
		       "%s:%zu: the last line is torn (the run did not end cleanly: a crash, or a "
		       "full disk); run.h5 holds whole runs only: to export the %zu whole rows "
		       "before it, delete that line first",
		       path, in->csv.torn_line, in->csv.rows);
		return -EINVAL;
	}
	return check_names(&in->csv, path, err, errlen); /* -EINVAL */
}

/* config.yaml's text and its tree, a mapping.  Return: 0 or -errno. */
static int load_config(struct run_in *in, const char *dir, char *err, size_t errlen)
{
	char path[1024];
	int ret;

	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	ret = load_text(path, &in->yaml, false, err, errlen);
	if (!ret)
		ret = cfg_tree_load(path, &in->config, err, errlen);
	if (!ret && in->config->kind != CFG_NODE_MAP) {
		errmsg(err, errlen, "%s: not a mapping of keys", path);
		ret = -EINVAL;
	}
	return ret;
}

/* A run.csv cut at a line boundary after the run ended is as torn.  Return: 0 or -EINVAL. */
static int check_rows_written(const struct run_in *in, const char *dir, char *err, size_t errlen)
{
	json_t *rw = in->summary ? json_object_get(in->summary, "rows_written") : NULL;

	if (json_is_integer(rw) && (json_int_t)in->csv.rows != json_integer_value(rw)) {
		errmsg(err, errlen,
		       "%s/run.csv has %zu rows, but summary.json says %lld were written: "
		       "run.csv was cut or changed after the run",
		       dir, in->csv.rows, (long long)json_integer_value(rw));
		return -EINVAL;
	}
	return 0;
}

int run_in_load(struct run_in *in, const char *dir, enum export_fail *why, char *err, size_t errlen)
{
	int ret;

	memset(in, 0, sizeof(*in));
	*why = EXPORT_NO_RUN;
	ret = check_dir(dir, err, errlen);
	if (ret)
		return ret;
	ret = load_csv(in, dir, err, errlen);
	if (!ret)
		ret = load_config(in, dir, err, errlen);
	if (!ret)
		ret = read_json(dir, "summary.json", &in->summary_text, &in->summary, err, errlen);
	if (!ret)
		ret = read_json(dir, "metrics.json", &in->metrics_text, &in->metrics, err, errlen);
	if (!ret)
		ret = check_rows_written(in, dir, err, errlen);
	if (ret) {
		*why = read_fail(ret);
		run_in_free(in);
		return ret;
	}
	*why = EXPORT_OK;
	return 0;
}
