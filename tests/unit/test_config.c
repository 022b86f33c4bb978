/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_config.c - config/: the presets load, print -> load round-trips, the
 * hash is the FNV-1a of the comment-free print, and every class of error
 * names the exact FILE:LINE:COL and key.  Fixtures are written to a temp
 * directory from the strings below, so each expected line:col is visible here.
 */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config/cfg.h"
#include "cli/cmd.h"
#include "test.h"

/* Five lines every fixture starts with: a valid rig, everything else default. */
#define BASE                                                                                       \
	"rig:\n"                                                                                   \
	"  links:\n"                                                                               \
	"    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4, hub_inertia_kgm2: "      \
	"1e-3, gauge_position_m: 0.1}\n"                                                           \
	"    - {length_m: 0.5, mass_kg: 0.05, flexural_rigidity_Nm2: 0.5, hub_inertia_kgm2: "      \
	"1e-3, gauge_position_m: 0.1}\n"                                                           \
	"  hub2_mass_kg: 0.155\n"

/* Every file the tests write lives in one temp directory, removed at exit. */
#define TMP_FILES_MAX 16
static char tmp_dir_buf[64];
static const char *tmp_files[TMP_FILES_MAX];
static int n_tmp_files;

static void tmp_cleanup(void)
{
	char path[256];

	for (int i = 0; i < n_tmp_files; i++) {
		snprintf(path, sizeof(path), "%s/%s", tmp_dir_buf, tmp_files[i]);
		unlink(path);
	}
	rmdir(tmp_dir_buf);
}

static const char *tmp_dir(void)
{
	if (!tmp_dir_buf[0]) {
		snprintf(tmp_dir_buf, sizeof(tmp_dir_buf), "/tmp/flexrig-test-config-XXXXXX");
		if (mkdtemp(tmp_dir_buf))
			atexit(tmp_cleanup);
		else
			snprintf(tmp_dir_buf, sizeof(tmp_dir_buf), "/tmp");
	}
	return tmp_dir_buf;
}

/* @name must be a string literal: it is kept for tmp_cleanup. */
static void tmp_path(const char *name, char *buf, size_t len)
{
	int i;

	for (i = 0; i < n_tmp_files && strcmp(tmp_files[i], name); i++)
		;
	if (i == n_tmp_files && n_tmp_files < TMP_FILES_MAX)
		tmp_files[n_tmp_files++] = name;
	snprintf(buf, len, "%s/%s", tmp_dir(), name);
}

static void write_file(const char *path, const char *text)
{
	FILE *f = fopen(path, "w");

	if (!f)
		return;
	fputs(text, f);
	fclose(f);
}

static char *read_file(const char *path)
{
	FILE *f = fopen(path, "rb");
	char *buf;
	long n;

	if (!f)
		return NULL;
	fseek(f, 0, SEEK_END);
	n = ftell(f);
	rewind(f);
	buf = calloc(1, (size_t)n + 1);
	if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
		free(buf);
		buf = NULL;
	}
	fclose(f);
	return buf;
}

/* Write @yaml to TMP/t.yaml and load it. */
static int load_text(const char *yaml, const struct cfg_override *over, int n, struct cfg *c,
		     char *err, size_t errlen)
{
	char path[256];

	tmp_path("t.yaml", path, sizeof(path));
	write_file(path, yaml);
	return cfg_load(path, over, n, c, err, errlen);
}

/*
 * The load fails with exactly "TMP/t.yaml:WHERE: KEY: " followed by text
 * containing @msg; WHERE "" means a --set error, whose prefix is checked by
 * the caller's @msg.
 */
static void check_err(const char *file, int line, const char *yaml, const struct cfg_override *over,
		      int n, const char *where, const char *key, const char *msg)
{
	static struct cfg c;
	char err[CFG_ERR_MAX], want[512], path[256];
	int ret = load_text(yaml, over, n, &c, err, sizeof(err));

	tmp_path("t.yaml", path, sizeof(path));
	if (ret != -EINVAL) {
		test_fail(file, line, "cfg_load returned %d, want -EINVAL (err '%s')", ret, err);
		return;
	}
	if (where[0])
		snprintf(want, sizeof(want), "%s:%s: %s: ", path, where, key);
	else
		snprintf(want, sizeof(want), "%s", key);
	if (strncmp(err, want, strlen(want)))
		test_fail(file, line, "error '%s' does not start with '%s'", err, want);
	else if (!strstr(err + strlen(want), msg))
		test_fail(file, line, "error '%s' lacks '%s'", err, msg);
}

#define EXPECT_ERR(yaml, where, key, msg)                                                          \
	check_err(__FILE__, __LINE__, yaml, NULL, 0, where, key, msg)
#define EXPECT_SET_ERR(yaml, over, n, prefix, msg)                                                 \
	check_err(__FILE__, __LINE__, yaml, over, n, "", prefix, msg)

static int load_ok(const char *path, const struct cfg_override *over, int n, struct cfg *c)
{
	char err[CFG_ERR_MAX];
	int ret = cfg_load(path, over, n, c, err, sizeof(err));

	if (ret)
		printf("    %s: %s\n", path, err);
	return ret;
}

/* cfg_print into a file, for reading back. */
static void print_to(const struct cfg *c, const char *path)
{
	FILE *f = fopen(path, "w");

	if (!f)
		return;
	cfg_print(c, f);
	fclose(f);
}

/* print -> load -> the same struct, byte for byte (but the source path). */
static void check_round_trip(const char *file, int line, const struct cfg *a)
{
	static struct cfg b;
	char path[256], err[CFG_ERR_MAX];
	int ret;

	tmp_path("round-trip.yaml", path, sizeof(path));
	print_to(a, path);
	ret = cfg_load(path, NULL, 0, &b, err, sizeof(err));
	if (ret) {
		test_fail(file, line, "reloading the print failed: %s", err);
		return;
	}
	memcpy(b.source, a->source, sizeof(b.source));
	for (size_t i = 0; i < sizeof(b); i++) {
		if (((const unsigned char *)a)[i] != ((const unsigned char *)&b)[i]) {
			test_fail(file, line, "print -> load differs from the original at byte %zu",
				  i);
			break;
		}
	}
	if (cfg_hash(a) != cfg_hash(&b))
		test_fail(file, line, "hash differs after the round trip");
}

TEST(config_preset_paper)
{
	static struct cfg c;
	char err[CFG_ERR_MAX];

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	CHECK(!strcmp(c.name, "paper"));
	CHECK(!strcmp(c.source, "config/paper.yaml"));
	CHECK_NEAR(c.rig.links[0].length_m, 0.5, 0);
	CHECK_NEAR(c.rig.links[0].mass_kg, 0.08, 0);
	CHECK_NEAR(c.rig.links[0].flexural_rigidity_Nm2, 1.40, 0);
	CHECK_NEAR(c.rig.links[0].hub_inertia_kgm2, 1.46e-3, 0);
	CHECK_NEAR(c.rig.links[0].gauge_position_m, 0.10, 0);
	CHECK_NEAR(c.rig.links[0].thickness_m, 2.0e-3, 0);
	CHECK_NEAR(c.rig.links[1].length_m, 0.5, 0);
	CHECK_NEAR(c.rig.links[1].mass_kg, 0.05, 0);
	CHECK_NEAR(c.rig.links[1].flexural_rigidity_Nm2, 0.482, 0);
	CHECK_NEAR(c.rig.links[1].hub_inertia_kgm2, 0.60e-3, 0);
	CHECK_NEAR(c.rig.links[1].gauge_position_m, 0.10, 0);
	CHECK_NEAR(c.rig.links[1].thickness_m, 1.49e-3, 0);
	CHECK_NEAR(c.rig.hub2_mass_kg, 0.155, 0);
	CHECK_NEAR(c.rig.payload_mass_kg, 0, 0);
	CHECK_NEAR(c.rig.payload_inertia_kgm2, 0, 0);
	CHECK_NEAR(c.rig.drive[0].gain_Nm_per_V, 1.296, 0);
	CHECK_NEAR(c.rig.drive[1].gain_Nm_per_V, 0.652, 0);
	CHECK_NEAR(c.backend.bridges[0].m_per_V, 4.444e-3, 0);
	CHECK(c.model.modes_per_link == 2);
	CHECK(c.model.stiffness == CFG_STIFFNESS_CONSISTENT);
	CHECK_NEAR(c.loop.period_ms, 10, 0);
	CHECK_NEAR(c.loop.duration_s, 5, 0);
	CHECK(c.backend.type == CFG_BACKEND_SIM);
	for (int j = 0; j < CFG_JOINTS; j++) {
		CHECK(c.profile[j].kind == CFG_PROFILE_BANGBANG);
		CHECK_NEAR(c.profile[j].start_s, 0.0, 0);
		CHECK_NEAR(c.profile[j].switch_s, 0.42, 0);
		CHECK_NEAR(c.profile[j].stop_s, 0.84, 0);
	}
	CHECK_NEAR(c.profile[0].amplitude_V, -0.15, 0);
	CHECK_NEAR(c.profile[1].amplitude_V, -0.03, 0);
	CHECK(cfg_validate(&c, err, sizeof(err)) == 0);
}

