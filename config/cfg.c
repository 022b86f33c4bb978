/*
 * cfg.c - the experiment file loader: defaults -> YAML (libyaml document
 * API) -> `--set` overrides -> validation -> a struct the caller keeps const.
 * The key table below is the single source of truth for names, types, units,
 * defaults and bounds: parsing, validation, cfg_print and cfg_schema_print
 * (the tables of docs/config.md) all walk it.  No I/O after cfg_load returns.
 */
#include <ctype.h>
#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <yaml.h>

#include "config/cfg.h"

#define ARRAY_SIZE(a) (sizeof(a) / sizeof((a)[0]))
#define KEYPATH_MAX   256 /* dotted instance path, e.g. profile.joints[1].points[63] */

/* ---------------------------------------------------------------------- */
/* The key table                                                          */
/* ---------------------------------------------------------------------- */

enum key_type {
	K_MAP,	  /* a mapping of further keys */
	K_SEQ,	  /* a sequence of CFG_JOINTS mappings, joint 1 first; children are "path[]." */
	K_NUM,	  /* double */
	K_INT,	  /* int */
	K_U64,	  /* uint64_t, non-negative integer */
	K_ENUM,	  /* int-sized enum, spelled as in .names */
	K_STR,	  /* char[.size] */
	K_PATH,	  /* char[.size], resolved against the YAML file's directory */
	K_PAIR,	  /* double[CFG_JOINTS], written [joint 1, joint 2] */
	K_POINTS, /* struct cfg_profile .points/.n_points, written [[t_s, V], ...] */
};

#define KF_REQ	    0x01 /* required when its parent is present (and the profile type fits) */
#define KF_LO_OPEN  0x02 /* lower bound excluded */
#define KF_HI_OPEN  0x04 /* upper bound excluded */
#define KF_MINUS1   0x08 /* -1 is also allowed, meaning "same as the rig" */
#define KF_SIGN	    0x10 /* exactly +1 or -1 */
#define KF_INTEGRAL 0x20 /* a whole number, though stored as a double */
#define KF_NONZERO  0x40 /* 0 excluded from the range */
#define KF_NONEMPTY 0x80 /* strings: "" rejected */

/* Profile types a key belongs to; 0 = every type. */
#define PK(k)  (1u << (k))
#define PK_BB  PK(CFG_PROFILE_BANGBANG)
#define PK_SEG PK(CFG_PROFILE_SEGMENTS)
#define PK_CSV PK(CFG_PROFILE_CSV)
#define PK_SP  (PK(CFG_PROFILE_STEP) | PK(CFG_PROFILE_TRAPEZOID) | PK(CFG_PROFILE_MINJERK))
#define PK_MOVE (PK(CFG_PROFILE_TRAPEZOID) | PK(CFG_PROFILE_MINJERK))

struct key {
	const char *path; /* pattern: "rig.links[].mass_kg"; "[]" = one per joint */
	enum key_type type;
	size_t off;	  /* of joint 1's field in struct cfg */
	size_t stride;	  /* from joint 1's field to joint 2's, for keys under "[]" */
	size_t size;	  /* K_STR, K_PATH: buffer size */
	const char *unit; /* as printed after values; "-" = dimensionless */
	double lo, hi;	  /* numeric bounds, closed unless KF_*_OPEN */
	unsigned flags;
	double def[CFG_JOINTS];	  /* default per joint (def[0] when not per joint) */
	const char *sdef;	  /* string default */
	const char *const *names; /* K_ENUM values, NULL-terminated */
	unsigned kinds;		  /* profile types the key belongs to (PK_*), 0 = all */
	const char *doc;	  /* one line for docs/config.md */
};

static const char *const stiffness_names[] = {"consistent", "paper", NULL};
static const char *const damping_names[] = {"modal", "paper", NULL};
static const char *const clock_names[] = {"virtual", "real", NULL};
static const char *const backend_names[] = {"sim", "comedi", "can", "replay", NULL};
static const char *const kind_names[] = {"zero", "bang-bang", "segments", "csv",
					 "step", "trapezoid", "min-jerk", NULL};
static const char *const control_names[] = {"open", "pid", NULL};
static const char *const feedback_names[] = {"hub", "tip", NULL};
static const char *const interp_names[] = {"linear", "hold", NULL};
static const char *const shaper_names[] = {"none", "zv", "zvd", "ei", NULL};
static const char *const aref_names[] = {"diff", "ground", "common", "other", NULL};
static const char *const counting_names[] = {"x4", "x2", "x1", "none", NULL};
static const char *const can_format_names[] = {"u8", "s8", "u16", "s16", "u32", "s32", "s64", NULL};
static const char *const byte_order_names[] = {"little", "big", NULL};
static const char *const sim_fault_names[] = {"none",	     "encoder-glitch", "frozen-bridge",
					      "adc-saturation", "dac-error",	  "read-timeout",
					      "overrun",	     NULL};

_Static_assert(sizeof(enum cfg_stiffness) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_damping) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_clock) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_backend) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_profile_kind) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_interp) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_control_type) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_feedback) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_shaper_type) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_aref) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_counting) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_can_format) == sizeof(int), "enums are stored as int");
_Static_assert(sizeof(enum cfg_byte_order) == sizeof(int), "enums are stored as int");
_Static_assert(CFG_JOINTS == 2, "the YAML layout and docs assume two joints");

#define OFF(f)	  .off = offsetof(struct cfg, f)
#define LINK(f)	  OFF(rig.links[0].f), .stride = sizeof(struct cfg_link)
#define DRIVE(f)  OFF(rig.drive[0].f), .stride = sizeof(struct cfg_drive)
#define ENC(f)	  OFF(backend.encoders[0].f), .stride = sizeof(struct cfg_encoder)
#define BRIDGE(f) OFF(backend.bridges[0].f), .stride = sizeof(struct cfg_bridge)
#define DAC(f)	  OFF(backend.dac[0].f), .stride = sizeof(struct cfg_dac)
#define PROF(f)	  OFF(profile[0].f), .stride = sizeof(struct cfg_profile)
#define SERVO(f)  OFF(control.joints[0].f), .stride = sizeof(struct cfg_servo)
#define SIM(f)	  OFF(backend.sim.f)
#define CMD(f)	  OFF(backend.comedi.f)
#define CAI(f)	  OFF(backend.comedi.ai[0].f), .stride = sizeof(struct cfg_comedi_ai)
#define CAO(f)	  OFF(backend.comedi.ao[0].f), .stride = sizeof(struct cfg_comedi_ao)
#define CENC(f)	  OFF(backend.comedi.encoders[0].f), .stride = sizeof(struct cfg_comedi_encoder)
#define CAN(f)	  OFF(backend.can.f)
#define REPLAY(f) OFF(backend.replay.f)
#define CANSIG(g, f) OFF(backend.can.g[0].f), .stride = sizeof(struct cfg_can_signal)

