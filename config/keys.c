/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * keys.c - the key table: every key of the experiment file, one macro call
 * each (path, field of struct cfg, unit, bounds, flags, default, doc line),
 * and the names of enum values as the YAML spells them.  Parsing,
 * validation, cfg_print and cfg_schema_print (docs/config.md's tables) all
 * walk it: a new key is a new line here (and, if it needs one, a cross-key
 * check in check.c).
 */
#include <math.h>
#include <sched.h>

#include "config/keys.h"

static const char *const stiffness_names[] = {"consistent", "paper", NULL};
static const char *const damping_names[] = {"modal", "paper", NULL};
static const char *const clock_names[] = {"virtual", "real", NULL};
static const char *const bool_names[] = {"false", "true", NULL};
static const char *const backend_names[] = {"sim", "comedi", "can", "replay", NULL};
const char *const cfg_kind_names[] = {"zero", "bang-bang", "segments", "csv",
				      "step", "trapezoid", "min-jerk", NULL};
static const char *const control_names[] = {"open", "pid", "lqr", "plugin", NULL};
static const char *const estimator_names[] = {"none", "kalman", NULL};
static const char *const feedback_names[] = {"hub", "tip", NULL};
static const char *const interp_names[] = {"linear", "hold", NULL};
static const char *const shaper_names[] = {"none", "zv", "zvd", "ei", NULL};
static const char *const aref_names[] = {"diff", "ground", "common", "other", NULL};
static const char *const counting_names[] = {"x4", "x2", "x1", "none", NULL};
static const char *const can_format_names[] = {"u8", "s8", "u16", "s16", "u32", "s32", "s64", NULL};
static const char *const byte_order_names[] = {"little", "big", NULL};
static const char *const sim_fault_names[] = {
    "none",	 "encoder-glitch", "frozen-bridge", "adc-saturation",
    "dac-error", "read-timeout",   "overrun",	    NULL};

_Static_assert(sizeof(enum cfg_bool) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_stiffness) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_damping) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_clock) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_backend) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_profile_kind) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_interp) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_control_type) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_feedback) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_estimator_type) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_shaper_type) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_aref) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_counting) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_can_format) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_byte_order) == sizeof(int), "enums are stored as int");
_Static_assert(CFG_JOINTS == 2, "the YAML layout and docs assume two joints");

/* One key a line or two: clang-format would spread the macros and the table out. */
/* clang-format off */

/*
 * Where a key's value lives.  OFF(f) is field f of struct cfg; the others
 * name joint 1's field of a per-joint struct and its stride to joint 2's
 * (keys under "[]"), or a field of one backend's settings.  .size is the
 * field's, so a string key's buffer size cannot disagree with its field.
 */
#define OFF(f)	     .off = offsetof(struct cfg, f), .size = sizeof(((struct cfg *)0)->f)
#define LINK(f)	     OFF(rig.links[0].f), .stride = sizeof(struct cfg_link)
#define DRIVE(f)     OFF(rig.drive[0].f), .stride = sizeof(struct cfg_drive)
#define ENC(f)	     OFF(backend.encoders[0].f), .stride = sizeof(struct cfg_encoder)
#define BRIDGE(f)    OFF(backend.bridges[0].f), .stride = sizeof(struct cfg_bridge)
#define DAC(f)	     OFF(backend.dac[0].f), .stride = sizeof(struct cfg_dac)
#define SERVO(f)     OFF(control.joints[0].f), .stride = sizeof(struct cfg_servo)
#define SIM(f)	     OFF(backend.sim.f)
#define CMD(f)	     OFF(backend.comedi.f)
#define CAI(f)	     OFF(backend.comedi.ai[0].f), .stride = sizeof(struct cfg_comedi_ai)
#define CAO(f)	     OFF(backend.comedi.ao[0].f), .stride = sizeof(struct cfg_comedi_ao)
#define CENC(f)	     OFF(backend.comedi.encoders[0].f), .stride = sizeof(struct cfg_comedi_encoder)
#define CAN(f)	     OFF(backend.can.f)
#define CANSIG(g, f) OFF(backend.can.g[0].f), .stride = sizeof(struct cfg_can_signal)
#define REPLAY(f)    OFF(backend.replay.f)
/* a profile's field, and the profile types the key belongs to (PK_*; 0 = all) */
#define PROF(f, k)   OFF(profile[0].f), .stride = sizeof(struct cfg_profile), .kinds = (k)

/* Defaults of a key under "[]": joint 1's, joint 2's.  A lone value is joint 1's. */
#define J(j1, j2) j1, j2

/*
 * One macro per key type, a call per key.  The arguments, where the type
 * has them, in this order: path ("[]" = one per joint), field (above),
 * unit ("-" = dimensionless), lo and hi (closed unless KF_LO_OPEN /
 * KF_HI_OPEN), flags (KF_*), default, and the doc line of docs/config.md.
 * ENUM takes its NULL-terminated names in place of unit and bounds, STR and
 * PATH take no unit or bounds, STR's default is a string (NULL = empty).
 */
#define MAP(p, fl, d)	 {.path = (p), .type = K_MAP, .flags = (fl), .doc = (d)}
#define SEQ(p, fl, d)	 {.path = (p), .type = K_SEQ, .flags = (fl), .doc = (d)}
#define NUM(p, f, u, l, h, fl, df, d)                                                              \
	{.path = (p), .type = K_NUM, f, .unit = (u), .lo = (l), .hi = (h), .flags = (fl),           \
	 .def = {df}, .doc = (d)}
#define INT(p, f, u, l, h, fl, df, d)                                                              \
	{.path = (p), .type = K_INT, f, .unit = (u), .lo = (l), .hi = (h), .flags = (fl),           \
	 .def = {df}, .doc = (d)}
#define PAIR(p, f, u, l, h, fl, df, d) /* double[CFG_JOINTS], written [joint 1, joint 2] */      \
	{.path = (p), .type = K_PAIR, f, .unit = (u), .lo = (l), .hi = (h), .flags = (fl),          \
	 .def = {df}, .doc = (d)}
#define U64(p, f, u, df, d) {.path = (p), .type = K_U64, f, .unit = (u), .def = {df}, .doc = (d)}
#define ENUM(p, f, nm, fl, df, d)                                                                  \
	{.path = (p), .type = K_ENUM, f, .names = (nm), .flags = (fl), .def = {df}, .doc = (d)}
