/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * profile.c - per-joint command profiles (zero, bang-bang, segments, CSV).
 * profile_init copies or reads the whole profile into two arrays at init;
 * profile_volts only reads them, with a cursor, so a tick costs O(1) for
 * increasing time and never allocates, prints or blocks.  Two layers: the
 * raw profile (init_raw, raw_volts) and the input shaper over it
 * (init_shaper, profile_volts), whatever the profile's kind.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "config/openfile.h"
#include "daemon/profile.h"
#include "model/shaping.h"

#define PROFILE_SCAN	  4    /* segments stepped forward before a binary search */
#define PROFILE_CSV_CAP0  1024 /* rows allocated first; doubled as needed */
#define PROFILE_QUOTE_MAX 40   /* characters of a bad field quoted in an error */

/* The shortest of %.15g / %.17g that reads back as @x, so that two close times differ. */
static const char *fmt_num(double x, char *buf, size_t len)
{
	snprintf(buf, len, "%.15g", x);
	if (strtod(buf, NULL) != x)
		snprintf(buf, len, "%.17g", x);
	return buf;
}

static bool volts_ok(const struct cfg_dac *d, double v)
{
	return v >= d->min_V && v <= d->max_V; /* false for NaN */
}

static int alloc_points(struct profile *p, int n)
{
	p->t_s = malloc((size_t)n * sizeof(*p->t_s));
	p->volts = malloc((size_t)n * sizeof(*p->volts));
	if (!p->t_s || !p->volts) {
		free(p->t_s);
		free(p->volts);
		p->t_s = p->volts = NULL;
		return -ENOMEM;
	}
	return 0;
}

/*
 * The config validator checks the same things; they are checked again
 * here because profile_volts relies on them (finite, ascending, in range)
 * and a struct cfg can be filled without cfg_validate.
 */
static int init_bangbang(struct profile *p, const struct cfg_profile *cp, const struct cfg_dac *d,
			 int joint, char *err, size_t errlen)
{
	char a[32], b[32], c[32];
	double amp = fabs(cp->amplitude_V);

	if (!isfinite(cp->amplitude_V) || !isfinite(cp->start_s) || !isfinite(cp->switch_s) ||
	    !isfinite(cp->stop_s)) {
		errmsg(err, errlen, "joint %d: bang-bang: amplitude and times must be finite",
		       joint);
		return -EINVAL;
	}
	if (!(cp->start_s >= 0 && cp->start_s < cp->switch_s && cp->switch_s < cp->stop_s)) {
		errmsg(
		    err, errlen,
		    "joint %d: bang-bang: need 0 <= start_s < switch_s < stop_s, got %s, %s, %s s",
		    joint, fmt_num(cp->start_s, a, sizeof(a)), fmt_num(cp->switch_s, b, sizeof(b)),
		    fmt_num(cp->stop_s, c, sizeof(c)));
		return -EINVAL;
	}
	if (!volts_ok(d, amp) || !volts_ok(d, -amp)) {
		errmsg(err, errlen,
		       "joint %d: bang-bang: +/-%s V is outside the DAC range [%s, %s] V", joint,
		       fmt_num(amp, a, sizeof(a)), fmt_num(d->min_V, b, sizeof(b)),
		       fmt_num(d->max_V, c, sizeof(c)));
		return -EINVAL;
	}
	p->amplitude_V = cp->amplitude_V;
	p->start_s = cp->start_s;
	p->switch_s = cp->switch_s;
	p->stop_s = cp->stop_s;
	return 0;
}

