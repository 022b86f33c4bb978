/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * can.h - what the SocketCAN backend offers beyond its ops table: the raw
 * socket set-up that `flexrig can-rig` shares, and zero-volt command
 * frames for `flexrig safe`.  Absent from builds without the CAN headers:
 * callers reference these weakly and check for NULL.
 */
#ifndef FLEXRIG_CAN_H
#define FLEXRIG_CAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "config/cfg.h"

extern const struct hal_ops hal_can_ops;

/*
 * can_socket_open - a non-blocking CAN_RAW socket bound to @ifname that
 * receives only frames with the @n_ids IDs (numbers as in the config)
 * and, if @errors, error frames.  Checks that the interface is up.
 * Context: init.  Return: the descriptor, or -errno with a reason in @err.
 */
int can_socket_open(const char *ifname, const uint32_t *ids, int n_ids, bool errors, char *err,
		    size_t errlen);

/*
 * can_send - one data frame (ID number @id, @len bytes; len 0 for SYNC).
 * Context: RT.  Return: 0 or -errno.
 */
int can_send(int fd, uint32_t id, const uint8_t *data, unsigned len);

/*
 * can_recv - the next received frame, without waiting.  Error frames are
 * returned with *@is_error set.  Context: RT.
 * Return: 1 a frame, 0 none waiting, or -errno.
 */
int can_recv(int fd, uint32_t *id, uint8_t data[8], unsigned *len, bool *is_error);

/*
 * can_zero_outputs - send zero-volt command frames on
 * backend.can.interface; report what was sent on @out.
 * Context: init.  Return: 0 or -errno with a reason in @err.
 */
int can_zero_outputs(const struct cfg *c, FILE *out, char *err, size_t errlen);

#endif
