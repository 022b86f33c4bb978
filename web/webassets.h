/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webassets.h - the page `flexrig web` serves, built into the binary:
 * web/src bundled by esbuild at build time and turned into C arrays by
 * web/embed.js ($(B)/web/assets.c).  Nothing is fetched at run time.
 */
#ifndef FLEXRIG_WEBASSETS_H
#define FLEXRIG_WEBASSETS_H

#include <stddef.h>

struct web_asset {
	const char *path; /* "/", "/app.js", ... */
	const char *type; /* Content-Type */
	const char *etag; /* "\"...\"", a hash of the content */
	const unsigned char *data;
	size_t len;
};

extern const struct web_asset web_assets[];
extern const size_t web_n_assets;

#endif
