/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * metrics.h - `flexrig web`'s /metrics: flexrigd's latest status reply and
 * flexrig web's own counters in the Prometheus text exposition format
 * (0.0.4) or as OpenMetrics 1.0, whichever the scraper asks for.  Pure
 * formatting: no HTTP, no socket (web.c serves it, webfeed.c keeps the
 * status).  The names and what each means: docs/web.md, "Metrics".
 */
#ifndef FLEXRIG_METRICS_H
#define FLEXRIG_METRICS_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#define METRICS_TYPE_TEXT	 "text/plain; version=0.0.4; charset=utf-8"
#define METRICS_TYPE_OPENMETRICS "application/openmetrics-text; version=1.0.0; charset=utf-8"

/*
 * metrics_wants_openmetrics - true if an HTTP Accept header @accept (may
 * be NULL) names OpenMetrics ahead of, or instead of, the text format.
 * Context: any.
 */
bool metrics_wants_openmetrics(const char *accept);

/*
 * metrics_render - the exposition: @status is the daemon's status reply
 * as flexrig web holds it (with its "web" object), or NULL when no daemon
 * is connected (then only flexrig_up 0 and flexrig web's own series);
 * @feed is webfeed_stats().  Context: any thread of flexrig web.
 * Return: a malloc'd text of *@len bytes, or NULL (out of memory).
 */
/*
 * metrics_trip_code - the trip reason @reason (the daemon's words, with
 * its numbers) as one of a fixed set of codes, flexrig_last_trip_info's
 * label: angle_limit, rate_limit, deflection_limit, command_limit,
 * encoder_jump, sensor_frozen, estimator_diverged, overruns, read_fault,
 * write_fault, observer_diverged, other.  Context: any.
 */
const char *metrics_trip_code(const char *reason);

char *metrics_render(const json_t *status, const json_t *feed, bool openmetrics, size_t *len);

#endif
