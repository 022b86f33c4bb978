/*
 * test_control.c - the control socket's request parser: every command,
 * and every kind of bad line a client could send, with its message.
 */
#include <errno.h>
#include <string.h>

#include "daemon/control.h"
#include "test.h"

static int parse(const char *line, struct ctl_req *r, char *err)
{
	return ctl_parse(line, strlen(line), r, err, 256);
}

TEST(control_parse_every_command)
{
	struct ctl_req r;
	char err[256];

	CHECK(parse("{\"cmd\":\"status\"}", &r, err) == 0 && r.op == CTL_STATUS);
	CHECK(parse("{\"cmd\":\"stop\"}", &r, err) == 0 && r.op == CTL_STOP);
	CHECK(parse("{\"cmd\":\"safe\"}", &r, err) == 0 && r.op == CTL_SAFE);
	CHECK(parse("{\"cmd\":\"reset\"}", &r, err) == 0 && r.op == CTL_RESET);
	CHECK(parse("{\"cmd\":\"shutdown\"}", &r, err) == 0 && r.op == CTL_SHUTDOWN);
	CHECK(parse("{\"cmd\":\"subscribe\"}", &r, err) == 0 && r.op == CTL_SUBSCRIBE &&
	      r.decimation == 1);
	CHECK(parse("{\"cmd\":\"subscribe\",\"decimation\":10}", &r, err) == 0 &&
	      r.decimation == 10);
	CHECK(parse("  {\"cmd\": \"start\", \"file\": \"/etc/flexrig/exp.yaml\", "
		    "\"out\": \"/tmp/o\", \"set\": {\"rig.payload.mass_kg\": \"0.05\"}}",
		    &r, err) == 0);
	CHECK(r.op == CTL_START && !strcmp(r.file, "/etc/flexrig/exp.yaml") &&
	      !strcmp(r.out, "/tmp/o") && r.n_set == 1 &&
	      !strcmp(r.set_key[0], "rig.payload.mass_kg") && !strcmp(r.set_val[0], "0.05"));
	CHECK(ctl_op_privileged(CTL_START) && ctl_op_privileged(CTL_RESET) &&
	      ctl_op_privileged(CTL_STOP) && ctl_op_privileged(CTL_SHUTDOWN));
	CHECK(!ctl_op_privileged(CTL_STATUS) && !ctl_op_privileged(CTL_SUBSCRIBE));
}

TEST(control_parse_rejects_bad_lines_with_a_reason)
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
	struct ctl_req r;

	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		char err[256] = "";
		CHECK_MSG(parse(bad[i].line, &r, err) == -EINVAL, "accepted: %s", bad[i].line);
		CHECK_MSG(strstr(err, bad[i].says) != NULL, "'%s' -> '%s', wanted '%s'",
			  bad[i].line, err, bad[i].says);
	}
	/* a line with a NUL byte inside is not JSON either */
	char err[256];
	CHECK(ctl_parse("{\"cmd\":\"st\0atus\"}", 17, &r, err, sizeof(err)) == -EINVAL);
}