static const struct key keys[] = {
    {.path = "name",
     .type = K_STR,
     OFF(name),
     .size = CFG_NAME_MAX,
     .flags = KF_NONEMPTY,
     .doc = "experiment name, used for run directories; not empty, no `/`"},

    {.path = "rig", .type = K_MAP, .flags = KF_REQ, .doc = "the physical rig (paper Table 1)"},
    {.path = "rig.links", .type = K_SEQ, .flags = KF_REQ, .doc = "the two links, hub 1's first"},
    {.path = "rig.links[].length_m",
     .type = K_NUM,
     LINK(length_m),
     .unit = "m",
     .lo = 0,
     .hi = 10,
     .flags = KF_REQ | KF_LO_OPEN,
     .doc = "link length l"},
    {.path = "rig.links[].mass_kg",
     .type = K_NUM,
     LINK(mass_kg),
     .unit = "kg",
     .lo = 0,
     .hi = 100,
     .flags = KF_REQ | KF_LO_OPEN,
     .doc = "link mass, uniform along the link"},
    {.path = "rig.links[].flexural_rigidity_Nm2",
     .type = K_NUM,
     LINK(flexural_rigidity_Nm2),
     .unit = "N m^2",
     .lo = 0,
     .hi = 1e6,
     .flags = KF_REQ | KF_LO_OPEN,
     .doc = "flexural rigidity EI"},
    {.path = "rig.links[].hub_inertia_kgm2",
     .type = K_NUM,
     LINK(hub_inertia_kgm2),
     .unit = "kg m^2",
     .lo = 0,
     .hi = 10,
     .flags = KF_REQ,
     .doc = "motor and hub inertia J_h, reflected to the joint"},
    {.path = "rig.links[].gauge_position_m",
     .type = K_NUM,
     LINK(gauge_position_m),
     .unit = "m",
     .lo = 0,
     .hi = 10,
     .flags = KF_REQ,
     .doc = "strain gauge distance from the hub; must be < length_m"},
    {.path = "rig.links[].thickness_m",
     .type = K_NUM,
     LINK(thickness_m),
     .unit = "m",
     .lo = 0,
     .hi = 0.1,
     .flags = KF_LO_OPEN,
     .def = {2e-3, 1.49e-3},
     .doc = "link thickness, for strain = (t/2) * curvature"},
    {.path = "rig.hub2_mass_kg",
     .type = K_NUM,
     OFF(rig.hub2_mass_kg),
     .unit = "kg",
     .lo = 0,
     .hi = 100,
     .flags = KF_REQ,
     .doc = "mass of hub 2 (motor 2) at link 1's tip, M_h2"},
    {.path = "rig.payload", .type = K_MAP, .doc = "payload at link 2's tip"},
    {.path = "rig.payload.mass_kg",
     .type = K_NUM,
     OFF(rig.payload_mass_kg),
     .unit = "kg",
     .lo = 0,
     .hi = 100,
     .doc = "payload mass M_p"},
    {.path = "rig.payload.inertia_kgm2",
     .type = K_NUM,
     OFF(rig.payload_inertia_kgm2),
     .unit = "kg m^2",
     .lo = 0,
     .hi = 10,
     .doc = "payload inertia J_p"},
    {.path = "rig.drive",
     .type = K_SEQ,
     .doc = "volts -> hub torque, per joint: tau = gain*V - viscous*w - coulomb*sgn(w) - "
	    "gain*back_emf*w"},
    {.path = "rig.drive[].gain_Nm_per_V",
     .type = K_NUM,
     DRIVE(gain_Nm_per_V),
     .unit = "N m/V",
     .lo = 0,
     .hi = 1000,
     .flags = KF_LO_OPEN,
     .def = {1, 1},
     .doc = "torque per amplifier volt (a calibration)"},
    {.path = "rig.drive[].viscous_Nms_per_rad",
     .type = K_NUM,
     DRIVE(viscous_Nms_per_rad),
     .unit = "N m s/rad",
     .lo = 0,
     .hi = 100,
     .doc = "viscous friction"},
    {.path = "rig.drive[].coulomb_Nm",
     .type = K_NUM,
     DRIVE(coulomb_Nm),
     .unit = "N m",
     .lo = 0,
     .hi = 100,
     .doc = "Coulomb friction"},
    {.path = "rig.drive[].back_emf_Vs_per_rad",
     .type = K_NUM,
     DRIVE(back_emf_Vs_per_rad),
     .unit = "V s/rad",
     .lo = 0,
     .hi = 100,
     .doc = "back-EMF constant"},

    {.path = "model", .type = K_MAP, .doc = "the observer model (model/)"},
    {.path = "model.modes_per_link",
     .type = K_INT,
     OFF(model.modes_per_link),
     .unit = "modes",
     .lo = 1,
     .hi = CFG_MODES_MAX,
     .def = {2},
     .doc = "assumed modes per link"},
    {.path = "model.stiffness",
     .type = K_ENUM,
     OFF(model.stiffness),
     .names = stiffness_names,
     .doc = "modal stiffness: consistent = EI*int(phi''^2); paper = omega^2*m (eq. 29)"},
    {.path = "model.damping",
     .type = K_ENUM,
     OFF(model.damping),
     .names = damping_names,
     .doc = "modal = damping_ratio; paper = 0.1*sqrt(K) (eq. 30)"},
    {.path = "model.damping_ratio",
     .type = K_NUM,
     OFF(model.damping_ratio),
     .unit = "-",
     .lo = 0,
     .hi = 1,
     .flags = KF_HI_OPEN,
     .def = {0.02},
     .doc = "modal damping ratio zeta"},
    {.path = "model.substeps",
     .type = K_INT,
     OFF(model.substeps),
     .unit = "steps/period",
     .lo = 0,
     .hi = 1000,
     .def = {0},
     .doc = "RK4 steps per loop period; 0 = the fewest with omega_max h <= 1 (3 for the paper rig at 10 ms)"},
    {.path = "model.pose_theta2_rad",
     .type = K_NUM,
     OFF(model.pose_theta2_rad),
     .unit = "rad",
     .lo = -M_PI,
     .hi = M_PI,
     .doc = "linearisation pose for `flexrig modes`"},
    {.path = "model.coulomb_smoothing_rad_per_s",
     .type = K_NUM,
     OFF(model.coulomb_smoothing_rad_per_s),
     .unit = "rad/s",
     .lo = 0,
     .hi = 10,
     .flags = KF_LO_OPEN,
     .def = {0.01},
     .doc = "sgn(w) ~ tanh(w / this)"},

    {.path = "loop", .type = K_MAP, .doc = "the real-time loop"},
    {.path = "loop.period_ms",
     .type = K_NUM,
     OFF(loop.period_ms),
     .unit = "ms",
     .lo = 1,
     .hi = 100,
     .def = {10},
     .doc = "control period"},
    {.path = "loop.duration_s",
     .type = K_NUM,
     OFF(loop.duration_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .flags = KF_LO_OPEN,
     .def = {5},
     .doc = "experiment length; at least one period"},
    {.path = "loop.clock",
     .type = K_ENUM,
     OFF(loop.clock),
     .names = clock_names,
     .doc = "virtual = as fast as possible (sim, replay); real = absolute deadlines"},
    {.path = "loop.priority",
     .type = K_INT,
     OFF(loop.priority),
     .unit = "-",
     .lo = 0,
     .hi = 99,
     .doc = "SCHED_FIFO priority; 0 = do not ask"},
    {.path = "loop.ring_records",
     .type = K_INT,
     OFF(loop.ring_records),
     .unit = "records",
     .lo = 16,
     .hi = 1048576,
     .def = {4096},
     .doc = "run-log ring capacity"},
    {.path = "loop.stop_ramp_s",
     .type = K_NUM,
     OFF(loop.stop_ramp_s),
     .unit = "s",
     .lo = 0,
     .hi = 60,
     .def = {0},
     .doc = "a stop ramps the outputs to 0 V over this time; 0 cuts them at once"},
    {.path = "loop.cpu",
     .type = K_INT,
     OFF(loop.cpu),
     .unit = "-",
     .lo = -1,
     .hi = CPU_SETSIZE - 1,
     .def = {-1},
     .doc = "real clock: the one CPU of the RT thread, which no other thread of flexrigd uses; -1 = not pinned"},
    {.path = "loop.other_cpus",
     .type = K_STR,
     OFF(loop.other_cpus),
     .size = sizeof(((struct cfg *)0)->loop.other_cpus),
     .doc = "with loop.cpu: the CPUs of every other thread, as a list like `0-2,5`; empty = the allowed CPUs but loop.cpu"},

    {.path = "backend", .type = K_MAP, .doc = "the HAL backend and its calibration"},
    {.path = "backend.type",
     .type = K_ENUM,
     OFF(backend.type),
     .names = backend_names,
     .doc = "which hal/ backend drives the loop"},
    {.path = "backend.encoders", .type = K_SEQ, .doc = "hub encoders, joint 1 first"},
    {.path = "backend.encoders[].counts_per_rev",
     .type = K_NUM,
     ENC(counts_per_rev),
     .unit = "counts/rev",
     .lo = 0,
     .hi = 1e9,
     .flags = KF_LO_OPEN,
     .def = {2000, 2000},
     .doc = "counts per revolution after quadrature decoding"},
    {.path = "backend.encoders[].direction",
     .type = K_INT,
     ENC(direction),
     .unit = "-",
     .lo = -1,
     .hi = 1,
     .flags = KF_SIGN,
     .def = {1, 1},
     .doc = "sign of the count"},
    {.path = "backend.bridges", .type = K_SEQ, .doc = "strain-gauge bridges, joint 1 first"},
    {.path = "backend.bridges[].m_per_V",
     .type = K_NUM,
     BRIDGE(m_per_V),
     .unit = "m/V",
     .lo = -1,
     .hi = 1,
     .flags = KF_NONZERO,
     .def = {1e-3, 1e-3},
     .doc = "deflection at the gauge per bridge volt (after the amplifier)"},
    {.path = "backend.bridges[].offset_V",
     .type = K_NUM,
     BRIDGE(offset_V),
     .unit = "V",
     .lo = -10,
     .hi = 10,
     .doc = "bridge output at zero deflection"},
    {.path = "backend.dac", .type = K_SEQ, .doc = "motor command outputs, joint 1 first"},
    {.path = "backend.dac[].min_V",
     .type = K_NUM,
     DAC(min_V),
     .unit = "V",
     .lo = -10,
     .hi = 10,
     .def = {-10, -10},
     .doc = "lowest command; < max_V"},
    {.path = "backend.dac[].max_V",
     .type = K_NUM,
     DAC(max_V),
     .unit = "V",
     .lo = -10,
     .hi = 10,
     .def = {10, 10},
     .doc = "highest command"},
    {.path = "backend.sim", .type = K_MAP, .doc = "the simulated rig's true plant (hal/sim.c)"},
    {.path = "backend.sim.seed",
     .type = K_U64,
     SIM(seed),
     .unit = "-",
     .def = {1},
     .doc = "noise seed; a run is deterministic for a seed"},
    {.path = "backend.sim.modes_per_link",
     .type = K_INT,
     SIM(modes_per_link),
     .unit = "modes",
     .lo = 1,
     .hi = CFG_MODES_MAX,
     .def = {4},
     .doc = "plant modes per link"},
    {.path = "backend.sim.substeps",
     .type = K_INT,
     SIM(substeps),
     .unit = "steps/period",
     .lo = 0,
     .hi = 10000,
     .def = {0},
     .doc = "plant RK4 steps per loop period; 0 = the fewest with omega_max h <= 1, and at least twice the observer's"},
    {.path = "backend.sim.payload_mass_kg",
     .type = K_NUM,
     SIM(payload_mass_kg),
     .unit = "kg",
     .lo = 0,
     .hi = 100,
     .flags = KF_MINUS1,
     .def = {-1},
     .doc = "true payload mass"},
    {.path = "backend.sim.payload_inertia_kgm2",
     .type = K_NUM,
     SIM(payload_inertia_kgm2),
     .unit = "kg m^2",
     .lo = 0,
     .hi = 10,
     .flags = KF_MINUS1,
     .def = {-1},
     .doc = "true payload inertia"},
    {.path = "backend.sim.ei_scale",
     .type = K_NUM,
     SIM(ei_scale),
     .unit = "-",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {1},
     .doc = "true EI = rig EI * this"},
    {.path = "backend.sim.drive_gain_scale",
     .type = K_NUM,
     SIM(drive_gain_scale),
     .unit = "-",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {1},
     .doc = "true drive gain = rig gain * this"},
    {.path = "backend.sim.hub_viscous_Nms_per_rad",
     .type = K_PAIR,
     SIM(hub_viscous_Nms_per_rad),
     .unit = "N m s/rad",
     .lo = 0,
     .hi = 100,
     .doc = "the rig's own viscous hub friction, beyond the model's [joint 1, joint 2]"},
    {.path = "backend.sim.hub_coulomb_Nm",
     .type = K_PAIR,
     SIM(hub_coulomb_Nm),
     .unit = "N m",
     .lo = 0,
     .hi = 100,
     .doc = "extra true Coulomb friction [joint 1, joint 2]"},
    {.path = "backend.sim.amp_limit_V",
     .type = K_PAIR,
     SIM(amp_limit_V),
     .unit = "V",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {10, 10},
     .doc = "amplifier saturation [joint 1, joint 2]"},
    {.path = "backend.sim.dac_bits",
     .type = K_NUM,
     SIM(dac_bits),
     .unit = "bits",
     .lo = 1,
     .hi = 24,
     .flags = KF_INTEGRAL,
     .def = {16},
     .doc = "DAC resolution over the DAC range"},
    {.path = "backend.sim.adc_bits",
     .type = K_NUM,
     SIM(adc_bits),
     .unit = "bits",
     .lo = 1,
     .hi = 24,
     .flags = KF_INTEGRAL,
     .def = {16},
     .doc = "ADC resolution over +/- adc_range_V"},
    {.path = "backend.sim.adc_range_V",
     .type = K_NUM,
     SIM(adc_range_V),
     .unit = "V",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {10},
     .doc = "ADC input range +/-"},
    {.path = "backend.sim.gauge_factor",
     .type = K_NUM,
     SIM(gauge_factor),
     .unit = "-",
     .lo = 0,
     .hi = 10,
     .flags = KF_LO_OPEN,
     .def = {2.1},
     .doc = "strain gauge factor"},
    {.path = "backend.sim.excitation_V",
     .type = K_NUM,
     SIM(excitation_V),
     .unit = "V",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {5},
     .doc = "bridge excitation"},
    {.path = "backend.sim.amp_gain",
     .type = K_NUM,
     SIM(amp_gain),
     .unit = "V/V",
     .lo = 0,
     .hi = 1e6,
     .flags = KF_LO_OPEN,
     .def = {500},
     .doc = "bridge amplifier gain"},
    {.path = "backend.sim.noise_V",
     .type = K_NUM,
     SIM(noise_V),
     .unit = "V",
     .lo = 0,
     .hi = 10,
     .def = {1e-3},
     .doc = "RMS noise at the ADC input"},
    {.path = "backend.sim.fault_stall_after_s",
     .type = K_NUM,
     SIM(fault_stall_after_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .def = {0},
     .doc = "test fault: after this long every read blocks, a stuck loop for watchdog "
	    "tests; 0 = never"},
    {.path = "backend.sim.fault",
     .type = K_ENUM,
     SIM(fault),
     .names = sim_fault_names,
     .doc = "test fault switched on at fault_after_s and left on (overrun: one tick of 1.5 "
	    "periods); docs/faults.md"},
    {.path = "backend.sim.fault_after_s",
     .type = K_NUM,
     SIM(fault_after_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .def = {0},
     .doc = "when backend.sim.fault switches on, counted in periods from the backend's open"},
    {.path = "backend.comedi",
     .type = K_MAP,
     .doc = "a Comedi DAQ card (hal/comedi.c); defaults fit an NI PCI-6221 (ni_pcimio)"},
    {.path = "backend.comedi.device",
     .type = K_STR,
     CMD(device),
     .size = CFG_PATH_MAX,
     .flags = KF_NONEMPTY,
     .sdef = "/dev/comedi0",
     .doc = "the Comedi device file"},
    {.path = "backend.comedi.ai_subdevice",
     .type = K_INT,
     CMD(ai_subdevice),
     .unit = "-",
     .lo = -1,
     .hi = 255,
     .def = {-1},
     .doc = "bridge input subdevice; -1 = the first analogue-input subdevice"},
    {.path = "backend.comedi.ao_subdevice",
     .type = K_INT,
     CMD(ao_subdevice),
     .unit = "-",
     .lo = -1,
     .hi = 255,
     .def = {-1},
     .doc = "motor command subdevice; -1 = the first analogue-output subdevice"},
    {.path = "backend.comedi.ai_samples",
     .type = K_INT,
     CMD(ai_samples),
     .unit = "samples",
     .lo = 1,
     .hi = 16,
     .def = {2},
     .doc = "conversions per bridge per tick; above 1 the first (multiplexer settling) is "
	    "discarded and the rest averaged"},
    {.path = "backend.comedi.calibration",
     .type = K_STR,
     CMD(calibration),
     .size = CFG_PATH_MAX,
     .flags = KF_NONEMPTY,
     .sdef = "auto",
     .doc = "comedi_soft_calibrate file; `auto` = comedilib's default path for the board"},
    {.path = "backend.comedi.max_speed_rad_per_s",
     .type = K_NUM,
     CMD(max_speed_rad_per_s),
     .unit = "rad/s",
     .lo = 0,
     .hi = 1e5,
     .flags = KF_LO_OPEN,
     .def = {100},
     .doc = "an encoder step faster than this within one period is a fault"},
    {.path = "backend.comedi.ai", .type = K_SEQ, .doc = "bridge inputs, joint 1 first"},
    {.path = "backend.comedi.ai[].channel",
     .type = K_INT,
     CAI(channel),
     .unit = "-",
     .lo = 0,
     .hi = 255,
     .def = {0, 1},
     .doc = "analogue-input channel"},
    {.path = "backend.comedi.ai[].range_V",
     .type = K_NUM,
     CAI(range_V),
     .unit = "V",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {10, 10},
     .doc = "the smallest card range covering +/- this is used"},
    {.path = "backend.comedi.ai[].aref",
     .type = K_ENUM,
     CAI(aref),
     .names = aref_names,
     .def = {CFG_AREF_DIFF, CFG_AREF_DIFF},
     .doc = "analogue reference"},
    {.path = "backend.comedi.ao", .type = K_SEQ, .doc = "motor command outputs, joint 1 first"},
    {.path = "backend.comedi.ao[].channel",
     .type = K_INT,
     CAO(channel),
     .unit = "-",
     .lo = 0,
     .hi = 255,
     .def = {0, 1},
     .doc = "analogue-output channel"},
    {.path = "backend.comedi.ao[].range_V",
     .type = K_NUM,
     CAO(range_V),
     .unit = "V",
     .lo = 0,
     .hi = 100,
     .flags = KF_LO_OPEN,
     .def = {10, 10},
     .doc = "the smallest card range covering +/- this is used"},
    {.path = "backend.comedi.ao[].aref",
     .type = K_ENUM,
     CAO(aref),
     .names = aref_names,
     .def = {CFG_AREF_GROUND, CFG_AREF_GROUND},
     .doc = "analogue reference"},
    {.path = "backend.comedi.encoders",
     .type = K_SEQ,
     .doc = "quadrature encoders on the card's counters, joint 1 first"},
    {.path = "backend.comedi.encoders[].counting",
     .type = K_ENUM,
     CENC(counting),
     .names = counting_names,
     .doc = "quadrature decoding; `none` = no encoder, counts read 0 (cards without counters)"},
    {.path = "backend.comedi.encoders[].subdevice",
     .type = K_INT,
     CENC(subdevice),
     .unit = "-",
     .lo = -1,
     .hi = 255,
     .def = {-1, -1},
     .doc = "counter subdevice; -1 = the card's first counter for joint 1, second for joint 2"},
    {.path = "backend.comedi.encoders[].pfi_a",
     .type = K_INT,
     CENC(pfi_a),
     .unit = "-",
     .lo = -1,
     .hi = 63,
     .def = {8, 3},
     .doc = "PFI line of channel A (PCI-6221: CTR 0 SRC = PFI 8, CTR 1 SRC = PFI 3)"},
    {.path = "backend.comedi.encoders[].pfi_b",
     .type = K_INT,
     CENC(pfi_b),
     .unit = "-",
     .lo = -1,
     .hi = 63,
     .def = {10, 11},
     .doc = "PFI line of channel B (PCI-6221: CTR 0 AUX = PFI 10, CTR 1 AUX = PFI 11)"},
    {.path = "backend.comedi.encoders[].pfi_z",
     .type = K_INT,
     CENC(pfi_z),
     .unit = "-",
     .lo = -1,
     .hi = 63,
     .def = {-1, -1},
     .doc = "PFI line of the index Z (PCI-6221: CTR 0 GATE = PFI 9, CTR 1 GATE = PFI 4); "
	    "-1 = not used"},

    {.path = "backend.replay",
     .type = K_MAP,
     .doc = "a recording fed through the loop and the observer (hal/replay.c)"},
    {.path = "backend.replay.file",
     .type = K_PATH,
     REPLAY(file),
     .size = CFG_PATH_MAX,
     .doc = "the recording: a flexrig run.csv, or a CSV with a header line"},
    {.path = "backend.replay.theta1_column",
     .type = K_STR,
     REPLAY(col_theta[0]),
     .size = 64,
     .doc = "column of hub angle 1, rad; empty: a run.csv's own"},
    {.path = "backend.replay.theta2_column",
     .type = K_STR,
     REPLAY(col_theta[1]),
     .size = 64,
     .doc = "column of hub angle 2, rad; empty: a run.csv's own"},
    {.path = "backend.replay.deflection1_column",
     .type = K_STR,
     REPLAY(col_defl[0]),
     .size = 64,
     .doc = "column of gauge deflection of link 1, m; empty: a run.csv's own"},
    {.path = "backend.replay.deflection2_column",
     .type = K_STR,
     REPLAY(col_defl[1]),
     .size = 64,
     .doc = "column of gauge deflection of link 2, m; empty: a run.csv's own"},
    {.path = "backend.replay.command1_column",
     .type = K_STR,
     REPLAY(col_cmd[0]),
     .size = 64,
     .doc = "column of commanded volts of joint 1; empty: a run.csv's own, else the profile's"},
    {.path = "backend.replay.command2_column",
     .type = K_STR,
     REPLAY(col_cmd[1]),
     .size = 64,
     .doc = "column of commanded volts of joint 2; empty: a run.csv's own, else the profile's"},
    {.path = "backend.can",
     .type = K_MAP,
     .doc = "drives and sensors on a CAN bus (hal/can.c), SocketCAN"},
    {.path = "backend.can.interface",
     .type = K_STR,
     CAN(interface),
     .size = CFG_NAME_MAX,
     .flags = KF_NONEMPTY,
     .sdef = "can0",
     .doc = "network interface, at most 15 characters"},
    {.path = "backend.can.sync_id",
     .type = K_INT,
     CAN(sync_id),
     .unit = "-",
     .lo = -1,
     .hi = 0x1fffffff,
     .def = {128},
     .doc = "SYNC frame (no data) sent at the start of each tick; 128 = CANopen 0x080; -1 = none"},
    {.path = "backend.can.rx_timeout_ms",
     .type = K_NUM,
     CAN(rx_timeout_ms),
     .unit = "ms",
     .lo = 0,
     .hi = 10000,
     .flags = KF_LO_OPEN,
     .def = {5},
     .doc = "every sensor frame of a tick must arrive within this of the tick's start"},
    {.path = "backend.can.max_speed_rad_per_s",
     .type = K_NUM,
     CAN(max_speed_rad_per_s),
     .unit = "rad/s",
     .lo = 0,
     .hi = 1e5,
     .flags = KF_LO_OPEN,
     .def = {100},
     .doc = "an encoder step faster than this within one period is a fault"},
    {.path = "backend.can.encoders", .type = K_SEQ, .doc = "encoder frames, joint 1 first"},
    {.path = "backend.can.encoders[].id",
     .type = K_INT,
     CANSIG(encoders, id),
     .unit = "-",
     .lo = 0,
     .hi = 0x1fffffff,
     .def = {385, 385},
     .doc = "CAN ID (decimal); above 2047 a 29-bit extended frame"},
    {.path = "backend.can.encoders[].byte",
     .type = K_INT,
     CANSIG(encoders, byte),
     .unit = "-",
     .lo = 0,
     .hi = 7,
     .def = {0, 4},
     .doc = "first data byte of the value; it must fit in the 8 data bytes"},
    {.path = "backend.can.encoders[].format",
     .type = K_ENUM,
     CANSIG(encoders, format),
     .names = can_format_names,
     .def = {CFG_CAN_S32, CFG_CAN_S32},
     .doc = "raw integer type"},
    {.path = "backend.can.encoders[].order",
     .type = K_ENUM,
     CANSIG(encoders, order),
     .names = byte_order_names,
     .doc = "byte order of the raw integer"},
    {.path = "backend.can.encoders[].scale",
     .type = K_NUM,
     CANSIG(encoders, scale),
     .unit = "counts/LSB",
     .lo = -1e6,
     .hi = 1e6,
     .flags = KF_NONZERO,
     .def = {1, 1},
     .doc = "counts per raw LSB"},
    {.path = "backend.can.encoders[].offset",
     .type = K_NUM,
     CANSIG(encoders, offset),
     .unit = "counts",
     .lo = -1e9,
     .hi = 1e9,
     .doc = "physical = raw * scale + offset"},
    {.path = "backend.can.bridges", .type = K_SEQ, .doc = "strain-gauge frames, joint 1 first"},
    {.path = "backend.can.bridges[].id",
     .type = K_INT,
     CANSIG(bridges, id),
     .unit = "-",
     .lo = 0,
     .hi = 0x1fffffff,
     .def = {641, 641},
     .doc = "CAN ID (decimal); above 2047 a 29-bit extended frame"},
    {.path = "backend.can.bridges[].byte",
     .type = K_INT,
     CANSIG(bridges, byte),
     .unit = "-",
     .lo = 0,
     .hi = 7,
     .def = {0, 2},
     .doc = "first data byte of the value; it must fit in the 8 data bytes"},
    {.path = "backend.can.bridges[].format",
     .type = K_ENUM,
     CANSIG(bridges, format),
     .names = can_format_names,
     .def = {CFG_CAN_S16, CFG_CAN_S16},
     .doc = "raw integer type"},
    {.path = "backend.can.bridges[].order",
     .type = K_ENUM,
     CANSIG(bridges, order),
     .names = byte_order_names,
     .doc = "byte order of the raw integer"},
    {.path = "backend.can.bridges[].scale",
     .type = K_NUM,
     CANSIG(bridges, scale),
     .unit = "V/LSB",
     .lo = -1e6,
     .hi = 1e6,
     .flags = KF_NONZERO,
     .def = {3.0517578125e-4, 3.0517578125e-4},
     .doc = "volts per raw LSB (10 V / 32768)"},
    {.path = "backend.can.bridges[].offset",
     .type = K_NUM,
     CANSIG(bridges, offset),
     .unit = "V",
     .lo = -1e9,
     .hi = 1e9,
     .doc = "physical = raw * scale + offset"},
    {.path = "backend.can.dac", .type = K_SEQ, .doc = "motor command frames, joint 1 first"},
    {.path = "backend.can.dac[].id",
     .type = K_INT,
     CANSIG(dac, id),
     .unit = "-",
     .lo = 0,
     .hi = 0x1fffffff,
     .def = {513, 513},
     .doc = "CAN ID (decimal); above 2047 a 29-bit extended frame"},
    {.path = "backend.can.dac[].byte",
     .type = K_INT,
     CANSIG(dac, byte),
     .unit = "-",
     .lo = 0,
     .hi = 7,
     .def = {0, 2},
     .doc = "first data byte of the value; it must fit in the 8 data bytes"},
    {.path = "backend.can.dac[].format",
     .type = K_ENUM,
     CANSIG(dac, format),
     .names = can_format_names,
     .def = {CFG_CAN_S16, CFG_CAN_S16},
     .doc = "raw integer type"},
    {.path = "backend.can.dac[].order",
     .type = K_ENUM,
     CANSIG(dac, order),
     .names = byte_order_names,
     .doc = "byte order of the raw integer"},
    {.path = "backend.can.dac[].scale",
     .type = K_NUM,
     CANSIG(dac, scale),
     .unit = "V/LSB",
     .lo = -1e6,
     .hi = 1e6,
     .flags = KF_NONZERO,
     .def = {3.0517578125e-4, 3.0517578125e-4},
     .doc = "volts per raw LSB; commands saturate at the format's limits"},
    {.path = "backend.can.dac[].offset",
     .type = K_NUM,
     CANSIG(dac, offset),
     .unit = "V",
     .lo = -1e9,
     .hi = 1e9,
     .doc = "physical = raw * scale + offset"},

    {.path = "profile", .type = K_MAP, .doc = "motor commands; absent = both joints zero"},
    {.path = "profile.shaper",
     .type = K_MAP,
     .doc = "input shaping of both joints' profiles, designed at init from the observer "
	    "model's coupled modes (docs/shaping.md)"},
    {.path = "profile.shaper.type",
     .type = K_ENUM,
     OFF(shaper.type),
     .names = shaper_names,
     .doc = "none, or a ZV, ZVD or EI shaper rounded to the loop period; the move ends "
	    "later by the shaper's duration"},
    {.path = "profile.shaper.mode",
     .type = K_INT,
     OFF(shaper.mode),
     .unit = "-",
     .lo = 1,
     .hi = 2 * CFG_MODES_MAX,
     .def = {1},
     .doc = "which coupled flexible mode (`flexrig modes`), 1 = the lowest; at most 2 * "
	    "model.modes_per_link"},
    {.path = "profile.shaper.vtol",
     .type = K_NUM,
     OFF(shaper.vtol),
     .unit = "-",
     .lo = 0,
     .hi = 1,
     .flags = KF_LO_OPEN | KF_HI_OPEN,
     .def = {0.05},
     .doc = "EI: the residual vibration allowed at the design frequency (0.05 = 5 %)"},
    {.path = "profile.shaper.frequency_hz",
     .type = K_NUM,
     OFF(shaper.frequency_hz),
     .unit = "Hz",
     .lo = 0,
     .hi = 1e4,
     .def = {0},
     .doc = "design natural frequency; 0 = the mode's, from the model at "
	    "model.pose_theta2_rad"},
    {.path = "profile.shaper.damping_ratio",
     .type = K_NUM,
     OFF(shaper.damping_ratio),
     .unit = "-",
     .lo = -1,
     .hi = 1,
     .flags = KF_HI_OPEN,
     .def = {-1},
     .doc = "design damping ratio in [0, 1); -1 = the mode's, from the model"},
    {.path = "profile.joints",
     .type = K_SEQ,
     .flags = KF_REQ,
     .doc = "one profile per joint, joint 1 first"},
    {.path = "profile.joints[].type",
     .type = K_ENUM,
     PROF(kind),
     .names = kind_names,
     .flags = KF_REQ,
     .doc = "which keys below apply"},
    {.path = "profile.joints[].amplitude_V",
     .type = K_NUM,
     PROF(amplitude_V),
     .unit = "V",
     .lo = -10,
     .hi = 10,
     .flags = KF_REQ,
     .kinds = PK_BB,
     .doc = "+A from start_s to switch_s, -A to stop_s, then 0; +/-A within the DAC range"},
    {.path = "profile.joints[].start_s",
     .type = K_NUM,
     PROF(start_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .kinds = PK_BB | PK_SP,
     .doc = "bang-bang: start of the +A pulse; setpoints: start of the move"},
    {.path = "profile.joints[].switch_s",
     .type = K_NUM,
     PROF(switch_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .flags = KF_REQ,
     .kinds = PK_BB,
     .doc = "switch to -A; > start_s"},
    {.path = "profile.joints[].stop_s",
     .type = K_NUM,
     PROF(stop_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .flags = KF_REQ,
     .kinds = PK_BB,
     .doc = "back to 0 V; > switch_s"},
    {.path = "profile.joints[].points",
     .type = K_POINTS,
     PROF(points),
     .unit = "[s, V]",
     .lo = 0,
     .hi = 86400,
     .flags = KF_REQ,
     .kinds = PK_SEG,
     .doc = "2..64 points [t_s, V]; t_s in [0, 86400] strictly increasing, V within the DAC "
	    "range"},
    {.path = "profile.joints[].file",
     .type = K_PATH,
     PROF(csv_path),
     .size = CFG_PATH_MAX,
     .flags = KF_REQ | KF_NONEMPTY,
     .kinds = PK_CSV,
     .doc = "`time_s,volts` lines, relative to the YAML file; must be readable"},
    {.path = "profile.joints[].interp",
     .type = K_ENUM,
     PROF(interp),
     .names = interp_names,
     .kinds = PK_SEG | PK_CSV,
     .doc = "between points: linear, or hold the last value"},
    {.path = "profile.joints[].target_rad",
     .type = K_NUM,
     PROF(target_rad),
     .unit = "rad",
     .lo = -1e3,
     .hi = 1e3,
     .flags = KF_REQ,
     .kinds = PK_SP,
     .doc = "setpoint at the end of the move; within safety.theta_limit_rad"},
    {.path = "profile.joints[].move_s",
     .type = K_NUM,
     PROF(move_s),
     .unit = "s",
     .lo = 0,
     .hi = 86400,
     .flags = KF_REQ | KF_LO_OPEN,
     .kinds = PK_MOVE,
     .doc = "duration of the move from start_s to target_rad"},
    {.path = "profile.joints[].accel_fraction",
     .type = K_NUM,
     PROF(accel_fraction),
     .unit = "-",
     .lo = 0,
     .hi = 0.5,
     .flags = KF_LO_OPEN,
     .def = {0.25, 0.25},
     .kinds = PK(CFG_PROFILE_TRAPEZOID),
     .doc = "share of move_s spent accelerating, and again braking; 0.5 = a triangle"},

    {.path = "control",
     .type = K_MAP,
     .doc = "closed loop: a PID per joint inside the tick; absent = open loop"},
    {.path = "control.type",
     .type = K_ENUM,
     OFF(control.type),
     .names = control_names,
     .doc = "open: profiles are volts; pid: profiles are hub-angle setpoints"},
    {.path = "control.feedback",
     .type = K_ENUM,
     OFF(control.feedback),
     .names = feedback_names,
     .doc = "hub: the encoder angle; tip: it plus the observer's tip deflection / length"},
    {.path = "control.joints",
     .type = K_SEQ,
     .doc = "one controller per joint, joint 1 first"},
    {.path = "control.joints[].kp_V_per_rad",
     .type = K_NUM,
     SERVO(kp_V_per_rad),
     .unit = "V/rad",
     .lo = 0,
     .hi = 1e4,
     .doc = "proportional gain on setpoint - feedback; > 0 with control.type pid"},
    {.path = "control.joints[].ki_V_per_rad_s",
     .type = K_NUM,
     SERVO(ki_V_per_rad_s),
     .unit = "V/(rad s)",
     .lo = 0,
     .hi = 1e5,
     .doc = "integral gain; the integral stops while the output is limited (anti-windup)"},
    {.path = "control.joints[].kd_V_s_per_rad",
     .type = K_NUM,
     SERVO(kd_V_s_per_rad),
     .unit = "V s/rad",
     .lo = 0,
     .hi = 1e3,
     .doc = "derivative gain, on the feedback's rate (no kick on a setpoint step)"},
    {.path = "control.joints[].derivative_filter_s",
     .type = K_NUM,
     SERVO(derivative_filter_s),
     .unit = "s",
     .lo = 0,
     .hi = 10,
     .def = {0.01, 0.01},
     .doc = "time constant of the first-order filter on that rate; 0 = none"},
    {.path = "control.joints[].limit_V",
     .type = K_NUM,
     SERVO(limit_V),
     .unit = "V",
     .lo = 0,
     .hi = 10,
     .flags = KF_LO_OPEN,
     .def = {2, 2},
     .doc = "largest |output|; also bounded by the DAC range and safety.dac_limit_V"},
    {.path = "control.joints[].strain_gain_V_per_m",
     .type = K_NUM,
     SERVO(strain_gain_V_per_m),
     .unit = "V/m",
     .lo = -1e5,
     .hi = 1e5,
     .doc = "gauge deflection feedback for vibration damping: adds this * deflection; 0 = off"},

    {.path = "output", .type = K_MAP, .doc = "where runs are written"},
    {.path = "output.dir",
     .type = K_STR,
     OFF(output.dir),
     .size = CFG_PATH_MAX,
     .sdef = "runs",
     .doc = "parent directory of run directories"},

    {.path = "safety", .type = K_MAP, .doc = "the supervisor's limits: a violation trips the rig to 0 V"},
    {.path = "safety.theta_limit_rad",
     .type = K_PAIR,
     OFF(safety.theta_limit_rad),
     .unit = "rad",
     .lo = 0,
     .hi = 1e6,
     .flags = KF_LO_OPEN,
     .def = {100, 100},
     .doc = "largest |hub angle| [joint 1, joint 2] (theta2 relative to link 1)"},
    {.path = "safety.rate_limit_rad_per_s",
     .type = K_PAIR,
     OFF(safety.rate_limit_rad_per_s),
     .unit = "rad/s",
     .lo = 0,
     .hi = 1e4,
     .flags = KF_LO_OPEN,
     .def = {20, 40},
     .doc = "largest |hub rate| [joint 1, joint 2], from the encoders over 5 ticks"},
    {.path = "safety.deflection_limit_m",
     .type = K_PAIR,
     OFF(safety.deflection_limit_m),
     .unit = "m",
     .lo = 0,
     .hi = 10,
     .flags = KF_LO_OPEN,
     .def = {0.05, 0.05},
     .doc = "largest |deflection at the gauge| [link 1, link 2]"},
    {.path = "safety.dac_limit_V",
     .type = K_PAIR,
     OFF(safety.dac_limit_V),
     .unit = "V",
     .lo = 0,
     .hi = 10,
     .flags = KF_LO_OPEN,
     .def = {10, 10},
     .doc = "largest |command| a profile may ask for [joint 1, joint 2]"},
    {.path = "safety.encoder_jump_rad",
     .type = K_NUM,
     OFF(safety.encoder_jump_rad),
     .unit = "rad",
     .lo = 0,
     .hi = 1e3,
     .flags = KF_LO_OPEN,
     .def = {0.5},
     .doc = "a hub angle that moves more than this in one tick is an encoder fault"},
    {.path = "safety.max_consecutive_overruns",
     .type = K_INT,
     OFF(safety.max_consecutive_overruns),
     .unit = "ticks",
     .lo = 0,
     .hi = 1000000,
     .def = {3},
     .doc = "this many overruns in a row trip the rig; 0 = never"},
    {.path = "safety.stale_s",
     .type = K_NUM,
     OFF(safety.stale_s),
     .unit = "s",
     .lo = 0,
     .hi = 3600,
     .def = {0.5},
     .doc = "a bridge reading the same code, or an encoder not moving under command, this long trips; 0 = never"},
    {.path = "safety.stale_min_V",
     .type = K_NUM,
     OFF(safety.stale_min_V),
     .unit = "V",
     .lo = 0,
     .hi = 10,
     .def = {0.05},
     .doc = "an encoder counts as frozen only while its joint is commanded at least this"},

    {.path = "daemon", .type = K_MAP, .doc = "flexrigd in service mode"},
    {.path = "daemon.socket_path",
     .type = K_STR,
     OFF(daemon.socket_path),
     .size = sizeof(((struct cfg *)0)->daemon.socket_path),
     .sdef = "/run/flexrig/flexrigd.sock",
     .doc = "the control socket (flexrigd --socket overrides it)"},
    {.path = "daemon.group",
     .type = K_STR,
     OFF(daemon.group),
     .size = sizeof(((struct cfg *)0)->daemon.group),
     .sdef = "flexrig",
     .doc = "group whose members may start, stop and reset (others may only read)"},
};

#define N_KEYS ((int)ARRAY_SIZE(keys))

/* ---------------------------------------------------------------------- */
/* Table helpers                                                          */
/* ---------------------------------------------------------------------- */

static int key_find(const char *pattern)
{
	for (int k = 0; k < N_KEYS; k++)
		if (!strcmp(keys[k].path, pattern))
			return k;
	return -1;
}

/* Length of the pattern prefix of @path's parent: "rig.links[]" for "rig.links[].mass_kg". */
static size_t parent_len(const char *path)
{
	const char *dot = strrchr(path, '.');

	return dot ? (size_t)(dot - path) : 0;
}

static bool is_child_of(const struct key *k, const char *prefix)
{
	size_t n = parent_len(k->path);

	return n == strlen(prefix) && !memcmp(k->path, prefix, n);
}

static const char *leaf_name(const struct key *k)
{
	const char *dot = strrchr(k->path, '.');

	return dot ? dot + 1 : k->path;
}

static bool per_joint(const struct key *k)
{
	return strstr(k->path, "[]") != NULL;
}

static bool is_group(const struct key *k)
{
	return k->type == K_MAP || k->type == K_SEQ;
}

static bool is_profile_key(const struct key *k)
{
	return !strncmp(k->path, "profile.joints[].", 17);
}

/* The group holding key @k, and which of its instances holds instance @idx; -1 = root. */
static int parent_key(int k, int idx, int *pidx)
{
	char p[KEYPATH_MAX];
	size_t n = parent_len(keys[k].path);

	*pidx = 0;
	if (!n)
		return -1;
	memcpy(p, keys[k].path, n);
	p[n] = '\0';
	if (n > 2 && !strcmp(p + n - 2, "[]")) {
		p[n - 2] = '\0';
		*pidx = idx;
	}
	return key_find(p);
}

/* "rig.links[].mass_kg", 1 -> "rig.links[1].mass_kg" */
static void inst_path(const struct key *k, int idx, char *buf, size_t len)
{
	const char *b = strstr(k->path, "[]");

	if (!b || k->type == K_SEQ)
		snprintf(buf, len, "%s", k->path);
	else
		snprintf(buf, len, "%.*s[%d]%s", (int)(b - k->path), k->path, idx, b + 2);
}

static void *field(struct cfg *c, const struct key *k, int idx)
{
	return (char *)c + k->off + (size_t)idx * k->stride;
}

static const void *cfield(const struct cfg *c, const struct key *k, int idx)
{
	return (const char *)c + k->off + (size_t)idx * k->stride;
}

static int n_names(const char *const *names)
{
	int n = 0;

	while (names[n])
		n++;
	return n;
}

/* Does key @k apply to joint @idx of @c (profile keys depend on the type)? */
static bool applies(const struct cfg *c, const struct key *k, int idx)
{
	return !k->kinds || (k->kinds & PK(c->profile[idx].kind));
}

/* Shortest "%g" that reads back to exactly @v, so cfg_print round-trips. */
static const char *fmt_num(double v, char *buf, size_t len)
{
	for (int prec = 15; prec <= 17; prec++) {
		snprintf(buf, len, "%.*g", prec, v);
		if (strtod(buf, NULL) == v)
			break;
	}
	return buf;
}

/*
 * The allowed values: "(0, 10] m", "+1 or -1", "[0, 100] kg, or -1 = same
 * as the rig", "consistent | paper".  @unit NULL leaves the unit out.
 */
static const char *range_str(const struct key *k, const char *unit, char *buf, size_t len)
{
	char lo[32], hi[32];

	if (k->type == K_ENUM) {
		size_t n = 0;

		buf[0] = '\0';
		for (int i = 0; k->names[i] && n < len; i++)
			n += snprintf(buf + n, len - n, "%s%s", i ? " | " : "", k->names[i]);
		return buf;
	}
	if (k->type == K_U64) {
		snprintf(buf, len, "integer >= 0");
		return buf;
	}
	if (k->flags & KF_SIGN) {
		snprintf(buf, len, "+1 or -1");
		return buf;
	}
	if (k->type != K_NUM && k->type != K_INT && k->type != K_PAIR) {
		buf[0] = '\0';
		return buf;
	}
	snprintf(buf, len, "%c%s, %s%c%s%s%s%s", (k->flags & KF_LO_OPEN) ? '(' : '[',
		 fmt_num(k->lo, lo, sizeof(lo)), fmt_num(k->hi, hi, sizeof(hi)),
		 (k->flags & KF_HI_OPEN) ? ')' : ']', unit && *unit ? " " : "", unit ? unit : "",
		 (k->flags & KF_NONZERO) ? ", not 0" : "",
		 (k->flags & KF_MINUS1) ? ", or -1 = same as the rig" : "");
	return buf;
}

static bool in_range(const struct key *k, double v)
{
	if (k->flags & KF_SIGN)
		return v == 1 || v == -1;
	if ((k->flags & KF_MINUS1) && v == -1)
		return true;
	if ((k->flags & KF_NONZERO) && v == 0)
		return false;
	if ((k->flags & KF_INTEGRAL) && v != floor(v))
		return false;
	if ((k->flags & KF_LO_OPEN) ? !(v > k->lo) : !(v >= k->lo))
		return false;
	if ((k->flags & KF_HI_OPEN) ? !(v < k->hi) : !(v <= k->hi))
		return false;
	return true;
}

static const char *unit_of(const struct key *k)
{
	return k->unit && strcmp(k->unit, "-") ? k->unit : "";
}

/* "must be in (0, 10] m, got -1"; @v NULL: got the text @s. */
static void range_msg(const struct key *k, const double *v, const char *s, char *buf, size_t len)
{
	char r[128], g[32];

	if (v)
		s = fmt_num(*v, g, sizeof(g));
	if (k->flags & KF_SIGN)
		snprintf(buf, len, "must be +1 or -1, got %s", s);
	else
		snprintf(buf, len, "must be %sin %s, got %s",
			 (k->flags & KF_INTEGRAL) ? "a whole number " : "",
			 range_str(k, unit_of(k), r, sizeof(r)), s);
}

/* Levenshtein distance, case-insensitive, on the first 63 characters. */
static int edit_distance(const char *a, const char *b)
{
	int d[64][64];
	int la = (int)strnlen(a, 63), lb = (int)strnlen(b, 63);

	for (int i = 0; i <= la; i++)
		d[i][0] = i;
	for (int j = 0; j <= lb; j++)
		d[0][j] = j;
	for (int i = 1; i <= la; i++) {
		for (int j = 1; j <= lb; j++) {
			int cost = (a[i - 1] | 0x20) != (b[j - 1] | 0x20);
			int m = d[i - 1][j - 1] + cost;

			if (d[i - 1][j] + 1 < m)
				m = d[i - 1][j] + 1;
			if (d[i][j - 1] + 1 < m)
				m = d[i][j - 1] + 1;
			d[i][j] = m;
		}
	}
	return d[la][lb];
}

static bool close_enough(const char *typed, const char *known, int d)
{
	int len = (int)strlen(known);

	return d <= 2 || d <= len / 3 || strstr(known, typed) == known;
}

/* The key under @prefix closest to @typed, or NULL if none is close. */
static const char *suggest_key(const char *prefix, const char *typed)
{
	const char *best = NULL;
	int best_d = INT_MAX;

	for (int k = 0; k < N_KEYS; k++) {
		int d;

		if (!is_child_of(&keys[k], prefix))
			continue;
		d = edit_distance(typed, leaf_name(&keys[k]));
		if (d < best_d && close_enough(typed, leaf_name(&keys[k]), d)) {
			best_d = d;
			best = leaf_name(&keys[k]);
		}
	}
	return best;
}

static const char *suggest_name(const char *const *names, const char *typed)
{
	const char *best = NULL;
	int best_d = INT_MAX;

	for (int i = 0; names[i]; i++) {
		int d = edit_distance(typed, names[i]);

		if (d < best_d && close_enough(typed, names[i], d)) {
			best_d = d;
			best = names[i];
		}
	}
	return best;
}

/* ---------------------------------------------------------------------- */
/* Load context and error reports                                         */
/* ---------------------------------------------------------------------- */

/* Where a value came from: a place in the file, or a --set. */
struct origin {
	bool seen;
	int line, col; /* 1-based; 0 = no place (cfg_validate) */
	int over;      /* index into the overrides, or -1 */
	int key, idx;  /* the key instance this origin belongs to */
};

struct ctx {
	struct cfg *c;
	const char *file;	/* as given, for messages */
	char dir[CFG_PATH_MAX]; /* the file's directory, absolute if possible */
	char cwd[CFG_PATH_MAX]; /* for --set file=... */
	const struct cfg_override *over;
	int n_over;
	yaml_document_t *doc;
	char *err;
	size_t errlen;
	struct origin root;
	struct origin org[ARRAY_SIZE(keys)][CFG_JOINTS];
	yaml_mark_t pt[CFG_JOINTS][CFG_SEGMENTS_MAX]; /* each point of a `points` key in the file */
};

static void ctx_init(struct ctx *x, struct cfg *c, const char *file, char *err, size_t errlen)
{
	memset(x, 0, sizeof(*x));
	x->c = c;
	x->file = file && *file ? file : "config";
	x->err = err;
	x->errlen = errlen;
	x->root.over = -1;
	x->root.key = -1;
	for (int k = 0; k < N_KEYS; k++)
		for (int i = 0; i < CFG_JOINTS; i++)
			x->org[k][i] = (struct origin){.over = -1, .key = k, .idx = i};
	if (errlen)
		err[0] = '\0';
}

static struct origin mark_origin(yaml_mark_t m, int k, int idx)
{
	return (struct origin){.seen = true,
			       .line = (int)m.line + 1,
			       .col = (int)m.column + 1,
			       .over = -1,
			       .key = k,
			       .idx = idx};
}

/*
 * The one place messages are formatted: "FILE:LINE:COL: PATH: msg",
 * "--set KEY=VALUE: [PATH: ]msg" or, with no place, "FILE: PATH: msg".
 * @path NULL is allowed for --set errors about the override's own key.
 */
__attribute__((format(printf, 4, 0))) static int
vreport(struct ctx *x, const struct origin *o, const char *path, const char *fmt, va_list ap)
{
	size_t n = 0;
	int w;

	if (!x->errlen)
		return -EINVAL;
	if (o && o->over >= 0)
		w = snprintf(x->err, x->errlen, "--set %s=%s: ", x->over[o->over].key,
			     x->over[o->over].value);
	else if (o && o->line > 0)
		w = snprintf(x->err, x->errlen, "%s:%d:%d: ", x->file, o->line, o->col);
	else
		w = snprintf(x->err, x->errlen, "%s: ", x->file);
	n = w > 0 ? (size_t)w : 0;
	if (path && n < x->errlen) {
		w = snprintf(x->err + n, x->errlen - n, "%s: ", path);
		n += w > 0 ? (size_t)w : 0;
	}
	if (n < x->errlen)
		vsnprintf(x->err + n, x->errlen - n, fmt, ap);
	return -EINVAL;
}

__attribute__((format(printf, 4, 5))) static int report(struct ctx *x, const struct origin *o,
							const char *path, const char *fmt, ...)
{
	va_list ap;
	int ret;

	va_start(ap, fmt);
	ret = vreport(x, o, path, fmt, ap);
	va_end(ap);
	return ret;
}

/* The origin of key instance (@k, @idx), or of its closest present ancestor. */
static const struct origin *locate(const struct ctx *x, int k, int idx)
{
	while (k >= 0) {
		int pidx;

		if (x->org[k][idx].seen)
			return &x->org[k][idx];
		k = parent_key(k, idx, &pidx);
		idx = pidx;
	}
	return x->root.seen ? &x->root : NULL;
}

/*
 * Report about key instance (@k, @idx) plus @sub (e.g. "[1]"), at @o or, if
 * NULL, where the key (or its closest ancestor) came from.  A --set about
 * its own key does not repeat the key.
 */
__attribute__((format(printf, 6, 7))) static int report_key(struct ctx *x, const struct origin *o,
							    int k, int idx, const char *sub,
							    const char *fmt, ...)
{
	char path[KEYPATH_MAX];
	bool own;
	va_list ap;
	int ret;

	if (!o)
		o = locate(x, k, idx);
	inst_path(&keys[k], idx, path, sizeof(path));
	if (sub)
		strncat(path, sub, sizeof(path) - strlen(path) - 1);
	own = o && o->over >= 0 && o->key == k && o->idx == idx && !sub;
	va_start(ap, fmt);
	ret = vreport(x, o, own ? NULL : path, fmt, ap);
	va_end(ap);
	return ret;
}

/* Mark (@k, @idx) and every absent ancestor as present, from @o. */
static void mark_present(struct ctx *x, int k, int idx, const struct origin *o)
{
	x->org[k][idx] = *o;
	x->org[k][idx].key = k;
	x->org[k][idx].idx = idx;
	for (;;) {
		int pidx;

		k = parent_key(k, idx, &pidx);
		idx = pidx;
		if (k < 0)
			break;
		if (!x->org[k][idx].seen) {
			x->org[k][idx] = *o;
			x->org[k][idx].key = k;
			x->org[k][idx].idx = idx;
		}
	}
	if (!x->root.seen)
		x->root = *o;
}

/* ---------------------------------------------------------------------- */
/* Scalars                                                                */
/* ---------------------------------------------------------------------- */

/* strtod over the whole string.  Return: 0, -EINVAL (not a number), -ERANGE. */
static int parse_double(const char *s, double *v)
{
	char *end;

	if (!*s || strchr(" \t\n\r\f\v", *s))
		return -EINVAL;
	errno = 0;
	*v = strtod(s, &end);
	if (*end)
		return -EINVAL;
	if (errno == ERANGE)
		return -ERANGE;
	return 0;
}

static const char *got(const char *s, bool plain, char *buf, size_t len)
{
	if (!*s && plain)
		snprintf(buf, len, "an empty value");
	else
		snprintf(buf, len, "%s'%.40s%s'", plain ? "" : "the quoted string ", s,
			 strlen(s) > 40 ? "..." : "");
	return buf;
}

/* One number for key @k at instance @idx (element @sub for K_PAIR), range-checked. */
static int apply_number(struct ctx *x, int k, int idx, const char *sub, const char *s, bool plain,
			const struct origin *o, double *dst)
{
	const struct key *kk = &keys[k];
	char g[64], msg[160];
	double v;
	int ret = plain ? parse_double(s, &v) : -EINVAL;

	if (ret == -ERANGE)
		return report_key(x, o, k, idx, sub, "number out of the range of a double: '%.40s'",
				  s);
	if (ret)
		return report_key(x, o, k, idx, sub, "expected a number, got %s",
				  got(s, plain, g, sizeof(g)));
	if (!isfinite(v))
		return report_key(x, o, k, idx, sub, "must be a finite number, got '%.40s'", s);
	if (!in_range(kk, v)) {
		range_msg(kk, &v, NULL, msg, sizeof(msg));
		return report_key(x, o, k, idx, sub, "%s", msg);
	}
	*dst = v;
	return 0;
}

/* A scalar for key @k, instance @idx, from the file or a --set. */
static int apply_scalar(struct ctx *x, int k, int idx, const char *s, bool plain,
			const struct origin *o)
{
	const struct key *kk = &keys[k];
	void *dst = field(x->c, kk, idx);
	char g[64], r[96], msg[160];

	switch (kk->type) {
	case K_NUM:
		return apply_number(x, k, idx, NULL, s, plain, o, dst);
	case K_INT: {
		char *end = NULL;
		long v = 0;
		double dv;

		if (plain && *s && !strchr(" \t\n\r\f\v", *s)) {
			errno = 0;
			v = strtol(s, &end, 10);
		}
		if (!end || *end)
			return report_key(x, o, k, idx, NULL, "expected an integer, got %s",
					  got(s, plain, g, sizeof(g)));
		dv = (double)v;
		if (errno == ERANGE || !in_range(kk, dv)) {
			range_msg(kk, errno == ERANGE ? NULL : &dv, s, msg, sizeof(msg));
			return report_key(x, o, k, idx, NULL, "%s", msg);
		}
		*(int *)dst = (int)v;
		return 0;
	}
	case K_U64: {
		char *end;
		unsigned long long v;

		if (!plain || !*s || *s < '0' || *s > '9')
			return report_key(x, o, k, idx, NULL,
					  "expected a non-negative integer, got %s",
					  got(s, plain, g, sizeof(g)));
		errno = 0;
		v = strtoull(s, &end, 10);
		if (*end)
			return report_key(x, o, k, idx, NULL,
					  "expected a non-negative integer, got %s",
					  got(s, plain, g, sizeof(g)));
		if (errno == ERANGE)
			return report_key(x, o, k, idx, NULL, "must be at most %" PRIu64 ", got %s",
					  UINT64_MAX, s);
		*(uint64_t *)dst = (uint64_t)v;
		return 0;
	}
	case K_ENUM:
		for (int i = 0; kk->names[i]; i++) {
			if (!strcmp(s, kk->names[i])) {
				*(int *)dst = i;
				return 0;
			}
		}
		{
			const char *near = suggest_name(kk->names, s);

			if (near)
				return report_key(x, o, k, idx, NULL,
						  "expected one of %s, got %s (did you mean %s?)",
						  range_str(kk, NULL, r, sizeof(r)),
						  got(s, plain, g, sizeof(g)), near);
			return report_key(x, o, k, idx, NULL, "expected one of %s, got %s",
					  range_str(kk, NULL, r, sizeof(r)),
					  got(s, plain, g, sizeof(g)));
		}
	case K_STR:
	case K_PATH: {
		size_t n = strlen(s);
		const char *base = o->over >= 0 ? x->cwd : x->dir;

		if ((kk->flags & KF_NONEMPTY) && !n)
			return report_key(x, o, k, idx, NULL, "must not be empty");
		/* whole buffer: equal configs are equal bytes (memcmp) */
		memset(dst, 0, kk->size);
		/* an empty path stays empty: "none given" */
		if (kk->type == K_PATH && n && s[0] != '/' && base[0]) {
			if (strlen(base) + 1 + n >= kk->size)
				return report_key(x, o, k, idx, NULL,
						  "path too long (at most %zu characters)",
						  kk->size - 1);
			snprintf(dst, kk->size, "%s/%s", base, s);
			return 0;
		}
		if (n >= kk->size)
			return report_key(x, o, k, idx, NULL, "too long (at most %zu characters)",
					  kk->size - 1);
		memcpy(dst, s, n + 1);
		return 0;
	}
	default:
		return report_key(x, o, k, idx, NULL, "internal error: not a scalar key");
	}
}

/* ---------------------------------------------------------------------- */
/* YAML nodes                                                             */
/* ---------------------------------------------------------------------- */

static const char *node_desc(const yaml_node_t *n, char *buf, size_t len)
{
	switch (n->type) {
	case YAML_SCALAR_NODE:
		return got((const char *)n->data.scalar.value,
			   n->data.scalar.style == YAML_PLAIN_SCALAR_STYLE, buf, len);
	case YAML_SEQUENCE_NODE:
		return "a sequence";
	case YAML_MAPPING_NODE:
		return "a mapping";
	default:
		return "nothing";
	}
}

static bool scalar_plain(const yaml_node_t *n)
{
	return n->data.scalar.style == YAML_PLAIN_SCALAR_STYLE;
}

static yaml_node_t *seq_item(struct ctx *x, yaml_node_t *seq, int i)
{
	return yaml_document_get_node(x->doc, seq->data.sequence.items.start[i]);
}

static int seq_len(const yaml_node_t *seq)
{
	return (int)(seq->data.sequence.items.top - seq->data.sequence.items.start);
}

/*
 * Check a profile's points: at least 2, at most CFG_SEGMENTS_MAX, finite,
 * times in range and strictly increasing.  Return: the index of the bad
 * point (or -1 when it is about the count) and a message, or -2 if fine.
 */
static int points_problem(const struct key *k, const struct cfg_profile *p, char *msg, size_t len)
{
	char a[32], b[32];

	if (p->n_points < 2 || p->n_points > CFG_SEGMENTS_MAX) {
		snprintf(msg, len, "expected 2..%d points [t_s, V], got %d", CFG_SEGMENTS_MAX,
			 p->n_points);
		return -1;
	}
	for (int i = 0; i < p->n_points; i++) {
		double t = p->points[i].t_s, v = p->points[i].volts;

		if (!isfinite(t) || !isfinite(v)) {
			snprintf(msg, len, "must be finite numbers");
			return i;
		}
		if (t < k->lo || t > k->hi) {
			snprintf(msg, len, "t_s must be in [%s, %s] s, got %s",
				 fmt_num(k->lo, a, sizeof(a)), fmt_num(k->hi, b, sizeof(b)),
				 fmt_num(t, a, sizeof(a)));
			return i;
		}
		if (i && !(t > p->points[i - 1].t_s)) {
			snprintf(msg, len,
				 "t_s must be greater than the previous point's (%s s), got %s",
				 fmt_num(p->points[i - 1].t_s, a, sizeof(a)),
				 fmt_num(t, b, sizeof(b)));
			return i;
		}
	}
	return -2;
}

static int apply_points(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	struct cfg_profile *p = &x->c->profile[idx];
	char g[64], sub[16], msg[160];
	int count, bad;

	if (n->type != YAML_SEQUENCE_NODE)
		return report_key(x, o, k, idx, NULL,
				  "expected a sequence of [t_s, V] points, got %s",
				  node_desc(n, g, sizeof(g)));
	count = seq_len(n);
	if (count < 2 || count > CFG_SEGMENTS_MAX)
		return report_key(x, o, k, idx, NULL, "expected 2..%d points [t_s, V], got %d",
				  CFG_SEGMENTS_MAX, count);
	for (int i = 0; i < count; i++) {
		yaml_node_t *pt = seq_item(x, n, i);
		struct origin po = o->over >= 0 ? *o : mark_origin(pt->start_mark, k, idx);
		double tv[2];

		snprintf(sub, sizeof(sub), "[%d]", i);
		if (pt->type != YAML_SEQUENCE_NODE)
			return report_key(x, &po, k, idx, sub, "expected a point [t_s, V], got %s",
					  node_desc(pt, g, sizeof(g)));
		if (seq_len(pt) != 2)
			return report_key(x, &po, k, idx, sub,
					  "expected a point [t_s, V], got %d entries", seq_len(pt));
		for (int j = 0; j < 2; j++) {
			yaml_node_t *e = seq_item(x, pt, j);
			struct origin eo = o->over >= 0 ? *o : mark_origin(e->start_mark, k, idx);

			if (e->type != YAML_SCALAR_NODE)
				return report_key(x, &eo, k, idx, sub, "expected a number, got %s",
						  node_desc(e, g, sizeof(g)));
			if (!scalar_plain(e) ||
			    parse_double((const char *)e->data.scalar.value, &tv[j]))
				return report_key(x, &eo, k, idx, sub, "expected a number, got %s",
						  node_desc(e, g, sizeof(g)));
			if (!isfinite(tv[j]))
				return report_key(x, &eo, k, idx, sub,
						  "must be a finite number, got '%s'",
						  (const char *)e->data.scalar.value);
		}
		p->points[i].t_s = tv[0];
		p->points[i].volts = tv[1];
		if (o->over < 0)
			x->pt[idx][i] = pt->start_mark;
	}
	p->n_points = count;
	bad = points_problem(&keys[k], p, msg, sizeof(msg));
	if (bad >= 0) {
		yaml_node_t *pt = seq_item(x, n, bad);
		struct origin po = o->over >= 0 ? *o : mark_origin(pt->start_mark, k, idx);

		snprintf(sub, sizeof(sub), "[%d]", bad);
		return report_key(x, &po, k, idx, sub, "%s", msg);
	}
	return 0;
}

static int apply_pair(struct ctx *x, int k, yaml_node_t *n, const struct origin *o)
{
	double *dst = field(x->c, &keys[k], 0);
	char g[64], sub[16];
	int ret;

	if (n->type != YAML_SEQUENCE_NODE)
		return report_key(x, o, k, 0, NULL,
				  "expected [joint 1, joint 2], a sequence of 2 numbers, got %s",
				  node_desc(n, g, sizeof(g)));
	if (seq_len(n) != CFG_JOINTS)
		return report_key(x, o, k, 0, NULL,
				  "expected [joint 1, joint 2], a sequence of 2 numbers, got %d "
				  "entries",
				  seq_len(n));
	for (int j = 0; j < CFG_JOINTS; j++) {
		yaml_node_t *e = seq_item(x, n, j);
		struct origin eo = o->over >= 0 ? *o : mark_origin(e->start_mark, k, 0);

		snprintf(sub, sizeof(sub), "[%d]", j);
		if (e->type != YAML_SCALAR_NODE)
			return report_key(x, &eo, k, 0, sub, "expected a number, got %s",
					  node_desc(e, g, sizeof(g)));
		ret = apply_number(x, k, 0, sub, (const char *)e->data.scalar.value,
				   scalar_plain(e), &eo, &dst[j]);
		if (ret)
			return ret;
	}
	return 0;
}

/* The value node @n of leaf key @k, instance @idx; @o is where it came from. */
static int apply_node(struct ctx *x, int k, int idx, yaml_node_t *n, const struct origin *o)
{
	const struct key *kk = &keys[k];
	char g[64];
	int ret;

	if (kk->type == K_PAIR)
		ret = apply_pair(x, k, n, o);
	else if (kk->type == K_POINTS)
		ret = apply_points(x, k, idx, n, o);
	else if (n->type != YAML_SCALAR_NODE)
		ret = report_key(x, o, k, idx, NULL, "expected %s, got %s",
				 kk->type == K_NUM    ? "a number"
				 : kk->type == K_INT  ? "an integer"
				 : kk->type == K_U64  ? "a non-negative integer"
				 : kk->type == K_ENUM ? "a name"
						      : "a string",
				 node_desc(n, g, sizeof(g)));
	else
		ret =
		    apply_scalar(x, k, idx, (const char *)n->data.scalar.value, scalar_plain(n), o);
	if (!ret)
		mark_present(x, k, idx, o);
	return ret;
}

static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath);

static int walk_seq(struct ctx *x, yaml_node_t *seq, int k, const char *ipath)
{
	char g[64], child[KEYPATH_MAX];
	struct origin o = mark_origin(seq->start_mark, k, 0);
	int n;

	if (seq->type != YAML_SEQUENCE_NODE)
		return report(x, &o, ipath,
			      "expected a sequence of %d mappings (joint 1 first), got %s",
			      CFG_JOINTS, node_desc(seq, g, sizeof(g)));
	n = seq_len(seq);
	if (n != CFG_JOINTS) {
		if (n > CFG_JOINTS)
			o = mark_origin(seq_item(x, seq, CFG_JOINTS)->start_mark, k, 0);
		return report(x, &o, ipath, "expected exactly %d entries (joint 1 first), got %d",
			      CFG_JOINTS, n);
	}
	for (int i = 0; i < n; i++) {
		int ret;

		if (snprintf(child, sizeof(child), "%s[%d]", ipath, i) >= (int)sizeof(child))
			return report(x, &o, ipath, "key path too long");
		ret = walk_map(x, seq_item(x, seq, i), k, i, child);
		if (ret)
			return ret;
	}
	return 0;
}

/* Mapping @map for group key @gk (-1 = the document), instance @idx. */
static int walk_map(struct ctx *x, yaml_node_t *map, int gk, int idx, const char *ipath)
{
	char prefix[KEYPATH_MAX], pattern[KEYPATH_MAX], child[KEYPATH_MAX], g[64];
	struct origin o = mark_origin(map->start_mark, gk, idx);
	const char *here = *ipath ? ipath : "(root)";
	yaml_node_pair_t *pairs, *p;

	if (map->type != YAML_MAPPING_NODE)
		return report(x, &o, here, "expected a mapping, got %s",
			      node_desc(map, g, sizeof(g)));
	if (gk < 0)
		x->root = o;
	else
		x->org[gk][idx] = o;
	if (gk < 0)
		prefix[0] = '\0';
	else
		snprintf(prefix, sizeof(prefix), "%s%s", keys[gk].path,
			 keys[gk].type == K_SEQ ? "[]" : "");

	pairs = map->data.mapping.pairs.start;
	for (p = pairs; p < map->data.mapping.pairs.top; p++) {
		yaml_node_t *kn = yaml_document_get_node(x->doc, p->key);
		yaml_node_t *vn = yaml_document_get_node(x->doc, p->value);
		struct origin ko = mark_origin(kn->start_mark, gk, idx);
		const char *name;
		int k, ret;

		if (kn->type != YAML_SCALAR_NODE)
			return report(x, &ko, here, "keys must be plain names, got %s",
				      node_desc(kn, g, sizeof(g)));
		name = (const char *)kn->data.scalar.value;
		snprintf(child, sizeof(child), "%s%s%s", ipath, gk < 0 ? "" : ".", name);
		for (yaml_node_pair_t *q = pairs; q < p; q++) {
			yaml_node_t *qn = yaml_document_get_node(x->doc, q->key);

			if (qn->type == YAML_SCALAR_NODE &&
			    !strcmp((char *)qn->data.scalar.value, name))
				return report(x, &ko, child, "duplicate key (first at %d:%d)",
					      (int)qn->start_mark.line + 1,
					      (int)qn->start_mark.column + 1);
		}
		snprintf(pattern, sizeof(pattern), "%s%s%s", prefix, gk < 0 ? "" : ".", name);
		k = key_find(pattern);
		if (k < 0 || strchr(name, '.') || strchr(name, '[')) {
			const char *near = suggest_key(prefix, name);
			bool odd =
			    !*name || name[strspn(name, "abcdefghijklmnopqrstuvwxyz"
							"ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")];

			/* a name with spaces or punctuation would garble "KEY: " */
			if (odd && near)
				return report(x, &ko, here,
					      "unknown key '%.60s' (did you mean %s?)", name, near);
			if (odd)
				return report(x, &ko, here, "unknown key '%.60s'", name);
			if (near)
				return report(x, &ko, child, "unknown key (did you mean %s?)",
					      near);
			return report(x, &ko, child, "unknown key");
		}
		if (keys[k].type == K_MAP)
			ret = walk_map(x, vn, k, 0, child);
		else if (keys[k].type == K_SEQ)
			ret = walk_seq(x, vn, k, child);
		else {
			struct origin vo = mark_origin(vn->start_mark, k, idx);

			ret = apply_node(x, k, per_joint(&keys[k]) ? idx : 0, vn, &vo);
		}
		if (ret)
			return ret;
	}
	return 0;
}

/* ---------------------------------------------------------------------- */
/* Syntax errors                                                          */
/* ---------------------------------------------------------------------- */

/*
 * The dotted path at which @file stops parsing, found by replaying it
 * through the event API: "rig.links[1]", or "(root)".
 */
static void syntax_path(const char *file, char *out, size_t len)
{
	struct frame {
		bool map, in_value;
		int idx;
		char key[64];
	} st[32];
	int depth = 0;
	yaml_parser_t p;
	yaml_event_t ev;
	FILE *f = fopen(file, "rb");
	size_t n = 0;

	snprintf(out, len, "(root)");
	if (!f)
		return;
	if (!yaml_parser_initialize(&p))
		goto err_close;
	yaml_parser_set_input_file(&p, f);
	for (;;) {
		yaml_event_type_t t;

		if (!yaml_parser_parse(&p, &ev))
			break;
		t = ev.type;
		if (t == YAML_SCALAR_EVENT || t == YAML_ALIAS_EVENT ||
		    t == YAML_MAPPING_END_EVENT || t == YAML_SEQUENCE_END_EVENT ||
		    t == YAML_MAPPING_START_EVENT || t == YAML_SEQUENCE_START_EVENT) {
			bool start =
			    t == YAML_MAPPING_START_EVENT || t == YAML_SEQUENCE_START_EVENT;
			bool end = t == YAML_MAPPING_END_EVENT || t == YAML_SEQUENCE_END_EVENT;

			if (end && depth > 0)
				depth--;
			if (!start && depth > 0) {
				/* a node completed inside the frame on top */
				struct frame *fr = &st[depth - 1];

				if (!fr->map) {
					fr->idx++;
				} else if (!fr->in_value) {
					fr->in_value = true;
					snprintf(fr->key, sizeof(fr->key), "%s",
						 t == YAML_SCALAR_EVENT
						     ? (const char *)ev.data.scalar.value
						     : "?");
				} else {
					fr->in_value = false;
				}
			}
			if (start && depth < (int)ARRAY_SIZE(st)) {
				st[depth] = (struct frame){.map = t == YAML_MAPPING_START_EVENT};
				depth++;
			}
		}
		yaml_event_delete(&ev);
		if (t == YAML_STREAM_END_EVENT)
			break;
	}
	out[0] = '\0';
	for (int d = 0; d < depth && n < len; d++) {
		int w = 0;

		if (st[d].map && st[d].in_value)
			w = snprintf(out + n, len - n, "%s%s", n ? "." : "", st[d].key);
		else if (!st[d].map)
			w = snprintf(out + n, len - n, "[%d]", st[d].idx);
		n += w > 0 ? (size_t)w : 0;
		if (!st[d].map || st[d].in_value)
			continue;
		break; /* between keys of this mapping: deeper frames are stale */
	}
	if (!out[0] || out[0] == '[') {
		char tail[KEYPATH_MAX];

		snprintf(tail, sizeof(tail), "%s", out);
		snprintf(out, len, "(root)%.*s", (int)(len > 7 ? len - 7 : 0), tail);
	}
	yaml_parser_delete(&p);
err_close:
	fclose(f);
}

/* Line and column (1-based) of byte @offset of @file. */
static void offset_mark(const char *file, size_t offset, int *line, int *col)
{
	FILE *f = fopen(file, "rb");
	int ch;

	*line = 1;
	*col = 1;
	if (!f)
		return;
	for (size_t i = 0; i < offset && (ch = fgetc(f)) != EOF; i++) {
		if (ch == '\n') {
			(*line)++;
			*col = 1;
		} else {
			(*col)++;
		}
	}
	fclose(f);
}

static int report_syntax(struct ctx *x, yaml_parser_t *p)
{
	struct origin o = {.seen = true, .over = -1};
	char path[KEYPATH_MAX];

	int read_errno = errno;

	/* libyaml's loader fails some allocations without setting an error */
	if (p->error == YAML_MEMORY_ERROR || p->error == YAML_NO_ERROR) {
		report(x, NULL, "(root)", "out of memory while parsing");
		return -ENOMEM;
	}
	/* its reader says "input error" when the read itself failed */
	if (p->error == YAML_READER_ERROR && p->problem && !strcmp(p->problem, "input error")) {
		report(x, NULL, "(root)", "cannot read: %s",
		       strerror(read_errno ? read_errno : EIO));
		return read_errno ? -read_errno : -EIO;
	}
	syntax_path(x->file, path, sizeof(path));
	if (p->error == YAML_READER_ERROR) {
		offset_mark(x->file, p->problem_offset, &o.line, &o.col);
		return report(x, &o, path, "syntax error: %s",
			      p->problem ? p->problem : "bad input");
	}
	o.line = (int)p->problem_mark.line + 1;
	o.col = (int)p->problem_mark.column + 1;
	if (p->context)
		return report(x, &o, path, "syntax error: %s (%s at %d:%d)",
			      p->problem ? p->problem : "?", p->context,
			      (int)p->context_mark.line + 1, (int)p->context_mark.column + 1);
	return report(x, &o, path, "syntax error: %s", p->problem ? p->problem : "?");
}

/* ---------------------------------------------------------------------- */
/* Overrides                                                              */
/* ---------------------------------------------------------------------- */

/* A --set value for a K_PAIR or K_POINTS key is a YAML flow sequence. */
static int apply_yaml_value(struct ctx *x, int k, int idx, const char *value,
			    const struct origin *o)
{
	yaml_parser_t p;
	yaml_document_t doc;
	yaml_document_t *saved = x->doc;
	yaml_node_t *root;
	int ret;

	if (!yaml_parser_initialize(&p))
		return report(x, o, NULL, "out of memory");
	yaml_parser_set_input_string(&p, (const unsigned char *)value, strlen(value));
	if (!yaml_parser_load(&p, &doc)) {
		ret = report(x, o, NULL, "syntax error at column %d: %s",
			     (int)p.problem_mark.column + 1, p.problem ? p.problem : "?");
		goto err_parser;
	}
	x->doc = &doc;
	root = yaml_document_get_root_node(&doc);
	if (!root)
		ret = report_key(x, o, k, idx, NULL, "expected a sequence, got an empty value");
	else
		ret = apply_node(x, k, idx, root, o);
	x->doc = saved;
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&p);
	return ret;
}

/*
 * Resolve a dotted key, "rig.links.1.mass_kg" or "rig.links[1].mass_kg",
 * to table key *@k, joint *@idx and, for one element of a [j1, j2] key,
 * *@elem (else -1); *@shown gets the path as typed, normalised.  Groups
 * (mappings) are refused.  Return: 0, or -EINVAL with the reason in @msg.
 */
static int resolve_key(const char *key, int *kp, int *idxp, int *elemp, char *shown,
		       size_t shownlen, char *msg, size_t msglen)
{
	char norm[KEYPATH_MAX], pattern[KEYPATH_MAX] = "";
	char *save, *seg;
	int k = -1, idx = 0, elem = -1;
	bool want_index = false;

	shown[0] = '\0';
	if (strlen(key) >= sizeof(norm)) {
		snprintf(msg, msglen, "key too long");
		return -EINVAL;
	}
	/* rig.links[1].mass_kg -> rig.links.1.mass_kg */
	{
		size_t n = 0;

		for (const char *s = key; *s; s++)
			if (*s != ']')
				norm[n++] = *s == '[' ? '.' : *s;
		norm[n] = '\0';
	}
	for (seg = strtok_r(norm, ".", &save); seg; seg = strtok_r(NULL, ".", &save)) {
		size_t pl = strlen(pattern), sl = strlen(shown);

		if (want_index || (k >= 0 && keys[k].type == K_PAIR)) {
			char *end;
			long v = strtol(seg, &end, 10);

			if (!*seg || *end || v < 0 || v >= CFG_JOINTS) {
				snprintf(msg, msglen,
					 "expected a joint index 0 or 1 after %s, got '%s'", shown,
					 seg);
				return -EINVAL;
			}
			if (want_index) {
				snprintf(pattern + pl, sizeof(pattern) - pl, "[]");
				idx = (int)v;
				want_index = false;
			} else if (elem >= 0) {
				snprintf(msg, msglen, "%s is a single number", shown);
				return -EINVAL;
			} else {
				elem = (int)v;
			}
			snprintf(shown + sl, shownlen - sl, "[%ld]", v);
			continue;
		}
		if (k >= 0 && !is_group(&keys[k])) {
			snprintf(msg, msglen, "%s is a value, it has no key '%s'", shown, seg);
			return -EINVAL;
		}
		{
			char prefix[KEYPATH_MAX], before[KEYPATH_MAX];

			snprintf(prefix, sizeof(prefix), "%s", pattern);
			snprintf(before, sizeof(before), "%s", shown);
			snprintf(pattern + pl, sizeof(pattern) - pl, "%s%s", pl ? "." : "", seg);
			snprintf(shown + sl, shownlen - sl, "%s%s", sl ? "." : "", seg);
			k = key_find(pattern);
			if (k < 0) {
				const char *near = suggest_key(prefix, seg);

				if (near)
					snprintf(msg, msglen, "unknown key %s (did you mean %s%s%s?)",
						 shown, before, sl ? "." : "", near);
				else
					snprintf(msg, msglen, "unknown key %s", shown);
				return -EINVAL;
			}
		}
		want_index = keys[k].type == K_SEQ;
	}
	if (k < 0) {
		snprintf(msg, msglen, "empty key");
		return -EINVAL;
	}
	if (want_index) {
		snprintf(msg, msglen, "%s needs a joint index, e.g. %s.0.<key>", shown, shown);
		return -EINVAL;
	}
	if (keys[k].type == K_MAP) {
		snprintf(msg, msglen, "%s is a mapping; set one of its keys", shown);
		return -EINVAL;
	}
	*kp = k;
	*idxp = idx;
	*elemp = elem;
	return 0;
}

/* Apply --set number @i: "rig.links.1.mass_kg" or "rig.links[1].mass_kg". */
static int apply_override(struct ctx *x, int i)
{
	const struct cfg_override *ov = &x->over[i];
	struct origin o = {.seen = true, .over = i};
	char shown[KEYPATH_MAX], msg[2 * KEYPATH_MAX + 64];
	int k, idx, elem;

	if (!ov->key || !ov->value)
		return report(x, &o, NULL, "missing key or value");
	if (resolve_key(ov->key, &k, &idx, &elem, shown, sizeof(shown), msg, sizeof(msg)))
		return report(x, &o, NULL, "%s", msg);
	o.key = k;
	o.idx = idx;
	if (keys[k].type == K_PAIR && elem >= 0) {
		double *dst = field(x->c, &keys[k], 0);
		char sub[16];
		int ret;

		snprintf(sub, sizeof(sub), "[%d]", elem);
		ret = apply_number(x, k, 0, sub, ov->value, true, &o, &dst[elem]);
		if (!ret)
			mark_present(x, k, 0, &o);
		return ret;
	}
	if (keys[k].type == K_PAIR || keys[k].type == K_POINTS)
		return apply_yaml_value(x, k, idx, ov->value, &o);
	{
		int ret = apply_scalar(x, k, idx, ov->value, true, &o);

		if (!ret)
			mark_present(x, k, idx, &o);
		return ret;
	}
}

/* ---------------------------------------------------------------------- */
/* Presence checks: keys of the wrong profile type, missing required keys */
/* ---------------------------------------------------------------------- */

static void kinds_str(unsigned kinds, char *buf, size_t len)
{
	size_t n = 0;

	buf[0] = '\0';
	for (int i = 0; kind_names[i] && n < len; i++)
		if (kinds & PK(i))
			n += snprintf(buf + n, len - n, "%s%s", n ? ", " : "", kind_names[i]);
}

/* Key @k, instance @idx, back to its default (from the table). */
static void set_default(struct cfg *c, const struct key *k, int idx)
{
	void *p = field(c, k, idx);

	switch (k->type) {
	case K_NUM:
		*(double *)p = k->def[idx];
		break;
	case K_INT:
	case K_ENUM:
		*(int *)p = (int)k->def[idx];
		break;
	case K_U64:
		*(uint64_t *)p = (uint64_t)k->def[idx];
		break;
	case K_PAIR:
		for (int j = 0; j < CFG_JOINTS; j++)
			((double *)p)[j] = k->def[j];
		break;
	case K_STR:
	case K_PATH:
		memset(p, 0, k->size);
		if (k->sdef)
			snprintf(p, k->size, "%s", k->sdef);
		break;
	case K_POINTS:
		memset(c->profile[idx].points, 0, sizeof(c->profile[idx].points));
		c->profile[idx].n_points = 0;
		break;
	default:
		break;
	}
}

static int check_presence(struct ctx *x)
{
	int type_k = key_find("profile.joints[].type");
	char kinds[64];

	for (int k = 0; k < N_KEYS; k++) {
		const struct key *kk = &keys[k];

		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			if (!x->org[k][i].seen || applies(x->c, kk, i))
				continue;
			if (x->org[type_k][i].over >= 0 && x->org[k][i].over < 0) {
				/* `--set ...type=` replaces the file's profile: drop its keys */
				set_default(x->c, kk, i);
				x->org[k][i].seen = false;
				continue;
			}
			kinds_str(kk->kinds, kinds, sizeof(kinds));
			return report_key(x, &x->org[k][i], k, i, NULL,
					  "not valid for type '%s' (only for %s)",
					  kind_names[x->c->profile[i].kind], kinds);
		}
	}
	for (int k = 0; k < N_KEYS; k++) {
		const struct key *kk = &keys[k];

		if (!(kk->flags & KF_REQ))
			continue;
		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			int pidx, pk = parent_key(k, i, &pidx);
			const struct origin *po = pk < 0 ? &x->root : &x->org[pk][pidx];

			/*
			 * A file's sequence always has both entries; a --set may
			 * bring in just one joint, the other keeps its defaults.
			 */
			if (x->org[k][i].seen || (kk->type == K_SEQ && x->org[k][1].seen) ||
			    !applies(x->c, kk, i))
				continue;
			if (pk >= 0 && !po->seen)
				continue; /* the parent is absent: checked as a key itself */
			if (kk->kinds && x->org[type_k][i].over >= 0)
				po = &x->org[type_k][i]; /* the --set that chose the type */
			if (kk->kinds)
				return report_key(x, po, k, i, NULL,
						  "missing required key (for type '%s')",
						  kind_names[x->c->profile[i].kind]);
			return report_key(x, po, k, i, NULL, "missing required key");
		}
	}
	return 0;
}

/* ---------------------------------------------------------------------- */
/* Validation                                                             */
/* ---------------------------------------------------------------------- */

/* Where point @i of joint @j's `points` came from, if the file said so; else NULL. */
static const struct origin *point_origin(const struct ctx *x, int k, int j, int i,
					 struct origin *buf)
{
	const struct origin *o = &x->org[k][j];

	if (!o->seen || o->over >= 0 || i < 0 || i >= CFG_SEGMENTS_MAX || !o->line)
		return NULL;
	*buf = mark_origin(x->pt[j][i], k, j);
	return buf;
}

static int validate_key(struct ctx *x, const struct cfg *c, int k, int idx)
{
	const struct key *kk = &keys[k];
	const void *p = cfield(c, kk, idx);
	char msg[192], sub[16];
	double v;

	switch (kk->type) {
	case K_NUM:
	case K_INT:
		v = kk->type == K_NUM ? *(const double *)p : *(const int *)p;
		if (!in_range(kk, v)) {
			range_msg(kk, &v, NULL, msg, sizeof(msg));
			return report_key(x, NULL, k, idx, NULL, "%s", msg);
		}
		return 0;
	case K_PAIR:
		for (int j = 0; j < CFG_JOINTS; j++) {
			v = ((const double *)p)[j];
			if (!in_range(kk, v)) {
				range_msg(kk, &v, NULL, msg, sizeof(msg));
				snprintf(sub, sizeof(sub), "[%d]", j);
				return report_key(x, NULL, k, idx, sub, "%s", msg);
			}
		}
		return 0;
	case K_ENUM: {
		int e = *(const int *)p;

		if (e < 0 || e >= n_names(kk->names))
			return report_key(x, NULL, k, idx, NULL, "invalid value %d", e);
		return 0;
	}
	case K_STR:
	case K_PATH: {
		const char *s = p;
		size_t n = strnlen(s, kk->size);

		if (n == kk->size)
			return report_key(x, NULL, k, idx, NULL, "not terminated");
		if ((kk->flags & KF_NONEMPTY) && !n)
			return report_key(x, NULL, k, idx, NULL, "must not be empty");
		for (size_t i = 0; i < n; i++)
			if ((unsigned char)s[i] < 0x20)
				return report_key(x, NULL, k, idx, NULL,
						  "must not contain control characters");
		return 0;
	}
	case K_POINTS: {
		int bad = points_problem(kk, &c->profile[idx], msg, sizeof(msg));

		if (bad == -1)
			return report_key(x, NULL, k, idx, NULL, "%s", msg);
		if (bad >= 0) {
			struct origin po;

			snprintf(sub, sizeof(sub), "[%d]", bad);
			return report_key(x, point_origin(x, k, idx, bad, &po), k, idx, sub, "%s",
					  msg);
		}
		return 0;
	}
	default:
		return 0;
	}
}

__attribute__((format(printf, 5, 6))) static int vfail(struct ctx *x, const char *pattern, int idx,
						       const char *sub, const char *fmt, ...)
{
	int k = key_find(pattern);
	char msg[CFG_ERR_MAX];
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(msg, sizeof(msg), fmt, ap);
	va_end(ap);
	return report_key(x, NULL, k, idx, sub, "%s", msg);
}

/* Volts a joint's profile commands must fit in its DAC range. */
static int check_volts(struct ctx *x, const struct cfg *c, int j)
{
	const struct cfg_profile *p = &c->profile[j];
	const struct cfg_dac *d = &c->backend.dac[j];
	char a[32], b[32], v[32];

	if (p->kind == CFG_PROFILE_BANGBANG) {
		double amp = fabs(p->amplitude_V);

		if (-amp < d->min_V || amp > d->max_V)
			return vfail(x, "profile.joints[].amplitude_V", j, NULL,
				     "+/-%s V must lie within backend.dac[%d] [min_V, max_V] = "
				     "[%s, %s] V",
				     fmt_num(amp, v, sizeof(v)), j, fmt_num(d->min_V, a, sizeof(a)),
				     fmt_num(d->max_V, b, sizeof(b)));
	}
	if (p->kind == CFG_PROFILE_SEGMENTS) {
		for (int i = 0; i < p->n_points; i++) {
			double volts = p->points[i].volts;
			char sub[16];

			snprintf(sub, sizeof(sub), "[%d]", i);
			if (volts < d->min_V || volts > d->max_V) {
				int k = key_find("profile.joints[].points");
				struct origin po;

				return report_key(
				    x, point_origin(x, k, j, i, &po), k, j, sub,
				    "%s V is outside backend.dac[%d] [min_V, max_V] = "
				    "[%s, %s] V",
				    fmt_num(volts, v, sizeof(v)), j,
				    fmt_num(d->min_V, a, sizeof(a)),
				    fmt_num(d->max_V, b, sizeof(b)));
			}
		}
	}
	return 0;
}

static bool is_setpoint_kind(enum cfg_profile_kind k)
{
	return k == CFG_PROFILE_STEP || k == CFG_PROFILE_TRAPEZOID || k == CFG_PROFILE_MINJERK;
}

/* Open loop a profile is volts, closed loop a setpoint: the two must agree. */
static int check_control(struct ctx *x, const struct cfg *c, int j)
{
	const struct cfg_profile *p = &c->profile[j];
	const struct cfg_servo *sv = &c->control.joints[j];
	char a[32], b[32];

	if (c->control.type == CFG_CONTROL_OPEN) {
		if (is_setpoint_kind(p->kind))
			return vfail(x, "profile.joints[].type", j, NULL,
				     "%s is a hub-angle setpoint: it needs control.type pid "
				     "(open loop takes bang-bang, segments or csv volts)",
				     kind_names[p->kind]);
		return 0;
	}
	if (p->kind != CFG_PROFILE_ZERO && !is_setpoint_kind(p->kind))
		return vfail(x, "profile.joints[].type", j, NULL,
			     "%s commands volts, but with control.type pid a profile is the "
			     "hub-angle setpoint: use step, trapezoid, min-jerk or zero (hold)",
			     kind_names[p->kind]);
	if (!(sv->kp_V_per_rad > 0))
		return vfail(x, "control.joints[].kp_V_per_rad", j, NULL,
			     "must be greater than 0 with control.type pid, got %s",
			     fmt_num(sv->kp_V_per_rad, a, sizeof(a)));
	if (is_setpoint_kind(p->kind) && !(fabs(p->target_rad) < c->safety.theta_limit_rad[j]))
		return vfail(x, "profile.joints[].target_rad", j, NULL,
			     "%s rad is not inside safety.theta_limit_rad[%d] = +/-%s rad",
			     fmt_num(p->target_rad, a, sizeof(a)), j,
			     fmt_num(c->safety.theta_limit_rad[j], b, sizeof(b)));
	return 0;
}

/* The shaper's fields that need no model (daemon/shaping.c checks the rest). */
static int check_shaper(struct ctx *x, const struct cfg *c)
{
	const struct cfg_shaper *sh = &c->shaper;
	char a[32];

	if (sh->type == CFG_SHAPER_NONE)
		return 0;
	if (sh->mode > 2 * c->model.modes_per_link)
		return vfail(x, "profile.shaper.mode", 0, NULL,
			     "the model has %d coupled flexible modes (2 * model.modes_per_link = "
			     "%d), got mode %d",
			     2 * c->model.modes_per_link, c->model.modes_per_link, sh->mode);
	if (sh->damping_ratio < 0 && sh->damping_ratio != -1)
		return vfail(x, "profile.shaper.damping_ratio", 0, NULL,
			     "must be in [0, 1), or -1 = the model's, got %s",
			     fmt_num(sh->damping_ratio, a, sizeof(a)));
	if (sh->frequency_hz > 0 && !(sh->frequency_hz * 2 * c->loop.period_ms * 1e-3 < 1))
		return vfail(x, "profile.shaper.frequency_hz", 0, NULL,
			     "must be below the loop's Nyquist frequency (%s Hz), got %s",
			     fmt_num(500 / c->loop.period_ms, a, sizeof(a)),
			     fmt_num(sh->frequency_hz, a, sizeof(a)));
	return 0;
}

/*
 * loop.other_cpus is a CPU list without loop.cpu.  Whether the CPUs exist
 * and the process may use them is the daemon's check, at start: a file
 * checked on one machine runs on another.
 */
static int check_cpus(struct ctx *x, const struct cfg *c)
{
	cpu_set_t set;

	if (cfg_cpu_list_parse(c->loop.other_cpus, &set))
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "must be a CPU list such as 0-2,5 (CPUs below %d), got '%s'",
			     CPU_SETSIZE, c->loop.other_cpus);
	if (c->loop.other_cpus[0] && c->loop.cpu < 0)
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "takes effect with loop.cpu only: set loop.cpu too, or leave "
			     "this empty");
	if (c->loop.other_cpus[0] && CPU_COUNT(&set) == 0)
		return vfail(x, "loop.other_cpus", 0, NULL, "names no CPU");
	if (c->loop.cpu >= 0 && CPU_ISSET(c->loop.cpu, &set))
		return vfail(x, "loop.other_cpus", 0, NULL,
			     "must not contain loop.cpu (%d): that CPU is the RT thread's alone, "
			     "got '%s'",
			     c->loop.cpu, c->loop.other_cpus);
	return 0;
}

