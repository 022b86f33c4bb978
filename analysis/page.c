/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * page.c - HTML page pieces and a table that renders as HTML or
 * Markdown.  The page is one file: its style is inline and its figures
 * are base64 data: URIs, so it opens anywhere without a network.  Also
 * the memory streams every output file is built in, which remember a lost
 * write.
 */
#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "analysis/page.h"
#include "config/errmsg.h"
#include "config/jbuild.h"
#include "config/outfile.h"

/* ---------------------------------------------------------------------- */
/* Lost output                                                            */
/* ---------------------------------------------------------------------- */

/* The count is config/jbuild.c's: a JSON value lost counts as a lost row does. */
void page_lost(void)
{
	jb_lost();
}

bool page_lost_since(unsigned long mark)
{
	return jb_lost_since(mark);
}

unsigned long page_mark(void)
{
	jb_watch();
	return jb_mark();
}

/* A page_stream's buffer: open_memstream's, and whether a write was lost. */
struct page_sink {
	char **buf;
	size_t *len, cap;
	unsigned long mark; /* page_mark() at the open */
	bool lost;
};

static ssize_t sink_write(void *cookie, const char *data, size_t n)
{
	struct page_sink *s = cookie;
	size_t need = *s->len + n + 1;

	if (s->lost)
		return 0; /* stdio sets the stream's error flag */
	if (need > s->cap) {
		size_t cap = s->cap ? s->cap : 4096;
		char *p;

		while (cap < need)
			cap *= 2;
		p = realloc(*s->buf, cap);
		if (!p) {
			s->lost = true;
			return 0;
		}
		*s->buf = p;
		s->cap = cap;
	}
	memcpy(*s->buf + *s->len, data, n);
	*s->len += n;
	(*s->buf)[*s->len] = '\0';
	return (ssize_t)n;
}

static int sink_close(void *cookie)
{
	struct page_sink *s = cookie;
	int ret = 0;

	if (s->lost || page_lost_since(s->mark)) {
		free(*s->buf);
		*s->buf = NULL;
		*s->len = 0;
		ret = -1;
	}
	free(s);
	return ret;
}

FILE *page_stream(char **buf, size_t *len)
{
	static const cookie_io_functions_t io = {.write = sink_write, .close = sink_close};
	struct page_sink *s = calloc(1, sizeof(*s));
	FILE *f;

	*buf = NULL;
	*len = 0;
	if (!s)
		return NULL;
	s->buf = buf;
	s->len = len;
	s->mark = page_mark();
	f = fopencookie(s, "w", io);
	if (!f)
		free(s);
	return f;
}

/* ---------------------------------------------------------------------- */
/* Tables                                                                 */
/* ---------------------------------------------------------------------- */

void table_init(struct table *t, const char *title, int ncols)
{
	memset(t, 0, sizeof(*t));
	snprintf(t->title, sizeof(t->title), "%s", title ? title : "");
	t->ncols = ncols < 1 ? 1 : ncols > TABLE_COLS_MAX ? TABLE_COLS_MAX : ncols;
}

void table_head(struct table *t, int c, const char *text)
{
	if (c >= 0 && c < t->ncols)
		snprintf(t->head[c], TABLE_CELL_MAX, "%s", text);
}

void table_heads(struct table *t, const char *const *heads)
{
	for (int c = 0; c < t->ncols; c++)
		table_head(t, c, heads[c]);
}

int table_row(struct table *t)
{
	if (t->nrows == t->cap) {
		int cap = t->cap ? 2 * t->cap : 16;
		void *p = realloc(t->cell, (size_t)cap * sizeof(*t->cell));

		if (!p) {
			t->oom = 1;
			page_lost();
			return -1;
		}
		t->cell = p;
		t->cap = cap;
	}
	memset(t->cell[t->nrows], 0, sizeof(*t->cell));
	return t->nrows++;
}

void table_set(struct table *t, int r, int c, const char *fmt, ...)
{
	va_list ap;

	if (r < 0 || r >= t->nrows || c < 0 || c >= t->ncols)
		return;
	va_start(ap, fmt);
	vsnprintf(t->cell[r][c], TABLE_CELL_MAX, fmt, ap);
	va_end(ap);
}

void table_free(struct table *t)
{
	free(t->cell);
	memset(t, 0, sizeof(*t));
}

