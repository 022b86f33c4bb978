/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * page.h - the pieces of a self-contained HTML report page (inline CSS,
 * figures embedded as data: URIs, nothing fetched from the network) and a
 * small table model that renders as HTML or as Markdown, so the page and
 * docs/reproduction.md show the same tables.
 */
#ifndef FLEXRIG_PAGE_H
#define FLEXRIG_PAGE_H

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include <jansson.h>

#define PAGE_NO_FIGURES 1 /* a page written without its figures (gnuplot failed) */

#define TABLE_COLS_MAX 16
#define TABLE_CELL_MAX 48

struct table {
	char title[256];
	char note[1024];
	int ncols, nrows, cap;
	char head[TABLE_COLS_MAX][TABLE_CELL_MAX];
	char (*cell)[TABLE_COLS_MAX][TABLE_CELL_MAX]; /* nrows rows */
	int oom;
};

/* table_init - an empty table titled @title with @ncols columns.  Context: init. */
void table_init(struct table *t, const char *title, int ncols);

/* table_head - column @c's heading.  Context: init. */
void table_head(struct table *t, int c, const char *text);

/* table_heads - every column's heading, @heads[0 .. ncols - 1].  Context: init. */
void table_heads(struct table *t, const char *const *heads);

/*
 * table_row - append an empty row.  Context: init.
 * Return: its index, or -1 (no memory: the row is lost, and so is the page
 * the table goes into, page_lost).
 */
int table_row(struct table *t);

/* table_set - cell (@r, @c) from a printf format; out-of-range cells are ignored. */
void table_set(struct table *t, int r, int c, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* table_html / table_md - render @t.  Context: init. */
void table_html(const struct table *t, FILE *f);
void table_md(const struct table *t, FILE *f);

void table_free(struct table *t);

/*
 * Output lost to a failed allocation is never written: every page, Markdown
 * file, gnuplot script and JSON file is built in memory through the streams
 * and marks below and refused whole, with "out of memory", if anything that
 * went into it was lost (a write that did not fit, a table's row, a JSON
 * value).  One sticky count per thread, checked once when the file is made.
 */

/*
 * page_stream - what open_memstream(3) is (the text in *@buf, *@len at
 * fflush and fclose, NUL-terminated, the caller frees it; NULL while
 * nothing is written), but a write that does not fit is remembered: from
 * then on every write fails, and so do fflush and fclose, which leave
 * *@buf NULL.  fclose fails too when page_lost was called on this thread
 * since the stream was opened.
 * Context: init.  Return: the stream, or NULL (no memory).
 */
FILE *page_stream(char **buf, size_t *len);

/*
 * page_mark - this thread's count of lost output (config/jbuild.c's), for
 * page_lost_since; the first call has every allocation of jansson's
 * counted (jb_watch), since jansson drops a member whose value it could
 * not make without a word.  Context: init.
 */
unsigned long page_mark(void);

/* page_lost - count output lost on this thread (a table's row, a figure).  Context: any. */
void page_lost(void);

/* page_lost_since - whether output was lost on this thread since @mark.  Context: any. */
bool page_lost_since(unsigned long mark);

/* page_begin - doctype, head, inline style, <h1>@title</h1>.  Context: init. */
void page_begin(FILE *f, const char *title);

/* page_end - a footer line and the closing tags.  Context: init. */
void page_end(FILE *f, const char *footer);

/*
 * page_open - a page to be written whole: a page_stream on *@buf /
 * *@len, begun (page_begin) with the title @fmt formats.  Context: init.
 * Return: the stream, or NULL with @err "out of memory" (nothing to free).
 */
FILE *page_open(char **buf, size_t *len, char *err, size_t errlen, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));

/*
 * page_finish - end @f, a page_open stream, with @footer (page_end) and
 * close it: the whole page is in *@buf / *@len (the caller frees *@buf).
 * Context: init.  Return: 0, or -ENOMEM with @err "out of memory" and
 * *@buf NULL when anything of the page was lost.
 */
int page_finish(FILE *f, char **buf, size_t *len, const char *footer, char *err, size_t errlen);

/*
 * page_close - end @f, a page_open stream, with @footer (page_end) and
 * write it to @path as page_write_stream does; *@buf is freed either way.
 * Context: init.  Return: 0 or -errno, with @err set.
 */
int page_close(FILE *f, char **buf, size_t *len, const char *footer, const char *path, char *err,
	       size_t errlen);

/* page_text - @s with &, <, >, " escaped.  Context: any. */
void page_text(FILE *f, const char *s);

/* page_printf - formatted text, escaped.  Context: init. */
void page_printf(FILE *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* page_no_figures - the note in the figures' place: none, and @why.  Context: init. */
void page_no_figures(FILE *f, const char *why);

/*
 * page_figure - <figure> with the SVG file @path embedded as a base64
 * data: URI in an <img>, and @caption.  Context: init.
 * Return: 0, or -errno when the file cannot be read (a note is written
 * in the figure's place; for -ENOMEM the page is lost, page_lost).
 */
int page_figure(FILE *f, const char *path, const char *alt, const char *caption);

/*
 * page_write_file - @len bytes of @data to @path through outfile_write
 * (config/outfile.h: a temporary file, fsync, rename), so a reader sees
 * the old file or the whole new one, never a cut one.
 * Context: init.  Return: 0 or -errno.
 */
int page_write_file(const char *path, const char *data, size_t len);

/*
 * page_write_stream - close @f, a page_stream on *@buf / *@len, and
 * write what it holds to @path as page_write_file does; *@buf is freed
 * either way.  Nothing is written if the stream lost output.
 * Context: init.  Return: 0 or -errno, with @err ("out of memory", or
 * "PATH: reason") when it is not NULL.
 */
int page_write_stream(FILE *f, char **buf, size_t *len, const char *path, char *err,
		      size_t errlen);

/*
 * page_json_text - @o indented, reals to @precision digits, with a final
 * newline (jb_text), into *@text / *@len (the caller frees *@text).  @mark is
 * page_mark() from before @o was built: if a value was lost since (or @o
 * is NULL), there is no text.  Context: init.
 * Return: 0, or -ENOMEM with @err "PATH: out of memory" (@path names the
 * file the text is for).
 */
int page_json_text(const char *path, json_t *o, int precision, unsigned long mark, char **text,
		   size_t *len, char *err, size_t errlen);

/*
 * page_write_json - page_json_text, then to @path as page_write_file does.
 * Context: init.  Return: 0 or -errno, with @err set.
 */
int page_write_json(const char *path, json_t *o, int precision, unsigned long mark, char *err,
		    size_t errlen);

#endif
