/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * shaper.h - input shapers for one lightly damped mode: the continuous ZV,
 * ZVD and EI impulse sequences, their rounding to a loop period that keeps
 * the shaper's robustness, and the residual vibration V(w) of either.
 * Pure maths: no model, no I/O.  docs/shaping.md derives every formula.
 */
#ifndef FLEXRIG_SHAPER_H
#define FLEXRIG_SHAPER_H

#include "config/cfg.h"

#define SHAPER_MAX 8 /* impulses of a shaper, continuous or rounded */

/* An impulse sequence: shaped u(t) = sum_i amp[i] u(t - t_s[i]). */
struct shaper {
	int n;
	double t_s[SHAPER_MAX]; /* ascending, t_s[0] = 0 */
	double amp[SHAPER_MAX]; /* sum 1 */
};

/*
 * shaper_design - the continuous shaper of @type for a mode of natural
 * frequency @hz and damping ratio @zeta (0 <= zeta < 1), with damped
 * period Td = 1 / (hz sqrt(1 - zeta^2)) and K = exp(-zeta pi / sqrt(1 - zeta^2)):
 *   ZV:  [1, K] / (1 + K) at 0, Td/2
 *   ZVD: [1, 2K, K^2] / (1 + K)^2 at 0, Td/2, Td
 *   EI:  [(1+v)/4, (1-v)/2 K, (1+v)/4 K^2] / N at 0, Td/2, Td, Singhose's
 *        undamped EI with ZVD's damping factors; v is chosen so that
 *        shaper_vibration() at the design frequency is exactly @vtol.
 * Context: any.  Return: 0, or -EINVAL (type none, bad hz, zeta or vtol).
 */
int shaper_design(struct shaper *s, enum cfg_shaper_type type, double hz, double zeta,
		  double vtol);

/*
 * shaper_round - @c moved onto multiples of @period_s, keeping its
 * robustness.  Each impulse is split onto the samples either side of it
 * (t = 0 stays on sample 0), and the weights are the ones nearest (least
 * squares) to a linear split that keep, exactly: the sum (unity gain) and
 * the transfer S(p0) = sum A e^{-p0 t} at the design pole p0 = -zeta w +
 * i w_d, and for shapers of three or more impulses its slope S'(p0) too.
 * So V(w) of the result has the continuous one's value, and slope, at the
 * design frequency.  ZV's three unknowns only allow the value.
 * Context: any.  Return: 0; -ERANGE if a rounded weight would be negative
 * (*bad_t_s, if not NULL, gets where); -EDOM if the period is too coarse
 * for the constraints (fewer samples than conditions).
 */
int shaper_round(struct shaper *d, const struct shaper *c, double hz, double zeta,
		 double period_s, double *bad_t_s);

/* shaper_round_nearest - each impulse on its nearest sample, amplitudes kept (for comparison).  Context: any. */
void shaper_round_nearest(struct shaper *d, const struct shaper *c, double period_s);

/*
 * shaper_vibration - the residual vibration V of a mode of natural
 * frequency @hz and damping ratio @zeta after shaper @s: the ratio of its
 * amplitude shaped to unshaped at the same time after the shaper ends,
 * |S(p)| = |sum A_i e^{-p t_i}|, p = -zeta w + i w sqrt(1 - zeta^2).
 * Context: any.
 */
double shaper_vibration(const struct shaper *s, double hz, double zeta);

/* shaper_duration_s - the last impulse's time.  Context: any. */
double shaper_duration_s(const struct shaper *s);

#endif