static int init_segments(struct profile *p, const struct cfg_profile *cp, const struct cfg_dac *d,
			 int joint, char *err, size_t errlen)
{
	char a[32], b[32], c[32];
	int ret;

	if (cp->n_points < 2 || cp->n_points > CFG_SEGMENTS_MAX) {
		errmsg(err, errlen, "joint %d: segments: need 2..%d points, got %d", joint,
		       CFG_SEGMENTS_MAX, cp->n_points);
		return -EINVAL;
	}
	for (int i = 0; i < cp->n_points; i++) {
		double t = cp->points[i].t_s, v = cp->points[i].volts;
		char at[48]; /* "joint J: segments: point I" */

		snprintf(at, sizeof(at), "joint %d: segments: point %d", joint, i);
		if (!isfinite(t) || !isfinite(v)) {
			errmsg(err, errlen, "%s is not finite", at);
			return -EINVAL;
		}
		if (t < 0) {
			errmsg(err, errlen, "%s: time must not be negative, got %s s", at,
			       fmt_num(t, a, sizeof(a)));
			return -EINVAL;
		}
		if (i && !(t > cp->points[i - 1].t_s)) {
			errmsg(err, errlen,
			       "%s: time %s s is not greater than the previous point's %s s", at,
			       fmt_num(t, a, sizeof(a)),
			       fmt_num(cp->points[i - 1].t_s, b, sizeof(b)));
			return -EINVAL;
		}
		if (!volts_ok(d, v)) {
			errmsg(err, errlen, "%s: %s V is outside the DAC range [%s, %s] V", at,
			       fmt_num(v, a, sizeof(a)), fmt_num(d->min_V, b, sizeof(b)),
			       fmt_num(d->max_V, c, sizeof(c)));
			return -EINVAL;
		}
	}
	ret = alloc_points(p, cp->n_points);
	if (ret) {
		errmsg(err, errlen, "joint %d: segments: out of memory", joint);
		return ret;
	}
	for (int i = 0; i < cp->n_points; i++) {
		p->t_s[i] = cp->points[i].t_s;
		p->volts[i] = cp->points[i].volts;
	}
	p->n = cp->n_points;
	return 0;
}

/* Trim spaces and tabs around [s, e) in place; Return: the NUL-terminated field. */
static char *trim(char *s, char *e)
{
	while (s < e && (*s == ' ' || *s == '\t'))
		s++;
	while (e > s && (e[-1] == ' ' || e[-1] == '\t'))
		e--;
	*e = '\0';
	return s;
}

/* A whole field as a number (NaN and inf included: they are numbers, just not finite). */
static bool parse_num(const char *s, double *x)
{
	char *end;

	if (!*s)
		return false;
	*x = strtod(s, &end);
	return *end == '\0'; /* overflow gives +/-HUGE_VAL = inf, caught as not finite */
}

static int grow_rows(struct profile *p, int *cap)
{
	int ncap = *cap ? *cap * 2 : PROFILE_CSV_CAP0;
	double *t, *v;

	if (ncap > PROFILE_CSV_MAX)
		ncap = PROFILE_CSV_MAX;
	t = realloc(p->t_s, (size_t)ncap * sizeof(*t));
	if (!t)
		return -ENOMEM;
	p->t_s = t;
	v = realloc(p->volts, (size_t)ncap * sizeof(*v));
	if (!v)
		return -ENOMEM;
	p->volts = v;
	*cap = ncap;
	return 0;
}

/* Give back what doubling over-allocated; keeping the larger block on failure is harmless. */
static void shrink_rows(struct profile *p)
{
	double *x;

	x = realloc(p->t_s, (size_t)p->n * sizeof(*x));
	if (x)
		p->t_s = x;
	x = realloc(p->volts, (size_t)p->n * sizeof(*x));
	if (x)
		p->volts = x;
}

/* A CSV profile being read: where, and how far. */
struct csv_reader {
	const char *path;
	const struct cfg_dac *d; /* the joint's DAC: its range */
	int lineno, cap;	 /* lines read; rows allocated */
	bool seen_content;	 /* a header or a row: no header can follow */
	char *err;
	size_t errlen;
};

/*
 * Line @r->lineno, [@line, @line + @len), cut to its content [*@sp, *@ep):
 * without a UTF-8 BOM (line 1), the line end and leading blanks.
 * Return: 0, 1 for a line to skip (blank, a comment), or -EINVAL (a NUL byte).
 */