void page_text(FILE *f, const char *s)
{
	for (; s && *s; s++) {
		switch (*s) {
		case '&':
			fputs("&amp;", f);
			break;
		case '<':
			fputs("&lt;", f);
			break;
		case '>':
			fputs("&gt;", f);
			break;
		case '"':
			fputs("&quot;", f);
			break;
		default:
			fputc(*s, f);
		}
	}
}

void page_printf(FILE *f, const char *fmt, ...)
{
	char buf[4096];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(buf, sizeof(buf), fmt, ap);
	va_end(ap);
	page_text(f, buf);
}

void table_html(const struct table *t, FILE *f)
{
	fputs("<table>\n", f);
	if (t->title[0]) {
		fputs("<caption>", f);
		page_text(f, t->title);
		fputs("</caption>\n", f);
	}
	fputs("<thead><tr>", f);
	for (int c = 0; c < t->ncols; c++) {
		fputs("<th>", f);
		page_text(f, t->head[c]);
		fputs("</th>", f);
	}
	fputs("</tr></thead>\n<tbody>\n", f);
	for (int r = 0; r < t->nrows; r++) {
		fputs("<tr>", f);
		for (int c = 0; c < t->ncols; c++) {
			fputs(c == 0 ? "<th scope=\"row\">" : "<td>", f);
			page_text(f, t->cell[r][c]);
			fputs(c == 0 ? "</th>" : "</td>", f);
		}
		fputs("</tr>\n", f);
	}
	fputs("</tbody>\n</table>\n", f);
	if (t->note[0]) {
		fputs("<p class=\"note\">", f);
		page_text(f, t->note);
		fputs("</p>\n", f);
	}
}

/* A Markdown cell: '|' would end it. */
static void md_cell(FILE *f, const char *s)
{
	for (; *s; s++) {
		if (*s == '|')
			fputc('\\', f);
		fputc(*s, f);
	}
}

void table_md(const struct table *t, FILE *f)
{
	if (t->title[0])
		fprintf(f, "**%s**\n\n", t->title);
	fputc('|', f);
	for (int c = 0; c < t->ncols; c++) {
		fputc(' ', f);
		md_cell(f, t->head[c]);
		fputs(" |", f);
	}
	fputs("\n|", f);
	for (int c = 0; c < t->ncols; c++)
		fputs(c == 0 ? "---|" : "--:|", f);
	fputc('\n', f);
	for (int r = 0; r < t->nrows; r++) {
		fputc('|', f);
		for (int c = 0; c < t->ncols; c++) {
			fputc(' ', f);
			md_cell(f, t->cell[r][c]);
			fputs(" |", f);
		}
		fputc('\n', f);
	}
	if (t->note[0])
		fprintf(f, "\n%s\n", t->note);
	fputc('\n', f);
}

void page_begin(FILE *f, const char *title)
{
	fputs("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
	      "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
	      "<title>",
	      f);
	page_text(f, title);
	fputs("</title>\n<style>\n"
	      "body { font-family: 'DejaVu Sans', Arial, sans-serif; margin: 1.5em auto;"
	      " max-width: 1100px; padding: 0 1em; color: #222; line-height: 1.4; }\n"
	      "h1 { font-size: 1.6em; margin-bottom: 0.2em; }\n"
	      "h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }\n"
	      "table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.9em; }\n"
	      "caption { text-align: left; font-weight: bold; padding: 0.3em 0; }\n"
	      "th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; }\n"
	      "td { text-align: right; font-variant-numeric: tabular-nums; }\n"
	      "thead th { background: #eef2f7; }\n"
	      "tbody th { text-align: left; font-weight: normal; background: #fafafa; }\n"
	      "figure { margin: 1em 0; }\n"
	      "figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }\n"
	      "figcaption { font-size: 0.9em; color: #444; }\n"
	      ".note { font-size: 0.88em; color: #444; max-width: 60em; }\n"
	      ".warn { border: 2px solid #b00; background: #fff0f0; color: #700;"
	      " padding: 0.5em 0.8em; font-weight: bold; max-width: 60em; }\n"
	      "dl.facts { display: grid; grid-template-columns: max-content auto;"
	      " gap: 0.1em 1em; font-size: 0.92em; }\n"
	      "dl.facts dt { font-weight: bold; }\n"
	      "dl.facts dd { margin: 0; }\n"
	      "code { background: #f3f3f3; padding: 0 0.2em; }\n"
	      "</style>\n</head>\n<body>\n<h1>",
	      f);
	page_text(f, title);
	fputs("</h1>\n", f);
}