static int check_cross(struct ctx *x, const struct cfg *c)
{
	char a[32], b[32];
	int ret;

	for (int j = 0; j < CFG_JOINTS; j++) {
		const struct cfg_link *l = &c->rig.links[j];
		const struct cfg_dac *d = &c->backend.dac[j];
		const struct cfg_profile *p = &c->profile[j];

		if (!(l->gauge_position_m < l->length_m))
			return vfail(x, "rig.links[].gauge_position_m", j, NULL,
				     "must be less than length_m (%s m), got %s",
				     fmt_num(l->length_m, a, sizeof(a)),
				     fmt_num(l->gauge_position_m, b, sizeof(b)));
		if (!(d->min_V < d->max_V))
			return vfail(x, "backend.dac[].max_V", j, NULL,
				     "must be greater than min_V (%s V), got %s",
				     fmt_num(d->min_V, a, sizeof(a)),
				     fmt_num(d->max_V, b, sizeof(b)));
		if (p->kind == CFG_PROFILE_BANGBANG) {
			if (!(p->start_s < p->switch_s))
				return vfail(x, "profile.joints[].switch_s", j, NULL,
					     "must be greater than start_s (%s s), got %s",
					     fmt_num(p->start_s, a, sizeof(a)),
					     fmt_num(p->switch_s, b, sizeof(b)));
			if (!(p->switch_s < p->stop_s))
				return vfail(x, "profile.joints[].stop_s", j, NULL,
					     "must be greater than switch_s (%s s), got %s",
					     fmt_num(p->switch_s, a, sizeof(a)),
					     fmt_num(p->stop_s, b, sizeof(b)));
		}
		ret = check_volts(x, c, j);
		if (ret)
			return ret;
		ret = check_control(x, c, j);
		if (ret)
			return ret;
		if (p->kind == CFG_PROFILE_CSV) {
			struct stat st;

			if (stat(p->csv_path, &st) || access(p->csv_path, R_OK))
				return vfail(x, "profile.joints[].file", j, NULL,
					     "cannot read '%s': %s", p->csv_path, strerror(errno));
			if (!S_ISREG(st.st_mode))
				return vfail(x, "profile.joints[].file", j, NULL,
					     "'%s' is not a regular file", p->csv_path);
		}
	}
	ret = check_shaper(x, c);
	if (ret)
		return ret;
	if (c->loop.duration_s * 1e3 < c->loop.period_ms)
		return vfail(x, "loop.duration_s", 0, NULL,
			     "must be at least one loop period (%s ms), got %s",
			     fmt_num(c->loop.period_ms, a, sizeof(a)),
			     fmt_num(c->loop.duration_s, b, sizeof(b)));
	if (strchr(c->name, '/'))
		return vfail(x, "name", 0, NULL, "must not contain '/', got '%s'", c->name);
	return check_cpus(x, c);
}

