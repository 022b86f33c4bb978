/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cfg.h - the experiment file as a validated, frozen struct.
 *
 * config/ turns a YAML experiment file into a `const struct cfg`:
 * defaults -> parse (libyaml) -> validate -> freeze.  Nothing outside
 * config/ ever sees YAML; the RT thread sees only the frozen struct.
 * Every field carries its unit in its name.  docs/config.md lists every key.
 */
#ifndef FLEXRIG_CFG_H
#define FLEXRIG_CFG_H

#include <sched.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define CFG_JOINTS 2          /* two links, two hubs, two drives */
#define CFG_MODES_MAX 4       /* assumed modes per link, at most */
#define CFG_SEGMENTS_MAX 64   /* points of a `segments` profile */
#define CFG_SIM_DELAY_MAX     100  /* backend.sim.dac_delay_ticks, at most */
#define CFG_OSC_REVERSALS_MAX 64   /* safety.oscillation_reversals, at most */
#define CFG_PATH_MAX 512
#define CFG_NAME_MAX 128
#define CFG_ERR_MAX 512
#define CFG_FILE_MAX (1 << 20) /* bytes of an experiment or rig file (docs/config.md) */
#define CFG_DEPTH_MAX 16       /* nesting of mappings and sequences in one */

/* One flexible link with its hub (paper Table 1). */
struct cfg_link {
	double length_m;
	double mass_kg;               /* uniform: rho = mass / length */
	double flexural_rigidity_Nm2; /* EI */
	double hub_inertia_kgm2;      /* J_h, reflected to the joint */
	double gauge_position_m;      /* strain gauge distance from the hub */
	double thickness_m;           /* for strain = (t/2) * curvature */
};

/* Volts -> hub torque: tau = gain*V - viscous*w - coulomb*sgn(w) - gain*back_emf*w. */
struct cfg_drive {
	double gain_Nm_per_V;
	double viscous_Nms_per_rad;
	double coulomb_Nm;
	double back_emf_Vs_per_rad;
};

/* A yes/no key, spelled false | true in the YAML. */
enum cfg_bool { CFG_FALSE, CFG_TRUE };

enum cfg_stiffness { CFG_STIFFNESS_CONSISTENT, CFG_STIFFNESS_PAPER };
enum cfg_damping { CFG_DAMPING_MODAL, CFG_DAMPING_PAPER };

struct cfg_rig {
	struct cfg_link links[CFG_JOINTS];
	double hub2_mass_kg;
	double payload_mass_kg;
	double payload_inertia_kgm2;
	struct cfg_drive drive[CFG_JOINTS];
};

struct cfg_model {
	int modes_per_link;                 /* 1..4 */
	enum cfg_stiffness stiffness;
	enum cfg_damping damping;
	double damping_ratio;               /* modal damping ratio zeta */
	int substeps;                       /* RK4 steps per loop period */
	double pose_theta2_rad;             /* linearisation pose for `flexrig modes` */
	double coulomb_smoothing_rad_per_s; /* sgn(w) ~ tanh(w / this) */
	enum cfg_bool foreshortening;       /* second-order kinematics: links shorten as they bend */
};

enum cfg_clock { CFG_CLOCK_VIRTUAL, CFG_CLOCK_REAL };

struct cfg_loop {
	double period_ms;    /* 1..100 */
	double duration_s;   /* experiment length */
	enum cfg_clock clock;
	int priority;        /* SCHED_FIFO priority, 0 = do not ask */
	int ring_records;    /* run-log ring capacity, records */
	double stop_ramp_s;  /* a stop ramps the outputs to 0 V over this; 0 = cut */
	int cpu;             /* the RT thread's CPU on the real clock; -1 = not pinned */
	char other_cpus[64]; /* CPU list for every other thread; "" = allowed minus cpu */
	double rest_rate_rad_per_s; /* a start waits for both hubs slower than this */
	double rest_deflection_m;   /* ... and both gauges' |deflection| under this */
	double rest_wait_s;	    /* ... for at most this long, then it is refused */
};

enum cfg_backend { CFG_BACKEND_SIM, CFG_BACKEND_COMEDI, CFG_BACKEND_CAN, CFG_BACKEND_REPLAY };

/* Encoder: counts per revolution after quadrature decoding, and sign. */
struct cfg_encoder {
	double counts_per_rev;
	int direction; /* +1 or -1 */
};

