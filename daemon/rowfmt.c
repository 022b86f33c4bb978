/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * rowfmt.c - run.csv's rows, formatted (see rowfmt.h).  A double's nine
 * significant digits come from exact integer arithmetic on its binary
 * value (m 2^e 10^k in 128 bits, rounded half to even, as glibc's printf
 * rounds), then %g's layout; what that does not cover (infinities, NaN,
 * subnormals, magnitudes below about 1e-14 or from 1e9 up) is left to
 * snprintf itself.  A unit test holds it to snprintf over millions of
 * values.  A row puts the numbers together in the order of run.csv's column table (hal/runcols.c).
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "daemon/rowfmt.h"
#include "daemon/runlog.h"

/* ---------------------------------------------------------------------- */
/* Numbers                                                                */
/* ---------------------------------------------------------------------- */

typedef unsigned __int128 u128;

static const uint64_t pow10_u64[20] = {
    1ULL,
    10ULL,
    100ULL,
    1000ULL,
    10000ULL,
    100000ULL,
    1000000ULL,
    10000000ULL,
    100000000ULL,
    1000000000ULL,
    10000000000ULL,
    100000000000ULL,
    1000000000000ULL,
    10000000000000ULL,
    100000000000000ULL,
    1000000000000000ULL,
    10000000000000000ULL,
    100000000000000000ULL,
    1000000000000000000ULL,
    10000000000000000000ULL,
};

/* round(m 2^-s 10^k), ties to even, for 0 <= k <= 22 and 1 <= s <= 127 */
static uint64_t scaled(uint64_t m, int s, int k)
{
	u128 p10 = k < 20 ? pow10_u64[k] : (u128)pow10_u64[19] * pow10_u64[k - 19];
	u128 p = (u128)m * p10; /* below 2^53 10^22 < 2^127 */
	u128 q = p >> s, r = p - (q << s), half = (u128)1 << (s - 1);

	if (r > half || (r == half && (q & 1)))
		q++;
	return (uint64_t)q;
}

int rowfmt_g9(char *s, double v)
{
	uint64_t bits, m, n = 0;
	int be, e, x, k, nd, len = 0;
	char d[9];

	memcpy(&bits, &v, sizeof(bits));
	be = (int)(bits >> 52) & 0x7ff;
	m = bits & ((1ULL << 52) - 1);
	if (be == 0 && m == 0)
		return snprintf(s, ROWFMT_MAX, "%s", bits >> 63 ? "-0" : "0");
	if (be == 0 || be == 0x7ff)
		goto slow; /* subnormal, infinite, NaN */
	m |= 1ULL << 52;
	e = be - 1075; /* |v| = m 2^e, in [2^(e+52), 2^(e+53)) */
	/* floor(log10 2^(e+52)): the decimal exponent x, or one below it */
	x = ((e + 52) * 78913) >> 18;
	for (int tries = 0;; tries++) {
		k = 8 - x;
		if (k < 0 || k > 22 || e >= 0 || -e > 127 || tries == 3)
			goto slow;
		n = scaled(m, -e, k); /* |v| 10^(8-x), rounded to an integer */
		if (n < 1000000000ULL)
			break;
		x++; /* ten digits, or nine that rounded up to 10^9 */
	}
	for (int i = 8; i >= 0; i--, n /= 10)
		d[i] = (char)('0' + n % 10);
	for (nd = 9; nd > 1 && d[nd - 1] == '0'; nd--)
		;
	if (bits >> 63)
		s[len++] = '-';
	if (x < -4) { /* %e: d.dddddddde-XX */
		s[len++] = d[0];
		if (nd > 1) {
			s[len++] = '.';
			memcpy(s + len, d + 1, (size_t)(nd - 1));
			len += nd - 1;
		}
		s[len++] = 'e';
		s[len++] = '-';
		s[len++] = (char)('0' + -x / 10); /* 5 to 14: k <= 22 */
		s[len++] = (char)('0' + -x % 10);
		s[len] = '\0';
		return len;
	}
	if (x >= 0) { /* %f: the x + 1 digits before the point, zeros too */
		int whole = x + 1;

		memcpy(s + len, d, (size_t)whole);
		len += whole;
		if (nd > whole) {
			s[len++] = '.';
			memcpy(s + len, d + whole, (size_t)(nd - whole));
			len += nd - whole;
		}
	} else { /* 0.000ddd */
		s[len++] = '0';
		s[len++] = '.';
		for (int i = 0; i < -x - 1; i++)
			s[len++] = '0';
		memcpy(s + len, d, (size_t)nd);
		len += nd;
	}
	s[len] = '\0';
	return len;

slow:
	return snprintf(s, ROWFMT_MAX, "%.9g", v);
}