static int validate(struct ctx *x, const struct cfg *c)
{
	int ret;

	for (int k = 0; k < N_KEYS; k++) {
		const struct key *kk = &keys[k];

		if (is_group(kk))
			continue;
		for (int i = 0; i < (per_joint(kk) ? CFG_JOINTS : 1); i++) {
			if (!applies(c, kk, i))
				continue;
			ret = validate_key(x, c, k, i);
			if (ret)
				return ret;
		}
	}
	return check_cross(x, c);
}

/* ---------------------------------------------------------------------- */
/* Public: defaults, load, validate                                       */
/* ---------------------------------------------------------------------- */

int cfg_cpu_list_parse(const char *s, cpu_set_t *set)
{
	CPU_ZERO(set);
	while (*s) {
		char *end;
		long lo, hi;

		while (*s == ' ')
			s++;
		if (*s < '0' || *s > '9')
			return -EINVAL;
		lo = hi = strtol(s, &end, 10);
		if (*end == '-') {
			s = end + 1;
			if (*s < '0' || *s > '9')
				return -EINVAL;
			hi = strtol(s, &end, 10);
		}
		if (lo > hi || hi >= CPU_SETSIZE)
			return -EINVAL;
		for (long cpu = lo; cpu <= hi; cpu++)
			CPU_SET((int)cpu, set);
		s = end;
		if (*s == ',' && s[1])
			s++;
		else if (*s)
			return -EINVAL;
	}
	return 0;
}