/* The payload presets are paper.yaml with only the payload and the name changed. */
TEST(config_preset_payloads)
{
	static struct cfg paper, c;
	static const struct {
		const char *path, *name;
		double m_kg, j_kgm2;
	} presets[] = {
	    {"config/paper-payload-0.05.yaml", "paper-0.05", 0.05, 0.25e-3},
	    {"config/paper-payload-0.1.yaml", "paper-0.1", 0.1, 0.5e-3},
	};

	CHECK(load_ok("config/paper.yaml", NULL, 0, &paper) == 0);
	for (size_t i = 0; i < sizeof(presets) / sizeof(presets[0]); i++) {
		CHECK(load_ok(presets[i].path, NULL, 0, &c) == 0);
		CHECK_MSG(!strcmp(c.name, presets[i].name), "name '%s'", c.name);
		CHECK_NEAR(c.rig.payload_mass_kg, presets[i].m_kg, 0);
		CHECK_NEAR(c.rig.payload_inertia_kgm2, presets[i].j_kgm2, 0);
		CHECK(cfg_hash(&c) != cfg_hash(&paper));
		memcpy(c.name, paper.name, sizeof(c.name));
		memcpy(c.source, paper.source, sizeof(c.source));
		c.rig.payload_mass_kg = paper.rig.payload_mass_kg;
		c.rig.payload_inertia_kgm2 = paper.rig.payload_inertia_kgm2;
		CHECK_MSG(!memcmp(&c, &paper, sizeof(c)), "%s differs from paper.yaml elsewhere",
			  presets[i].path);
	}
}

TEST(config_defaults)
{
	static struct cfg c;

	cfg_defaults(&c);
	CHECK_NEAR(c.rig.links[0].thickness_m, 2e-3, 0);
	CHECK_NEAR(c.rig.links[1].thickness_m, 1.49e-3, 0);
	CHECK_NEAR(c.rig.drive[1].gain_Nm_per_V, 1.0, 0);
	CHECK(c.model.modes_per_link == 2);
	CHECK(c.model.damping == CFG_DAMPING_MODAL);
	CHECK_NEAR(c.model.damping_ratio, 0.02, 0);
	CHECK(c.model.substeps == 0);
	CHECK_NEAR(c.model.coulomb_smoothing_rad_per_s, 0.01, 0);
	CHECK_NEAR(c.loop.period_ms, 10, 0);
	CHECK_NEAR(c.loop.duration_s, 5, 0);
	CHECK(c.loop.clock == CFG_CLOCK_VIRTUAL);
	CHECK(c.loop.ring_records == 4096);
	CHECK_NEAR(c.backend.encoders[1].counts_per_rev, 2000, 0);
	CHECK(c.backend.encoders[1].direction == 1);
	CHECK_NEAR(c.backend.bridges[0].m_per_V, 1e-3, 0);
	CHECK_NEAR(c.backend.dac[1].min_V, -10, 0);
	CHECK_NEAR(c.backend.dac[1].max_V, 10, 0);
	CHECK(c.backend.sim.seed == 1);
	CHECK(c.backend.sim.modes_per_link == 4);
	CHECK(c.backend.sim.substeps == 0);
	CHECK_NEAR(c.backend.sim.payload_mass_kg, -1, 0);
	CHECK_NEAR(c.backend.sim.payload_inertia_kgm2, -1, 0);
	CHECK_NEAR(c.backend.sim.amp_limit_V[1], 10, 0);
	CHECK_NEAR(c.backend.sim.dac_bits, 16, 0);
	CHECK_NEAR(c.backend.sim.gauge_factor, 2.1, 0);
	CHECK_NEAR(c.backend.sim.amp_gain, 500, 0);
	CHECK_NEAR(c.backend.sim.noise_V, 1e-3, 0);
	CHECK(c.profile[0].kind == CFG_PROFILE_ZERO && c.profile[1].kind == CFG_PROFILE_ZERO);
	CHECK(!strcmp(c.output.dir, "runs"));
}

/* Only the required keys: the name defaults to the base name, profiles to zero. */
TEST(config_minimal)
{
	static struct cfg c;
	char err[CFG_ERR_MAX];

	CHECK(load_text(BASE, NULL, 0, &c, err, sizeof(err)) == 0);
	CHECK_MSG(!strcmp(c.name, "t"), "name '%s'", c.name);
	CHECK_NEAR(c.rig.links[1].flexural_rigidity_Nm2, 0.5, 0);
	CHECK_NEAR(c.rig.links[1].thickness_m, 1.49e-3, 0);
	CHECK(c.profile[0].kind == CFG_PROFILE_ZERO && c.profile[1].kind == CFG_PROFILE_ZERO);
}

TEST(config_round_trip_presets)
{
	static struct cfg c;

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	check_round_trip(__FILE__, __LINE__, &c);
	CHECK(load_ok("config/paper-payload-0.1.yaml", NULL, 0, &c) == 0);
	check_round_trip(__FILE__, __LINE__, &c);
}

/* Every kind of value away from its default, awkward strings and numbers included. */
TEST(config_round_trip_everything)
{
	static struct cfg c;
	char yaml[4096], csv[256], err[CFG_ERR_MAX];

	tmp_path("volts.csv", csv, sizeof(csv));
	write_file(csv, "0,0\n1,0.5\n");
	snprintf(yaml, sizeof(yaml),
		 "name: 'odd \"name\" \\\\ here'\n" BASE
		 "  payload: {mass_kg: 0.0123456789012345678, inertia_kgm2: 1e-7}\n"
		 "  drive:\n"
		 "    - {gain_Nm_per_V: 0.1, viscous_Nms_per_rad: 3e-3, coulomb_Nm: 0.01, "
		 "back_emf_Vs_per_rad: 0.2}\n"
		 "    - {gain_Nm_per_V: 0.3}\n"
		 "model: {modes_per_link: 3, stiffness: paper, damping: paper, damping_ratio: 0.5,"
		 " substeps: 7, pose_theta2_rad: -3.14159, coulomb_smoothing_rad_per_s: 10}\n"
		 "loop: {period_ms: 2.5, duration_s: 86400, clock: real, priority: 99,"
		 " ring_records: 16}\n"
		 "backend:\n"
		 "  type: comedi\n"
		 "  encoders: [{counts_per_rev: 2048, direction: -1}, {direction: +1}]\n"
		 "  bridges: [{m_per_V: -2.5e-4, offset_V: 0.1}, {offset_V: -9.99}]\n"
		 "  dac: [{min_V: -5, max_V: 5}, {min_V: 0.5, max_V: 1}]\n"
		 "  sim: {seed: 18446744073709551615, modes_per_link: 1, substeps: 10000,"
		 " payload_mass_kg: 0, payload_inertia_kgm2: 2e-4, ei_scale: 0.9,"
		 " drive_gain_scale: 1.1, hub_viscous_Nms_per_rad: [0.1, 0.2],"
		 " hub_coulomb_Nm: [0, 1e-3], amp_limit_V: [12, 0.5], dac_bits: 12, adc_bits: 24,"
		 " adc_range_V: 5, gauge_factor: 2, excitation_V: 2.5, amp_gain: 1000,"
		 " noise_V: 0}\n"
		 "profile:\n"
		 "  joints:\n"
		 "    - {type: segments, points: [[0, 0], [0.1, -4.9], [0.3, 4.9], [2, 1]],"
		 " interp: hold}\n"
		 "    - {type: csv, file: volts.csv}\n"
		 "output: {dir: '/tmp/a dir/with # hash'}\n");
	CHECK(load_text(yaml, NULL, 0, &c, err, sizeof(err)) == 0);
	if (err[0])
		printf("    %s\n", err);
	CHECK(!strcmp(c.name, "odd \"name\" \\\\ here")); /* '' quotes keep both \\ */
	CHECK(c.backend.sim.seed == UINT64_MAX);
	CHECK(c.backend.encoders[0].direction == -1);
	CHECK(c.profile[0].n_points == 4);
	CHECK(c.profile[0].interp == CFG_INTERP_HOLD);
	CHECK_MSG(!strcmp(c.profile[1].csv_path + strlen(c.profile[1].csv_path) - 10, "/volts.csv"),
		  "csv_path '%s'", c.profile[1].csv_path);
	CHECK(c.profile[1].csv_path[0] == '/');
	check_round_trip(__FILE__, __LINE__, &c);
}