int rowfmt_u64(char *s, uint64_t v)
{
	char t[20];
	int n = 0, len;

	do
		t[n++] = (char)('0' + v % 10);
	while (v /= 10);
	for (len = 0; n > 0; len++)
		s[len] = t[--n];
	s[len] = '\0';
	return len;
}

int rowfmt_i64(char *s, int64_t v)
{
	if (v >= 0)
		return rowfmt_u64(s, (uint64_t)v);
	s[0] = '-';
	return 1 + rowfmt_u64(s + 1, -(uint64_t)v);
}

/* ---------------------------------------------------------------------- */
/* Whole rows                                                             */
/* ---------------------------------------------------------------------- */

/*
 * The shortest of %.15g / %.16g / %.17g that reads back as exactly @v:
 * for the columns a replay feeds back into the loop (volts), so a replay
 * of run.csv sees bit-identical inputs.
 */
static void fmt_exact(char *s, size_t size, double v)
{
	for (int prec = 15; prec < 17; prec++) {
		snprintf(s, size, "%.*g", prec, v);
		if (strtod(s, NULL) == v)
			return;
	}
	snprintf(s, size, "%.17g", v);
}

/* t_ns as seconds with exactly nine decimals, without going through a double. */
static void fmt_seconds(char *s, size_t size, int64_t t_ns)
{
	uint64_t a = t_ns < 0 ? -(uint64_t)t_ns : (uint64_t)t_ns;

	snprintf(s, size, "%s%" PRIu64 ".%09" PRIu64, t_ns < 0 ? "-" : "", a / 1000000000u,
		 a % 1000000000u);
}

/* @v as "%.9g" (rowfmt_g9) at @p, then a comma.  Return: the end. */
static char *put_g9(char *p, double v)
{
	p += rowfmt_g9(p, v);
	*p++ = ',';
	return p;
}

static char *put_i64(char *p, int64_t v)
{
	p += rowfmt_i64(p, v);
	*p++ = ',';
	return p;
}

static char *put_str(char *p, const char *s)
{
	size_t n = strlen(s);

	memcpy(p, s, n);
	p[n] = ',';
	return p + n + 1;
}

/* see rowfmt.h: the numbers by rowfmt, printf's own output without its cost */
int rowfmt_row(char *p, size_t room, const struct tick_record *r)
{
	char t[32], cmd[2][32], br[2][32], row[ROWFMT_ROW_MAX], *q = row;
	const double mid[] = {r->theta_rad[0],	   r->theta_rad[1],	  r->defl_m[0],
			      r->defl_m[1],	   r->model_theta_rad[0], r->model_theta_rad[1],
			      r->model_defl_m[0],  r->model_defl_m[1],	  r->err_theta_rad[0],
			      r->err_theta_rad[1], r->err_defl_m[0],	  r->err_defl_m[1]};
	const double tail[] = {r->setpoint_rad[0],
			       r->setpoint_rad[1],
			       r->tip_rad[0],
			       r->tip_rad[1],
			       r->est_tip_rad[0],
			       r->est_tip_rad[1],
			       r->innov[0],
			       r->innov[1],
			       r->innov[2],
			       r->innov[3],
			       r->nis,
			       r->true_theta_rad[0],
			       r->true_theta_rad[1],
			       r->true_tip_rad[0],
			       r->true_tip_rad[1]};
	size_t n;

	/* 39 numbers of at most 24 characters and their commas: within the row */
	_Static_assert(RUNLOG_NCOLS * 25 < ROWFMT_ROW_MAX, "a row may not fit ROWFMT_ROW_MAX");
	fmt_seconds(t, sizeof(t), r->t_ns);
	for (int j = 0; j < 2; j++) {
		fmt_exact(cmd[j], sizeof(cmd[j]), r->cmd_V[j]);
		fmt_exact(br[j], sizeof(br[j]), r->bridge_V[j]);
	}
	q += rowfmt_u64(q, r->tick);
	*q++ = ',';
	q = put_str(q, t);
	q = put_str(q, cmd[0]);
	q = put_str(q, cmd[1]);
	q = put_i64(q, r->enc_counts[0]);
	q = put_i64(q, r->enc_counts[1]);
	q = put_str(q, br[0]);
	q = put_str(q, br[1]);
	for (size_t i = 0; i < sizeof(mid) / sizeof(mid[0]); i++)
		q = put_g9(q, mid[i]);
	q = put_i64(q, r->latency_ns);
	q = put_i64(q, r->compute_ns);
	q = put_i64(q, r->faults);
	q = put_i64(q, r->state);
	for (size_t i = 0; i < sizeof(tail) / sizeof(tail[0]); i++)
		q = put_g9(q, tail[i]);
	q[-1] = '\n'; /* the last comma */
	n = (size_t)(q - row);
	if (n >= room)
		return -1;
	memcpy(p, row, n);
	p[n] = '\0';
	return (int)n;
}