int cfg_override_parse(char *arg, struct cfg_override *o)
{
	char *eq = strchr(arg, '=');

	if (!eq || eq == arg)
		return -EINVAL;
	*eq = '\0';
	o->key = arg;
	o->value = eq + 1;
	return 0;
}

void cfg_defaults(struct cfg *c)
{
	/* zero first: padding and unused string bytes too, so configs compare with memcmp */
	memset(c, 0, sizeof(*c));
	for (int k = 0; k < N_KEYS; k++)
		for (int i = 0; i < (per_joint(&keys[k]) ? CFG_JOINTS : 1); i++)
			set_default(c, &keys[k], i);
	snprintf(c->name, sizeof(c->name), "unnamed");
}

/* "config/paper-0.05.yaml" -> "paper-0.05" */
static void base_name(const char *path, char *out, size_t len)
{
	const char *b = strrchr(path, '/');
	const char *dot;
	size_t n;

	memset(out, 0, len);
	b = b ? b + 1 : path;
	dot = strrchr(b, '.');
	n = dot && dot != b ? (size_t)(dot - b) : strlen(b);
	if (n >= len)
		n = len - 1;
	memcpy(out, b, n);
	out[n] = '\0';
}

/* The directory of @path, absolute when realpath() can tell. */
static void dir_of(const char *path, char *out, size_t len)
{
	char d[CFG_PATH_MAX], *abs;
	const char *slash = strrchr(path, '/');

	if (!slash)
		snprintf(d, sizeof(d), ".");
	else if (slash == path)
		snprintf(d, sizeof(d), "/");
	else
		snprintf(d, sizeof(d), "%.*s", (int)(slash - path), path);
	abs = realpath(d, NULL);
	snprintf(out, len, "%s", abs ? abs : d);
	free(abs);
}