static int csv_content(const struct csv_reader *r, char *line, ssize_t len, char **sp, char **ep)
{
	char *s = line, *e = line + len;

	if ((size_t)len != strlen(line)) {
		errmsg(r->err, r->errlen, "%s:%d: NUL byte in line", r->path, r->lineno);
		return -EINVAL;
	}
	if (r->lineno == 1 && len >= 3 && !memcmp(s, "\xEF\xBB\xBF", 3))
		s += 3;
	if (e > s && e[-1] == '\n')
		e--;
	if (e > s && e[-1] == '\r')
		e--;
	*e = '\0';
	s += strspn(s, " \t");
	*sp = s;
	*ep = e;
	return !*s || *s == '#';
}

/*
 * The content [@s, @e) as a row's two numbers, @t and @v, both finite;
 * the first content line is a header when its first field is not a
 * number.  Return: 0, 1 for the header, or -EINVAL.
 */
static int csv_fields(struct csv_reader *r, char *s, char *e, double *t, double *v)
{
	char *comma, *f1, *f2;
	int n_fields = 1;
	bool t_ok;

	for (char *q = s; (q = strchr(q, ',')); q++)
		n_fields++;
	comma = strchr(s, ',');
	f1 = trim(s, comma ? comma : e); /* overwrites the comma, counted above */
	t_ok = parse_num(f1, t);
	if (!r->seen_content) {
		r->seen_content = true;
		if (!t_ok)
			return 1; /* the header */
	}
	if (n_fields != 2) {
		errmsg(r->err, r->errlen,
		       "%s:%d: expected 2 comma-separated fields (time_s,volts), got %d", r->path,
		       r->lineno, n_fields);
		return -EINVAL;
	}
	f2 = trim(comma + 1, e);
	if (!t_ok || !parse_num(f2, v)) {
		errmsg(r->err, r->errlen, "%s:%d: %s is not a number: '%.*s'", r->path, r->lineno,
		       t_ok ? "volts" : "time_s", PROFILE_QUOTE_MAX, t_ok ? f2 : f1);
		return -EINVAL;
	}
	if (!isfinite(*t) || !isfinite(*v)) {
		bool t_bad = !isfinite(*t);

		errmsg(r->err, r->errlen, "%s:%d: %s is not finite: '%.*s'", r->path, r->lineno,
		       t_bad ? "time_s" : "volts", PROFILE_QUOTE_MAX, t_bad ? f1 : f2);
		return -EINVAL;
	}
	return 0;
}

/*
 * Row (@t, @v) against the rows before it in @p: a time not negative and
 * after the last, volts in the DAC's range, room for one more.
 * Return: 0 or -EINVAL.
 */
static int csv_check(const struct csv_reader *r, const struct profile *p, double t, double v)
{
	char a[32], b[32], c[32];

	if (t < 0) {
		errmsg(r->err, r->errlen, "%s:%d: time must not be negative, got %s s", r->path,
		       r->lineno, fmt_num(t, a, sizeof(a)));
		return -EINVAL;
	}
	if (p->n && !(t > p->t_s[p->n - 1])) {
		errmsg(r->err, r->errlen,
		       "%s:%d: time %s s is not greater than the previous row's %s s", r->path,
		       r->lineno, fmt_num(t, a, sizeof(a)),
		       fmt_num(p->t_s[p->n - 1], b, sizeof(b)));
		return -EINVAL;
	}
	if (!volts_ok(r->d, v)) {
		errmsg(r->err, r->errlen, "%s:%d: %s V is outside the DAC range [%s, %s] V",
		       r->path, r->lineno, fmt_num(v, a, sizeof(a)),
		       fmt_num(r->d->min_V, b, sizeof(b)), fmt_num(r->d->max_V, c, sizeof(c)));
		return -EINVAL;
	}
	if (p->n == PROFILE_CSV_MAX) {
		errmsg(r->err, r->errlen, "%s:%d: more than %d data rows", r->path, r->lineno,
		       PROFILE_CSV_MAX);
		return -EINVAL;
	}
	return 0;
}

/* Row (@t, @v) appended to @p, its arrays grown as needed.  Return: 0 or -ENOMEM. */
static int csv_append(struct csv_reader *r, struct profile *p, double t, double v)
{
	if (p->n == r->cap && grow_rows(p, &r->cap)) {
		errmsg(r->err, r->errlen, "%s:%d: out of memory", r->path, r->lineno);
		return -ENOMEM;
	}
	p->t_s[p->n] = t;
	p->volts[p->n] = v;
	p->n++;
	return 0;
}

