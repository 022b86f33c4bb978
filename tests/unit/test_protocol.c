/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_protocol.c - the socket's request parser: every command, and
 * every kind of bad line a client could send, with its message.
 */
#include <errno.h>
#include <string.h>

#include "daemon/protocol.h"
#include "test.h"

static int parse(const char *line, struct proto_req *r, char *err)
{
	return proto_parse(line, strlen(line), r, err, 256);
}

TEST(protocol_parse_every_command)
{
	struct proto_req r;
	char err[256];

	CHECK(parse("{\"cmd\":\"status\"}", &r, err) == 0 && r.op == PROTO_STATUS);
	CHECK(parse("{\"cmd\":\"stop\"}", &r, err) == 0 && r.op == PROTO_STOP);
	CHECK(parse("{\"cmd\":\"safe\"}", &r, err) == 0 && r.op == PROTO_SAFE);
	CHECK(parse("{\"cmd\":\"reset\"}", &r, err) == 0 && r.op == PROTO_RESET);
	CHECK(parse("{\"cmd\":\"shutdown\"}", &r, err) == 0 && r.op == PROTO_SHUTDOWN);
	CHECK(parse("{\"cmd\":\"subscribe\"}", &r, err) == 0 && r.op == PROTO_SUBSCRIBE &&
	      r.decimation == 1);
	CHECK(parse("{\"cmd\":\"subscribe\",\"decimation\":10}", &r, err) == 0 &&
	      r.decimation == 10);
	CHECK(parse("  {\"cmd\": \"start\", \"file\": 0, \"name\": \"/etc/flexrig/exp.yaml\", "
		    "\"cwd\": \"/home/u\", \"out\": 1, \"profiles\": [null, 2], "
		    "\"set\": {\"rig.payload.mass_kg\": \"0.05\"}}",
		    &r, err) == 0);
	CHECK(r.op == PROTO_START && !strcmp(r.file, "/etc/flexrig/exp.yaml") &&
	      !strcmp(r.cwd, "/home/u") && r.file_fd == 0 && r.out_fd == 1 && r.csv_fd[0] == -1 &&
	      r.csv_fd[1] == 2 && r.n_set == 1 && !strcmp(r.set_key[0], "rig.payload.mass_kg") &&
	      !strcmp(r.set_val[0], "0.05"));
	CHECK(parse("{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\"}", &r, err) == 0 &&
	      r.out_fd == -1 && r.csv_fd[0] == -1 && r.csv_fd[1] == -1);
	CHECK(proto_op_privileged(PROTO_START) && proto_op_privileged(PROTO_RESET) &&
	      proto_op_privileged(PROTO_STOP) && proto_op_privileged(PROTO_SHUTDOWN));
	CHECK(!proto_op_privileged(PROTO_STATUS) && !proto_op_privileged(PROTO_SUBSCRIBE));
}

TEST(protocol_parse_rejects_bad_lines_with_a_reason)
{
	static const struct {
		const char *line, *says;
	} bad[] = {
	    {"", "an empty line"},
	    {" \t\r", "an empty line"},
	    {"hello", "not JSON"},
	    {"{\"cmd\":\"status\"", "not JSON"},
	    {"[1,2]", "a JSON object"},
	    {"{}", "missing \"cmd\""},
	    {"{\"cmd\":3}", "missing \"cmd\""},
	    {"{\"cmd\":\"launch\"}", "unknown command 'launch'"},
	    {"{\"cmd\":\"status\",\"cmd\":\"stop\"}", "not JSON"}, /* duplicate key */
	    {"{\"cmd\":\"status\",\"verbose\":true}", "takes no key 'verbose'"},
	    {"{\"cmd\":\"start\"}", "needs \"file\""},
	    /* an old client's path: refused, never opened */
	    {"{\"cmd\":\"start\",\"file\":\"/etc/shadow\"}", "from a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":\"exp.yaml\"}", "from a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":-1,\"name\":\"/a\",\"cwd\":\"/\"}",
	     "index of a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":4,\"name\":\"/a\",\"cwd\":\"/\"}",
	     "index of a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":true,\"name\":\"/a\",\"cwd\":\"/\"}",
	     "index of a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":0,\"cwd\":\"/\"}", "needs \"name\""},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\"}", "needs \"cwd\""},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"a.yaml\",\"cwd\":\"/\"}",
	     "\"name\" must be an absolute"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"rel\"}",
	     "\"cwd\" must be an absolute"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\",\"out\":\"/tmp/x\"}",
	     "index of a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\\u0000b\",\"cwd\":\"/\"}", "NUL"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\",\"profiles\":[1]}",
	     "one per joint"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\",\"profiles\":[\"/"
	     "x.csv\",null]}",
	     "index of a descriptor"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\",\"set\":[1]}",
	     "\"set\" is an object"},
	    {"{\"cmd\":\"start\",\"file\":0,\"name\":\"/a\",\"cwd\":\"/\",\"set\":{\"k\":1}}",
	     "'k' must be a string"},
	    {"{\"cmd\":\"subscribe\",\"decimation\":0}", "integer from 1"},
	    {"{\"cmd\":\"subscribe\",\"decimation\":\"2\"}", "integer from 1"},
	    {"{\"cmd\":\"subscribe\",\"decimation\":1.5}", "integer from 1"},
	};
	struct proto_req r;

	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		char err[256] = "";
		CHECK_MSG(parse(bad[i].line, &r, err) == -EINVAL, "accepted: %s", bad[i].line);
		CHECK_MSG(strstr(err, bad[i].says) != NULL, "'%s' -> '%s', wanted '%s'",
			  bad[i].line, err, bad[i].says);
	}
	/* a line with a NUL byte inside is not JSON either */
	char err[256];
	CHECK(proto_parse("{\"cmd\":\"st\0atus\"}", 17, &r, err, sizeof(err)) == -EINVAL);
}