int cfg_load(const char *path, const struct cfg_override *over, int n_over, struct cfg *c,
	     char *err, size_t errlen)
{
	return cfg_load_checked(path, over, n_over, NULL, c, err, errlen);
}

/* The model-level @check of cfg_load_checked, reported at its key's place. */
static int deep_check(struct ctx *x, const struct cfg *c,
		      int (*check)(const struct cfg *c, const char **key, char *msg, size_t len))
{
	char msg[CFG_ERR_MAX];
	const char *key = NULL;
	int k;

	msg[0] = '\0';
	if (!check || !check(c, &key, msg, sizeof(msg)))
		return 0;
	k = key ? key_find(key) : -1;
	if (k < 0 || per_joint(&keys[k]))
		return report(x, NULL, key ? key : "(root)", "%s", msg);
	return report_key(x, NULL, k, 0, NULL, "%s", msg);
}

int cfg_load_checked(const char *path, const struct cfg_override *over, int n_over,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
		     struct cfg *c, char *err, size_t errlen)
{
	struct ctx *x;
	yaml_parser_t parser;
	yaml_document_t doc, extra;
	yaml_node_t *root;
	FILE *f;
	int ret;

	cfg_defaults(c);
	x = malloc(sizeof(*x));
	if (!x) {
		snprintf(err, errlen, "%s: out of memory", path);
		return -ENOMEM;
	}
	ctx_init(x, c, path, err, errlen);
	x->over = over;
	x->n_over = n_over;
	snprintf(c->source, sizeof(c->source), "%s", path);
	base_name(path, c->name, sizeof(c->name));
	dir_of(path, x->dir, sizeof(x->dir));
	dir_of("./x", x->cwd, sizeof(x->cwd)); /* the current directory, for --set file= */