/*
 * After the last line, @len the reader's end (0, or -errno): a line too
 * long, a read error, or fewer than two rows.  Return: 0 or -errno.
 */
static int csv_end(const struct csv_reader *r, const struct profile *p, ssize_t len)
{
	if (len == -E2BIG) {
		errmsg(r->err, r->errlen, "%s:%d: line longer than %d bytes", r->path,
		       r->lineno + 1, PROFILE_LINE_MAX);
		return -EINVAL;
	}
	if (len == -ENOMEM) {
		errmsg(r->err, r->errlen, "%s:%d: out of memory", r->path, r->lineno + 1);
		return -ENOMEM;
	}
	if (len < 0) {
		errmsg(r->err, r->errlen, "%s:%d: read error: %s", r->path, r->lineno + 1,
		       strerror((int)-len));
		return (int)len;
	}
	if (p->n < 2) {
		errmsg(r->err, r->errlen, "%s:%d: need at least 2 data rows, got %d", r->path,
		       r->lineno ? r->lineno : 1, p->n);
		return -EINVAL;
	}
	return 0;
}

/*
 * The CSV format: one `time_s,volts` row per line, comma-separated (no
 * `;` or tab), spaces and tabs around fields ignored; blank lines and
 * lines whose first non-blank character is `#` skipped; the first other
 * line is a header, skipped, if its first field is not a number; LF or
 * CRLF line ends, final newline optional, a UTF-8 BOM ignored.  Numbers
 * are read with strtod in the C locale (the daemon never calls setlocale).
 * Each line: its content, its fields, the row checked, the row added.
 */
static int read_csv(struct profile *p, const char *path, int fd, const struct cfg_dac *d, char *err,
		    size_t errlen)
{
	struct csv_reader r = {.path = path, .d = d, .err = err, .errlen = errlen};
	char *line = NULL;
	size_t line_cap = 0;
	ssize_t len;
	int ret;
	FILE *f;

	ret = fd >= 0 ? openfile_stream_fd(fd, path, OPENFILE_ANY_SIZE, &f, err, errlen)
		      : openfile_stream(path, OPENFILE_ANY_SIZE, &f, err, errlen);
	if (ret)
		return ret;
	while ((len = openfile_getline(f, &line, &line_cap, PROFILE_LINE_MAX)) > 0) {
		char *s, *e;
		double t = 0, v = 0;

		r.lineno++;
		ret = csv_content(&r, line, len, &s, &e);
		if (!ret)
			ret = csv_fields(&r, s, e, &t, &v);
		if (!ret)
			ret = csv_check(&r, p, t, v);
		if (!ret)
			ret = csv_append(&r, p, t, v);
		if (ret < 0)
			goto err_free_rows;
	}
	ret = csv_end(&r, p, len);
	if (ret)
		goto err_free_rows;
	shrink_rows(p);
	free(line);
	fclose(f);
	return 0;

err_free_rows:
	free(p->t_s);
	free(p->volts);
	p->t_s = p->volts = NULL;
	p->n = 0;
	free(line);
	fclose(f);
	return ret;
}

