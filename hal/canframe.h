/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * canframe.h - the byte layout of the CAN backend's frames, as pure
 * functions of backend.can and a frame's bytes: no sockets, no clocks, no
 * state beyond what the caller passes.  hal/can.c (the daemon's side) and
 * `flexrig can-rig` (the rig's side) both use them, and so can a fuzzer.
 *
 * An ID's number is as in the config: 0..0x7ff a standard frame, above a
 * 29-bit extended one.  Several signals may share one frame at different
 * bytes; a frame's length is the end of its last signal.
 */
#ifndef FLEXRIG_CANFRAME_H
#define FLEXRIG_CANFRAME_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "config/cfg.h"

#define CANFRAME_DATA_MAX 8
#define CANFRAME_SENSORS (2 * CFG_JOINTS) /* encoder 1, 2, bridge 1, 2 */
#define CANFRAME_TX_MAX (2 * CFG_JOINTS)  /* frames one side sends per tick, at most */

/* Sensor signal numbers: bit i of the masks below. */
enum { CANFRAME_ENC0 = 0, CANFRAME_BRIDGE0 = CFG_JOINTS };

/* What the received frames of one tick said. */
struct canframe_rx {
	int64_t raw[CANFRAME_SENSORS]; /* latest raw value, sign-extended */
	uint32_t seen;                 /* signals that arrived since the caller cleared this */
	uint32_t bad;                  /* signals whose frame was too short */
};

/* Frames to send: built by the functions below, sent by the caller. */
struct canframe_tx {
	int n;
	uint32_t id[CANFRAME_TX_MAX];
	uint8_t len[CANFRAME_TX_MAX];
	uint8_t data[CANFRAME_TX_MAX][CANFRAME_DATA_MAX];
};

/* Bytes of a format (1, 2, 4 or 8).  Context: any. */
int canframe_width(enum cfg_can_format f);

/*
 * canframe_check - every signal of @c fits in 8 data bytes, no two
 * overlap in one frame, and no ID is both sensor and command.
 * Context: init.  Return: 0 or -EINVAL with the key in @err.
 */
int canframe_check(const struct cfg_can *c, char *err, size_t errlen);

/*
 * canframe_get - the raw integer of @s in @data (@len bytes).
 * Context: any.  Return: false if the frame is too short for it.
 */
bool canframe_get(const struct cfg_can_signal *s, const uint8_t *data, unsigned len,
		  int64_t *raw);

/* canframe_put - @raw into @data at @s's place, truncated to its width.  Context: any. */
void canframe_put(const struct cfg_can_signal *s, int64_t raw, uint8_t *data);

/*
 * canframe_raw_of - physical @value to @s's raw integer: rounded, and
 * saturated at the format's limits (a NaN is 0 V's code).  Context: any.
 */
int64_t canframe_raw_of(const struct cfg_can_signal *s, double value);

/* canframe_value - raw to physical: raw * scale + offset.  Context: any. */
double canframe_value(const struct cfg_can_signal *s, int64_t raw);

/*
 * canframe_rx_sensors - take one received frame (ID number @id, @len data
 * bytes) into @rx: every sensor signal carried by that ID.  This is the
 * decoder a fuzzer calls: any bytes and any length 0..8 are safe.
 * Context: RT.  Return: the number of signals it carried (0 for an ID of
 * no sensor), or -EBADMSG if the frame was too short for one of them.
 */
int canframe_rx_sensors(const struct cfg_can *c, uint32_t id, const uint8_t *data, unsigned len,
			struct canframe_rx *rx);

/*
 * canframe_rx_commands - the rig's side: the command volts carried by a
 * frame.  Joints it carries are written to @volts and set in *@seen.
 * Context: RT.  Return: as canframe_rx_sensors.
 */
int canframe_rx_commands(const struct cfg_can *c, uint32_t id, const uint8_t *data,
			 unsigned len, double volts[CFG_JOINTS], uint32_t *seen);

/* canframe_tx_commands - the command frames for @volts.  Context: RT. */
void canframe_tx_commands(const struct cfg_can *c, const double volts[CFG_JOINTS],
			  struct canframe_tx *tx);

/*
 * canframe_tx_sensors - the rig's side: sensor frames for encoder counts
 * @enc_counts (wrapped to the format's width, as a counter does) and
 * bridge volts @bridge_V (saturated).  Context: RT.
 */
void canframe_tx_sensors(const struct cfg_can *c, const int64_t enc_counts[CFG_JOINTS],
			 const double bridge_V[CFG_JOINTS], struct canframe_tx *tx);

/* canframe_sensor_ids - the distinct sensor IDs, at most CANFRAME_SENSORS.  Context: any. */
int canframe_sensor_ids(const struct cfg_can *c, uint32_t ids[CANFRAME_SENSORS]);

#endif
