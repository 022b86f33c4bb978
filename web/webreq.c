/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webreq.c - which requests `flexrig web` refuses unread, as ones that
 * two readers could read two ways (request_ambiguity): a folded header
 * line, a header name that is not a token, no Host or more than one,
 * Content-Length twice or beside Transfer-Encoding.  web.c answers them
 * 400 and closes the connection.
 */
#include <stdbool.h>
#include <string.h>
#include <strings.h>

#include "web/web_internal.h"

/* Counts the request's headers called @cls's name. */
struct header_count {
	const char *name;
	int n;
};

static enum MHD_Result count_header(void *cls, enum MHD_ValueKind kind, const char *key,
				    const char *value)
{
	struct header_count *hc = cls;

	(void)kind;
	(void)value;
	if (key && !strcasecmp(key, hc->name))
		hc->n++;
	return MHD_YES;
}

static int header_count(struct MHD_Connection *c, const char *name)
{
	struct header_count hc = {name, 0};

	MHD_get_connection_values(c, MHD_HEADER_KIND, count_header, &hc);
	return hc.n;
}

/*
 * Folded header lines (obs-fold, RFC 9112 5.2: a line that starts with a
 * space or tab continues the one before; a server must reject it or
 * replace it by a space).  libmicrohttpd 0.9.75 does neither, and
 * MHD_OPTION_STRICT_FOR_CLIENT (at 1 or -1) does not change it: it
 * appends the continuation to the header's *name*, after the fold's
 * blanks ("X-A: a\r\n b" becomes a header "X-Ab" of value "a"; "Host:
 * a\r\n x" one called "Hostx", so that a second Host line passes for the
 * only one), and the merged name and value carry no trace of it.
 *
 * What keeps the trace is the request itself.  The library parses the
 * header block in place, in its read buffer: the block starts where the
 * handler's method string does and is MHD_CONNECTION_INFO_REQUEST_HEADER_
 * SIZE long; each line end (CR LF, or a bare LF) is overwritten with NULs,
 * and a header's value points into its line.  So the line after a value
 * starts one NUL past the value's end, or two past it after CR LF; if that
 * line starts with a space or tab, it was a continuation.  (The merged
 * name moves to a new block, and its old bytes are zeroed, but the value
 * and the continuation line stay where they were.)  Every byte read lies
 * inside the header block, so a library that parses otherwise (a later
 * release that replaces the fold, or copies values) makes the check find
 * nothing, never read out of bounds; tests/service/web-peers.sh holds the
 * library to the refusal.  A NUL inside a value followed by a blank is
 * refused too, rightly (RFC 9110 5.5).  This needs no socket of its own
 * and no peek at the raw bytes (the library has taken them off the
 * socket, in its own thread, before the handler runs; a peek at accept
 * would see only the first request of a connection, and perhaps part of
 * it): it runs in the first call of the handler, once for each request
 * on a connection, and leaves the connection limits and the reaper's
 * clocks as they were.
 */
struct fold_scan {
	const char *start, *end; /* the header block */
	bool folded;
};

static enum MHD_Result scan_fold(void *cls, enum MHD_ValueKind kind, const char *key,
				 const char *value)
{
	struct fold_scan *fs = cls;
	const char *p;

	(void)kind;
	(void)key;
	if (!value || value < fs->start || value >= fs->end)
		return MHD_YES; /* not in the block: nothing to tell */
	p = value + strnlen(value, (size_t)(fs->end - value));
	for (int nul = 0; nul < 2 && p < fs->end && !*p; nul++)
		p++; /* the CR and the LF, or a bare LF */
	if (p < fs->end && (*p == ' ' || *p == '\t')) {
		fs->folded = true;
		return MHD_NO;
	}
	return MHD_YES;
}

static bool header_folded(struct MHD_Connection *c, const char *method)
{
	const union MHD_ConnectionInfo *ci =
	    MHD_get_connection_info(c, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
	struct fold_scan fs = {method, method, false};

	if (!ci || !method)
		return false;
	fs.end = method + ci->header_size;
	MHD_get_connection_values(c, MHD_HEADER_KIND, scan_fold, &fs);
	return fs.folded;
}

/*
 * A header name that is not a token (RFC 9110 5.1): `Host :` gives one
 * called "Host ", a first header line that starts with a blank (RFC 9112
 * 2.2) one that starts with it, a fold with a blank in its continuation
 * one that holds it.
 */
static enum MHD_Result scan_name(void *cls, enum MHD_ValueKind kind, const char *key,
				 const char *value)
{
	static const char tchar[] = "!#$%&'*+-.^_`|~0123456789"
				    "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ";
	bool *bad = cls;

	(void)kind;
	(void)value;
	if (!key || !key[0] || key[strspn(key, tchar)]) {
		*bad = true;
		return MHD_NO;
	}
	return MHD_YES;
}

static bool header_name_bad(struct MHD_Connection *c)
{
	bool bad = false;

	MHD_get_connection_values(c, MHD_HEADER_KIND, scan_name, &bad);
	return bad;
}

/*
 * What makes a request mean two things to two readers, so that a check
 * on one reading lets the other through: a folded line (above), a name
 * that is not a token, more than one Host (webauth reads the first),
 * Content-Length beside Transfer-Encoding (RFC 9112 6.3: a sign of
 * request smuggling).  @method: the handler's.  Return: why, or NULL.
 */
const char *request_ambiguity(struct MHD_Connection *c, const char *method)
{
	const char *host = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);

	if (header_folded(c, method))
		return "a folded header line (one that starts with a space or tab)";
	if (header_name_bad(c))
		return "a header name with a space, tab or other character a name may not hold";
	if (header_count(c, MHD_HTTP_HEADER_HOST) > 1)
		return "more than one Host header";
	/* no Host, or one a reader could take for another name (`Host :`) */
	if (!host)
		return "no Host header";
	if (!host[strspn(host, " \t")])
		return "an empty Host header";
	if (header_count(c, MHD_HTTP_HEADER_CONTENT_LENGTH) > 1)
		return "more than one Content-Length header";
	if (header_count(c, MHD_HTTP_HEADER_CONTENT_LENGTH) &&
	    header_count(c, MHD_HTTP_HEADER_TRANSFER_ENCODING))
		return "both Content-Length and Transfer-Encoding";
	return NULL;
}