/* The unshaped profile of joint @joint. */
static int init_raw(struct profile *p, const struct cfg *c, int joint, int csv_fd, char *err,
		    size_t errlen)
{
	const struct cfg_profile *cp;
	const struct cfg_dac *d;
	int ret;

	memset(p, 0, sizeof(*p));
	if (joint < 0 || joint >= CFG_JOINTS) {
		errmsg(err, errlen, "joint %d: no such joint (0..%d)", joint, CFG_JOINTS - 1);
		return -EINVAL;
	}
	cp = &c->profile[joint];
	d = &c->backend.dac[joint];
	if (cp->interp != CFG_INTERP_LINEAR && cp->interp != CFG_INTERP_HOLD) {
		errmsg(err, errlen, "joint %d: unknown interp %d", joint, (int)cp->interp);
		return -EINVAL;
	}
	switch (cp->kind) {
	case CFG_PROFILE_ZERO:
		ret = 0;
		break;
	case CFG_PROFILE_BANGBANG:
		ret = init_bangbang(p, cp, d, joint, err, errlen);
		break;
	case CFG_PROFILE_SEGMENTS:
		ret = init_segments(p, cp, d, joint, err, errlen);
		break;
	case CFG_PROFILE_CSV:
		ret = read_csv(p, cp->csv_path, csv_fd, d, err, errlen);
		break;
	case CFG_PROFILE_STEP:
	case CFG_PROFILE_TRAPEZOID:
	case CFG_PROFILE_MINJERK:
		p->start_s = cp->start_s;
		p->target = cp->target_rad;
		p->move_s = cp->kind == CFG_PROFILE_STEP ? 0 : cp->move_s;
		p->accel_fraction = cp->accel_fraction;
		ret = 0;
		break;
	default:
		errmsg(err, errlen, "joint %d: unknown profile kind %d", joint, (int)cp->kind);
		ret = -EINVAL;
		break;
	}
	if (ret) {
		memset(p, 0, sizeof(*p));
		return ret;
	}
	p->kind = cp->kind;
	p->interp = cp->interp;
	return 0;
}

/* profile.shaper, the same for both joints (model/shaping.c, docs/shaping.md). */
static int init_shaper(struct profile *p, const struct cfg *c, char *err, size_t errlen)
{
	struct shaping sh;
	int ret;

	ret = shaping_design(&sh, c, NULL, err, errlen);
	if (ret)
		return ret;
	p->shaper = sh.disc; /* n = 0 for none */
	p->period_ns = (int64_t)llround(c->loop.period_ms * 1e6);
	for (int i = 0; i < p->shaper.n; i++)
		p->shaper_ticks[i] = llround(p->shaper.t_s[i] * 1e9 / (double)p->period_ns);
	return 0;
}

int profile_init(struct profile *p, const struct cfg *c, int joint, char *err, size_t errlen)
{
	return profile_init_fd(p, c, joint, -1, err, errlen);
}

int profile_init_fd(struct profile *p, const struct cfg *c, int joint, int csv_fd, char *err,
		    size_t errlen)
{
	int ret;

	ret = init_raw(p, c, joint, csv_fd, err, errlen);
	if (ret)
		return ret;
	ret = init_shaper(p, c, err, errlen);
	if (ret)
		profile_free(p);
	return ret;
}

/*
 * The segment i, t_s[i] <= t < t_s[i + 1], given t_s[0] < t < t_s[n - 1]
 * and the last one used, @i.  Forward by a few steps (the usual tick),
 * else binary search: O(1) per tick for increasing t, O(log n) at worst.
 */
static int find_segment(const struct profile *p, double t, int i)
{
	int lo, hi;

	if (t >= p->t_s[i]) {
		/* t < t_s[n - 1] stops this at i = n - 2 at the latest */
		for (int k = 0; k < PROFILE_SCAN; k++, i++)
			if (t < p->t_s[i + 1])
				return i;
		lo = i;
		hi = p->n - 2;
	} else {
		/* time went backwards: t_s[0] < t < t_s[i], so i >= 1 */
		lo = 0;
		hi = i - 1;
	}
	/* invariant: t_s[lo] <= t < t_s[hi + 1] */
	while (lo < hi) {
		int mid = lo + (hi - lo + 1) / 2;

		if (p->t_s[mid] <= t)
			lo = mid;
		else
			hi = mid - 1;
	}
	return lo;
}

/*
 * Share of a setpoint move done at @tau seconds into it, 0..1.  Trapezoid:
 * constant acceleration for a*T, constant speed, constant braking for a*T.
 * Minimum jerk: 10u^3 - 15u^4 + 6u^5, u = tau/T (Flash and Hogan 1985),
 * zero speed and acceleration at both ends.
 */
