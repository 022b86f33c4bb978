/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz_canframe.c - libFuzzer harness of the CAN frame decoder.  The
 * first 12 bytes of an input choose a frame layout (for each of the six
 * signals: its ID among three, its first byte, format and byte order);
 * layouts canframe_check refuses are skipped, as the backend refuses
 * them at open.  The rest is a stream of received frames: a 4-byte ID
 * (sensor IDs most of the time), a length byte (taken as is, so also
 * beyond 8) and up to 8 data bytes, each through canframe_rx_sensors and
 * canframe_rx_commands, on both sides' code.
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include "config/cfg.h"
#include "hal/canframe.h"
#include "tests/fuzz/fuzz.h"

static const int ids[] = {385, 641, 513};

static void layout(struct cfg_can_signal *s, uint8_t a, uint8_t b)
{
	s->id = ids[a % 3];
	s->byte = (a >> 2) & 7;
	s->format = (enum cfg_can_format)(b % 7);
	s->order = (b >> 3) & 1 ? CFG_ORDER_BIG : CFG_ORDER_LITTLE;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct cfg c;
	struct cfg_can *cc = &c.backend.can;
	struct canframe_rx rx;
	char err[256];
	size_t at = 12;

	if (size < 12)
		return 0;
	cfg_defaults(&c);
	for (int j = 0; j < 2; j++) {
		layout(&cc->encoders[j], data[2 * j], data[2 * j + 1]);
		layout(&cc->bridges[j], data[4 + 2 * j], data[5 + 2 * j]);
		layout(&cc->dac[j], data[8 + 2 * j], data[9 + 2 * j]);
	}
	if (canframe_check(cc, err, sizeof(err)))
		return 0;
	memset(&rx, 0, sizeof(rx));
	while (at + 5 <= size) {
		uint32_t id;
		unsigned len = data[at + 4];
		uint8_t frame[CANFRAME_DATA_MAX] = {0};
		double volts[CFG_JOINTS] = {0, 0};
		uint32_t seen = 0;

		memcpy(&id, data + at, 4);
		if (id % 4)
			id = (uint32_t)ids[id % 3]; /* mostly IDs the layout uses */
		at += 5;
		memcpy(frame, data + at, size - at < 8 ? size - at : 8);
		at += size - at < 8 ? size - at : 8;
		int n = canframe_rx_sensors(cc, id, frame, len, &rx);
		if (n < 0 && n != -EBADMSG)
			abort();
		canframe_rx_commands(cc, id, frame, len, volts, &seen);
		for (int j = 0; j < CFG_JOINTS; j++)
			if ((seen >> j) & 1 && !isfinite(volts[j]))
				abort();
	}
	return 0;
}
