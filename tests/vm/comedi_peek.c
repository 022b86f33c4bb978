/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * comedi_peek.c - a test tool for the VM: the code and volts on analogue
 * inputs of a Comedi device, on range 0 (comedi_test: +/-10 V, where AI
 * channel N reads back what AO channel N holds).  Not part of flexrig.
 * Usage: comedi-peek DEVICE CHANNEL...   prints "CHANNEL CODE VOLTS" lines
 */
#include <stdio.h>
#include <stdlib.h>

#include <comedilib.h>

int main(int argc, char **argv)
{
	comedi_t *dev;
	int s;

	if (argc < 3) {
		fprintf(stderr, "usage: comedi-peek DEVICE CHANNEL...\n");
		return 64;
	}
	dev = comedi_open(argv[1]);
	if (!dev) {
		comedi_perror(argv[1]);
		return 1;
	}
	s = comedi_find_subdevice_by_type(dev, COMEDI_SUBD_AI, 0);
	if (s < 0) {
		fprintf(stderr, "comedi-peek: no analogue input\n");
		return 1;
	}
	for (int i = 2; i < argc; i++) {
		unsigned ch = (unsigned)atoi(argv[i]);
		lsampl_t code;
		comedi_range *r = comedi_get_range(dev, (unsigned)s, ch, 0);

		if (comedi_data_read(dev, (unsigned)s, ch, 0, AREF_GROUND, &code) < 0 || !r) {
			comedi_perror("comedi_data_read");
			return 1;
		}
		printf("%u %u %.6f\n", ch, code,
		       comedi_to_phys(code, r, comedi_get_maxdata(dev, (unsigned)s, ch)));
	}
	comedi_close(dev);
	return 0;
}
