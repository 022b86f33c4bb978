/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * errmsg.h - the one way a message gets into a caller's error buffer.
 * Every init-time function that can fail takes (char *err, size_t errlen)
 * and fills it with this; a NULL or empty buffer is allowed.  The buffers
 * are fixed on purpose (no allocation on error paths): a message too long
 * is cut.
 */
#ifndef FLEXRIG_ERRMSG_H
#define FLEXRIG_ERRMSG_H

#include <stdarg.h>
#include <stddef.h>

/* errmsg - vsnprintf into @err.  Context: any (not async-signal-safe). */
void errmsg(char *err, size_t errlen, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* verrmsg - errmsg with a va_list, for a function that takes a format of its own. */
void verrmsg(char *err, size_t errlen, const char *fmt, va_list ap)
    __attribute__((format(printf, 3, 0)));

#endif