#define STR(p, f, fl, sd, d) {.path = (p), .type = K_STR, f, .flags = (fl), .sdef = (sd), .doc = (d)}
#define PATH(p, f, fl, d)    {.path = (p), .type = K_PATH, f, .flags = (fl), .doc = (d)}
#define KV(p, f, d)	     {.path = (p), .type = K_KV, f, .doc = (d)}
#define POINTS(p, f, u, l, h, fl, d) /* [[t_s, V], ...]: the lo..hi bounds are t_s's */         \
	{.path = (p), .type = K_POINTS, f, .unit = (u), .lo = (l), .hi = (h), .flags = (fl),        \
	 .doc = (d)}

/* The table, in docs/config.md's order: a group before its keys. */
const struct key cfg_keys[] = {
	STR("name", OFF(name),    KF_NONEMPTY, NULL,
	    "experiment name, used for run directories; not empty, no `/`"),

	MAP("rig",                               KF_REQ, "the physical rig (paper Table 1)"),
	SEQ("rig.links",                         KF_REQ, "the two links, hub 1's first"),
	NUM("rig.links[].length_m",              LINK(length_m),                "m",         0, 10,   KF_REQ | KF_LO_OPEN, 0,
	    "link length l"),
	NUM("rig.links[].mass_kg",               LINK(mass_kg),                 "kg",        0, 100,  KF_REQ | KF_LO_OPEN, 0,
	    "link mass, uniform along the link"),
	NUM("rig.links[].flexural_rigidity_Nm2", LINK(flexural_rigidity_Nm2),   "N m^2",     0, 1e6,  KF_REQ | KF_LO_OPEN, 0,
	    "flexural rigidity EI"),
	NUM("rig.links[].hub_inertia_kgm2",      LINK(hub_inertia_kgm2),        "kg m^2",    0, 10,   KF_REQ,              0,
	    "motor and hub inertia J_h, reflected to the joint"),
	NUM("rig.links[].gauge_position_m",      LINK(gauge_position_m),        "m",         0, 10,   KF_REQ,              0,
	    "strain gauge distance from the hub; must be < length_m"),
	NUM("rig.links[].thickness_m",           LINK(thickness_m),             "m",         0, 0.1,  KF_LO_OPEN,          J(2e-3, 1.49e-3),
	    "link thickness, for strain = (t/2) * curvature"),
	NUM("rig.hub2_mass_kg",                  OFF(rig.hub2_mass_kg),         "kg",        0, 100,  KF_REQ,              0,
	    "mass of hub 2 (motor 2) at link 1's tip, M_h2"),

	MAP("rig.payload",                       0, "payload at link 2's tip"),
	NUM("rig.payload.mass_kg",               OFF(rig.payload_mass_kg),      "kg",        0, 100,  0,                   0,
	    "payload mass M_p; at most 10 times the arm's own (both links' and hub 2's masses)"),
	NUM("rig.payload.inertia_kgm2",          OFF(rig.payload_inertia_kgm2), "kg m^2",    0, 10,   0,                   0,
	    "payload inertia J_p"),
	SEQ("rig.drive",                         0,
	    "volts -> hub torque, per joint: tau = gain*V - viscous*w - coulomb*sgn(w) - gain*back_emf*w"),
	NUM("rig.drive[].gain_Nm_per_V",         DRIVE(gain_Nm_per_V),          "N m/V",     0, 1000, KF_LO_OPEN,          J(1, 1),
	    "torque per amplifier volt (a calibration)"),
	NUM("rig.drive[].viscous_Nms_per_rad",   DRIVE(viscous_Nms_per_rad),    "N m s/rad", 0, 100,  0,                   0,
	    "viscous friction"),
	NUM("rig.drive[].coulomb_Nm",            DRIVE(coulomb_Nm),             "N m",       0, 100,  0,                   0,
	    "Coulomb friction"),
	NUM("rig.drive[].back_emf_Vs_per_rad",   DRIVE(back_emf_Vs_per_rad),    "V s/rad",   0, 100,  0,                   0,
	    "back-EMF constant"),

	MAP( "model",                             0, "the observer model (model/)"),
	INT( "model.modes_per_link",              OFF(model.modes_per_link),              "modes",        1,     CFG_MODES_MAX, 0,          2,
	     "assumed modes per link"),
	ENUM("model.stiffness",                   OFF(model.stiffness),                   stiffness_names,                      0,          0,
	     "modal stiffness: consistent = EI*int(phi''^2); paper = omega^2*m (eq. 29)"),
	ENUM("model.damping",                     OFF(model.damping),                     damping_names,                        0,          0,
	     "modal = damping_ratio; paper = 0.1*sqrt(K) (eq. 30)"),
	NUM( "model.damping_ratio",               OFF(model.damping_ratio),               "-",            0,     1,             KF_HI_OPEN, 0.02,
	     "modal damping ratio zeta"),
	INT( "model.substeps",                    OFF(model.substeps),                    "steps/period", 0,     1000,          0,          0,
	     "RK4 steps per loop period; 0 = the fewest with omega_max h <= 1 (3 for the paper rig at 10 ms)"),
	NUM( "model.pose_theta2_rad",             OFF(model.pose_theta2_rad),             "rad",          -M_PI, M_PI,          0,          0,
	     "linearisation pose for `flexrig modes`"),
	NUM( "model.coulomb_smoothing_rad_per_s", OFF(model.coulomb_smoothing_rad_per_s), "rad/s",        0,     10,            KF_LO_OPEN, 0.01,
	     "sgn(w) ~ tanh(w / this)"),
	ENUM("model.foreshortening",              OFF(model.foreshortening),              bool_names,                           0,          CFG_TRUE,
	     "second-order kinematics: each link shortens along its axis as it bends, which brings the geometric stiffening of a spinning link (docs/model.md)"),

	MAP( "loop",              0, "the real-time loop"),
	NUM( "loop.period_ms",    OFF(loop.period_ms),    "ms",      1,  100,     0,          10,
	     "control period"),
	NUM( "loop.duration_s",   OFF(loop.duration_s),   "s",       0,  86400,   KF_LO_OPEN, 5,
	     "experiment length; at least one period"),
	ENUM("loop.clock",        OFF(loop.clock),        clock_names,            0,          0,
	     "virtual = as fast as possible (sim, replay); real = absolute deadlines"),
	INT( "loop.priority",     OFF(loop.priority),     "-",       0,  99,      0,          0,
	     "SCHED_FIFO priority; 0 = do not ask"),
	INT( "loop.ring_records", OFF(loop.ring_records), "records", 16, 1048576, 0,          4096,
	     "run-log ring capacity"),
	NUM( "loop.stop_ramp_s",  OFF(loop.stop_ramp_s),  "s",       0,  60,      0,          0,
	     "a stop ramps the outputs to 0 V over this time; 0 cuts them at once"),
	INT( "loop.cpu",          OFF(loop.cpu),          "-",       -1, CPU_SETSIZE - 1, 0,  -1,
	     "real clock: the one CPU of the RT thread, which no other thread of flexrigd uses; -1 = not pinned"),
	STR( "loop.other_cpus",   OFF(loop.other_cpus),   0, NULL,
	     "with loop.cpu: the CPUs of every other thread, as a list like `0-2,5`; empty = the allowed CPUs but loop.cpu"),
	NUM( "loop.rest_rate_rad_per_s", OFF(loop.rest_rate_rad_per_s), "rad/s", 0, 1e4, KF_LO_OPEN, 0.2,
	     "in service mode an experiment starts only from rest: both hubs turning slower than this over half a second"),
	NUM( "loop.rest_deflection_m", OFF(loop.rest_deflection_m), "m", 0, 10, KF_LO_OPEN, 5e-4,
	     "and both gauges' deflections under this"),
	NUM( "loop.rest_wait_s",  OFF(loop.rest_wait_s),  "s",       0,  3.5,     0,          3,
	     "a start waits this long at most for the arm to come to rest, then is refused with what still moves (at most 3.5 s: with the last half second of stillness, within the 5 s a client waits for its reply)"),

	MAP( "backend",                             0, "the HAL backend and its calibration"),
	ENUM("backend.type",                        OFF(backend.type),            backend_names,                       0,           0,
	     "which hal/ backend drives the loop"),
	SEQ( "backend.encoders",                    0, "hub encoders, joint 1 first"),
	NUM( "backend.encoders[].counts_per_rev",   ENC(counts_per_rev),          "counts/rev",   0,    1e9,           KF_LO_OPEN,  J(2000, 2000),
	     "counts per revolution after quadrature decoding"),
	INT( "backend.encoders[].direction",        ENC(direction),               "-",            -1,   1,             KF_SIGN,     J(1, 1),
	     "sign of the count"),
	SEQ( "backend.bridges",                     0, "strain-gauge bridges, joint 1 first"),
	NUM( "backend.bridges[].m_per_V",           BRIDGE(m_per_V),              "m/V",          -1,   1,             KF_NONZERO,  J(1e-3, 1e-3),
	     "deflection at the gauge per bridge volt (after the amplifier)"),
	NUM( "backend.bridges[].offset_V",          BRIDGE(offset_V),             "V",            -10,  10,            0,           0,
	     "bridge output at zero deflection"),
	SEQ( "backend.dac",                         0, "motor command outputs, joint 1 first"),
	NUM( "backend.dac[].min_V",                 DAC(min_V),                   "V",            -10,  10,            0,           J(-10, -10),
	     "lowest command; < max_V"),
	NUM( "backend.dac[].max_V",                 DAC(max_V),                   "V",            -10,  10,            0,           J(10, 10),
	     "highest command"),

	MAP( "backend.sim",                         0, "the simulated rig's true plant (hal/sim.c)"),
	U64( "backend.sim.seed",                    SIM(seed),                    "-",                                              1,
	     "noise seed; a run is deterministic for a seed"),
	INT( "backend.sim.modes_per_link",          SIM(modes_per_link),          "modes",        1,    CFG_MODES_MAX, 0,           4,
	     "plant modes per link"),
	INT( "backend.sim.substeps",                SIM(substeps),                "steps/period", 0,    10000,         0,           0,
	     "plant RK4 steps per loop period; 0 = the fewest with omega_max h <= 1, and at least twice the observer's"),
	ENUM("backend.sim.foreshortening",          SIM(foreshortening),          bool_names,                                        0,           CFG_TRUE,
	     "the plant's kinematics, as model.foreshortening; the simulated rig stands for a real arm, whose links do shorten"),
	NUM( "backend.sim.payload_mass_kg",         SIM(payload_mass_kg),         "kg",           0,    100,           KF_MINUS1,   -1,
	     "true payload mass"),
	NUM( "backend.sim.payload_inertia_kgm2",    SIM(payload_inertia_kgm2),    "kg m^2",       0,    10,            KF_MINUS1,   -1,
	     "true payload inertia"),
	PAIR("backend.sim.ei_scale",                SIM(ei_scale),                "-",            0,    100,           KF_LO_OPEN | KF_BOTH, J(1, 1),
	     "true EI = rig EI * this [link 1, link 2]; a single number is both links'"),
	PAIR("backend.sim.drive_gain_scale",        SIM(drive_gain_scale),        "-",            0,    100,           KF_LO_OPEN | KF_BOTH, J(1, 1),
	     "true drive gain = rig gain * this [joint 1, joint 2]; a single number is both joints'"),
	NUM( "backend.sim.damping_ratio",           SIM(damping_ratio),           "-",            0,    1,             KF_HI_OPEN | KF_MINUS1, -1,
	     "the plant's own modal damping ratio; -1 = the model's (model.damping, model.damping_ratio)"),
	PAIR("backend.sim.stiction_Nm",             SIM(stiction_Nm),             "N m",          0,    100,           KF_BOTH,     J(0, 0),
	     "breakaway torque [joint 1, joint 2]: a hub at rest stays at rest until the torque holding it would exceed this (docs/hal.md)"),
	INT( "backend.sim.dac_delay_ticks",         SIM(dac_delay_ticks),         "ticks",        0,    CFG_SIM_DELAY_MAX, 0,         0,
	     "the plant gets each command this many periods after it was written (computation, amplifier)"),
	PAIR("backend.sim.bridge_gain_scale",       SIM(bridge_gain_scale),       "-",            0,    100,           KF_LO_OPEN | KF_BOTH, J(1, 1),
	     "true bridge gain = the sim's chain (gauge_factor, excitation_V, amp_gain) * this [bridge 1, bridge 2]; backend.bridges[].m_per_V does not follow"),
	PAIR("backend.sim.hub_viscous_Nms_per_rad", SIM(hub_viscous_Nms_per_rad), "N m s/rad",    0,    100,           0,           0,
	     "the rig's own viscous hub friction, beyond the model's [joint 1, joint 2]"),
	PAIR("backend.sim.hub_coulomb_Nm",          SIM(hub_coulomb_Nm),          "N m",          0,    100,           0,           J(2e-4, 2e-5),
	     "the simulated rig's bearing (Coulomb) friction [joint 1, joint 2], beyond the model's; it brings a coasting hub to rest (docs/hal.md)"),
	PAIR("backend.sim.amp_limit_V",             SIM(amp_limit_V),             "V",            0,    100,           KF_LO_OPEN,  J(10, 10),
	     "amplifier saturation [joint 1, joint 2]"),
	NUM( "backend.sim.dac_bits",                SIM(dac_bits),                "bits",         1,    24,            KF_INTEGRAL, 16,
	     "DAC resolution over the DAC range"),
	NUM( "backend.sim.adc_bits",                SIM(adc_bits),                "bits",         1,    24,            KF_INTEGRAL, 16,
	     "ADC resolution over +/- adc_range_V"),
	NUM( "backend.sim.adc_range_V",             SIM(adc_range_V),             "V",            0,    100,           KF_LO_OPEN,  10,
	     "ADC input range +/-"),
	NUM( "backend.sim.gauge_factor",            SIM(gauge_factor),            "-",            0,    10,            KF_LO_OPEN,  2.1,
	     "strain gauge factor"),
	NUM( "backend.sim.excitation_V",            SIM(excitation_V),            "V",            0,    100,           KF_LO_OPEN,  5,
	     "bridge excitation"),
	NUM( "backend.sim.amp_gain",                SIM(amp_gain),                "V/V",          0,    1e6,           KF_LO_OPEN,  500,
	     "bridge amplifier gain"),
	NUM( "backend.sim.noise_V",                 SIM(noise_V),                 "V",            0,    10,            0,           1e-3,
	     "RMS noise at the ADC input"),
	NUM( "backend.sim.fault_stall_after_s",     SIM(fault_stall_after_s),     "s",            0,    86400,         0,           0,
	     "test fault: after this long every read blocks, a stuck loop for watchdog tests; 0 = never"),
	ENUM("backend.sim.fault",                   SIM(fault),                   sim_fault_names,                     0,           0,
	     "test fault switched on at fault_after_s and left on (overrun: one tick of 1.5 periods); docs/faults.md"),
	NUM( "backend.sim.fault_after_s",           SIM(fault_after_s),           "s",            0,    86400,         0,           0,
	     "when backend.sim.fault switches on, counted in periods from the backend's open"),

	MAP( "backend.comedi",                      0,
	     "a Comedi DAQ card (hal/comedi.c); defaults fit an NI PCI-6221 (ni_pcimio)"),
	STR( "backend.comedi.device",               CMD(device),                                                       KF_NONEMPTY, "/dev/comedi0",
	     "the Comedi device file"),
	INT( "backend.comedi.ai_subdevice",         CMD(ai_subdevice),            "-",            -1,   255,           0,           -1,
	     "bridge input subdevice; -1 = the first analogue-input subdevice"),
	INT( "backend.comedi.ao_subdevice",         CMD(ao_subdevice),            "-",            -1,   255,           0,           -1,
	     "motor command subdevice; -1 = the first analogue-output subdevice"),
	INT( "backend.comedi.ai_samples",           CMD(ai_samples),              "samples",      1,    16,            0,           2,
	     "conversions per bridge per tick; above 1 the first (multiplexer settling) is discarded and the rest averaged"),
	STR( "backend.comedi.calibration",          CMD(calibration),                                                  KF_NONEMPTY, "auto",
	     "comedi_soft_calibrate file; `auto` = comedilib's default path for the board"),
	NUM( "backend.comedi.max_speed_rad_per_s",  CMD(max_speed_rad_per_s),     "rad/s",        0,    1e5,           KF_LO_OPEN,  100,
	     "an encoder step faster than this within one period is a fault"),
	SEQ( "backend.comedi.ai",                   0, "bridge inputs, joint 1 first"),
	INT( "backend.comedi.ai[].channel",         CAI(channel),                 "-",            0,    255,           0,           J(0, 1),
	     "analogue-input channel"),
	NUM( "backend.comedi.ai[].range_V",         CAI(range_V),                 "V",            0,    100,           KF_LO_OPEN,  J(10, 10),
	     "the smallest card range covering +/- this is used"),
	ENUM("backend.comedi.ai[].aref",            CAI(aref),                    aref_names,                          0,           J(CFG_AREF_DIFF, CFG_AREF_DIFF),
	     "analogue reference"),
	SEQ( "backend.comedi.ao",                   0, "motor command outputs, joint 1 first"),
	INT( "backend.comedi.ao[].channel",         CAO(channel),                 "-",            0,    255,           0,           J(0, 1),
	     "analogue-output channel"),
	NUM( "backend.comedi.ao[].range_V",         CAO(range_V),                 "V",            0,    100,           KF_LO_OPEN,  J(10, 10),
	     "the smallest card range covering +/- this is used"),
	ENUM("backend.comedi.ao[].aref",            CAO(aref),                    aref_names,                          0,           J(CFG_AREF_GROUND, CFG_AREF_GROUND),
	     "analogue reference"),
	SEQ( "backend.comedi.encoders",             0, "quadrature encoders on the card's counters, joint 1 first"),
	ENUM("backend.comedi.encoders[].counting",  CENC(counting),               counting_names,                      0,           0,
	     "quadrature decoding; `none` = no encoder, counts read 0 (cards without counters)"),
	INT( "backend.comedi.encoders[].subdevice", CENC(subdevice),              "-",            -1,   255,           0,           J(-1, -1),
	     "counter subdevice; -1 = the card's first counter for joint 1, second for joint 2"),
	INT( "backend.comedi.encoders[].pfi_a",     CENC(pfi_a),                  "-",            -1,   63,            0,           J(8, 3),
	     "PFI line of channel A (PCI-6221: CTR 0 SRC = PFI 8, CTR 1 SRC = PFI 3)"),
	INT( "backend.comedi.encoders[].pfi_b",     CENC(pfi_b),                  "-",            -1,   63,            0,           J(10, 11),
	     "PFI line of channel B (PCI-6221: CTR 0 AUX = PFI 10, CTR 1 AUX = PFI 11)"),
	INT( "backend.comedi.encoders[].pfi_z",     CENC(pfi_z),                  "-",            -1,   63,            0,           J(-1, -1),
	     "PFI line of the index Z (PCI-6221: CTR 0 GATE = PFI 9, CTR 1 GATE = PFI 4); -1 = not used"),

	MAP( "backend.replay",                      0,
	     "a recording fed through the loop and the observer (hal/replay.c)"),
	PATH("backend.replay.file",                 REPLAY(file),                                                      0,
	     "the recording: a flexrig run.csv, or a CSV with a header line"),
	STR( "backend.replay.theta1_column",        REPLAY(col_theta[0]),                                              0,           NULL,
	     "column of hub angle 1, rad; empty: a run.csv's own"),
	STR( "backend.replay.theta2_column",        REPLAY(col_theta[1]),                                              0,           NULL,
	     "column of hub angle 2, rad; empty: a run.csv's own"),
	STR( "backend.replay.deflection1_column",   REPLAY(col_defl[0]),                                               0,           NULL,
	     "column of gauge deflection of link 1, m; empty: a run.csv's own"),
	STR( "backend.replay.deflection2_column",   REPLAY(col_defl[1]),                                               0,           NULL,
	     "column of gauge deflection of link 2, m; empty: a run.csv's own"),
	STR( "backend.replay.command1_column",      REPLAY(col_cmd[0]),                                                0,           NULL,
	     "column of commanded volts of joint 1; empty: a run.csv's own, else the profile's"),
	STR( "backend.replay.command2_column",      REPLAY(col_cmd[1]),                                                0,           NULL,
	     "column of commanded volts of joint 2; empty: a run.csv's own, else the profile's"),

	MAP( "backend.can",                         0, "drives and sensors on a CAN bus (hal/can.c), SocketCAN"),
	STR( "backend.can.interface",               CAN(interface),                                                    KF_NONEMPTY, "can0",
	     "network interface, at most 15 characters"),
	INT( "backend.can.sync_id",                 CAN(sync_id),                 "-",            -1,   0x1fffffff,    0,           128,
	     "SYNC frame (no data) sent at the start of each tick; 128 = CANopen 0x080; -1 = none"),
	NUM( "backend.can.rx_timeout_ms",           CAN(rx_timeout_ms),           "ms",           0,    10000,         KF_LO_OPEN,  5,
	     "every sensor frame of a tick must arrive within this of the tick's start"),
	NUM( "backend.can.max_speed_rad_per_s",     CAN(max_speed_rad_per_s),     "rad/s",        0,    1e5,           KF_LO_OPEN,  100,
	     "an encoder step faster than this within one period is a fault"),
	SEQ( "backend.can.encoders",                0, "encoder frames, joint 1 first"),
	INT( "backend.can.encoders[].id",           CANSIG(encoders, id),         "-",            0,    0x1fffffff,    0,           J(385, 385),
	     "CAN ID (decimal); above 2047 a 29-bit extended frame"),
	INT( "backend.can.encoders[].byte",         CANSIG(encoders, byte),       "-",            0,    7,             0,           J(0, 4),
	     "first data byte of the value; it must fit in the 8 data bytes"),
	ENUM("backend.can.encoders[].format",       CANSIG(encoders, format),     can_format_names,                    0,           J(CFG_CAN_S32, CFG_CAN_S32),
	     "raw integer type"),
	ENUM("backend.can.encoders[].order",        CANSIG(encoders, order),      byte_order_names,                    0,           0,
	     "byte order of the raw integer"),
	NUM( "backend.can.encoders[].scale",        CANSIG(encoders, scale),      "counts/LSB",   -1e6, 1e6,           KF_NONZERO,  J(1, 1),
	     "counts per raw LSB"),
	NUM( "backend.can.encoders[].offset",       CANSIG(encoders, offset),     "counts",       -1e9, 1e9,           0,           0,
	     "physical = raw * scale + offset"),
	SEQ( "backend.can.bridges",                 0, "strain-gauge frames, joint 1 first"),
	INT( "backend.can.bridges[].id",            CANSIG(bridges, id),          "-",            0,    0x1fffffff,    0,           J(641, 641),
	     "CAN ID (decimal); above 2047 a 29-bit extended frame"),
	INT( "backend.can.bridges[].byte",          CANSIG(bridges, byte),        "-",            0,    7,             0,           J(0, 2),
	     "first data byte of the value; it must fit in the 8 data bytes"),
	ENUM("backend.can.bridges[].format",        CANSIG(bridges, format),      can_format_names,                    0,           J(CFG_CAN_S16, CFG_CAN_S16),
	     "raw integer type"),
	ENUM("backend.can.bridges[].order",         CANSIG(bridges, order),       byte_order_names,                    0,           0,
	     "byte order of the raw integer"),
	NUM( "backend.can.bridges[].scale",         CANSIG(bridges, scale),       "V/LSB",        -1e6, 1e6,           KF_NONZERO,  J(3.0517578125e-4, 3.0517578125e-4),
	     "volts per raw LSB (10 V / 32768)"),
	NUM( "backend.can.bridges[].offset",        CANSIG(bridges, offset),      "V",            -1e9, 1e9,           0,           0,
	     "physical = raw * scale + offset"),
	SEQ( "backend.can.dac",                     0, "motor command frames, joint 1 first"),
	INT( "backend.can.dac[].id",                CANSIG(dac, id),              "-",            0,    0x1fffffff,    0,           J(513, 513),
	     "CAN ID (decimal); above 2047 a 29-bit extended frame"),
	INT( "backend.can.dac[].byte",              CANSIG(dac, byte),            "-",            0,    7,             0,           J(0, 2),
	     "first data byte of the value; it must fit in the 8 data bytes"),
	ENUM("backend.can.dac[].format",            CANSIG(dac, format),          can_format_names,                    0,           J(CFG_CAN_S16, CFG_CAN_S16),
	     "raw integer type"),
	ENUM("backend.can.dac[].order",             CANSIG(dac, order),           byte_order_names,                    0,           0,
	     "byte order of the raw integer"),
	NUM( "backend.can.dac[].scale",             CANSIG(dac, scale),           "V/LSB",        -1e6, 1e6,           KF_NONZERO,  J(3.0517578125e-4, 3.0517578125e-4),
	     "volts per raw LSB; commands saturate at the format's limits"),
	NUM( "backend.can.dac[].offset",            CANSIG(dac, offset),          "V",            -1e9, 1e9,           0,           0,
	     "physical = raw * scale + offset"),

	MAP(   "profile",                         0, "motor commands; absent = both joints zero"),

	MAP(   "profile.shaper",                  0,
	       "input shaping of both joints' profiles, designed at init from the observer model's coupled modes (docs/shaping.md)"),
	ENUM(  "profile.shaper.type",             OFF(shaper.type),              shaper_names,                      0,                       0,
	       "none, or a ZV, ZVD or EI shaper rounded to the loop period; the move ends later by the shaper's duration"),
	INT(   "profile.shaper.mode",             OFF(shaper.mode),              "-",      1,    2 * CFG_MODES_MAX, 0,                       1,
	       "which coupled flexible mode (`flexrig modes`), 1 = the lowest; at most 2 * model.modes_per_link"),
	NUM(   "profile.shaper.vtol",             OFF(shaper.vtol),              "-",      0,    1,                 KF_LO_OPEN | KF_HI_OPEN, 0.05,
	       "EI: the residual vibration allowed at the design frequency (0.05 = 5 %)"),
	NUM(   "profile.shaper.frequency_hz",     OFF(shaper.frequency_hz),      "Hz",     0,    1e4,               0,                       0,
	       "design natural frequency; 0 = the mode's, from the model at model.pose_theta2_rad"),
	NUM(   "profile.shaper.damping_ratio",    OFF(shaper.damping_ratio),     "-",      -1,   1,                 KF_HI_OPEN,              -1,
	       "design damping ratio in [0, 1); -1 = the mode's, from the model"),
	SEQ(   "profile.joints",                  KF_REQ, "one profile per joint, joint 1 first"),
	ENUM(  "profile.joints[].type",           PROF(kind, 0),                 cfg_kind_names,                    KF_REQ,                  0,
	       "which keys below apply"),
	NUM(   "profile.joints[].amplitude_V",    PROF(amplitude_V, PK_BB),      "V",      -10,  10,                KF_REQ,                  0,
	       "+A from start_s to switch_s, -A to stop_s, then 0; +/-A within the DAC range"),
	NUM(   "profile.joints[].start_s",        PROF(start_s, PK_BB | PK_SP),  "s",      0,    86400,             0,                       0,
	       "bang-bang: start of the +A pulse; setpoints: start of the move"),
	NUM(   "profile.joints[].switch_s",       PROF(switch_s, PK_BB),         "s",      0,    86400,             KF_REQ,                  0,
	       "switch to -A; > start_s"),
	NUM(   "profile.joints[].stop_s",         PROF(stop_s, PK_BB),           "s",      0,    86400,             KF_REQ,                  0,
	       "back to 0 V; > switch_s"),
	POINTS("profile.joints[].points",         PROF(points, PK_SEG),          "[s, V]", 0,    86400,             KF_REQ,
	       "2..64 points [t_s, V]; t_s in [0, 86400] strictly increasing, V within the DAC range"),
	PATH(  "profile.joints[].file",           PROF(csv_path, PK_CSV),                                           KF_REQ | KF_NONEMPTY,
	       "`time_s,volts` lines, relative to the YAML file; must be readable"),
	ENUM(  "profile.joints[].interp",         PROF(interp, PK_SEG | PK_CSV), interp_names,                      0,                       0,
	       "between points: linear, or hold the last value"),
	NUM(   "profile.joints[].target_rad",     PROF(target_rad, PK_SP),       "rad",    -1e3, 1e3,               KF_REQ,                  0,
	       "setpoint at the end of the move; within safety.theta_limit_rad"),
	NUM(   "profile.joints[].move_s",         PROF(move_s, PK_MOVE),         "s",      0,    86400,             KF_REQ | KF_LO_OPEN,     0,
	       "duration of the move from start_s to target_rad"),
	NUM(   "profile.joints[].accel_fraction", PROF(accel_fraction, PK_TRAP), "-",      0,    0.5,               KF_LO_OPEN,              J(0.25, 0.25),
	       "share of move_s spent accelerating, and again braking; 0.5 = a triangle"),

	MAP( "control",                              0,
	     "closed loop: a PID per joint, an LQR or a plugin, inside the tick; absent = open loop"),
	ENUM("control.type",                         OFF(control.type),          control_names,          0,          0,
	     "open: profiles are volts; pid, lqr, plugin: profiles are hub-angle setpoints (lqr needs estimator.type kalman; plugin: docs/controllers.md)"),
	ENUM("control.feedback",                     OFF(control.feedback),      feedback_names,         0,          0,
	     "hub: the encoder angle; tip: it plus the observer's tip deflection / length (lqr: the estimate's tip angle)"),
	INT( "control.design_modes",                 OFF(control.design_modes),  "modes",     0,    2 * CFG_MODES_MAX, 0, 0,
	     "lqr: coupled flexible modes, lowest first, the design keeps (modal truncation); 0 = all 2 * model.modes_per_link"),
	MAP( "control.lqr",                          0,
	     "lqr weights, as sizes that cost alike (weight = 1 / size^2), [joint 1, joint 2]"),
	PAIR("control.lqr.angle_rad",                OFF(control.lqr.angle_rad),          "rad",   0, 100, KF_LO_OPEN, J(0.02, 0.02),
	     "hub angle error (tip angle error with control.feedback tip)"),
	PAIR("control.lqr.hub_rate_rad_per_s",       OFF(control.lqr.hub_rate_rad_per_s), "rad/s", 0, 1e4, KF_LO_OPEN, J(0.05, 0.05),
	     "hub rate"),
	PAIR("control.lqr.tip_deflection_m",         OFF(control.lqr.tip_deflection_m),   "m",     0, 10,  KF_LO_OPEN, J(0.002, 0.002),
	     "deflection of each link's tip"),
	PAIR("control.lqr.tip_rate_m_per_s",         OFF(control.lqr.tip_rate_m_per_s),   "m/s",   0, 1e4, KF_LO_OPEN, J(0.02, 0.02),
	     "rate of that deflection"),
	PAIR("control.lqr.volts_V",                  OFF(control.lqr.volts_V),            "V",     0, 100, KF_LO_OPEN, J(0.3, 0.3),
	     "the command"),
	PAIR("control.lqr.volts_rate_V_per_s",       OFF(control.lqr.volts_rate_V_per_s), "V/s",   0, 1e6, KF_LO_OPEN, J(0.3, 0.3),
	     "how fast the command changes, (V(k) - V(k-1)) / period"),
	NUM( "control.lqr.max_pole_radius",          OFF(control.lqr.max_pole_radius),    "-",     0, 1,   KF_LO_OPEN | KF_HI_OPEN, 0.999,
	     "a design whose closed loop on the observer model has a pole per tick beyond this is refused"),
	NUM( "control.lqr.payload_margin",           OFF(control.lqr.payload_margin),     "-",     0, 1,   KF_HI_OPEN, 0,
	     "the estimator and the design assume rig.payload.mass_kg * (1 - this): never more payload than is there"),
	NUM( "control.lqr.min_gain_margin_dB",       OFF(control.lqr.min_gain_margin_dB), "dB",    0, 60,  0,          0,
	     "refuse a design whose gain margin at either plant input, up or down, is below this; 0 = no minimum (docs/closed-loop.md, \"Margins\")"),
	NUM( "control.lqr.min_phase_margin_deg",     OFF(control.lqr.min_phase_margin_deg), "deg", 0, 90,  0,          0,
	     "refuse a design whose phase margin at either plant input is below this; 0 = no minimum"),
	NUM( "control.lqr.min_disk_margin",          OFF(control.lqr.min_disk_margin),    "-",     0, 2,   0,          0,
	     "refuse a design whose disk margin alpha at either plant input is below this; 0 = no minimum"),
	PAIR("control.lqr.integral_rad_s",           OFF(control.lqr.integral_rad_s),     "rad s", 0, 100, 0,          J(0, 0),
	     "integral action: the size of the tracked angle's error integral that costs as the other sizes do [joint 1, joint 2]; 0 = none (docs/closed-loop.md, \"Offset-free\")"),
	NUM( "control.lqr.integral_band_rad",        OFF(control.lqr.integral_band_rad),  "rad",   0, 10,  KF_LO_OPEN, 0.005,
	     "the error the integral takes is clipped to +/- this, so a large step does not wind it up"),
	NUM( "control.lqr.prefilter_s",              OFF(control.lqr.prefilter_s),        "s",     0, 100, 0,          0,
	     "each setpoint passes through a critically damped third-order reference model with this 2 % settling time before the LQR sees it, the feed-forward from its rate, acceleration and jerk; 0 = none (docs/closed-loop.md, \"Reference prefilter\")"),
	MAP( "control.plugin",                       0,
	     "control.type plugin: a control law in a shared object, called every tick (docs/controllers.md)"),
	PATH("control.plugin.path",                  OFF(control.plugin.path),                                   KF_BARE,
	     "the plugin (.so); a bare name is looked up in daemon.plugin_dirs; flexrigd's clients may load only from those"),
	KV(  "control.plugin.params",                OFF(control.plugin.params),
	     "the plugin's own parameters: a mapping of scalars, passed to its init as key/value text; each must be taken"),
	INT( "control.plugin.max_bad_outputs",       OFF(control.plugin.max_bad_outputs), "ticks", 1, 1000000, 0,  3,
	     "a non-finite or out-of-range output is clamped and counted; this many ticks in a row trip the rig"),
	NUM( "control.plugin.max_step_share",        OFF(control.plugin.max_step_share),  "-",     0, 1,       KF_LO_OPEN, 0.5,
	     "a step that takes longer than this share of loop.period_ms trips the rig"),
	SEQ( "control.joints",                       0, "one controller per joint, joint 1 first"),
	NUM( "control.joints[].kp_V_per_rad",        SERVO(kp_V_per_rad),        "V/rad",     0,    1e4, 0,          0,
	     "proportional gain on setpoint - feedback; > 0 with control.type pid"),
	NUM( "control.joints[].ki_V_per_rad_s",      SERVO(ki_V_per_rad_s),      "V/(rad s)", 0,    1e5, 0,          0,
	     "integral gain; the integral stops while the output is limited (anti-windup)"),
	NUM( "control.joints[].kd_V_s_per_rad",      SERVO(kd_V_s_per_rad),      "V s/rad",   0,    1e3, 0,          0,
	     "derivative gain, on the feedback's rate (no kick on a setpoint step)"),
	NUM( "control.joints[].derivative_filter_s", SERVO(derivative_filter_s), "s",         0,    10,  0,          J(0.01, 0.01),
	     "time constant of the first-order filter on that rate; 0 = none"),
	NUM( "control.joints[].limit_V",             SERVO(limit_V),             "V",         0,    10,  KF_LO_OPEN, J(2, 2),
	     "largest |output|; also bounded by the DAC range and safety.dac_limit_V"),
	NUM( "control.joints[].strain_gain_V_per_m", SERVO(strain_gain_V_per_m), "V/m",       -1e5, 1e5, 0,          0,
	     "gauge deflection feedback for vibration damping: adds this * deflection; 0 = off"),

	MAP( "estimator",                     0, "a Kalman filter beside the open-loop observer; absent = none"),
	ENUM("estimator.type",                OFF(estimator.type),                  estimator_names,        0,          0,
	     "none, or kalman: steady-state, on the observer model linearised at rest"),
	PAIR("estimator.encoder_noise_rad",   OFF(estimator.encoder_noise_rad),     "rad",    0,  1,    0,          J(0, 0),
	     "encoder angle noise, 1 sigma; 0 = one count / sqrt(12) (backend.encoders)"),
	NUM( "estimator.encoder_offset_counts", OFF(estimator.encoder_offset_counts), "counts", -1, 1,   0,          0,
	     "added to each count before the filter: 0.5 for an encoder whose zero is an edge (homed on its index; the sim's counts floor from one), 0 for an unknown offset"),
	PAIR("estimator.gauge_noise_m",       OFF(estimator.gauge_noise_m),         "m",      0,  0.1,  0,          J(0, 0),
	     "gauge deflection noise, 1 sigma; 0 = backend.sim's bridge noise and ADC step times backend.bridges[].m_per_V"),
	PAIR("estimator.torque_noise_Nm",     OFF(estimator.torque_noise_Nm),       "N m",    0,  100,  KF_LO_OPEN, J(0.1, 0.05),
	     "process noise: a white torque at each hub, 1 sigma over each period"),
	PAIR("estimator.tip_force_noise_N",   OFF(estimator.tip_force_noise_N),     "N",      0,  1000, 0,          J(0.05, 0.05),
	     "process noise: a white force at each link's tip, on its own modes"),
	NUM( "estimator.divergence_sigma",    OFF(estimator.divergence_sigma),      "sigma",  1,  100,  0,          50,
	     "an innovation beyond this many of its own sigma (at most 100: a larger one would let a diverged estimate run on unchecked) ..."),
	NUM( "estimator.divergence_s",        OFF(estimator.divergence_s),          "s",      0,  3600, 0,          0.1,
	     "... on every tick for this long trips the rig (the estimate diverged); 0 = never"),

	MAP("output",     0, "where runs are written"),
	STR("output.dir", OFF(output.dir),    0, "runs",
	    "parent directory of run directories"),
	ENUM("output.hdf5", OFF(output.hdf5), bool_names, 0, 0,
	    "also write run.h5 when the run has ended (`flexrig run`, `flexrig start --wait`; not flexrigd itself): docs/hdf5.md"),

	MAP( "safety",                          0, "the supervisor's limits: a violation trips the rig to 0 V"),
	PAIR("safety.theta_limit_rad",          OFF(safety.theta_limit_rad),          "rad",   0, 1e6,     KF_LO_OPEN, J(100, 100),
	     "largest |hub angle| [joint 1, joint 2] (theta2 relative to link 1)"),
	PAIR("safety.rate_limit_rad_per_s",     OFF(safety.rate_limit_rad_per_s),     "rad/s", 0, 1e4,     KF_LO_OPEN, J(20, 40),
	     "largest |hub rate| [joint 1, joint 2], from the encoders over 5 ticks"),
	PAIR("safety.deflection_limit_m",       OFF(safety.deflection_limit_m),       "m",     0, 10,      KF_LO_OPEN, J(0.05, 0.05),
	     "largest |deflection| [link 1, link 2] at the gauge, and at the tip as the Kalman filter estimates it"),
	PAIR("safety.dac_limit_V",              OFF(safety.dac_limit_V),              "V",     0, 10,      KF_LO_OPEN, J(10, 10),
	     "largest |command| a profile may ask for [joint 1, joint 2]"),
	NUM( "safety.encoder_jump_rad",         OFF(safety.encoder_jump_rad),         "rad",   0, 1e3,     KF_LO_OPEN, 0.5,
	     "a hub angle that moves more than this in one tick is an encoder fault"),
	INT( "safety.max_consecutive_overruns", OFF(safety.max_consecutive_overruns), "ticks", 0, 1000000, 0,          3,
	     "this many overruns in a row, while an experiment runs, trip the rig; 0 = never (idle overruns are counted and logged)"),
	NUM( "safety.stale_s",                  OFF(safety.stale_s),                  "s",     0, 3600,    0,          0.5,
	     "a bridge reading the same code, or an encoder not moving under command, this long trips; 0 = never"),
	NUM( "safety.stale_min_V",              OFF(safety.stale_min_V),              "V",     0, 10,      0,          0.05,
	     "an encoder counts as frozen only while its joint is commanded at least this"),
	NUM( "safety.oscillation_s",            OFF(safety.oscillation_s),            "s",     0, 60,      0,          2,
	     "a closed loop's sustained oscillation: oscillation_reversals swings within this long trip the rig; 0 = never (docs/safety.md)"),
	INT( "safety.oscillation_reversals",    OFF(safety.oscillation_reversals),    "swings", 2, CFG_OSC_REVERSALS_MAX, 0, 6,
	     "swings of one signal within oscillation_s that trip"),
	NUM( "safety.oscillation_command_fraction", OFF(safety.oscillation_command_fraction), "-", 0, 1, KF_LO_OPEN, 0.9,
	     "a controller's command swings when it goes from at least this fraction of its limit on one side to as much on the other"),
	PAIR("safety.oscillation_tip_m",        OFF(safety.oscillation_tip_m),        "m",     0, 10,      KF_LO_OPEN, J(0.01, 0.01),
	     "the Kalman filter's tip deflection swings when it goes from beyond +this to beyond -this, or back [link 1, link 2]"),

	MAP("daemon",             0, "flexrigd in service mode"),
	STR("daemon.socket_path", OFF(daemon.socket_path),    0, "/run/flexrig/flexrigd.sock",
	    "the socket's path (flexrigd --socket overrides it)"),
	STR("daemon.group",       OFF(daemon.group),          0, "flexrig",
	    "group whose members may start, stop and reset (others may only read)"),
	STR("daemon.plugin_dirs", OFF(daemon.plugin_dirs),    0, "/usr/lib/flexrig/controllers:/etc/flexrig/controllers",
	    "`:`-separated directories a client's experiment may load control plugins from; each, and every directory above it, owned by root and not writable by group or others"),
};
/* clang-format on */

const int cfg_n_keys = (int)ARRAY_SIZE(cfg_keys);

const char *cfg_backend_name(enum cfg_backend b)
{
	return (unsigned)b < ARRAY_SIZE(backend_names) - 1 ? backend_names[b] : "?";
}

const char *cfg_profile_kind_name(enum cfg_profile_kind k)
{
	return (unsigned)k < ARRAY_SIZE(cfg_kind_names) - 1 ? cfg_kind_names[k] : "?";
}

const char *cfg_shaper_type_name(enum cfg_shaper_type t)
{
	return (unsigned)t < ARRAY_SIZE(shaper_names) - 1 ? shaper_names[t] : "?";
}

const char *cfg_control_type_name(enum cfg_control_type t)
{
	return (unsigned)t < ARRAY_SIZE(control_names) - 1 ? control_names[t] : "?";
}
