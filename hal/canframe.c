/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * canframe.c - encode and decode the CAN backend's frames (canframe.h).
 * Pure: every function is a function of its arguments.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "config/errmsg.h"
#include "hal/canframe.h"

int canframe_width(enum cfg_can_format f)
{
	switch (f) {
	case CFG_CAN_U8:
	case CFG_CAN_S8:
		return 1;
	case CFG_CAN_U16:
	case CFG_CAN_S16:
		return 2;
	case CFG_CAN_U32:
	case CFG_CAN_S32:
		return 4;
	case CFG_CAN_S64:
		return 8;
	}
	return 8;
}

static bool is_signed(enum cfg_can_format f)
{
	return f == CFG_CAN_S8 || f == CFG_CAN_S16 || f == CFG_CAN_S32 || f == CFG_CAN_S64;
}

/* The signals of @c in one array: encoders, bridges, then commands. */
static const struct cfg_can_signal *sig_at(const struct cfg_can *c, int i, const char **group)
{
	static const char *const names[] = {"encoders", "bridges", "dac"};
	const struct cfg_can_signal *g[] = {c->encoders, c->bridges, c->dac};

	if (group)
		*group = names[i / CFG_JOINTS];
	return &g[i / CFG_JOINTS][i % CFG_JOINTS];
}

int canframe_check(const struct cfg_can *c, char *err, size_t errlen)
{
	const int n = 3 * CFG_JOINTS;
	const char *ga, *gb;

	for (int i = 0; i < n; i++) {
		const struct cfg_can_signal *a = sig_at(c, i, &ga);
		int wa = canframe_width(a->format);

		if (a->byte + wa > CANFRAME_DATA_MAX) {
			errmsg(err, errlen,
			       "backend.can.%s[%d]: byte %d + %d bytes of %s runs past the 8 data "
			       "bytes",
			       ga, i % CFG_JOINTS, a->byte, wa,
			       wa == 1	 ? "u8/s8"
			       : wa == 2 ? "u16/s16"
			       : wa == 4 ? "u32/s32"
					 : "s64");
			return -EINVAL;
		}
		if (c->sync_id >= 0 && a->id == c->sync_id) {
			errmsg(err, errlen, "backend.can.%s[%d].id: %d is also backend.can.sync_id",
			       ga, i % CFG_JOINTS, a->id);
			return -EINVAL;
		}
		for (int k = 0; k < i; k++) {
			const struct cfg_can_signal *b = sig_at(c, k, &gb);
			int wb = canframe_width(b->format);
			bool a_cmd = i >= 2 * CFG_JOINTS, b_cmd = k >= 2 * CFG_JOINTS;

			if (a->id != b->id)
				continue;
			if (a_cmd != b_cmd) {
				errmsg(err, errlen,
				       "backend.can.%s[%d].id: %d is also backend.can.%s[%d].id; "
				       "sensor and command frames need their own IDs",
				       ga, i % CFG_JOINTS, a->id, gb, k % CFG_JOINTS);
				return -EINVAL;
			}
			if (a->byte < b->byte + wb && b->byte < a->byte + wa) {
				errmsg(
				    err, errlen,
				    "backend.can.%s[%d]: bytes %d..%d overlap backend.can.%s[%d] "
				    "in frame %d",
				    ga, i % CFG_JOINTS, a->byte, a->byte + wa - 1, gb,
				    k % CFG_JOINTS, a->id);
				return -EINVAL;
			}
		}
	}
	return 0;
}

bool canframe_get(const struct cfg_can_signal *s, const uint8_t *data, unsigned len,
		  int64_t *raw)
{
	int w = canframe_width(s->format);
	uint64_t u = 0;

	if (s->byte < 0 || (unsigned)(s->byte + w) > len || s->byte + w > CANFRAME_DATA_MAX)
		return false;
	for (int i = 0; i < w; i++) {
		int b = s->order == CFG_ORDER_LITTLE ? w - 1 - i : i;

		u = u << 8 | data[s->byte + b];
	}
	if (is_signed(s->format) && w < 8 && (u >> (8 * w - 1)) & 1)
		u |= ~UINT64_C(0) << (8 * w); /* sign-extend */
	*raw = (int64_t)u;
	return true;
}

void canframe_put(const struct cfg_can_signal *s, int64_t raw, uint8_t *data)
{
	int w = canframe_width(s->format);
	uint64_t u = (uint64_t)raw;

	if (s->byte < 0 || s->byte + w > CANFRAME_DATA_MAX)
		return;
	for (int i = 0; i < w; i++) {
		int b = s->order == CFG_ORDER_LITTLE ? i : w - 1 - i;

		data[s->byte + b] = (uint8_t)(u >> (8 * i));
	}
}