/* Strain-gauge bridge: HAL converts bridge volts to deflection at the gauge. */
struct cfg_bridge {
	double m_per_V;  /* deflection at the gauge per bridge volt (after amplifier) */
	double offset_V; /* bridge output at zero deflection */
};

struct cfg_dac {
	double min_V;
	double max_V;
};

/* Test faults the sim backend can switch on by itself (hal/sim.h). */
enum cfg_sim_fault {
	CFG_SIM_FAULT_NONE,
	CFG_SIM_FAULT_ENCODER_GLITCH,
	CFG_SIM_FAULT_FROZEN_BRIDGE,
	CFG_SIM_FAULT_ADC_SATURATION,
	CFG_SIM_FAULT_DAC_ERROR,
	CFG_SIM_FAULT_READ_TIMEOUT,
	CFG_SIM_FAULT_OVERRUN,
};

/* The simulated rig's own plant and sensor models (hal/sim.c). */
struct cfg_sim {
	uint64_t seed;
	int modes_per_link;           /* plant modes, default 4 */
	int substeps;                 /* plant steps per loop period */
	enum cfg_bool foreshortening; /* plant kinematics, as model.foreshortening */
	double payload_mass_kg;       /* true payload; < 0 = same as rig */
	double payload_inertia_kgm2;  /* < 0 = same as rig */
	double ei_scale[CFG_JOINTS];  /* true EI = rig EI * this, per link */
	double drive_gain_scale[CFG_JOINTS]; /* true drive gain = rig gain * this, per joint */
	double damping_ratio;		/* the plant's modal damping ratio; < 0 = the model's */
	double stiction_Nm[CFG_JOINTS]; /* breakaway torque of a hub at rest; 0 = none */
	int dac_delay_ticks; /* the plant gets the command written this many ticks earlier */
	double bridge_gain_scale[CFG_JOINTS];	    /* true bridge gain = the sim's chain * this */
	double hub_viscous_Nms_per_rad[CFG_JOINTS]; /* extra true friction */
	double hub_coulomb_Nm[CFG_JOINTS];
	double amp_limit_V[CFG_JOINTS]; /* amplifier saturation */
	double dac_bits;              /* DAC quantisation, bits over the DAC range */
	double adc_bits;
	double adc_range_V;           /* ADC input +/- range */
	double gauge_factor;
	double excitation_V;
	double amp_gain;              /* bridge amplifier gain */
	double noise_V;               /* RMS noise at the ADC input */
	double fault_stall_after_s;   /* test fault: reads block from then on; 0 = never */
	enum cfg_sim_fault fault;     /* test fault switched on at fault_after_s */
	double fault_after_s;         /* since the backend opened */
};

/* Comedi backend (hal/comedi.c): where each signal is on the card. */
enum cfg_aref { CFG_AREF_DIFF, CFG_AREF_GROUND, CFG_AREF_COMMON, CFG_AREF_OTHER };
enum cfg_counting { CFG_COUNTING_X4, CFG_COUNTING_X2, CFG_COUNTING_X1, CFG_COUNTING_NONE };

struct cfg_comedi_ai {
	int channel;
	double range_V;     /* the smallest card range covering +/- this */
	enum cfg_aref aref;
};

struct cfg_comedi_ao {
	int channel;
	double range_V;     /* the smallest card range covering +/- this */
	enum cfg_aref aref;
};

struct cfg_comedi_encoder {
	enum cfg_counting counting; /* quadrature decoding; none = no encoder (counts read 0) */
	int subdevice;              /* counter subdevice; -1 = the joint's counter in card order */
	int pfi_a, pfi_b, pfi_z;    /* PFI lines routed to A, B, Z; -1 = not routed */
};

struct cfg_comedi {
	char device[CFG_PATH_MAX];
	int ai_subdevice;           /* -1 = the first analogue-input subdevice */
	int ao_subdevice;           /* -1 = the first analogue-output subdevice */
	int ai_samples;             /* conversions per bridge per tick, the first discarded if > 1 */
	char calibration[CFG_PATH_MAX]; /* "auto" = comedilib's default file for the board */
	double max_speed_rad_per_s; /* a larger encoder step in one period is a fault */
	struct cfg_comedi_ai ai[CFG_JOINTS];
	struct cfg_comedi_ao ao[CFG_JOINTS];
	struct cfg_comedi_encoder encoders[CFG_JOINTS];
};