TEST(config_print_units)
{
	static struct cfg c;
	char path[256];
	char *text;

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	tmp_path("print.yaml", path, sizeof(path));
	print_to(&c, path);
	text = read_file(path);
	CHECK(text != NULL);
	if (!text)
		return;
	CHECK(strstr(text, "    - length_m: 0.5                     # m\n") != NULL);
	CHECK(strstr(text, "      flexural_rigidity_Nm2: 0.482      # N m^2\n") != NULL);
	CHECK(strstr(text, "  hub2_mass_kg: 0.155                   # kg\n") != NULL);
	CHECK(strstr(text, "  period_ms: 10                         # ms\n") != NULL);
	CHECK(strstr(text, "    amp_limit_V: [10, 10]               # V, [joint 1, joint 2]\n"));
	CHECK(
	    strstr(text, "    - type: bang-bang                   # zero | bang-bang | segments"));
	/* keys of other profile types are not printed */
	CHECK(strstr(text, "points") == NULL && strstr(text, "interp") == NULL);
	free(text);
}

/* FNV-1a 64 of the print with every comment and the padding before it removed. */
static uint64_t fnv_of_print(const struct cfg *c)
{
	char path[256], *text, *line, *save;
	uint64_t h = 0xcbf29ce484222325ULL;

	tmp_path("hash.yaml", path, sizeof(path));
	print_to(c, path);
	text = read_file(path);
	if (!text)
		return 0;
	for (line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
		char *hash = strstr(line, " #");
		size_t n;

		if (line[strspn(line, " ")] == '#')
			continue;
		if (hash)
			*hash = '\0';
		n = strlen(line);
		while (n && line[n - 1] == ' ')
			n--;
		for (size_t i = 0; i < n; i++) {
			h ^= (unsigned char)line[i];
			h *= 0x100000001b3ULL;
		}
		h ^= '\n';
		h *= 0x100000001b3ULL;
	}
	free(text);
	return h;
}

TEST(config_hash)
{
	static struct cfg a, b;

	CHECK(load_ok("config/paper.yaml", NULL, 0, &a) == 0);
	CHECK(cfg_hash(&a) == fnv_of_print(&a));
	b = a;
	snprintf(b.source, sizeof(b.source), "somewhere/else.yaml");
	CHECK(cfg_hash(&a) == cfg_hash(&b));	     /* the source is not part of the config */
	b.rig.links[1].mass_kg = nextafter(0.05, 1); /* the next double after 0.05 */
	CHECK(b.rig.links[1].mass_kg != a.rig.links[1].mass_kg);
	CHECK(cfg_hash(&a) != cfg_hash(&b));
	b = a;
	b.backend.sim.seed = 2;
	CHECK(cfg_hash(&a) != cfg_hash(&b));
}

TEST(config_overrides)
{
	static struct cfg c;
	static const struct cfg_override over[] = {
	    {"rig.payload.mass_kg", "0.05"},
	    {"rig.links.1.mass_kg", "0.06"},
	    {"rig.links[0].thickness_m", "3e-3"},
	    {"backend.sim.amp_limit_V.1", "5"},
	    {"backend.sim.hub_viscous_Nms_per_rad", "[0.1, 0.2]"},
	    {"profile.joints.1.type", "segments"},
	    {"profile.joints[1].points", "[[0, 0], [1, 0.5]]"},
	    {"loop.clock", "real"},
	    {"name", "from-the-command-line"},
	    {"rig.payload.mass_kg", "0.07"}, /* the last one wins */
	};

	CHECK(load_ok("config/paper.yaml", over, sizeof(over) / sizeof(over[0]), &c) == 0);
	CHECK_NEAR(c.rig.payload_mass_kg, 0.07, 0);
	CHECK_NEAR(c.rig.links[1].mass_kg, 0.06, 0);
	CHECK_NEAR(c.rig.links[0].thickness_m, 3e-3, 0);
	CHECK_NEAR(c.backend.sim.amp_limit_V[0], 10, 0);
	CHECK_NEAR(c.backend.sim.amp_limit_V[1], 5, 0);
	CHECK_NEAR(c.backend.sim.hub_viscous_Nms_per_rad[1], 0.2, 0);
	/* the --set type replaced the file's bang-bang keys of joint 2 */
	CHECK(c.profile[1].kind == CFG_PROFILE_SEGMENTS);
	CHECK(c.profile[1].n_points == 2);
	CHECK_NEAR(c.profile[1].amplitude_V, 0, 0);
	CHECK_NEAR(c.profile[1].stop_s, 0, 0);
	CHECK(c.profile[0].kind == CFG_PROFILE_BANGBANG);
	CHECK(c.loop.clock == CFG_CLOCK_REAL);
	CHECK(!strcmp(c.name, "from-the-command-line"));
	check_round_trip(__FILE__, __LINE__, &c);
}

/* The sim's per-joint mismatch: one number is both joints', a pair each one's. */
TEST(config_pair_or_one)
{
	static struct cfg c;
	static const struct cfg_override over[] = {
	    {"backend.sim.drive_gain_scale", "1.2"},
	    {"backend.sim.ei_scale", "[0.85, 1.15]"},
	    {"backend.sim.stiction_Nm.1", "0.005"},
	};

	CHECK(load_ok("config/paper.yaml", over, sizeof(over) / sizeof(over[0]), &c) == 0);
	CHECK_NEAR(c.backend.sim.drive_gain_scale[0], 1.2, 0);
	CHECK_NEAR(c.backend.sim.drive_gain_scale[1], 1.2, 0);
	CHECK_NEAR(c.backend.sim.ei_scale[0], 0.85, 0);
	CHECK_NEAR(c.backend.sim.ei_scale[1], 1.15, 0);
	CHECK_NEAR(c.backend.sim.stiction_Nm[0], 0, 0);
	CHECK_NEAR(c.backend.sim.stiction_Nm[1], 0.005, 0);
	CHECK_NEAR(c.backend.sim.damping_ratio, -1, 0);
	CHECK(c.backend.sim.dac_delay_ticks == 0);
	check_round_trip(__FILE__, __LINE__, &c);
	EXPECT_ERR(BASE "backend: {sim: {ei_scale: 0}}\n", "6:27", "backend.sim.ei_scale",
		   "must be in (0, 100], got 0");
	EXPECT_ERR(BASE "backend: {sim: {drive_gain_scale: [1, 2, 3]}}\n", "6:35",
		   "backend.sim.drive_gain_scale", "expected [joint 1, joint 2]");
	/* a pair that has no one-for-both meaning still wants two */
	EXPECT_ERR(BASE "backend: {sim: {amp_limit_V: 5}}\n", "6:30", "backend.sim.amp_limit_V",
		   "expected [joint 1, joint 2], a sequence of 2 numbers, got");
}

