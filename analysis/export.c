/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * export.c - flexrig export: a run directory into one HDF5 file.  The
 * pipeline: the run is read and checked first (exportin.c), then run.h5
 * is assembled under a temporary name (the root's attributes, one dataset
 * per column, the config and the JSON files: h5write.c, h5tree.c),
 * fsync()ed and renamed into place; a failed write unwinds to a removed
 * temporary file.  The layout is docs/hdf5.md.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "analysis/export_internal.h"
#include "config/cfg.h"
#include "config/errmsg.h"
#include "config/outfile.h"

#include "version.h" /* FLEXRIG_VERSION, from the file VERSION */

#define LAYOUT_VERSION 1 /* docs/hdf5.md's layout; bumped when it changes */

static int write_root(struct h5 *h, const struct run_in *in, const char *const *sources,
		      size_t n_sources)
{
	char hash[32];
	hid_t root = H5Gopen2(h->file, "/", H5P_DEFAULT);

	if (root < 0)
		return h5_fail(h, -1, "opening /");
	snprintf(hash, sizeof(hash), "%016" PRIx64, in->csv.config_hash);
	h5_attr_str(h, root, "flexrig_version", FLEXRIG_VERSION);
	h5_attr_i64(h, root, "layout_version", LAYOUT_VERSION);
	h5_attr_str(h, root, "name", in->csv.name);
	h5_attr_str(h, root, "config_hash", hash);
	h5_attr_str(h, root, "start_time", in->csv.start_time);
	h5_attr_i64(h, root, "rows", (int64_t)in->csv.rows);
	h5_attr_strs(h, root, "columns", (const char *const *)in->csv.names, in->csv.cols);
	h5_attr_strs(h, root, "sources", sources, n_sources);
	if (H5Gclose(root) < 0)
		h5_fail(h, -1, "closing /");
	return h->ret;
}

/* The whole of run.h5: the root's attributes, /data, /config, /summary, /metrics. */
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
	g = h5_group(h, h->file, "data");
	for (size_t c = 0; c < in->csv.cols && !h->ret; c++)
		h5_column(h, g, &in->csv, c, buf);
	h5_close_group(h, g);
	free(buf);

	h5_config(h, in->yaml, in->config);
	if (in->summary)
		h5_json_file(h, "summary", in->summary_text, in->summary);
	if (in->metrics)
		h5_json_file(h, "metrics", in->metrics_text, in->metrics);
	return h->ret;
}

/*
 * An open-file-description lock of @type (F_WRLCK: the writer's, F_RDLCK:
 * a test that none is held) on the whole of @fd, not waited for (not
 * flock: HDF5 takes one of those on the file it creates).  Return: 0 or -1.
 */
static int ofd_lock(int fd, short type)
{
	struct flock l = {.l_type = type, .l_whence = SEEK_SET};

	return fcntl(fd, F_OFD_SETLK, &l);
}

/*
 * A new empty file beside @path, named into @tmp (@path.tmp-XXXXXX), as
 * readable as run.csv, its lock held (ofd_lock) until the descriptor
 * returned is closed.  Return: the descriptor, or -errno with @err set and
 * no file left.
 */
static int create_tmp(const char *path, char *tmp, size_t tmplen, char *err, size_t errlen)
{
	mode_t mask;
	int fd, ret;

	snprintf(tmp, tmplen, "%s.tmp-XXXXXX", path);
	fd = mkostemp(tmp, O_CLOEXEC);
	if (fd < 0) {
		ret = -errno;
		errmsg(err, errlen, "%s: cannot create it: %s", path, strerror(-ret));
		return ret;
	}
	ofd_lock(fd, F_WRLCK); /* held while it is written: remove_stale leaves it */
	/* mkostemp makes it 0600; a run file is as readable as run.csv */
	mask = umask(0);
	umask(mask);
	if (fchmod(fd, 0666 & ~mask)) {
		ret = -errno;
		errmsg(err, errlen, "%s: chmod: %s", tmp, strerror(-ret));
		close(fd);
		unlink(tmp);
		return ret;
	}
	return fd;
}