/* SocketCAN backend (hal/can.c): one signal's place in a frame. */
enum cfg_can_format { CFG_CAN_U8, CFG_CAN_S8, CFG_CAN_U16, CFG_CAN_S16, CFG_CAN_U32, CFG_CAN_S32,
		      CFG_CAN_S64 };
enum cfg_byte_order { CFG_ORDER_LITTLE, CFG_ORDER_BIG };

struct cfg_can_signal {
	int id;                     /* CAN ID; > 0x7ff = 29-bit extended frame */
	int byte;                   /* first data byte, 0..7 */
	enum cfg_can_format format;
	enum cfg_byte_order order;
	double scale;               /* physical unit per raw count (counts, V) */
	double offset;              /* physical = raw * scale + offset */
};

struct cfg_can {
	char interface[CFG_NAME_MAX];
	int sync_id;                /* SYNC frame sent at the start of a tick; -1 = none */
	double rx_timeout_ms;       /* a tick's sensor frames must all arrive within this */
	double max_speed_rad_per_s; /* a larger encoder step in one period is a fault */
	struct cfg_can_signal encoders[CFG_JOINTS]; /* counts */
	struct cfg_can_signal bridges[CFG_JOINTS];  /* V */
	struct cfg_can_signal dac[CFG_JOINTS];      /* V, commands to the drives */
};

/*
 * The replay backend: a recording fed through the loop.  A flexrig run.csv
 * is read by its own column names (raw counts and volts, and the commanded
 * volts); another system's CSV names its columns here, in SI units.
 */
struct cfg_replay {
	char file[CFG_PATH_MAX];
	char col_theta[CFG_JOINTS][64]; /* hub angles, rad */
	char col_defl[CFG_JOINTS][64];  /* gauge deflections, m */
	char col_cmd[CFG_JOINTS][64];   /* commanded volts; "" = the profile's */
};

/*
 * Open loop, a profile is a joint's volts; with control.type pid it is the
 * hub-angle setpoint, rad: step, trapezoid and min-jerk move from where the
 * hub is when the experiment starts to target_rad, and zero holds it there.
 */
enum cfg_profile_kind { CFG_PROFILE_ZERO, CFG_PROFILE_BANGBANG, CFG_PROFILE_SEGMENTS, CFG_PROFILE_CSV,
			CFG_PROFILE_STEP, CFG_PROFILE_TRAPEZOID, CFG_PROFILE_MINJERK };
enum cfg_interp { CFG_INTERP_LINEAR, CFG_INTERP_HOLD };

struct cfg_segment_point {
	double t_s;
	double volts;
};

struct cfg_profile {
	enum cfg_profile_kind kind;
	/* bang-bang: +amplitude from start to switch, -amplitude to stop, then 0 */
	double amplitude_V;
	double start_s, switch_s, stop_s;
	/* segments: points (t, V) */
	int n_points;
	struct cfg_segment_point points[CFG_SEGMENTS_MAX];
	/* csv: file of `time_s,volts` lines, resolved relative to the YAML file */
	char csv_path[CFG_PATH_MAX];
	enum cfg_interp interp;
	/* setpoints (control.type pid): from the start angle to target_rad */
	double target_rad;
	double move_s;         /* trapezoid, min-jerk: duration of the move from start_s */
	double accel_fraction; /* trapezoid: share of move_s spent accelerating (and braking) */
};

/* Input shaping of both joints' profiles (model/shaper.h, docs/shaping.md). */
enum cfg_shaper_type { CFG_SHAPER_NONE, CFG_SHAPER_ZV, CFG_SHAPER_ZVD, CFG_SHAPER_EI };

struct cfg_shaper {
	enum cfg_shaper_type type;
	int mode;              /* coupled flexible mode targeted, 1 = lowest */
	double vtol;           /* EI: residual vibration allowed at the design frequency */
	double frequency_hz;   /* design natural frequency; 0 = the model's */
	double damping_ratio;  /* design damping ratio; -1 = the model's */
};

struct cfg_backend_cfg {
	enum cfg_backend type;
	struct cfg_encoder encoders[CFG_JOINTS];
	struct cfg_bridge bridges[CFG_JOINTS];
	struct cfg_dac dac[CFG_JOINTS];
	struct cfg_sim sim;
	struct cfg_comedi comedi;
	struct cfg_can can;
	struct cfg_replay replay;
};