void page_end(FILE *f, const char *footer)
{
	fputs("<hr>\n<p class=\"note\">", f);
	page_text(f, footer);
	fputs("</p>\n</body>\n</html>\n", f);
}

FILE *page_open(char **buf, size_t *len, char *err, size_t errlen, const char *fmt, ...)
{
	char *title = NULL;
	va_list ap;
	FILE *f;
	int n;

	*buf = NULL;
	*len = 0;
	va_start(ap, fmt);
	n = vasprintf(&title, fmt, ap);
	va_end(ap);
	f = n < 0 ? NULL : page_stream(buf, len);
	if (!f) {
		if (n >= 0)
			free(title);
		errmsg(err, errlen, "out of memory");
		return NULL;
	}
	page_begin(f, title);
	free(title);
	return f;
}

int page_finish(FILE *f, char **buf, size_t *len, const char *footer, char *err, size_t errlen)
{
	page_end(f, footer);
	if (fclose(f)) {
		free(*buf);
		*buf = NULL;
		*len = 0;
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	return 0;
}

int page_close(FILE *f, char **buf, size_t *len, const char *footer, const char *path, char *err,
	       size_t errlen)
{
	page_end(f, footer);
	return page_write_stream(f, buf, len, path, err, errlen);
}

void page_no_figures(FILE *f, const char *why)
{
	fputs("<p class=\"note\">No figures: ", f);
	page_text(f, why);
	fputs("</p>\n", f);
}

static const char b64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

static void base64_file(FILE *out, FILE *in)
{
	unsigned char buf[3 * 1024];
	size_t n;

	while ((n = fread(buf, 1, sizeof(buf), in)) > 0) {
		for (size_t i = 0; i < n; i += 3) {
			unsigned v = (unsigned)buf[i] << 16;
			size_t left = n - i;

			if (left > 1)
				v |= (unsigned)buf[i + 1] << 8;
			if (left > 2)
				v |= buf[i + 2];
			fputc(b64[(v >> 18) & 63], out);
			fputc(b64[(v >> 12) & 63], out);
			fputc(left > 1 ? b64[(v >> 6) & 63] : '=', out);
			fputc(left > 2 ? b64[v & 63] : '=', out);
		}
		/* a short read mid-file would misalign the groups: read whole blocks */
		if (n < sizeof(buf))
			break;
	}
}

int page_figure(FILE *f, const char *path, const char *alt, const char *caption)
{
	FILE *in = fopen(path, "re");

	fputs("<figure>\n", f);
	if (!in) {
		int e = errno;

		if (e == ENOMEM) /* the figure is there: the page is not whole without it */
			page_lost();
		fputs("<p class=\"note\">figure missing: ", f);
		page_text(f, strerror(e));
		fputs("</p>\n</figure>\n", f);
		return -e;
	}
	fputs("<img alt=\"", f);
	page_text(f, alt);
	fputs("\" src=\"data:image/svg+xml;base64,", f);
	base64_file(f, in);
	fclose(in);
	fputs("\">\n<figcaption>", f);
	page_text(f, caption);
	fputs("</figcaption>\n</figure>\n", f);
	return 0;
}

int page_write_file(const char *path, const char *data, size_t len)
{
	return outfile_write(path, data, len, NULL, 0);
}

int page_write_stream(FILE *f, char **buf, size_t *len, const char *path, char *err,
		      size_t errlen)
{
	int ret;

	if (fclose(f)) {
		free(*buf);
		*buf = NULL;
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	ret = page_write_file(path, *buf, *len);
	free(*buf);
	*buf = NULL;
	if (ret)
		errmsg(err, errlen, "%s: %s", path, strerror(-ret));
	return ret;
}

int page_json_text(const char *path, json_t *o, int precision, unsigned long mark, char **text,
		   size_t *len, char *err, size_t errlen)
{
	int ret = -ENOMEM;

	*text = NULL;
	*len = 0;
	if (o && !page_lost_since(mark))
		ret = jb_text(o, precision, text, len);
	if (ret)
		errmsg(err, errlen, "%s: out of memory", path);
	return ret;
}

int page_write_json(const char *path, json_t *o, int precision, unsigned long mark, char *err,
		    size_t errlen)
{
	char *text;
	size_t len;
	int ret = page_json_text(path, o, precision, mark, &text, &len, err, errlen);

	if (ret)
		return ret;
	ret = outfile_write(path, text, len, err, errlen);
	free(text);
	return ret;
}