	f = fopen(path, "rb");
	if (!f) {
		ret = -errno;
		snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
		goto err_free;
	}
	if (!yaml_parser_initialize(&parser)) {
		ret = report(x, NULL, "(root)", "out of memory");
		goto err_close;
	}
	yaml_parser_set_input_file(&parser, f);
	if (!yaml_parser_load(&parser, &doc)) {
		ret = report_syntax(x, &parser);
		goto err_parser;
	}
	x->doc = &doc;
	root = yaml_document_get_root_node(&doc);
	if (!root) {
		struct origin o = {.seen = true, .line = 1, .col = 1, .over = -1};

		ret = report(x, &o, "(root)", "expected a mapping, got an empty document");
		goto err_doc;
	}
	ret = walk_map(x, root, -1, 0, "");
	if (ret)
		goto err_doc;
	/* a second document would be silently ignored: refuse it */
	if (!yaml_parser_load(&parser, &extra)) {
		ret = report_syntax(x, &parser);
		goto err_doc;
	}
	if (yaml_document_get_root_node(&extra)) {
		struct origin o = mark_origin(extra.start_mark, -1, 0);

		ret = report(x, &o, "(root)", "only one YAML document is allowed");
		yaml_document_delete(&extra);
		goto err_doc;
	}
	yaml_document_delete(&extra);

	for (int i = 0; i < n_over; i++) {
		ret = apply_override(x, i);
		if (ret)
			goto err_doc;
	}
	ret = check_presence(x);
	if (ret)
		goto err_doc;
	ret = validate(x, c);
	if (!ret)
		ret = deep_check(x, c, check);
err_doc:
	yaml_document_delete(&doc);
err_parser:
	yaml_parser_delete(&parser);
err_close:
	fclose(f);
err_free:
	free(x);
	return ret;
}

int cfg_validate(const struct cfg *c, char *err, size_t errlen)
{
	struct ctx *x = malloc(sizeof(*x));
	int ret;

	if (!x) {
		snprintf(err, errlen, "%s: out of memory", c->source);
		return -ENOMEM;
	}
	/* no places are known: messages read "SOURCE: KEY: message" */
	ctx_init(x, (struct cfg *)c, c->source, err, errlen);
	ret = validate(x, c);
	free(x);
	return ret;
}

