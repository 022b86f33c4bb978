/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * misbehave.c - a controller plugin that misbehaves on purpose, for the
 * tests of the daemon's defences (tests/fault/plugin-*.sh,
 * tests/meta/alloc.sh, tests/service/plugin-trust.sh).  Built by each test
 * against include/flexrig/controller.h.  A hold-still law (0 V) until
 * params.after_s, then params.mode:
 *
 *   ok      go on holding 0 V
 *   nan     NaN on joint 1
 *   range   params.burst ticks of 50 V on joint 2, then 10 good ones, over and over
 *   sleep   sleep params.sleep_ms in every step
 *   crash   write through a null pointer (SIGSEGV)
 *   alloc   malloc and free in every step
 *   fail    (at init) refuse, with a reason
 *
 * Compile-time: -DABI=N exports a descriptor of ABI N; -DNO_DESCRIPTOR
 * exports it under a misspelt name; -DNO_STEP one without a step.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "controller.h"

#ifndef ABI
#define ABI FLEXRIG_CONTROLLER_ABI
#endif

struct bad {
	char mode[16];
	double after_s, sleep_ms;
	int burst, n;
};

static int bad_init(const struct flexrig_ctl_setup *s, void **state, char *err, size_t errlen)
{
	struct bad *b = calloc(1, sizeof(*b));
	double burst;

	if (!b)
		return -1;
	snprintf(b->mode, sizeof(b->mode), "%s", flexrig_param_string(s, "mode", "ok"));
	if (flexrig_param_double(s, "after_s", 0.2, &b->after_s, err, errlen) ||
	    flexrig_param_double(s, "sleep_ms", 8, &b->sleep_ms, err, errlen) ||
	    flexrig_param_double(s, "burst", 2, &burst, err, errlen)) {
		free(b);
		return -1;
	}
	b->burst = (int)burst;
	if (!strcmp(b->mode, "fail")) {
		snprintf(err, errlen, "mode fail: refused on purpose");
		free(b);
		return -1;
	}
	*state = b;
	return 0;
}

__attribute__((unused)) static void bad_step(void *state, const struct flexrig_ctl_input *in,
					     double out_V[2])
{
	struct bad *b = state;

	out_V[0] = out_V[1] = 0;
	if (in->t_s < b->after_s)
		return;
	if (!strcmp(b->mode, "nan")) {
		out_V[0] = NAN;
	} else if (!strcmp(b->mode, "range")) {
		if (b->n++ % (b->burst + 10) < b->burst)
			out_V[1] = 50;
	} else if (!strcmp(b->mode, "sleep")) {
		struct timespec ts = {0, (long)(b->sleep_ms * 1e6)};

		nanosleep(&ts, NULL);
	} else if (!strcmp(b->mode, "crash")) {
		*(volatile int *)(uintptr_t)(in->tick & 0) = 1;
	} else if (!strcmp(b->mode, "alloc")) {
		void *volatile p = malloc(64);

		free(p);
	}
}

static void bad_fini(void *state)
{
	free(state);
}

#ifndef NO_DESCRIPTOR
FLEXRIG_CONTROLLER_EXPORT const struct flexrig_controller flexrig_controller = {
#else
FLEXRIG_CONTROLLER_EXPORT const struct flexrig_controller flexrig_controler = {
#endif
    .abi_version = ABI,
    .name = "misbehave",
    .version = "0",
    .init = bad_init,
#ifndef NO_STEP
    .step = bad_step,
#endif
    .fini = bad_fini,
};