struct cfg_output {
	char dir[CFG_PATH_MAX]; /* run directory parent; "" = runs/ */
	enum cfg_bool hdf5;     /* run.h5 after the run (the client's flexrig export) */
};

/*
 * The safety supervisor's limits (daemon/supervise.c, docs/safety.md).  A
 * violation trips the rig: outputs to 0 V in the same tick, motion
 * refused until reset.  It guards the rig, not a recording: the replay
 * backend is not supervised.
 */
struct cfg_safety {
	double theta_limit_rad[CFG_JOINTS];      /* |hub angle| at most */
	double rate_limit_rad_per_s[CFG_JOINTS]; /* |hub rate| at most */
	double deflection_limit_m[CFG_JOINTS];   /* |gauge deflection| at most */
	double dac_limit_V[CFG_JOINTS];          /* |commanded volts| at most */
	double encoder_jump_rad;                 /* one tick's step larger than this is implausible */
	int max_consecutive_overruns;            /* more in a row trips; 0 = never */
	double stale_s;                          /* a sensor frozen this long trips; 0 = never */
	double stale_min_V;                      /* encoders count as frozen only under at least this command */
	double oscillation_s;			 /* window of the oscillation trip; 0 = never */
	int oscillation_reversals;		 /* this many swings within it trip */
	double oscillation_command_fraction;  /* a command's swing: from one limit's fraction to the
						 other's */
	double oscillation_tip_m[CFG_JOINTS]; /* an estimated tip's swing: from +this to -this */
};

/*
 * The state estimator (daemon/estimator.c, model/lqgdesign.c,
 * docs/closed-loop.md): a steady-state Kalman filter on the observer
 * model linearised at rest, beside the open-loop observer.  Noise is
 * given in physical units, as one standard deviation per tick.
 */
enum cfg_estimator_type { CFG_ESTIMATOR_NONE, CFG_ESTIMATOR_KALMAN };

struct cfg_estimator {
	enum cfg_estimator_type type;
	double encoder_noise_rad[CFG_JOINTS]; /* measurement; 0 = resolution / sqrt(12) */
	double encoder_offset_counts;         /* where in its count the angle is taken to be */
	double gauge_noise_m[CFG_JOINTS];     /* measurement; 0 = the bridge noise and ADC step */
	double torque_noise_Nm[CFG_JOINTS];   /* process: a white torque at each hub */
	double tip_force_noise_N[CFG_JOINTS]; /* process: a white force at each link's tip */
	double divergence_sigma;              /* an innovation beyond this many sigma ... */
	double divergence_s;                  /* ... for this long trips the rig */
};

/*
 * Closed loop (daemon/servo.c, daemon/lqr.c, docs/closed-loop.md): a PID
 * per joint on the hub angle, or on the tip estimate, or full-state
 * feedback (LQR) from the Kalman estimate, inside the tick.
 */
enum cfg_control_type { CFG_CONTROL_OPEN, CFG_CONTROL_PID, CFG_CONTROL_LQR, CFG_CONTROL_PLUGIN };
enum cfg_feedback { CFG_FEEDBACK_HUB, CFG_FEEDBACK_TIP };

struct cfg_servo {
	double kp_V_per_rad;
	double ki_V_per_rad_s;
	double kd_V_s_per_rad;
	double derivative_filter_s;  /* first-order filter on the rate of the feedback */
	double limit_V;              /* |output| at most; the integrator stops winding here */
	double strain_gain_V_per_m;  /* volts per metre of gauge deflection, added to the output */
};

/*
 * The LQR's weights, as the size of each quantity that costs as much as
 * each other one (Bryson's rule: weight = 1 / size^2), per joint.
 */
struct cfg_lqr {
	double angle_rad[CFG_JOINTS];           /* hub (or tip) angle error */
	double hub_rate_rad_per_s[CFG_JOINTS];
	double tip_deflection_m[CFG_JOINTS];
	double tip_rate_m_per_s[CFG_JOINTS];
	double volts_V[CFG_JOINTS];
	double volts_rate_V_per_s[CFG_JOINTS];  /* how fast the command changes */
	double max_pole_radius;                 /* closed loop per tick, at most */
	double payload_margin;                  /* design for the payload * (1 - this) */
	double min_gain_margin_dB;		/* at each plant input, both ways; 0 = none */
	double min_phase_margin_deg;		/* 0 = none */
	double min_disk_margin;			/* alpha; 0 = none */
	double integral_rad_s[CFG_JOINTS];	/* size of the angle error's integral; 0 = none */
	double integral_band_rad;		/* the error integrated is clipped to +/- this */
	double prefilter_s;			/* the reference model's 2 % settling time; 0 = none */
};