/* A file without a profile: --set can build one joint's, the other stays zero. */
TEST(config_overrides_new_profile)
{
	static struct cfg c;
	static const struct cfg_override over[] = {
	    {"profile.joints.1.type", "bang-bang"},
	    {"profile.joints.1.amplitude_V", "0.03"},
	    {"profile.joints.1.switch_s", "0.35"},
	    {"profile.joints.1.stop_s", "0.7"},
	};
	char err[CFG_ERR_MAX];

	CHECK(load_text(BASE, over, 4, &c, err, sizeof(err)) == 0);
	CHECK(c.profile[0].kind == CFG_PROFILE_ZERO);
	CHECK(c.profile[1].kind == CFG_PROFILE_BANGBANG);
	CHECK_NEAR(c.profile[1].amplitude_V, 0.03, 0);
	CHECK_NEAR(c.profile[1].stop_s, 0.7, 0);
	CHECK(load_text(BASE, over, 3, &c, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(!strcmp(err, "--set profile.joints.1.type=bang-bang: profile.joints[1].stop_s: "
			       "missing required key (for type 'bang-bang')"),
		  "err '%s'", err);
}

TEST(config_override_errors)
{
	static const struct cfg_override abc[] = {{"rig.payload.mass_kg", "abc"}};
	static const struct cfg_override typo[] = {{"rig.payload.mas_kg", "1"}};
	static const struct cfg_override range[] = {{"rig.links.1.mass_kg", "-1"}};
	static const struct cfg_override bad_index[] = {{"rig.links.2.mass_kg", "1"}};
	static const struct cfg_override group[] = {{"rig.payload", "1"}};
	static const struct cfg_override elem[] = {{"backend.sim.amp_limit_V.1", "200"}};
	static const struct cfg_override pair[] = {{"backend.sim.amp_limit_V", "[1, 2, 3]"}};
	static const struct cfg_override cross[] = {{"rig.links[1].gauge_position_m", "0.7"}};
	static const struct cfg_override wrong[] = {{"profile.joints.0.interp", "hold"}};
	static const struct cfg_override needs[] = {{"profile.joints.1.type", "csv"}};
	static const struct cfg_override second[] = {{"loop.period_ms", "10"},
						     {"loop.period_ms", "0"}};
	/* a divergence check that can never fire is no check (1e9 sigma passed) */
	static const struct cfg_override sigma[] = {{"estimator.divergence_sigma", "1e9"}};

	EXPECT_SET_ERR(BASE, abc, 1, "--set rig.payload.mass_kg=abc: expected a number",
		       ", got 'abc'");
	EXPECT_SET_ERR(BASE, typo, 1, "--set rig.payload.mas_kg=1: unknown key rig.payload.mas_kg",
		       "did you mean rig.payload.mass_kg?");
	EXPECT_SET_ERR(BASE, range, 1,
		       "--set rig.links.1.mass_kg=-1: must be in (0, 100] kg, got -1", "");
	EXPECT_SET_ERR(BASE, bad_index, 1,
		       "--set rig.links.2.mass_kg=1: expected a joint index 0 or 1", "got '2'");
	EXPECT_SET_ERR(BASE, group, 1, "--set rig.payload=1: rig.payload is a mapping", "");
	EXPECT_SET_ERR(BASE, elem, 1,
		       "--set backend.sim.amp_limit_V.1=200: backend.sim.amp_limit_V[1]: ",
		       "must be in (0, 100] V, got 200");
	EXPECT_SET_ERR(BASE, pair, 1, "--set backend.sim.amp_limit_V=[1, 2, 3]: expected [joint 1",
		       "got 3 entries");
	EXPECT_SET_ERR(BASE, cross, 1, "--set rig.links[1].gauge_position_m=0.7: ",
		       "must be less than length_m (0.5 m), got 0.7");
	EXPECT_SET_ERR("profile:\n  joints:\n    - {type: zero}\n    - {type: zero}\n" BASE, wrong,
		       1, "--set profile.joints.0.interp=hold: not valid for type 'zero'",
		       "(only for segments, csv)");
	EXPECT_SET_ERR(
	    BASE, needs, 1,
	    "--set profile.joints.1.type=csv: profile.joints[1].file: missing required key",
	    "(for type 'csv')");
	EXPECT_SET_ERR(BASE, second, 2, "--set loop.period_ms=0: must be in [1, 100] ms, got 0",
		       "");
	EXPECT_SET_ERR(BASE, sigma, 1, "--set estimator.divergence_sigma=1e9: must be in [1, 100]",
		       "got 1000000000");
}

TEST(config_err_syntax)
{
	EXPECT_ERR("rig:\n  links:\n    - length_m: 0.5\n      mass_kg 0.08\n", "5:1",
		   "rig.links[0]", "syntax error: could not find expected ':'");
	EXPECT_ERR(
	    "rig:\n  links: [1, 2\n", "3:1", "rig.links[2]",
	    "syntax error: did not find expected ',' or ']' (while parsing a flow sequence at "
	    "2:10)");
	EXPECT_ERR("rig:\n\tlinks: 1\n", "2:1", "rig", "syntax error: found character that cannot");
	EXPECT_ERR("name: b: c\n", "1:8", "(root)", "mapping values are not allowed");
	EXPECT_ERR(BASE "---\nmore: 1\n", "6:1", "(root)", "only one YAML document is allowed");
	EXPECT_ERR("", "1:1", "(root)", "expected a mapping, got an empty document");
	EXPECT_ERR("- 1\n- 2\n", "1:1", "(root)", "expected a mapping, got a sequence");
	EXPECT_ERR("- a\n- b: c\n  - d\n", "3:3", "(root)[1]", "did not find expected key");
}

TEST(config_err_unknown_key)
{
	EXPECT_ERR(BASE "model:\n  stifness: paper\n", "7:3", "model.stifness",
		   "unknown key (did you mean stiffness?)");
	EXPECT_ERR(BASE "rigg: 1\n", "6:1", "rigg", "unknown key (did you mean rig?)");
	EXPECT_ERR(BASE "loop:\n  wibble: 1\n", "7:3", "loop.wibble", "unknown key");
	/* names that would garble "KEY: " are quoted after their parent's path */
	EXPECT_ERR(BASE "loop:\n  period ms: 1\n", "7:3", "loop",
		   "unknown key 'period ms' (did you mean period_ms?)");
	EXPECT_ERR(BASE "see docs/config.md: 1\n", "6:1", "(root)",
		   "unknown key 'see docs/config.md'");
	EXPECT_ERR("rig:\n  links:\n    - {lenght_m: 1}\n    - {}\n", "3:8",
		   "rig.links[0].lenght_m", "unknown key (did you mean length_m?)");
	EXPECT_ERR(BASE "model:\n  stiffness: papr\n", "7:14", "model.stiffness",
		   "expected one of consistent | paper, got 'papr' (did you mean paper?)");
}

/*
 * Keys are checked as the file streams in, before libyaml builds the
 * document: the first unknown key is refused even when a syntax error or
 * a bad value comes after it, or before it; the walk words it the same.
 */
TEST(config_err_unknown_key_streaming)
{
	EXPECT_ERR(BASE "loop:\n  wibble: 1\n  period_ms: [1\n", "7:3", "loop.wibble",
		   "unknown key");
	EXPECT_ERR(BASE "loop: {period_ms: abc}\nprofile:\n  joints:\n    - {typ: zero}\n",
		   "9:8", "profile.joints[0].typ", "unknown key (did you mean type?)");
	EXPECT_ERR("rig:\n  links:\n    - {}\n    - {length_m: 1, lenght_m: 1}\n", "4:21",
		   "rig.links[1].lenght_m", "unknown key (did you mean length_m?)");
	/* what the walk never enters keeps the walk's own error */
	EXPECT_ERR(BASE "name: {nope: 1}\n", "6:7", "name", "expected a string");
	EXPECT_ERR(BASE "loop: [{nope: 1}]\n", "6:7", "loop", "expected a mapping");
	EXPECT_ERR("rig:\n  links: [{}, {}, {nope: 1}]\n", "2:19", "rig.links",
		   "expected exactly 2 entries");
	EXPECT_ERR(BASE "? {a: 1}\n: 2\n", "6:3", "(root)", "keys must be plain names");
	EXPECT_ERR(BASE "loop:\n  period_ms: 1\n  period_ms: 2\n", "8:3", "loop.period_ms",
		   "duplicate key (first at 7:3)");
	/* after an alias, and in a second document, the walk decides */
	EXPECT_ERR(BASE "name: &n x\n*n : 1\n", "6:7", "x", "unknown key");
	EXPECT_ERR(BASE "---\nnope: 1\n", "6:1", "(root)", "only one YAML document is allowed");
}

TEST(config_err_types)
{
	EXPECT_ERR(BASE "loop:\n  period_ms: abc\n", "7:14", "loop.period_ms",
		   "expected a number, got 'abc'");
	EXPECT_ERR(BASE "loop:\n  period_ms: 10ms\n", "7:14", "loop.period_ms",
		   "expected a number, got '10ms'");
	EXPECT_ERR(BASE "loop:\n  period_ms: \"10\"\n", "7:14", "loop.period_ms",
		   "expected a number, got the quoted string '10'");
	EXPECT_ERR(BASE "loop:\n  period_ms:\n", "7:13", "loop.period_ms",
		   "expected a number, got an empty value");
	EXPECT_ERR(BASE "loop:\n  priority: 2.5\n", "7:13", "loop.priority",
		   "expected an integer, got '2.5'");
	EXPECT_ERR(BASE "loop: [1, 2]\n", "6:7", "loop", "expected a mapping, got a sequence");
	EXPECT_ERR(BASE "loop:\n  period_ms: [1]\n", "7:14", "loop.period_ms",
		   "expected a number, got a sequence");
	EXPECT_ERR("rig:\n  links: {length_m: 1}\n", "2:10", "rig.links",
		   "expected a sequence of 2 mappings (joint 1 first), got a mapping");
	EXPECT_ERR(BASE "backend:\n  sim: {seed: -1}\n", "7:15", "backend.sim.seed",
		   "expected a non-negative integer, got '-1'");
	EXPECT_ERR(BASE "backend:\n  sim: {hub_coulomb_Nm: 0.1}\n", "7:25",
		   "backend.sim.hub_coulomb_Nm", "expected [joint 1, joint 2]");
}

TEST(config_err_missing)
{
	EXPECT_ERR("rig:\n  links:\n"
		   "    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4,"
		   " hub_inertia_kgm2: 1e-3, gauge_position_m: 0.1}\n"
		   "    - length_m: 0.5\n"
		   "      flexural_rigidity_Nm2: 1.4\n"
		   "      hub_inertia_kgm2: 1e-3\n"
		   "      gauge_position_m: 0.1\n"
		   "  hub2_mass_kg: 0.1\n",
		   "4:7", "rig.links[1].mass_kg", "missing required key");
	EXPECT_ERR("# a comment\n\nloop: {}\n", "3:1", "rig", "missing required key");
	EXPECT_ERR("rig:\n  hub2_mass_kg: 1\n", "2:3", "rig.links", "missing required key");
	EXPECT_ERR(
	    "rig:\n  links:\n    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4,"
	    " hub_inertia_kgm2: 1e-3, gauge_position_m: 0.1}\n"
	    "    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4,"
	    " hub_inertia_kgm2: 1e-3, gauge_position_m: 0.1}\n",
	    "2:3", "rig.hub2_mass_kg", "missing required key");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - type: bang-bang\n      amplitude_V: 1\n"
			"      switch_s: 1\n    - type: zero\n",
		   "8:7", "profile.joints[0].stop_s",
		   "missing required key (for type 'bang-bang')");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {}\n    - type: zero\n", "8:7",
		   "profile.joints[0].type", "missing required key");
	EXPECT_ERR(BASE "profile: {}\n", "6:10", "profile.joints", "missing required key");
}

