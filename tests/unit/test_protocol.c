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
	CHECK(parse("  {\"cmd\": \"start\", \"file\": \"/etc/flexrig/exp.yaml\", "
		    "\"out\": \"/tmp/o\", \"set\": {\"rig.payload.mass_kg\": \"0.05\"}}",
		    &r, err) == 0);
	CHECK(r.op == PROTO_START && !strcmp(r.file, "/etc/flexrig/exp.yaml") &&
	      !strcmp(r.out, "/tmp/o") && r.n_set == 1 &&
	      !strcmp(r.set_key[0], "rig.payload.mass_kg") && !strcmp(r.set_val[0], "0.05"));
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
		{"{\"cmd\":\"start\",\"file\":7}", "'file' must be a string"},
		{"{\"cmd\":\"start\",\"file\":\"exp.yaml\"}", "absolute path"},
		{"{\"cmd\":\"start\",\"file\":\"/a\",\"out\":\"runs/x\"}", "\"out\" must be an absolute"},
		{"{\"cmd\":\"start\",\"file\":\"/a\",\"out\":\"\"}", "\"out\" must be an absolute"},
		{"{\"cmd\":\"start\",\"file\":\"/a\\u0000b\"}", "NUL"},
		{"{\"cmd\":\"start\",\"file\":\"/a\",\"set\":[1]}", "\"set\" is an object"},
		{"{\"cmd\":\"start\",\"file\":\"/a\",\"set\":{\"k\":1}}", "'k' must be a string"},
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