/* control.plugin.params: a free mapping of scalars, kept as the text written. */
#define CFG_PARAMS_MAX 32
struct cfg_params {
	int n;
	struct {
		char key[64];
		char value[128];
	} p[CFG_PARAMS_MAX];
};

/* control.type plugin: a control law in a shared object (docs/controllers.md). */
struct cfg_plugin {
	char path[CFG_PATH_MAX];  /* a .so; a bare name is looked up in daemon.plugin_dirs */
	struct cfg_params params; /* passed to its init */
	int max_bad_outputs;	  /* non-finite or out-of-range outputs in a row that trip */
	double max_step_share;	  /* of the period: a longer step trips */
};

struct cfg_control {
	enum cfg_control_type type;
	enum cfg_feedback feedback;
	int design_modes;          /* coupled flexible modes the LQR is designed on; 0 = all */
	struct cfg_servo joints[CFG_JOINTS];
	struct cfg_lqr lqr;
	struct cfg_plugin plugin;
};

/* flexrigd in service mode. */
struct cfg_daemon {
	char socket_path[108]; /* sun_path's size */
	char group[64];
	char plugin_dirs[1024]; /* ':'-separated: a client's plugins come from these */
};

struct cfg {
	char name[CFG_NAME_MAX];   /* experiment name; default: file's base name */
	char source[CFG_PATH_MAX]; /* the file it came from */
	struct cfg_rig rig;
	struct cfg_model model;
	struct cfg_loop loop;
	struct cfg_backend_cfg backend;
	struct cfg_profile profile[CFG_JOINTS];
	struct cfg_control control;
	struct cfg_estimator estimator;
	struct cfg_shaper shaper; /* applies to both joints' profiles */
	struct cfg_output output;
	struct cfg_daemon daemon;
	struct cfg_safety safety;
};

/* One override from the command line: dotted key = YAML scalar. */
struct cfg_override {
	const char *key;   /* e.g. "rig.payload.mass_kg" or "rig.links.1.mass_kg" */
	const char *value; /* e.g. "0.05" */
};

/*
 * cfg_override_parse - a command line's "KEY=VALUE" into @o, split in
 * place in @arg (the first '=' becomes '\0').  The key is checked when
 * the config is loaded, not here.  Context: init.
 * Return: 0, or -EINVAL (no '=', or nothing before it).
 */
int cfg_override_parse(char *arg, struct cfg_override *o);

/*
 * cfg_cpu_list_parse - a CPU list as taskset -c and cpuset(7) write it
 * ("0-2,5"; blanks allowed after commas) into @set.  The empty string is
 * the empty set.  Context: any.
 * Return: 0, or -EINVAL (bad syntax, a reversed range, a CPU at or above
 * CPU_SETSIZE).
 */
int cfg_cpu_list_parse(const char *s, cpu_set_t *set);

/*
 * cfg_defaults - fill @c with every default value.
 * Context: init.
 */
void cfg_defaults(struct cfg *c);

/*
 * cfg_load - defaults, then parse @path, then apply @n_over overrides, then
 * validate.  On error writes "file:line:col: key: message" into @err.
 * Context: init.  Return: 0, or -EINVAL (bad content) / -ENOMEM (out of
 * memory, "out of memory" in @err) / -errno (I/O).
 */
int cfg_load(const char *path, const struct cfg_override *over, int n_over, struct cfg *c,
	     char *err, size_t errlen);

/*
 * cfg_load_checked - cfg_load, then @check (if not NULL) on the valid
 * config: a check that needs more than the config, such as the model's
 * modes (config/ cannot call model/).  On failure @check returns nonzero,
 * sets @key to the key at fault (as in docs/config.md, e.g.
 * "profile.shaper.type") and writes why into @msg; the error then reads
 * "file:line:col: key: msg" at that key, or its closest ancestor.
 * Context: init.  Return: as cfg_load.
 */
int cfg_load_checked(const char *path, const struct cfg_override *over, int n_over,
		     int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
		     struct cfg *c, char *err, size_t errlen);