TEST(config_err_range)
{
	EXPECT_ERR("rig:\n  links:\n    - {length_m: -1}\n    - {}\n", "3:18",
		   "rig.links[0].length_m", "must be in (0, 10] m, got -1");
	EXPECT_ERR(BASE "loop: {ring_records: 8}\n", "6:22", "loop.ring_records",
		   "must be in [16, 1048576] records, got 8");
	EXPECT_ERR(BASE "loop: {ring_records: 99999999999999999999}\n", "6:22", "loop.ring_records",
		   "must be in [16, 1048576] records, got 99999999999999999999");
	EXPECT_ERR(BASE "model: {damping_ratio: 1}\n", "6:24", "model.damping_ratio",
		   "must be in [0, 1), got 1");
	EXPECT_ERR(BASE "backend:\n  sim: {payload_mass_kg: -2}\n", "7:26",
		   "backend.sim.payload_mass_kg",
		   "must be in [0, 100] kg, or -1 = same as the rig, got -2");
	EXPECT_ERR(BASE "backend:\n  sim: {hub_coulomb_Nm: [0, -1]}\n", "7:29",
		   "backend.sim.hub_coulomb_Nm[1]", "must be in [0, 100] N m, got -1");
	EXPECT_ERR(BASE "backend:\n  encoders: [{direction: 0}, {}]\n", "7:26",
		   "backend.encoders[0].direction", "must be +1 or -1, got 0");
	EXPECT_ERR(BASE "backend:\n  sim: {dac_bits: 12.5}\n", "7:19", "backend.sim.dac_bits",
		   "must be a whole number in [1, 24] bits, got 12.5");
	EXPECT_ERR(BASE "backend:\n  bridges: [{m_per_V: 0}, {}]\n", "7:23",
		   "backend.bridges[0].m_per_V", "must be in [-1, 1] m/V, not 0, got 0");
}

TEST(config_err_nonfinite)
{
	EXPECT_ERR(BASE "loop:\n  period_ms: nan\n", "7:14", "loop.period_ms",
		   "must be a finite number, got 'nan'");
	EXPECT_ERR(BASE "loop:\n  duration_s: -inf\n", "7:15", "loop.duration_s",
		   "must be a finite number, got '-inf'");
	EXPECT_ERR(BASE "loop:\n  duration_s: .inf\n", "7:15", "loop.duration_s",
		   "expected a number, got '.inf'");
	EXPECT_ERR(BASE "loop:\n  duration_s: 1e999\n", "7:15", "loop.duration_s",
		   "number out of the range of a double");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: segments, points: [[0, 0], [nan, 1]]}\n"
			"    - {type: zero}\n",
		   "8:42", "profile.joints[0].points[1]", "must be a finite number, got 'nan'");
}

TEST(config_err_duplicate)
{
	EXPECT_ERR(BASE "loop:\n  period_ms: 10\n  period_ms: 20\n", "8:3", "loop.period_ms",
		   "duplicate key (first at 7:3)");
	EXPECT_ERR(BASE "rig: {}\n", "6:1", "rig", "duplicate key (first at 1:1)");
}

TEST(config_err_sequence_length)
{
	EXPECT_ERR("rig:\n  links:\n    - {length_m: 0.5}\n", "3:5", "rig.links",
		   "expected exactly 2 entries (joint 1 first), got 1");
	EXPECT_ERR(BASE "  drive: [{}, {}, {gain_Nm_per_V: 2}]\n", "6:19", "rig.drive",
		   "expected exactly 2 entries (joint 1 first), got 3");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: segments, points: [[0, 0]]}\n"
			"    - {type: zero}\n",
		   "8:32", "profile.joints[0].points", "expected 2..64 points [t_s, V], got 1");
}

