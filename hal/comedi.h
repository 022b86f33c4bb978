/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * comedi.h - what the Comedi backend offers beyond its ops table: outputs
 * to 0 V without the rest of the set-up (`flexrig safe`), and a survey of
 * a card (`flexrig probe`).  Absent from builds without libcomedi: callers
 * reference these weakly and check for NULL.
 */
#ifndef FLEXRIG_COMEDI_H
#define FLEXRIG_COMEDI_H

#include <stddef.h>
#include <stdio.h>

#include "config/cfg.h"

extern const struct hal_ops hal_comedi_ops;

/*
 * comedi_zero_outputs - open backend.comedi.device and write 0 V (through
 * the same calibration as the backend) to both motor outputs; nothing else
 * on the card is touched.  What was done goes to @out.
 * Context: init.  Return: 0 or -errno with a reason in @err.
 */
int comedi_zero_outputs(const struct cfg *c, FILE *out, char *err, size_t errlen);

/*
 * comedi_probe - list @device's board, subdevices, channels, ranges and
 * calibration state on @out, then a starting `backend:` section.
 * Context: init.  Return: 0 or -errno with a reason in @err.
 */
int comedi_probe(const char *device, FILE *out, char *err, size_t errlen);

#endif