/*
 * cfg_load_fd_checked - cfg_load_checked of the file open on @fd (a
 * regular file of at most CFG_FILE_MAX bytes, read from its start), which
 * a client opened with its own rights and passed.  @name is the file's
 * absolute path as the client knows it, for messages and as the base of
 * the relative paths in the file; @cwd the client's directory (absolute),
 * the base of relative paths in @over.  Both are taken as strings: no
 * path is opened, resolved or stat()ed (a CSV profile's existence is not
 * checked: its reader gets a descriptor of its own).
 * Context: init.  Return: as cfg_load.
 */
int cfg_load_fd_checked(int fd, const char *name, const char *cwd, const struct cfg_override *over,
			int n_over,
			int (*check)(const struct cfg *c, const char **key, char *msg, size_t len),
			struct cfg *c, char *err, size_t errlen);

/*
 * cfg_validate - bounds and cross-field checks on a filled struct.
 * Context: init.  Return: 0 or -EINVAL with a message in @err.
 */
int cfg_validate(const struct cfg *c, char *err, size_t errlen);

/*
 * cfg_print - the resolved values, with units, one per line, as YAML
 * that cfg_load reads back.  Context: init.
 */
void cfg_print(const struct cfg *c, FILE *out);

/* Names of enum values, as in the YAML. */
const char *cfg_backend_name(enum cfg_backend b);
const char *cfg_profile_kind_name(enum cfg_profile_kind k);
const char *cfg_shaper_type_name(enum cfg_shaper_type t);
const char *cfg_control_type_name(enum cfg_control_type t);

/*
 * cfg_hash - a stable 64-bit FNV-1a hash of the resolved config, for run logs.
 * Context: init.
 */
uint64_t cfg_hash(const struct cfg *c);

/*
 * One numeric key of the table as a parameter: a single double of struct
 * cfg, with the table's bounds (what `flexrig fit` adjusts).
 */
struct cfg_param {
	char path[256];        /* canonical: "rig.drive[0].gain_Nm_per_V", "backend.sim.amp_limit_V[1]" */
	char unit[32];         /* "" when dimensionless */
	double lo, hi;         /* the key table's range */
	bool lo_open, hi_open; /* bound excluded */
	size_t off;            /* of the double in struct cfg */
	int key, idx, elem;    /* table entry, joint, element of a [j1, j2] key (-1: none) */
};

/*
 * cfg_param_find - resolve @key, spelled as for --set ("rig.drive.1.gain_Nm_per_V"
 * or "rig.drive[1].gain_Nm_per_V"), to a real-valued key.  Unknown keys
 * get "did you mean"; integers, names, strings and groups are refused.
 * Context: init.  Return: 0, or -EINVAL with the reason in @err.
 */
int cfg_param_find(const char *key, struct cfg_param *p, char *err, size_t errlen);

/* cfg_param_ptr - the parameter's field in @c.  Context: any. */
double *cfg_param_ptr(struct cfg *c, const struct cfg_param *p);

/*
 * cfg_print_params - YAML in the config's own nesting with only the
 * branches that hold the @n parameters @p: a sequence of joints that holds
 * one is printed whole (both entries, every key), so that it replaces the
 * config's; a mapping only with the keys asked for.  Each parameter's line
 * carries @notes[i] as its comment (NULL: the unit).  Context: init.
 */
void cfg_print_params(const struct cfg *c, const struct cfg_param *p, const char *const *notes,
		      int n, FILE *out);

/*
 * cfg_print_noted - cfg_print's YAML (without its header line), each of
 * the @n parameters @p commented with @notes[i] instead of its unit.
 * Context: init.
 */
void cfg_print_noted(const struct cfg *c, const struct cfg_param *p, const char *const *notes,
		     int n, FILE *out);

/*
 * cfg_schema_print - every key with its type, unit, default and allowed
 * values, as the markdown tables of docs/config.md (`flexrig check --schema`).
 * Context: init.
 */
void cfg_schema_print(FILE *out);

/*
 * cfg_first_difference - the first key under @prefix ("rig.", "backend.")
 * whose value differs between @a and @b, as "KEY: A here, B in the running
 * rig's" into @out.  Context: init.  Return: 1 if one was found, else 0.
 */
int cfg_first_difference(const struct cfg *a, const struct cfg *b, const char *prefix, char *out,
			 size_t len);

#endif
