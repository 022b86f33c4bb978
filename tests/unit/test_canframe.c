/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_canframe.c - the CAN backend's frame layout (hal/canframe.c) and
 * the counter unwrapping both hardware backends share (hal/unwrap.h):
 * pure functions, so tested here rather than in the VM.
 */
#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "config/cfg.h"
#include "hal/canframe.h"
#include "hal/unwrap.h"
#include "test.h"

static void can_defaults(struct cfg_can *cc)
{
	static struct cfg c;

	cfg_defaults(&c);
	*cc = c.backend.can;
}

TEST(canframe_defaults_are_valid)
{
	struct cfg_can cc;
	char err[256];
	uint32_t ids[CANFRAME_SENSORS];

	can_defaults(&cc);
	CHECK_MSG(canframe_check(&cc, err, sizeof(err)) == 0, "%s", err);
	CHECK(canframe_sensor_ids(&cc, ids) == 2);
	CHECK(ids[0] == 0x181 && ids[1] == 0x281);
}

TEST(canframe_sensors_round_trip)
{
	struct cfg_can cc;
	struct canframe_tx tx;
	struct canframe_rx rx = {0};
	const int64_t counts[2] = {-123456, 7};
	const double volts[2] = {1.2345, -9.87};

	can_defaults(&cc);
	canframe_tx_sensors(&cc, counts, volts, &tx);
	CHECK(tx.n == 2);
	for (int i = 0; i < tx.n; i++)
		CHECK(canframe_rx_sensors(&cc, tx.id[i], tx.data[i], tx.len[i], &rx) == 2);
	CHECK(rx.seen == 0xf && rx.bad == 0);
	CHECK(rx.raw[CANFRAME_ENC0] == -123456 && rx.raw[CANFRAME_ENC0 + 1] == 7);
	for (int j = 0; j < 2; j++)
		CHECK_NEAR(canframe_value(&cc.bridges[j], rx.raw[CANFRAME_BRIDGE0 + j]), volts[j],
			   cc.bridges[j].scale / 2);
}

TEST(canframe_byte_order_and_sign)
{
	struct cfg_can_signal s = {.id = 1, .byte = 1, .format = CFG_CAN_S16,
				   .order = CFG_ORDER_BIG, .scale = 1};
	const uint8_t d[8] = {0xaa, 0xff, 0xfe, 0, 0, 0, 0, 0};
	uint8_t out[8] = {0};
	int64_t raw;

	CHECK(canframe_get(&s, d, 3, &raw) && raw == -2);
	s.order = CFG_ORDER_LITTLE;
	CHECK(canframe_get(&s, d, 3, &raw) && raw == (int16_t)0xfeff);
	s.format = CFG_CAN_U16;
	CHECK(canframe_get(&s, d, 3, &raw) && raw == 0xfeff);
	CHECK(!canframe_get(&s, d, 2, &raw)); /* one byte short */
	s.format = CFG_CAN_U32;
	s.order = CFG_ORDER_BIG;
	s.byte = 4;
	canframe_put(&s, 0x01020304, out);
	CHECK(out[4] == 1 && out[5] == 2 && out[6] == 3 && out[7] == 4);
}

TEST(canframe_commands_saturate_and_zero)
{
	struct cfg_can cc;
	struct canframe_tx tx;
	double v[2] = {25.0, -25.0}, back[2] = {0, 0};
	uint32_t seen = 0;

	can_defaults(&cc);
	canframe_tx_commands(&cc, v, &tx);
	CHECK(tx.n == 1 && tx.id[0] == 0x201 && tx.len[0] == 4);
	CHECK(canframe_rx_commands(&cc, tx.id[0], tx.data[0], tx.len[0], back, &seen) == 2);
	CHECK(seen == 3);
	CHECK_NEAR(back[0], 32767 * cc.dac[0].scale, 1e-12);
	CHECK_NEAR(back[1], -32768 * cc.dac[1].scale, 1e-12);
	v[0] = 0;
	v[1] = 0.0 / 0.0; /* a NaN goes out as 0 V */
	canframe_tx_commands(&cc, v, &tx);
	for (int b = 0; b < 4; b++)
		CHECK(tx.data[0][b] == 0);
}

TEST(canframe_short_frame_is_bad)
{
	struct cfg_can cc;
	struct canframe_rx rx = {0};
	const uint8_t d[8] = {0};

	can_defaults(&cc);
	CHECK(canframe_rx_sensors(&cc, 0x181, d, 7, &rx) == -EBADMSG);
	CHECK(rx.bad == 2 && rx.seen == 1); /* encoder 2 lies in bytes 4..7 */
	CHECK(canframe_rx_sensors(&cc, 0x999, d, 8, &rx) == 0);
}

TEST(canframe_check_rejects_bad_layouts)
{
	struct cfg_can cc;
	char err[256];

	can_defaults(&cc);
	cc.bridges[1].byte = 1; /* overlaps bridge 1 at bytes 0..1 */
	CHECK(canframe_check(&cc, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "backend.can.bridges[1]") != NULL, "%s", err);
	can_defaults(&cc);
	cc.encoders[1].byte = 6; /* s32 at 6..9 */
	CHECK(canframe_check(&cc, err, sizeof(err)) == -EINVAL);
	can_defaults(&cc);
	cc.dac[0].id = cc.encoders[0].id;
	CHECK(canframe_check(&cc, err, sizeof(err)) == -EINVAL);
	can_defaults(&cc);
	cc.sync_id = cc.bridges[0].id;
	CHECK(canframe_check(&cc, err, sizeof(err)) == -EINVAL);
}

/* Any bytes at any length: no crash, and only known signals are touched. */
TEST(canframe_decoder_takes_any_frame)
{
	struct cfg_can cc;
	struct canframe_rx rx;
	uint8_t d[8];
	uint64_t x = 88172645463325252ULL;

	can_defaults(&cc);
	for (int i = 0; i < 20000; i++) {
		x ^= x << 13;
		x ^= x >> 7;
		x ^= x << 17;
		memcpy(d, &x, 8);
		memset(&rx, 0, sizeof(rx));
		int r = canframe_rx_sensors(&cc, (uint32_t)(x % 3 ? 0x181 + (x >> 60) : x >> 35), d,
					    (unsigned)(x >> 8) % 9, &rx);
		CHECK(r == -EBADMSG || (r >= 0 && r <= CANFRAME_SENSORS));
		CHECK((rx.seen & ~0xfu) == 0);
	}
}

TEST(unwrap_counter_wraps_and_limits_steps)
{
	struct hal_unwrap u;

	CHECK(hal_unwrap_bits(0xffff) == 16 && hal_unwrap_bits(0xffffffff) == 32);
	CHECK(hal_unwrap_bits(UINT64_MAX) == 64 && hal_unwrap_bits(1000) == 0);
	hal_unwrap_init(&u, 16, 100);
	CHECK(hal_unwrap_step(&u, 65530));
	CHECK(u.count == 0);
	CHECK(hal_unwrap_step(&u, 4)); /* through the wrap: +10 */
	CHECK(u.count == 10);
	CHECK(hal_unwrap_step(&u, 65534)); /* back: -6 */
	CHECK(u.count == 4);
	CHECK(!hal_unwrap_step(&u, 1000)); /* a jump: refused, count kept */
	CHECK(u.count == 4);
	hal_unwrap_init(&u, 32, 1 << 20);
	CHECK(hal_unwrap_step(&u, 0xfffffff0u));
	CHECK(hal_unwrap_step(&u, 0x10));
	CHECK(u.count == 32);
}
