/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runcsv.c - reads a run.csv back into a row-major table of doubles:
 * optional "# key: value" comment lines (name, config_hash, start_time
 * are kept), one column-name line, then one row of numbers per line.
 * It also reads a plain "header + rows" CSV from another system (comma
 * separated, optional double quotes, CRLF and a UTF-8 BOM tolerated).
 */
#include <errno.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "config/openfile.h"
#include "hal/runcsv.h"

#define RUNCSV_ROWS_INITIAL 1024

static bool is_blank(char c)
{
	return c == ' ' || c == '\t';
}

static char *skip_blank(char *p)
{
	while (is_blank(*p))
		p++;
	return p;
}

static void copy_str(char *dst, size_t size, const char *src)
{
	snprintf(dst, size, "%s", src);
}

/* "# key: value" -> the fields of @r we know; other comments are ignored. */
static void parse_comment(struct runcsv *r, char *line)
{
	char *p = skip_blank(line + 1), *end;

	if (!strncmp(p, "name:", 5)) {
		copy_str(r->name, sizeof(r->name), skip_blank(p + 5));
	} else if (!strncmp(p, "start_time:", 11)) {
		copy_str(r->start_time, sizeof(r->start_time), skip_blank(p + 11));
	} else if (!strncmp(p, "config_hash:", 12)) {
		unsigned long long h;

		p = skip_blank(p + 12);
		errno = 0;
		h = strtoull(p, &end, 16);
		if (end != p && !errno)
			r->config_hash = (uint64_t)h;
	}
}

/* Split the column-name line into @r->names.  Return: 0 or -ENOMEM. */
static int parse_header(struct runcsv *r, char *line)
{
	size_t n = 1;
	char *p = line;

	for (char *q = line; *q; q++)
		if (*q == ',')
			n++;
	r->names = calloc(n, sizeof(*r->names));
	if (!r->names)
		return -ENOMEM;
	for (size_t i = 0; i < n; i++) {
		char *comma = strchr(p, ',');
		char *s, *e;

		if (comma)
			*comma = '\0';
		s = skip_blank(p);
		e = s + strlen(s);
		while (e > s && is_blank(e[-1]))
			e--;
		if (e - s >= 2 && *s == '"' && e[-1] == '"') {
			s++;
			e--;
		}
		*e = '\0';
		r->names[i] = strdup(s);
		if (!r->names[i])
			return -ENOMEM;
		r->cols = i + 1;
		p = comma ? comma + 1 : e;
	}
	return 0;
}

enum row_status { ROW_OK, ROW_SHORT, ROW_LONG, ROW_NAN };

/*
 * strtod(@p, @end), faster for what run.csv holds (%.9g and the like):
 * a decimal number of at most 19 significant digits whose value w is
 * below 2^53, with a decimal exponent e within +-22, is w * 10^e or
 * w / 10^-e, one correctly rounded operation on two exact doubles, and
 * so the very double strtod (correctly rounded too) returns.  Anything
 * else (more digits, a larger exponent, hex, inf, nan, an exponent mark
 * without digits, nothing to read) is left to strtod itself.
 */