int64_t canframe_raw_of(const struct cfg_can_signal *s, double value)
{
	int w = canframe_width(s->format);
	double lo, hi, r = nearbyint((value - s->offset) / s->scale);

	if (is_signed(s->format)) {
		hi = ldexp(1, 8 * w - 1) - 1;
		lo = -hi - 1;
	} else {
		hi = ldexp(1, 8 * w) - 1;
		lo = 0;
	}
	if (isnan(r))
		r = nearbyint(-s->offset / s->scale);
	if (!(r >= lo))
		r = lo;
	/* 2^63 - 1 is not a double: stay below it */
	if (!(r <= hi) || r >= 9.2233720368547748e18)
		return w == 8 ? INT64_MAX : (int64_t)hi;
	return (int64_t)r;
}

double canframe_value(const struct cfg_can_signal *s, int64_t raw)
{
	return (double)raw * s->scale + s->offset;
}

int canframe_rx_sensors(const struct cfg_can *c, uint32_t id, const uint8_t *data, unsigned len,
			struct canframe_rx *rx)
{
	int n = 0, ret = 0;

	for (int i = 0; i < CANFRAME_SENSORS; i++) {
		const struct cfg_can_signal *s = sig_at(c, i, NULL);
		int64_t raw;

		if ((uint32_t)s->id != id)
			continue;
		n++;
		if (!canframe_get(s, data, len, &raw)) {
			rx->bad |= 1u << i;
			ret = -EBADMSG;
			continue;
		}
		rx->raw[i] = raw;
		rx->seen |= 1u << i;
	}
	return ret ? ret : n;
}

int canframe_rx_commands(const struct cfg_can *c, uint32_t id, const uint8_t *data,
			 unsigned len, double volts[CFG_JOINTS], uint32_t *seen)
{
	int n = 0, ret = 0;

	for (int j = 0; j < CFG_JOINTS; j++) {
		const struct cfg_can_signal *s = &c->dac[j];
		int64_t raw;

		if ((uint32_t)s->id != id)
			continue;
		n++;
		if (!canframe_get(s, data, len, &raw)) {
			ret = -EBADMSG;
			continue;
		}
		volts[j] = canframe_value(s, raw);
		*seen |= 1u << j;
	}
	return ret ? ret : n;
}

/* The frame of @tx with @id, added (zeroed) if it is new. */
static int tx_slot(struct canframe_tx *tx, uint32_t id)
{
	for (int i = 0; i < tx->n; i++)
		if (tx->id[i] == id)
			return i;
	if (tx->n == CANFRAME_TX_MAX)
		return -1;
	tx->id[tx->n] = id;
	tx->len[tx->n] = 0;
	memset(tx->data[tx->n], 0, CANFRAME_DATA_MAX);
	return tx->n++;
}

static void tx_add(struct canframe_tx *tx, const struct cfg_can_signal *s, int64_t raw)
{
	int k = tx_slot(tx, (uint32_t)s->id), end = s->byte + canframe_width(s->format);

	if (k < 0 || end > CANFRAME_DATA_MAX)
		return;
	canframe_put(s, raw, tx->data[k]);
	if (end > tx->len[k])
		tx->len[k] = (uint8_t)end;
}

void canframe_tx_commands(const struct cfg_can *c, const double volts[CFG_JOINTS],
			  struct canframe_tx *tx)
{
	tx->n = 0;
	for (int j = 0; j < CFG_JOINTS; j++)
		tx_add(tx, &c->dac[j], canframe_raw_of(&c->dac[j], volts[j]));
}

void canframe_tx_sensors(const struct cfg_can *c, const int64_t enc_counts[CFG_JOINTS],
			 const double bridge_V[CFG_JOINTS], struct canframe_tx *tx)
{
	tx->n = 0;
	for (int j = 0; j < CFG_JOINTS; j++) {
		const struct cfg_can_signal *s = &c->encoders[j];
		double r = nearbyint(((double)enc_counts[j] - s->offset) / s->scale);

		/* truncated to the width by canframe_put: a counter wraps */
		tx_add(tx, s, fabs(r) < 9.2e18 ? (int64_t)r : 0);
	}
	for (int j = 0; j < CFG_JOINTS; j++)
		tx_add(tx, &c->bridges[j], canframe_raw_of(&c->bridges[j], bridge_V[j]));
}

int canframe_sensor_ids(const struct cfg_can *c, uint32_t ids[CANFRAME_SENSORS])
{
	int n = 0;

	for (int i = 0; i < CANFRAME_SENSORS; i++) {
		uint32_t id = (uint32_t)sig_at(c, i, NULL)->id;
		bool dup = false;

		for (int k = 0; k < n; k++)
			dup |= ids[k] == id;
		if (!dup)
			ids[n++] = id;
	}
	return n;
}