TEST(config_err_profile_type_keys)
{
	EXPECT_ERR(BASE "profile:\n  joints:\n    - type: zero\n      amplitude_V: 1\n"
			"    - type: zero\n",
		   "9:20", "profile.joints[0].amplitude_V",
		   "not valid for type 'zero' (only for bang-bang)");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: zero}\n"
			"    - {type: bang-bang, amplitude_V: 1, switch_s: 1, stop_s: 2,"
			" points: [[0, 0], [1, 1]]}\n",
		   "9:73", "profile.joints[1].points", "not valid for type 'bang-bang'");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: bangbang}\n    - {type: zero}\n", "8:14",
		   "profile.joints[0].type", "got 'bangbang' (did you mean bang-bang?)");
}

TEST(config_err_cross)
{
	EXPECT_ERR("rig:\n  links:\n"
		   "    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4,"
		   " hub_inertia_kgm2: 1e-3, gauge_position_m: 0.5}\n"
		   "    - {length_m: 0.5, mass_kg: 0.05, flexural_rigidity_Nm2: 0.5,"
		   " hub_inertia_kgm2: 1e-3, gauge_position_m: 0.1}\n"
		   "  hub2_mass_kg: 0.155\n",
		   "3:108", "rig.links[0].gauge_position_m",
		   "must be less than length_m (0.5 m), got 0.5");
	EXPECT_ERR(BASE "backend:\n  dac:\n    - {min_V: 5, max_V: 1}\n    - {}\n", "8:25",
		   "backend.dac[0].max_V", "must be greater than min_V (5 V), got 1");
	EXPECT_ERR(
	    BASE "profile:\n  joints:\n    - {type: zero}\n"
		 "    - {type: bang-bang, amplitude_V: 1, start_s: 1, switch_s: 1, stop_s: 2}\n",
	    "9:63", "profile.joints[1].switch_s", "must be greater than start_s (1 s), got 1");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: zero}\n"
			"    - {type: bang-bang, amplitude_V: 1, switch_s: 2, stop_s: 1.5}\n",
		   "9:62", "profile.joints[1].stop_s",
		   "must be greater than switch_s (2 s), got 1.5");
	EXPECT_ERR(BASE "backend:\n  dac: [{}, {min_V: -0.5, max_V: 2}]\n"
			"profile:\n  joints:\n    - {type: zero}\n"
			"    - {type: bang-bang, amplitude_V: 1, switch_s: 2, stop_s: 3}\n",
		   "11:38", "profile.joints[1].amplitude_V",
		   "+/-1 V must lie within backend.dac[1] [min_V, max_V] = [-0.5, 2] V");
	EXPECT_ERR(BASE "profile:\n  joints:\n    - type: segments\n      points:\n"
			"        - [0, 0]\n        - [1, 1]\n        - [2, 20]\n    - type: zero\n",
		   "12:11", "profile.joints[0].points[2]",
		   "20 V is outside backend.dac[0] [min_V, max_V] = [-10, 10] V");
	EXPECT_ERR(BASE
		   "profile:\n  joints:\n    - {type: segments, points: [[0, 0], [1, 1], [1, 2]]}\n"
		   "    - {type: zero}\n",
		   "8:49", "profile.joints[0].points[2]",
		   "t_s must be greater than the previous point's (1 s), got 1");
	/* the time out of range is the one printed, not the range's low end */
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: segments, points: [[0, 0], [99999, 1]]}\n"
			"    - {type: zero}\n",
		   "8:41", "profile.joints[0].points[1]", "t_s must be in [0, 86400] s, got 99999");
	EXPECT_ERR(BASE "loop: {period_ms: 100, duration_s: 0.05}\n", "6:36", "loop.duration_s",
		   "must be at least one loop period (100 ms), got 0.05");
	EXPECT_ERR(BASE "name: a/b\n", "6:7", "name", "must not contain '/', got 'a/b'");
	EXPECT_ERR(BASE "name: ''\n", "6:7", "name", "must not be empty");
}

TEST(config_csv_file)
{
	static struct cfg c;
	char csv[256], want[300], err[CFG_ERR_MAX];
	static const char yaml[] = BASE "profile:\n"
					"  joints:\n"
					"    - type: zero\n"
					"    - type: csv\n"
					"      file: volts-here.csv\n";

	tmp_path("volts-here.csv", csv, sizeof(csv));
	unlink(csv);
	EXPECT_ERR(yaml, "10:13", "profile.joints[1].file", "cannot read '");
	CHECK(load_text(yaml, NULL, 0, &c, err, sizeof(err)) == -EINVAL);
	CHECK(strstr(err, "volts-here.csv': No such file or directory") != NULL);
	write_file(csv, "0,0\n");
	CHECK(load_text(yaml, NULL, 0, &c, err, sizeof(err)) == 0);
	/* resolved against the YAML file's directory, made absolute */
	{
		char *real_dir = realpath(tmp_dir(), NULL);

		snprintf(want, sizeof(want), "%s/volts-here.csv", real_dir ? real_dir : "?");
		free(real_dir);
	}
	CHECK_MSG(!strcmp(c.profile[1].csv_path, want), "csv_path '%s', want '%s'",
		  c.profile[1].csv_path, want);
	CHECK(c.profile[1].interp == CFG_INTERP_LINEAR);
	/* a directory is not a CSV file */
	EXPECT_ERR(BASE "profile:\n  joints:\n    - {type: zero}\n    - {type: csv, file: /tmp}\n",
		   "9:25", "profile.joints[1].file", "'/tmp' is not a regular file");
	unlink(csv);
}

TEST(config_io_errors)
{
	static struct cfg c;
	char err[CFG_ERR_MAX];

	CHECK(cfg_load("/nonexistent/x.yaml", NULL, 0, &c, err, sizeof(err)) == -ENOENT);
	CHECK(!strcmp(err, "/nonexistent/x.yaml: cannot open: No such file or directory"));
}