static double parse_number(char *p, char **end)
{
	static const double pow10[] = {1e0,  1e1,  1e2,	 1e3,  1e4,  1e5,  1e6,	 1e7,
				       1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
				       1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
	const char *s = p;
	uint64_t w = 0;
	int sig = 0, digits = 0, e = 0;
	bool neg = false;
	double v;

	if (*s == '-' || *s == '+')
		neg = *s++ == '-';
	if (s[0] == '0' && (s[1] == 'x' || s[1] == 'X'))
		goto slow; /* hex */
	for (; *s >= '0' && *s <= '9'; s++, digits++) {
		if (w || *s != '0')
			sig++;
		w = w * 10 + (uint64_t)(*s - '0');
		if (sig > 19)
			goto slow;
	}
	if (*s == '.') {
		for (s++; *s >= '0' && *s <= '9'; s++, digits++, e--) {
			if (w || *s != '0')
				sig++;
			w = w * 10 + (uint64_t)(*s - '0');
			if (sig > 19)
				goto slow;
		}
	}
	if (!digits)
		goto slow;
	if (*s == 'e' || *s == 'E') {
		const char *x = s + 1;
		bool xneg = false;
		int xe = 0, xd = 0;

		if (*x == '-' || *x == '+')
			xneg = *x++ == '-';
		for (; *x >= '0' && *x <= '9'; x++)
			if (++xd > 4)
				goto slow;
			else
				xe = xe * 10 + (*x - '0');
		if (!xd)
			goto slow; /* "1e" is 1 followed by an 'e': strtod knows */
		e += xneg ? -xe : xe;
		s = x;
	}
	if (w >> 53 || e > 22 || e < -22)
		goto slow;
	v = e < 0 ? (double)w / pow10[-e] : (double)w * pow10[e];
	*end = (char *)s;
	return neg ? -v : v;

slow:
	return strtod(p, end);
}

/*
 * One row of @cols numbers into @out.  On ROW_SHORT @field is the number
 * of fields found; on ROW_NAN it is the 0-based field that is not a number.
 */
static enum row_status parse_row(char *line, double *out, size_t cols, size_t *field)
{
	char *p = line, *end;

	for (size_t i = 0; i < cols; i++) {
		bool quoted;

		p = skip_blank(p);
		quoted = *p == '"';
		if (quoted)
			p++;
		out[i] = parse_number(p, &end);
		if (end == p) {
			*field = i;
			/* an empty last field of a short line is "short", not "not a number" */
			return *p == '\0' && !quoted ? ROW_SHORT : ROW_NAN;
		}
		p = end;
		if (quoted) {
			if (*p != '"') {
				*field = i;
				return ROW_NAN;
			}
			p++;
		}
		p = skip_blank(p);
		if (*p == ',') {
			if (i == cols - 1)
				return ROW_LONG;
			p++;
		} else if (*p == '\0') {
			if (i < cols - 1) {
				*field = i + 1;
				return ROW_SHORT;
			}
		} else {
			*field = i;
			return ROW_NAN;
		}
	}
	return ROW_OK;
}

/* Room for one more row.  Return: 0 or -ENOMEM. */
static int grow(struct runcsv *r, size_t *cap_rows)
{
	size_t cap = *cap_rows ? *cap_rows * 2 : RUNCSV_ROWS_INITIAL;
	double *d;

	if (r->rows < *cap_rows)
		return 0;
	if (cap > SIZE_MAX / sizeof(double) / r->cols)
		return -ENOMEM;
	d = realloc(r->data, cap * r->cols * sizeof(double));
	if (!d)
		return -ENOMEM;
	r->data = d;
	*cap_rows = cap;
	return 0;
}

/*
 * runcsv_load - read @path into @r (which need not be initialised).
 * A last line without its newline, or with fewer fields than the header,
 * is what a crash mid-write leaves: it is dropped, and its line number
 * kept in @r->torn_line (0 when the file ends on a whole row).  Blank lines
 * and '#' lines are skipped anywhere.  On error @r is left empty.  @path
 * is opened with openfile_fd: a FIFO or a directory is refused, not
 * waited on.
 * Context: init.
 * Return: 0; -errno on I/O errors ("PATH: reason"); -EINVAL for a bad
 * row ("PATH:LINE: message"), a line longer than RUNCSV_LINE_MAX, a file
 * without a column-name line, or a path that is not a regular file;
 * -ENOMEM.
 */
/*
 * Data row @s (line @lineno, @has_nl if it ended in a newline) into @r.
 * Return: 0 to go on, 1 at a torn last line (@r keeps the rows before
 * it), or a negative errno with @err set.
 */
static int data_row(struct runcsv *r, FILE *f, char *s, bool has_nl, const char *path,
		    size_t lineno, size_t *cap_rows, char *err, size_t errlen)
{
	size_t field = 0;
	enum row_status st;

	if (!has_nl) {
		r->torn_line = lineno; /* torn last line */
		return 1;
	}
	if (grow(r, cap_rows)) {
		errmsg(err, errlen, "%s:%zu: out of memory", path, lineno);
		return -ENOMEM;
	}
	st = parse_row(s, r->data + r->rows * r->cols, r->cols, &field);
	if (st == ROW_SHORT) {
		int c = getc(f);

		if (c == EOF) {
			r->torn_line = lineno; /* torn last line */
			return 1;
		}
		ungetc(c, f);
		errmsg(err, errlen, "%s:%zu: %zu fields, the header has %zu", path, lineno, field,
		       r->cols);
		return -EINVAL;
	}
	if (st == ROW_LONG) {
		errmsg(err, errlen, "%s:%zu: more fields than the header's %zu", path, lineno,
		       r->cols);
		return -EINVAL;
	}
	if (st == ROW_NAN) {
		errmsg(err, errlen, "%s:%zu: field %zu (%s) is not a number", path, lineno,
		       field + 1, r->names[field]);
		return -EINVAL;
	}
	r->rows++;
	return 0;
}

/* How the reading ended: @len is openfile_getline's last return.  Return: 0 or -errno. */
static int end_of_read(ssize_t len, bool have_header, const char *path, size_t lineno, char *err,
		       size_t errlen)
{
	if (len == -E2BIG) {
		errmsg(err, errlen, "%s:%zu: line longer than %d bytes", path, lineno + 1,
		       RUNCSV_LINE_MAX);
		return -EINVAL;
	}
	/* openfile_getline's own allocation failing */
	if (len == -ENOMEM) {
		errmsg(err, errlen, "%s:%zu: out of memory", path, lineno + 1);
		return -ENOMEM;
	}
	if (len < 0) {
		errmsg(err, errlen, "%s: read error", path);
		return -EIO;
	}
	if (!have_header) {
		errmsg(err, errlen, "%s: no column-name line", path);
		return -EINVAL;
	}
	return 0;
}

int runcsv_load(const char *path, struct runcsv *r, char *err, size_t errlen)
{
	char *line = NULL;
	size_t line_cap = 0, cap_rows = 0, lineno = 0;
	ssize_t len;
	bool have_header = false;
	FILE *f;
	int ret = 0;

	memset(r, 0, sizeof(*r));
	ret = openfile_stream(path, OPENFILE_ANY_SIZE, &f, err, errlen);
	if (ret)
		return ret;
	while ((len = openfile_getline(f, &line, &line_cap, RUNCSV_LINE_MAX)) > 0) {
		bool has_nl = line[len - 1] == '\n';
		char *s = line;

		lineno++;
		while (len > 0 && (line[len - 1] == '\n' || line[len - 1] == '\r'))
			line[--len] = '\0';
		if (lineno == 1 && !strncmp(s, "\xEF\xBB\xBF", 3))
			s += 3;
		if (*skip_blank(s) == '\0')
			continue;
		if (s[0] == '#') {
			if (!have_header)
				parse_comment(r, s);
			continue;
		}
		if (!have_header) {
			ret = parse_header(r, s);
			if (ret) {
				errmsg(err, errlen, "%s: out of memory", path);
				goto err_free;
			}
			have_header = true;
			continue;
		}
		ret = data_row(r, f, s, has_nl, path, lineno, &cap_rows, err, errlen);
		if (ret < 0)
			goto err_free;
		if (ret)
			break;
	}
	ret = ret == 1 ? 0 : end_of_read(len, have_header, path, lineno, err, errlen);
	if (ret)
		goto err_free;
	free(line);
	fclose(f);
	return 0;

err_free:
	free(line);
	fclose(f);
	runcsv_free(r);
	return ret;
}

/* runcsv_col - index of the first column called @name, or -1.  Context: any. */
int runcsv_col(const struct runcsv *r, const char *name)
{
	for (size_t i = 0; i < r->cols; i++)
		if (r->names[i] && !strcmp(r->names[i], name))
			return (int)i;
	return -1;
}

/* runcsv_free - release @r; safe on a zeroed or freed table.  Context: init. */
void runcsv_free(struct runcsv *r)
{
	if (r->names)
		for (size_t i = 0; i < r->cols; i++)
			free(r->names[i]);
	free(r->names);
	free(r->data);
	memset(r, 0, sizeof(*r));
}
