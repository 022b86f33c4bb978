/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * h5write.c - the HDF5 file of flexrig export and the objects in it: the
 * property lists every object shares (UTF-8 names, creation order, no
 * timestamps: two exports of one run are the same bytes), attributes,
 * groups, string datasets and a run.csv column as a chunked, deflated
 * dataset; HDF5's error stack worded into one message.
 */
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "analysis/export_internal.h"
#include "config/errmsg.h"
#include "hal/runcols.h"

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
int h5_fail(struct h5 *h, hid_t loc, const char *fmt, ...)
{
	struct h5_reason r = {"", ""};
	char what[512], where[256] = "";
	int sys = errno; /* the system's reason, when HDF5 names none (a disk full to the end) */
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
	       : sys	    ? strerror(sys)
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

int h5_attr_str(struct h5 *h, hid_t loc, const char *name, const char *s)
{
	return attr(h, loc, name, h->str, h->str, 0, NULL, &s);
}

int h5_attr_strs(struct h5 *h, hid_t loc, const char *name, const char *const *v, size_t n)
{
	hsize_t dims[1] = {n};

	return attr(h, loc, name, h->str, h->str, 1, dims, v);
}

int h5_attr_f64(struct h5 *h, hid_t loc, const char *name, double v)
{
	return attr(h, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 0, NULL, &v);
}

int h5_attr_f64s(struct h5 *h, hid_t loc, const char *name, const double *v, size_t rows,
		 size_t cols)
{
	hsize_t dims[2] = {rows, cols};
	double none = 0; /* an empty array is written from a valid pointer too */

	return attr(h, loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, cols ? 2 : 1, dims,
		    rows ? v : &none);
}

int h5_attr_i64(struct h5 *h, hid_t loc, const char *name, int64_t v)
{
	return attr(h, loc, name, H5T_STD_I64LE, H5T_NATIVE_INT64, 0, NULL, &v);
}

int h5_attr_u64(struct h5 *h, hid_t loc, const char *name, uint64_t v)
{
	return attr(h, loc, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, 0, NULL, &v);
}

int h5_attr_i8(struct h5 *h, hid_t loc, const char *name, int8_t v)
{
	return attr(h, loc, name, H5T_STD_I8LE, H5T_NATIVE_INT8, 0, NULL, &v);
}

/* A new group in @loc; close it with H5Gclose.  Return: its id, or -1 with h->ret set. */
hid_t h5_group(struct h5 *h, hid_t loc, const char *name)
{
	hid_t g;

	if (h->ret)
		return -1;
	g = H5Gcreate2(loc, name, h->lcpl, h->gcpl, H5P_DEFAULT);
	if (g < 0)
		h5_fail(h, loc, "group %s", name);
	return g;
}

int h5_close_group(struct h5 *h, hid_t g)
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
int h5_text_dataset(struct h5 *h, hid_t loc, const char *name, const char *text)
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
int h5_column(struct h5 *h, hid_t data, const struct runcsv *csv, size_t c, double *buf)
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
	h5_attr_str(h, d, "units", unit);
	h5_attr_str(h, d, "description", desc);
	h5_attr_i64(h, d, "column", (int64_t)c);
	if (H5Dclose(d) < 0)
		return h5_fail(h, data, "closing dataset %s", name);
	return h->ret;
}

/* Property lists and the string type, shared by every object written. */
int h5_open(struct h5 *h, const char *tmp)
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
	errno = 0; /* what the create's own system calls leave is its reason */
	h->file = H5Fcreate(tmp, H5F_ACC_TRUNC, fcpl, fapl);
	H5Pclose(fcpl);
	H5Pclose(fapl);
	if (h->file < 0)
		return h5_fail(h, -1, "creating %s", tmp);
	return 0;
}

/* Close everything; the file last, which writes its metadata.  Return: h->ret. */
int h5_close(struct h5 *h)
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