TEST(config_validate_struct)
{
	static struct cfg c;
	char err[CFG_ERR_MAX];

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	CHECK(cfg_validate(&c, err, sizeof(err)) == 0);
	c.rig.links[1].length_m = 0;
	CHECK(cfg_validate(&c, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(
	    !strcmp(err, "config/paper.yaml: rig.links[1].length_m: must be in (0, 10] m, got 0"),
	    "err '%s'", err);
	c.rig.links[1].length_m = 0.5;
	c.profile[0].amplitude_V = NAN;
	CHECK(cfg_validate(&c, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "profile.joints[0].amplitude_V: must be in [-10, 10] V, got nan"),
		  "err '%s'", err);
	cfg_defaults(&c);
	CHECK(cfg_validate(&c, err, sizeof(err)) == -EINVAL); /* required keys are unset */
}

TEST(config_names)
{
	CHECK(!strcmp(cfg_backend_name(CFG_BACKEND_SIM), "sim"));
	CHECK(!strcmp(cfg_backend_name(CFG_BACKEND_REPLAY), "replay"));
	CHECK(!strcmp(cfg_backend_name((enum cfg_backend)7), "?"));
	CHECK(!strcmp(cfg_profile_kind_name(CFG_PROFILE_BANGBANG), "bang-bang"));
	CHECK(!strcmp(cfg_profile_kind_name(CFG_PROFILE_CSV), "csv"));
	CHECK(!strcmp(cfg_profile_kind_name((enum cfg_profile_kind) - 1), "?"));
}

/* docs/config.md carries cfg_schema_print's tables verbatim between its markers. */
TEST(config_docs_match_schema)
{
	static const char begin[] = "<!-- BEGIN cfg_schema_print -->\n";
	static const char end[] = "<!-- END cfg_schema_print -->";
	char path[256];
	char *doc = read_file("docs/config.md"), *schema, *b, *e;
	FILE *f;

	CHECK(doc != NULL);
	if (!doc)
		return;
	tmp_path("schema.md", path, sizeof(path));
	f = fopen(path, "w");
	CHECK(f != NULL);
	if (!f) {
		free(doc);
		return;
	}
	cfg_schema_print(f);
	fclose(f);
	schema = read_file(path);
	b = strstr(doc, begin);
	e = b ? strstr(b, end) : NULL;
	CHECK(schema && b && e);
	if (schema && b && e) {
		b += strlen(begin);
		*e = '\0';
		CHECK_MSG(!strcmp(b, schema),
			  "docs/config.md's tables differ from `flexrig check --schema`; "
			  "regenerate them");
		CHECK(strstr(schema, "`rig.links[i].flexural_rigidity_Nm2`") != NULL);
		CHECK(strstr(schema, "`backend.sim.noise_V`") != NULL);
		CHECK(strstr(schema, "`profile.joints[i].file`") != NULL);
	}
	free(schema);
	free(doc);
}

/* Run cmd_check with stdout and stderr captured into one file; return its exit code. */
static int run_check(char **argv, int argc, char **out)
{
	char path[256];
	int saved_out = dup(1), saved_err = dup(2), fd, ret;

	tmp_path("check.out", path, sizeof(path));
	fflush(stdout);
	fflush(stderr);
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
	dup2(fd, 1);
	dup2(fd, 2);
	close(fd);
	ret = cmd_check(argc, argv);
	fflush(stdout);
	fflush(stderr);
	dup2(saved_out, 1);
	dup2(saved_err, 2);
	close(saved_out);
	close(saved_err);
	*out = read_file(path);
	return ret;
}

TEST(config_cmd_check)
{
	char bad[256], *out = NULL;
	char *ok_argv[] = {"check", "config/paper.yaml", "--set", "rig.payload.mass_kg=0.05", NULL};
	char *bad_argv[] = {"check", bad, NULL};
	char *set_argv[] = {"check", "config/paper.yaml", "--set=loop.period_ms=abc", NULL};
	char *noeq_argv[] = {"check", "config/paper.yaml", "--set", "loop.period_ms", NULL};
	char *none_argv[] = {"check", NULL};
	char *two_argv[] = {"check", "a.yaml", "b.yaml", NULL};

	CHECK(run_check(ok_argv, 4, &out) == 0);
	CHECK(out && !strncmp(out, "config/paper.yaml: ok\n", 22));
	CHECK(out && strstr(out, "    mass_kg: 0.05                     # kg\n"));
	free(out);

	tmp_path("t.yaml", bad, sizeof(bad));
	write_file(bad, BASE "loop: {period_ms: 0}\n");
	CHECK(run_check(bad_argv, 2, &out) == EXIT_CONFIG);
	CHECK_MSG(out && strstr(out, "flexrig: ") == out &&
		      strstr(out, "t.yaml:6:19: loop.period_ms: "
				  "must be in [1, 100] ms, got 0\n"),
		  "output '%s'", out ? out : "(none)");
	free(out);

	CHECK(run_check(set_argv, 3, &out) == EXIT_CONFIG);
	CHECK(out &&
	      !strcmp(out, "flexrig: --set loop.period_ms=abc: expected a number, got 'abc'\n"));
	free(out);

	CHECK(run_check(noeq_argv, 4, &out) == EXIT_USAGE);
	CHECK(out && strstr(out, "usage: flexrig check FILE [--set KEY=VALUE]..."));
	free(out);
	CHECK(run_check(none_argv, 1, &out) == EXIT_USAGE);
	free(out);
	CHECK(run_check(two_argv, 3, &out) == EXIT_USAGE);
	free(out);
}

/* cfg_param_find: the --set spellings, bounds, fields, and refusals. */
TEST(config_param_find)
{
	static struct cfg c;
	struct cfg_param p;
	char err[512];

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	CHECK(cfg_param_find("rig.drive.1.gain_Nm_per_V", &p, err, sizeof(err)) == 0);
	CHECK(!strcmp(p.path, "rig.drive[1].gain_Nm_per_V"));
	CHECK(cfg_param_ptr(&c, &p) == &c.rig.drive[1].gain_Nm_per_V);
	CHECK(!strcmp(p.unit, "N m/V") && p.lo == 0 && p.hi == 1000 && p.lo_open && !p.hi_open);
	CHECK(cfg_param_find("rig.drive[0].gain_Nm_per_V", &p, err, sizeof(err)) == 0);
	CHECK(cfg_param_ptr(&c, &p) == &c.rig.drive[0].gain_Nm_per_V);
	CHECK(cfg_param_find("rig.payload.mass_kg", &p, err, sizeof(err)) == 0);
	CHECK(cfg_param_ptr(&c, &p) == &c.rig.payload_mass_kg && !p.lo_open);
	CHECK(cfg_param_find("backend.sim.hub_viscous_Nms_per_rad.1", &p, err, sizeof(err)) == 0);
	CHECK(cfg_param_ptr(&c, &p) == &c.backend.sim.hub_viscous_Nms_per_rad[1]);
	CHECK(!strcmp(p.path, "backend.sim.hub_viscous_Nms_per_rad[1]"));
	CHECK(cfg_param_find("model.damping_ratio", &p, err, sizeof(err)) == 0);
	CHECK(p.hi_open && p.hi == 1 && !strcmp(p.unit, ""));

	CHECK(cfg_param_find("rig.payload.mas_kg", &p, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "did you mean rig.payload.mass_kg"), "%s", err);
	CHECK(cfg_param_find("model.modes_per_link", &p, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "not a real number (an integer)"), "%s", err);
	CHECK(cfg_param_find("model.damping", &p, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "(a name)"), "%s", err);
	CHECK(cfg_param_find("rig.drive", &p, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "needs a joint index"), "%s", err);
	CHECK(cfg_param_find("rig.payload", &p, err, sizeof(err)) == -EINVAL);
	CHECK(cfg_param_find("backend.sim.amp_limit_V", &p, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "name one element"), "%s", err);
	CHECK(cfg_param_find("backend.encoders.0.direction", &p, err, sizeof(err)) == -EINVAL);
	CHECK(cfg_param_find("rig.drive.2.gain_Nm_per_V", &p, err, sizeof(err)) == -EINVAL);
}

/* cfg_print_params: only the branches asked for, sequences whole, and it loads back. */
TEST(config_print_params)
{
	static struct cfg c, d;
	struct cfg_param p[2];
	const char *notes[2] = {"fitted: +- 1", NULL};
	char err[512], *text = NULL, yaml[8192];
	size_t len = 0;
	FILE *f;

	CHECK(load_ok("config/paper.yaml", NULL, 0, &c) == 0);
	CHECK(cfg_param_find("rig.drive.1.gain_Nm_per_V", &p[0], err, sizeof(err)) == 0);
	CHECK(cfg_param_find("rig.payload.mass_kg", &p[1], err, sizeof(err)) == 0);
	c.rig.drive[1].gain_Nm_per_V = 0.7;
	c.rig.payload_mass_kg = 0.05;
	f = open_memstream(&text, &len);
	cfg_print_params(&c, p, notes, 2, f);
	fclose(f);
	CHECK_MSG(strstr(text, "rig:\n") && strstr(text, "  drive:\n") &&
		      strstr(text, "  payload:\n    mass_kg: 0.05"),
		  "%s", text);
	CHECK_MSG(strstr(text, "gain_Nm_per_V: 0.7") && strstr(text, "# fitted: +- 1"), "%s", text);
	/* the sequence whole: joint 1's gain and both joints' friction too */
	CHECK_MSG(strstr(text, "gain_Nm_per_V: 1.296") && strstr(text, "viscous_Nms_per_rad"),
		  "%s", text);
	CHECK_MSG(!strstr(text, "links:") && !strstr(text, "inertia_kgm2") && !strstr(text, "model:"),
		  "%s", text);
	/* a snippet is a valid config fragment: with the rest of a config it loads */
	snprintf(yaml, sizeof(yaml),
		 "%s  links:\n"
		 "    - {length_m: 0.5, mass_kg: 0.08, flexural_rigidity_Nm2: 1.4,\n"
		 "       hub_inertia_kgm2: 1.46e-3, gauge_position_m: 0.1}\n"
		 "    - {length_m: 0.5, mass_kg: 0.05, flexural_rigidity_Nm2: 0.482,\n"
		 "       hub_inertia_kgm2: 0.6e-3, gauge_position_m: 0.1}\n"
		 "  hub2_mass_kg: 0.155\n",
		 text);
	CHECK_MSG(load_text(yaml, NULL, 0, &d, err, sizeof(err)) == 0, "%s\n%s", err, yaml);
	CHECK_NEAR(d.rig.drive[1].gain_Nm_per_V, 0.7, 0);
	CHECK_NEAR(d.rig.drive[0].gain_Nm_per_V, 1.296, 0);
	CHECK_NEAR(d.rig.payload_mass_kg, 0.05, 0);
	free(text);
}

/* control.plugin: params kept as text in order, a bare name kept, a path resolved, round trip. */
TEST(config_plugin_params)
{
	static struct cfg c;
	char err[CFG_ERR_MAX], yaml[8192];
	const struct cfg_params *p = &c.control.plugin.params;

	CHECK(load_text(BASE "control:\n  type: plugin\n  plugin:\n    path: my.so\n"
			     "    params: {kp: 1.5, label: 'a \"b\" c', on: true, n: 007}\n",
			NULL, 0, &c, err, sizeof(err)) == 0);
	if (err[0])
		printf("    %s\n", err);
	CHECK(c.control.type == CFG_CONTROL_PLUGIN);
	CHECK_MSG(!strcmp(c.control.plugin.path, "my.so"), "path '%s'", c.control.plugin.path);
	CHECK(p->n == 4);
	CHECK(!strcmp(p->p[0].key, "kp") && !strcmp(p->p[0].value, "1.5"));
	CHECK(!strcmp(p->p[1].key, "label") && !strcmp(p->p[1].value, "a \"b\" c"));
	CHECK(!strcmp(p->p[2].value, "true") && !strcmp(p->p[3].value, "007"));
	CHECK(c.control.plugin.max_bad_outputs == 3);
	CHECK_NEAR(c.control.plugin.max_step_share, 0.5, 0);
	check_round_trip(__FILE__, __LINE__, &c);

	/* a path with a '/' is the file's directory's; no params: empty */
	CHECK(load_text(BASE "control: {type: plugin, plugin: {path: lib/my.so}}\n", NULL, 0, &c,
			err, sizeof(err)) == 0);
	CHECK_MSG(
	    c.control.plugin.path[0] == '/' &&
		!strcmp(c.control.plugin.path + strlen(c.control.plugin.path) - 10, "/lib/my.so"),
	    "path '%s'", c.control.plugin.path);
	CHECK(p->n == 0);
	check_round_trip(__FILE__, __LINE__, &c);

	/* --set: a flow mapping replaces the file's */
	{
		static const struct cfg_override over[] = {
		    {"control.plugin.params", "{a: 1, b: x}"}};

		CHECK(load_text(
			  BASE "control:\n  type: plugin\n  plugin: {path: x.so, params: {c: 3}}\n",
			  over, 1, &c, err, sizeof(err)) == 0);
		CHECK(p->n == 2 && !strcmp(p->p[1].key, "b") && !strcmp(p->p[1].value, "x"));
	}

	/* the shapes refused */
	EXPECT_ERR(BASE "control: {type: plugin, plugin: {path: x.so, params: [1, 2]}}\n", "6:54",
		   "control.plugin.params",
		   "expected a mapping of names to values, got a sequence");
	EXPECT_ERR(BASE "control: {type: plugin, plugin: {path: x.so, params: {a: [1]}}}\n", "6:58",
		   "control.plugin.params.a", "expected a scalar, got a sequence");
	EXPECT_ERR(BASE "control: {type: plugin, plugin: {path: x.so, params: {a: 1, a: 2}}}\n",
		   "6:61", "control.plugin.params.a", "duplicate parameter");
	EXPECT_ERR(BASE "control: {type: plugin, plugin: {path: x.so, params: {'a b': 1}}}\n",
		   "6:55", "control.plugin.params",
		   "a parameter's name is letters, digits, _ and -");
	EXPECT_ERR(BASE "control: {type: plugin}\n", "", "", "control.type plugin needs");
	snprintf(yaml, sizeof(yaml), "%scontrol: {type: plugin, plugin: {path: x.so, params: {",
		 BASE);
	for (int i = 0; i <= CFG_PARAMS_MAX; i++)
		snprintf(yaml + strlen(yaml), sizeof(yaml) - strlen(yaml), "%sk%d: %d",
			 i ? ", " : "", i, i);
	snprintf(yaml + strlen(yaml), sizeof(yaml) - strlen(yaml), "}}}\n");
	CHECK(load_text(yaml, NULL, 0, &c, err, sizeof(err)) == -EINVAL);
	CHECK_MSG(strstr(err, "more than 32 parameters"), "err '%s'", err);
}

/*
 * A file a client passed as a descriptor: read from it (not from its
 * name, which names nothing on disk here), its relative paths joined to
 * the name's directory and --set's to the caller's, none stat()ed; a FIFO
 * descriptor refused at once; relative names refused.
 */
TEST(config_load_fd_resolves_nothing)
{
	static struct cfg c;
	static const struct cfg_override rel[] = {{"profile.joints[1].type", "csv"},
						  {"profile.joints[1].file", "mine.csv"}};
	char path[256], fifo[256], err[CFG_ERR_MAX];
	int fd;

	tmp_path("fd.yaml", path, sizeof(path));
	write_file(path, BASE "profile:\n  joints:\n    - {type: csv, file: p.csv}\n"
			      "    - {type: zero}\n");
	fd = open(path, O_RDONLY);
	CHECK(fd >= 0);
	CHECK_MSG(cfg_load_fd_checked(fd, "/nowhere/exp/x.yaml", "/home/u", rel, 2, NULL, &c, err,
				      sizeof(err)) == 0,
		  "%s", err);
	CHECK_MSG(!strcmp(c.profile[0].csv_path, "/nowhere/exp/p.csv"), "%s",
		  c.profile[0].csv_path);
	CHECK_MSG(!strcmp(c.profile[1].csv_path, "/home/u/mine.csv"), "%s", c.profile[1].csv_path);
	CHECK(!strcmp(c.source, "/nowhere/exp/x.yaml") && !strcmp(c.name, "x"));
	/* read from its start, wherever its offset was left */
	CHECK(lseek(fd, 17, SEEK_SET) == 17);
	CHECK(cfg_load_fd_checked(fd, "/a/x.yaml", "/", NULL, 0, NULL, &c, err, sizeof(err)) == 0);
	CHECK(cfg_load_fd_checked(fd, "x.yaml", "/", NULL, 0, NULL, &c, err, sizeof(err)) ==
	      -EINVAL);
	CHECK(cfg_load_fd_checked(fd, "/a/x.yaml", "home", NULL, 0, NULL, &c, err, sizeof(err)) ==
	      -EINVAL);
	close(fd);
	/* an error names the client's name, with its line and column */
	write_file(path, BASE "bogus_key: 1\n");
	fd = open(path, O_RDONLY);
	CHECK(cfg_load_fd_checked(fd, "/c/e.yaml", "/", NULL, 0, NULL, &c, err, sizeof(err)) ==
	      -EINVAL);
	CHECK_MSG(!strncmp(err, "/c/e.yaml:", 10) && strstr(err, "bogus_key"), "%s", err);
	close(fd);
	tmp_path("fd.fifo", fifo, sizeof(fifo));
	unlink(fifo);
	CHECK(mkfifo(fifo, 0600) == 0);
	fd = open(fifo, O_RDONLY | O_NONBLOCK);
	CHECK(cfg_load_fd_checked(fd, "/f/x.yaml", "/", NULL, 0, NULL, &c, err, sizeof(err)) ==
	      -EINVAL);
	CHECK_MSG(strstr(err, "not a regular file (a FIFO)") != NULL, "%s", err);
	close(fd);
	unlink(fifo);
}