const char *cfg_backend_name(enum cfg_backend b)
{
	return (unsigned)b < ARRAY_SIZE(backend_names) - 1 ? backend_names[b] : "?";
}

const char *cfg_profile_kind_name(enum cfg_profile_kind k)
{
	return (unsigned)k < ARRAY_SIZE(kind_names) - 1 ? kind_names[k] : "?";
}

const char *cfg_shaper_type_name(enum cfg_shaper_type t)
{
	return (unsigned)t < ARRAY_SIZE(shaper_names) - 1 ? shaper_names[t] : "?";
}

/* ---------------------------------------------------------------------- */
/* Printing and hashing                                                   */
/* ---------------------------------------------------------------------- */

/* Output goes to a FILE, or only into an FNV-1a hash (canonical text, no comments). */
struct sink {
	FILE *f;
	bool comments;
	uint64_t h;
	/* cfg_print_params: only the branches holding these, each with its note */
	const struct cfg_param *sel;
	const char *const *notes;
	int n_sel;
	int whole; /* inside a sequence that holds one: print all of it */
};

#define FNV64_OFFSET 0xcbf29ce484222325ULL
#define FNV64_PRIME  0x100000001b3ULL

static void sink_put(struct sink *s, const char *p, size_t n)
{
	if (s->f) {
		fwrite(p, 1, n, s->f);
		return;
	}
	for (size_t i = 0; i < n; i++) {
		s->h ^= (unsigned char)p[i];
		s->h *= FNV64_PRIME;
	}
}

#define COMMENT_COL 40

/*
 * One "key: value" line at @indent; "- " in place of the last two indent
 * columns if *@dash; "# comment" after it when comments are on.
 */
static void put_line(struct sink *s, int indent, bool *dash, const char *key, const char *value,
		     const char *comment)
{
	char line[4 * CFG_PATH_MAX + 256];
	int n;

	if (*dash) {
		n = snprintf(line, sizeof(line), "%*s- %s:", indent - 2, "", key);
		*dash = false;
	} else {
		n = snprintf(line, sizeof(line), "%*s%s:", indent, "", key);
	}
	if (n < 0 || (size_t)n >= sizeof(line))
		return;
	if (value && *value)
		n += snprintf(line + n, sizeof(line) - n, " %s", value);
	if (s->comments && comment && *comment && (size_t)n < sizeof(line)) {
		int pad = n < COMMENT_COL ? COMMENT_COL - n : 1;

		n += snprintf(line + n, sizeof(line) - n, "%*s# %s", pad, "", comment);
	}
	if ((size_t)n >= sizeof(line) - 1)
		n = (int)sizeof(line) - 2;
	line[n++] = '\n';
	sink_put(s, line, (size_t)n);
}

static void put_comment(struct sink *s, int indent, const char *text)
{
	char line[256];
	int n;

	if (!s->comments)
		return;
	n = snprintf(line, sizeof(line), "%*s# %s\n", indent, "", text);
	if (n > 0 && (size_t)n < sizeof(line))
		sink_put(s, line, (size_t)n);
}

/* A YAML double-quoted scalar. */
static void quote(const char *s, char *out, size_t len)
{
	size_t n = 0;

	if (len < 3)
		return;
	out[n++] = '"';
	for (; *s && n + 5 < len; s++) {
		unsigned char ch = (unsigned char)*s;

		if (ch == '"' || ch == '\\') {
			out[n++] = '\\';
			out[n++] = (char)ch;
		} else if (ch < 0x20 || ch == 0x7f) {
			n += snprintf(out + n, len - n, "\\x%02x", ch);
		} else {
			out[n++] = (char)ch;
		}
	}
	out[n++] = '"';
	out[n] = '\0';
}

/* The caller's note for key instance (@k, @idx), or NULL (cfg_print_params). */
static const char *sel_note(const struct sink *s, int k, int idx)
{
	for (int i = 0; i < s->n_sel; i++)
		if (s->sel[i].key == k && (!per_joint(&keys[k]) || s->sel[i].idx == idx))
			return s->notes && s->notes[i] ? s->notes[i] : NULL;
	return NULL;
}

/* Does key @k (instance @idx) hold, or is it, one of the selected keys? */
static bool sel_holds(const struct sink *s, int k, int idx)
{
	size_t n = strlen(keys[k].path);

	for (int i = 0; i < s->n_sel; i++) {
		const struct key *sk = &keys[s->sel[i].key];

		if (per_joint(&keys[k]) && keys[k].type != K_SEQ && s->sel[i].idx != idx)
			continue;
		if (s->sel[i].key == k ||
		    (!strncmp(sk->path, keys[k].path, n) &&
		     (sk->path[n] == '.' || sk->path[n] == '[')))
			return true;
	}
	return false;
}

static void print_group(struct sink *s, const struct cfg *c, const char *prefix, int idx,
			int indent, bool dash);

static void print_key(struct sink *s, const struct cfg *c, int k, int idx, int indent, bool *dash)
{
	const struct key *kk = &keys[k];
	const void *p = cfield(c, kk, idx);
	char v[4 * CFG_PATH_MAX + 8], a[32], b[32], r[96];
	const char *note;

	switch (kk->type) {
	case K_MAP:
		put_line(s, indent, dash, leaf_name(kk), NULL, NULL);
		print_group(s, c, kk->path, 0, indent + 2, false);
		return;
	case K_SEQ: {
		char prefix[KEYPATH_MAX];

		put_line(s, indent, dash, leaf_name(kk), NULL, NULL);
		snprintf(prefix, sizeof(prefix), "%s[]", kk->path);
		s->whole++;
		for (int i = 0; i < CFG_JOINTS; i++) {
			snprintf(v, sizeof(v), "joint %d", i + 1);
			put_comment(s, indent + 2, v);
			print_group(s, c, prefix, i, indent + 4, true);
		}
		s->whole--;
		return;
	}
	case K_NUM:
		note = s->sel ? sel_note(s, k, idx) : NULL;
		put_line(s, indent, dash, leaf_name(kk), fmt_num(*(const double *)p, v, sizeof(v)),
			 note ? note : kk->unit);
		return;
	case K_INT:
		snprintf(v, sizeof(v), "%d", *(const int *)p);
		put_line(s, indent, dash, leaf_name(kk), v, kk->unit);
		return;
	case K_U64:
		snprintf(v, sizeof(v), "%" PRIu64, *(const uint64_t *)p);
		put_line(s, indent, dash, leaf_name(kk), v, kk->unit);
		return;
	case K_ENUM: {
		int e = *(const int *)p;

		put_line(s, indent, dash, leaf_name(kk),
			 e >= 0 && e < n_names(kk->names) ? kk->names[e] : "?",
			 range_str(kk, NULL, r, sizeof(r)));
		return;
	}
	case K_STR:
	case K_PATH:
		quote(p, v, sizeof(v));
		put_line(s, indent, dash, leaf_name(kk), v, NULL);
		return;
	case K_PAIR:
		snprintf(v, sizeof(v), "[%s, %s]", fmt_num(((const double *)p)[0], a, sizeof(a)),
			 fmt_num(((const double *)p)[1], b, sizeof(b)));
		note = s->sel ? sel_note(s, k, idx) : NULL;
		snprintf(r, sizeof(r), "%s, [joint 1, joint 2]", kk->unit);
		put_line(s, indent, dash, leaf_name(kk), v, note ? note : r);
		return;
	case K_POINTS: {
		const struct cfg_profile *prof = &c->profile[idx];

		put_line(s, indent, dash, leaf_name(kk), NULL, kk->unit);
		for (int i = 0; i < prof->n_points && i < CFG_SEGMENTS_MAX; i++) {
			int n = snprintf(v, sizeof(v), "%*s- [%s, %s]\n", indent + 2, "",
					 fmt_num(prof->points[i].t_s, a, sizeof(a)),
					 fmt_num(prof->points[i].volts, b, sizeof(b)));

			sink_put(s, v, (size_t)n);
		}
		return;
	}
	}
}

static void print_group(struct sink *s, const struct cfg *c, const char *prefix, int idx,
			int indent, bool dash)
{
	for (int k = 0; k < N_KEYS; k++) {
		if (!is_child_of(&keys[k], prefix))
			continue;
		if (is_profile_key(&keys[k]) && !applies(c, &keys[k], idx))
			continue;
		if (s->sel && !s->whole && !sel_holds(s, k, idx))
			continue;
		print_key(s, c, k, idx, indent, &dash);
	}
}

static void print_all(struct sink *s, const struct cfg *c)
{
	print_group(s, c, "", 0, 0, false);
}

void cfg_print(const struct cfg *c, FILE *out)
{
	struct sink s = {.f = out, .comments = true};

	fprintf(out, "# flexrig config '%s' from %s, hash %016" PRIx64 "\n", c->name,
		c->source[0] ? c->source : "(none)", cfg_hash(c));
	print_all(&s, c);
}

uint64_t cfg_hash(const struct cfg *c)
{
	struct sink s = {.f = NULL, .comments = false, .h = FNV64_OFFSET};

	print_all(&s, c);
	return s.h;
}

void cfg_print_params(const struct cfg *c, const struct cfg_param *p, const char *const *notes,
		      int n, FILE *out)
{
	struct sink s = {.f = out, .comments = true, .sel = p, .notes = notes, .n_sel = n};

	if (n > 0)
		print_all(&s, c);
}

/* ---------------------------------------------------------------------- */
/* Numeric keys as parameters (flexrig fit)                               */
/* ---------------------------------------------------------------------- */

int cfg_param_find(const char *key, struct cfg_param *p, char *err, size_t errlen)
{
	char shown[KEYPATH_MAX], msg[2 * KEYPATH_MAX + 64];
	const struct key *kk;
	int k, idx, elem;

	memset(p, 0, sizeof(*p));
	if (resolve_key(key, &k, &idx, &elem, shown, sizeof(shown), msg, sizeof(msg))) {
		snprintf(err, errlen, "%s", msg);
		return -EINVAL;
	}
	kk = &keys[k];
	if (kk->type == K_PAIR && elem < 0) {
		snprintf(err, errlen, "%s is a pair [joint 1, joint 2]; name one element, e.g. %s.0",
			 shown, shown);
		return -EINVAL;
	}
	if (kk->type != K_NUM && kk->type != K_PAIR) {
		snprintf(err, errlen, "%s is not a real number (%s)", shown,
			 kk->type == K_INT || kk->type == K_U64 ? "an integer"
			 : kk->type == K_ENUM			? "a name"
			 : kk->type == K_POINTS			? "a list of points"
								: "a string");
		return -EINVAL;
	}
	if (kk->flags & (KF_SIGN | KF_INTEGRAL)) {
		snprintf(err, errlen, "%s takes whole values only", shown);
		return -EINVAL;
	}
	p->key = k;
	p->idx = per_joint(kk) ? idx : 0;
	p->elem = elem;
	inst_path(kk, p->idx, p->path, sizeof(p->path));
	if (elem >= 0) {
		size_t n = strlen(p->path);

		snprintf(p->path + n, sizeof(p->path) - n, "[%d]", elem);
	}
	snprintf(p->unit, sizeof(p->unit), "%s", unit_of(kk));
	p->lo = kk->lo;
	p->hi = kk->hi;
	p->lo_open = kk->flags & KF_LO_OPEN;
	p->hi_open = kk->flags & KF_HI_OPEN;
	p->off = kk->off + (size_t)p->idx * kk->stride + (elem > 0 ? sizeof(double) * (size_t)elem : 0);
	return 0;
}

double *cfg_param_ptr(struct cfg *c, const struct cfg_param *p)
{
	return (double *)((char *)c + p->off);
}

/* ---------------------------------------------------------------------- */
/* Schema, as the markdown tables of docs/config.md                       */
/* ---------------------------------------------------------------------- */

static const char *type_name(const struct key *k)
{
	switch (k->type) {
	case K_MAP:
		return "mapping";
	case K_SEQ:
		return "2 mappings";
	case K_NUM:
		return "number";
	case K_INT:
		return "integer";
	case K_U64:
		return "integer";
	case K_ENUM:
		return "name";
	case K_STR:
		return "string";
	case K_PATH:
		return "path";
	case K_PAIR:
		return "[j1, j2]";
	case K_POINTS:
		return "[[t, V], ...]";
	}
	return "?";
}

static void default_str(const struct key *k, char *buf, size_t len)
{
	char a[32], b[32];

	if (k->flags & KF_REQ) {
		snprintf(buf, len, "required");
		return;
	}
	switch (k->type) {
	case K_NUM:
	case K_INT:
	case K_U64:
		if (per_joint(k) && k->def[0] != k->def[1])
			snprintf(buf, len, "%s / %s", fmt_num(k->def[0], a, sizeof(a)),
				 fmt_num(k->def[1], b, sizeof(b)));
		else
			snprintf(buf, len, "%s", fmt_num(k->def[0], a, sizeof(a)));
		return;
	case K_PAIR:
		snprintf(buf, len, "[%s, %s]", fmt_num(k->def[0], a, sizeof(a)),
			 fmt_num(k->def[1], b, sizeof(b)));
		return;
	case K_ENUM:
		snprintf(buf, len, "`%s`", k->names[(int)k->def[0]]);
		return;
	case K_STR:
	case K_PATH:
		if (k->sdef)
			snprintf(buf, len, "`%s`", k->sdef);
		else if (!strcmp(k->path, "name"))
			snprintf(buf, len, "file's base name");
		else
			snprintf(buf, len, "empty");
		return;
	default:
		snprintf(buf, len, "-");
		return;
	}
}

void cfg_schema_print(FILE *out)
{
	const char *section = NULL;

	for (int k = 0; k < N_KEYS; k++) {
		const struct key *kk = &keys[k];
		char shown[KEYPATH_MAX], def[96], r[128], kinds[64];
		size_t n = 0;
		const char *top = kk->path;
		size_t top_len = strcspn(top, ".");

		if (!section || strlen(section) != top_len || strncmp(section, top, top_len)) {
			bool leafy = !is_group(kk) && !strchr(kk->path, '.');

			if (section)
				fprintf(out, "\n");
			fprintf(out, "### %s\n\n", leafy ? "Top level" : kk->path);
			if (is_group(kk) && kk->doc)
				fprintf(out, "%c%s.\n\n", toupper((unsigned char)kk->doc[0]),
					kk->doc + 1);
			fprintf(out, "| key | type | unit | default | allowed | meaning |\n");
			fprintf(out, "|---|---|---|---|---|---|\n");
			section = kk->path;
		}
		/* rig.links[].mass_kg -> rig.links[i].mass_kg */
		for (const char *p = kk->path; *p && n + 2 < sizeof(shown); p++) {
			shown[n++] = *p;
			if (p[0] == '[' && p[1] == ']')
				shown[n++] = 'i';
		}
		shown[n] = '\0';
		if (kk->type == K_MAP && !strchr(kk->path, '.'))
			continue; /* the section heading says it */
		default_str(kk, def, sizeof(def));
		range_str(kk, NULL, r, sizeof(r));
		if (kk->type == K_ENUM) {
			/* "a | b" would split the markdown table's cell */
			size_t m = 0;

			for (int i = 0; kk->names[i] && m < sizeof(r); i++)
				m += snprintf(r + m, sizeof(r) - m, "%s`%s`", i ? ", " : "",
					      kk->names[i]);
		}
		if (kk->flags & KF_INTEGRAL)
			strncat(r, ", whole", sizeof(r) - strlen(r) - 1);
		kinds[0] = '\0';
		if (kk->kinds) {
			char ks[48];

			kinds_str(kk->kinds, ks, sizeof(ks));
			snprintf(kinds, sizeof(kinds), " (%s)", ks);
		}
		fprintf(out, "| `%s` | %s | %s | %s | %s | %s%s |\n", shown, type_name(kk),
			kk->unit && strcmp(kk->unit, "-") ? kk->unit : "", def, r,
			kk->doc ? kk->doc : "", kinds);
	}
}
