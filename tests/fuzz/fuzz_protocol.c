/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * fuzz_protocol.c - libFuzzer harness of the socket's request parser:
 * any bytes as one request line through proto_parse.  A request that
 * parses must satisfy what the daemon then relies on: a known op, terminated
 * strings, an absolute start file (and out, if given), a decimation of
 * 1..100000, at most PROTO_SET_MAX overrides.
 */
#include <string.h>

#include "daemon/protocol.h"
#include "tests/fuzz/fuzz.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct proto_req req;
	char err[256];

	if (proto_parse((const char *)data, size, &req, err, sizeof(err))) {
		if (!memchr(err, '\0', sizeof(err)) || !err[0])
			abort(); /* every refusal says why */
		return 0;
	}
	if (req.op < PROTO_STATUS || req.op > PROTO_SHUTDOWN || req.n_set < 0 ||
	    req.n_set > PROTO_SET_MAX || req.decimation < 1 || req.decimation > 100000)
		abort();
	if (!memchr(req.file, '\0', sizeof(req.file)) || !memchr(req.cwd, '\0', sizeof(req.cwd)))
		abort();
	if (req.op == PROTO_START && (req.file[0] != '/' || req.cwd[0] != '/'))
		abort(); /* the names of a start are absolute */
	if (req.op == PROTO_START &&
	    (req.file_fd < 0 || req.file_fd >= PROTO_FDS_MAX || req.out_fd < -1 ||
	     req.out_fd >= PROTO_FDS_MAX || req.csv_fd[0] < -1 || req.csv_fd[0] >= PROTO_FDS_MAX ||
	     req.csv_fd[1] < -1 || req.csv_fd[1] >= PROTO_FDS_MAX))
		abort(); /* every descriptor index in range */
	for (int i = 0; i < req.n_set; i++)
		if (!memchr(req.set_key[i], '\0', sizeof(req.set_key[i])) ||
		    !memchr(req.set_val[i], '\0', sizeof(req.set_val[i])))
			abort();
	return 0;
}