/*
 * The temporary files of exports of @path that were killed (SIGKILL, a
 * power cut) removed: PATH.tmp-XXXXXX, regular, older than a minute, and
 * locked by no one (a running export holds its lock).  Best effort.
 */
static void remove_stale(const char *path)
{
	char dir[1024], pre[300], full[1400];
	const char *slash = strrchr(path, '/');
	struct dirent *e;
	DIR *d;

	snprintf(dir, sizeof(dir), "%.*s", slash ? (int)(slash - path) : 1, slash ? path : ".");
	if (slash == path)
		snprintf(dir, sizeof(dir), "/");
	snprintf(pre, sizeof(pre), "%s.tmp-", slash ? slash + 1 : path);
	d = opendir(dir);
	while (d && (e = readdir(d))) {
		struct stat st;
		int fd;

		if (strncmp(e->d_name, pre, strlen(pre)) || strlen(e->d_name) != strlen(pre) + 6)
			continue;
		snprintf(full, sizeof(full), "%s/%s", dir, e->d_name);
		fd = open(full, O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
		if (fd < 0)
			continue;
		if (!fstat(fd, &st) && S_ISREG(st.st_mode) && time(NULL) - st.st_mtime > 60 &&
		    !ofd_lock(fd, F_RDLCK))
			unlink(full);
		close(fd);
	}
	if (d)
		closedir(d);
}

/* run.h5 of @in into @tmp (messages name @path).  Return: 0 or -errno with @why set. */
static int write_h5(const struct run_in *in, const char *dir, const char *path, const char *tmp,
		    enum export_fail *why, char *err, size_t errlen)
{
	struct h5 h = {.err = err, .errlen = errlen, .path = path};
	char ypath[1100];
	int ret;

	snprintf(ypath, sizeof(ypath), "%s/config.yaml", dir);
	h.yaml_path = ypath;
	if (h5_open(&h, tmp) == 0)
		write_all(&h, in);
	ret = h5_close(&h);
	if (ret)
		*why = h.why;
	return ret;
}

/* config.yaml's config hash against run.csv's, into @info when they differ (best effort). */
static void config_agrees(const struct run_in *in, const char *dir, struct export_info *info)
{
	char path[1100], err[CFG_ERR_MAX];
	struct cfg *c = malloc(sizeof(*c));
	uint64_t h;

	if (!c)
		return;
	snprintf(path, sizeof(path), "%s/config.yaml", dir);
	if (!cfg_load(path, NULL, 0, c, err, sizeof(err))) {
		h = cfg_hash(c);
		if (in->csv.config_hash && h != in->csv.config_hash) {
			info->yaml_hash = h;
			info->run_hash = in->csv.config_hash;
		}
	}
	free(c);
}

int export_run_h5(const char *dir, const char *out, struct export_info *info, enum export_fail *why,
		  char *err, size_t errlen)
{
	enum export_fail dummy;
	struct run_in in;
	char path[1024], tmp[1100];
	int ret, lock;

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
	/* refused before anything is written: a FIFO, a device, a symlink is never replaced */
	ret = outfile_check_target(path, err, errlen);
	if (ret)
		goto err_free_in;
	remove_stale(path);
	lock = create_tmp(path, tmp, sizeof(tmp), err, errlen);
	if (lock < 0) {
		ret = lock;
		goto err_free_in;
	}
	ret = write_h5(&in, dir, path, tmp, why, err, errlen);
	if (!ret)
		ret = outfile_place(tmp, path, err, errlen);
	if (ret)
		unlink(tmp);
	close(lock);
	if (ret)
		goto err_free_in;
	if (info) {
		config_agrees(&in, dir, info);
		snprintf(info->path, sizeof(info->path), "%s", path);
		info->rows = in.csv.rows;
		info->cols = in.csv.cols;
		info->summary = in.summary != NULL;
		info->metrics = in.metrics != NULL;
	}
	*why = EXPORT_OK;
err_free_in:
	run_in_free(&in);
	return ret;
}