static double move_share(const struct profile *p, double tau)
{
	double T = p->move_s, u, ta, v;

	if (!(tau > 0)) /* also NaN */
		return 0.0;
	if (p->kind == CFG_PROFILE_STEP || tau >= T)
		return 1.0;
	u = tau / T;
	if (p->kind == CFG_PROFILE_MINJERK)
		return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
	ta = p->accel_fraction * T;
	v = 1.0 / (T - ta); /* peak speed for a unit move */
	if (tau < ta)
		return 0.5 * v * tau * tau / ta;
	if (tau < T - ta)
		return v * (tau - 0.5 * ta);
	return 1.0 - 0.5 * v * (T - tau) * (T - tau) / ta;
}

void profile_set_origin(struct profile *p, double origin)
{
	p->origin = origin;
}

/* The unshaped profile at @t_s, with its own segment @cursor. */
static double raw_volts(const struct profile *p, int *cursor, double t_s)
{
	double r;
	int i;

	switch (p->kind) {
	case CFG_PROFILE_STEP:
	case CFG_PROFILE_TRAPEZOID:
	case CFG_PROFILE_MINJERK:
		/* the step itself lands on the tick at start_s: >= there, hence tau + 0 */
		if (!(t_s >= p->start_s))
			return p->origin;
		if (p->kind == CFG_PROFILE_STEP)
			return p->target;
		return p->origin + (p->target - p->origin) * move_share(p, t_s - p->start_s);
	case CFG_PROFILE_BANGBANG:
		if (t_s >= p->start_s && t_s < p->switch_s)
			return p->amplitude_V;
		if (t_s >= p->switch_s && t_s < p->stop_s)
			return -p->amplitude_V;
		return 0.0; /* outside [start, stop), and NaN t */
	case CFG_PROFILE_SEGMENTS:
	case CFG_PROFILE_CSV:
		if (!(t_s > p->t_s[0])) /* also NaN t */
			return p->volts[0];
		if (t_s >= p->t_s[p->n - 1])
			return p->volts[p->n - 1];
		i = find_segment(p, t_s, *cursor);
		*cursor = i;
		if (p->interp == CFG_INTERP_HOLD)
			return p->volts[i];
		/* r in [0, 1] (up to rounding): a convex combination stays within the two volts */
		r = (t_s - p->t_s[i]) / (p->t_s[i + 1] - p->t_s[i]);
		return (1.0 - r) * p->volts[i] + r * p->volts[i + 1];
	case CFG_PROFILE_ZERO:
	default:
		return p->origin; /* 0 open loop; closed loop, hold the start angle */
	}
}

/*
 * Shaped: sum_i A_i u(t - t_i), each delayed copy with its own cursor so
 * that each stays O(1) per tick.  On the loop's tick grid a copy is
 * evaluated at the time the loop gives tick n - k_i, computed as the loop
 * computes it, so the shaped command at tick n is exactly
 * sum_i A_i u[n - k_i]: an edge of u on a tick moves by whole ticks only.
 */
double profile_volts(struct profile *p, double t_s)
{
	double period_s, v = 0, x;
	long long n;

	if (!p->shaper.n)
		return raw_volts(p, &p->cursor, t_s);
	period_s = (double)p->period_ns * 1e-9;
	x = t_s / period_s;
	n = llround(x);
	for (int i = 0; i < p->shaper.n; i++) {
		double ti;

		if (fabs(x - (double)n) < 1e-6) /* also false for NaN t */
			ti = (double)(n - p->shaper_ticks[i]) * (double)p->period_ns * 1e-9;
		else
			ti = t_s - p->shaper.t_s[i];
		v += p->shaper.amp[i] * raw_volts(p, &p->shaper_cursor[i], ti);
	}
	return v;
}

double profile_rate(struct profile *p, double t_s)
{
	const double h = 1e-4;

	if (p->kind != CFG_PROFILE_TRAPEZOID && p->kind != CFG_PROFILE_MINJERK)
		return 0.0;
	return (profile_volts(p, t_s + h) - profile_volts(p, t_s - h)) / (2.0 * h);
}

void profile_free(struct profile *p)
{
	free(p->t_s);
	free(p->volts);
	memset(p, 0, sizeof(*p));
}
