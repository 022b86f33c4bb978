/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * loop.h - the fixed-rate control loop.  It owns the HAL and ticks for as
 * long as the daemon lives: idle ticks read the rig and hold the DACs at
 * 0 V; when an experiment has been handed to it, each tick reads the HAL,
 * evaluates the profiles, writes the DACs, steps the observer with the
 * same volts, compares, and pushes a record.  The same code runs on the
 * real clock (absolute deadlines) and on a virtual one.
 *
 * States: idle -> running -> idle, and from anywhere -> tripped (0 V),
 * which only an explicit reset leaves (docs/architecture.md).
 *
 * The loop's files, one job each: loop.c (the tick and loop_run),
 * setup.c (init and teardown), cpus.c (CPU placement), handover.c (what
 * the other threads hand the RT thread, and back), supervise.c (the
 * safety checks and the overrun rule), prepare.c (an experiment made
 * ready and finished, off the RT thread).  What they share among
 * themselves: loop_internal.h.
 */
#ifndef FLEXRIG_LOOP_H
#define FLEXRIG_LOOP_H

#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "config/cfg.h"
#include "daemon/estimator.h"
#include "daemon/hist.h"
#include "daemon/lqr.h"
#include "daemon/plugin.h"
#include "daemon/profile.h"
#include "daemon/record.h"
#include "daemon/ring.h"
#include "daemon/runlog.h"
#include "daemon/servo.h"
#include "daemon/telem.h"
#include "hal/hal.h"
#include "model/model.h"

enum loop_state {
	LOOP_IDLE = 0,
	LOOP_RUNNING = 1,
	LOOP_STOPPING = 2, /* ramping the outputs to 0 V after a stop */
	LOOP_TRIPPED = 3,  /* a fault: outputs at 0 V until reset */
	LOOP_EXITED = 4,   /* the loop has returned */
};

/* How an experiment ended. */
enum exp_end {
	EXP_RUNNING = 0,
	EXP_DONE,     /* ran to its end */
	EXP_STOPPED,  /* stop command or signal */
	EXP_SAFE,     /* safe command: cut to 0 V */
	EXP_FAULT,    /* a HAL or observer fault tripped the rig */
	EXP_SHUTDOWN, /* the daemon was shut down under it */
};

/* Commands to the RT thread, read at the start of a tick. */
enum loop_cmd {
	LOOP_CMD_NONE = 0,
	LOOP_CMD_STOP,	   /* end the experiment, ramping to 0 V as configured */
	LOOP_CMD_SAFE,	   /* cut to 0 V now, end any experiment */
	LOOP_CMD_RESET,	   /* leave the tripped state */
	LOOP_CMD_SHUTDOWN, /* end any experiment, 0 V, return from loop_run */
};

/* Running observer error per signal: theta1, theta2, defl1, defl2. */
struct loop_err {
	double sum_sq[4];
	double max_abs[4];
	uint64_t n;
};

/* One experiment: prepared off the RT thread (prepare.c), run by it, finished off it. */
struct exp {
	struct cfg cfg;	  /* its own copy */
	struct model obs; /* the observer: the AMM model in lockstep */
	struct profile prof[2];
	bool closed;	   /* control.type pid, lqr or plugin: profiles are setpoints */
	bool tip_feedback; /* control.feedback tip */
	struct servo servo[2];
	bool kalman; /* estimator.type kalman: the filter runs beside the observer */
	struct estimator est;
	bool lqr; /* control.type lqr: state feedback from the filter's estimate */
	struct lqr lqr_ctl;
	bool plugin;	  /* control.type plugin: the law is a plugin's (daemon/plugin.c) */
	bool plugin_lqr;  /* and the LQR design in lqr_ctl is its to use */
	bool plugin_open; /* plug is loaded: plugin_close it */
	struct plugin plug;
	double inv_len_per_m[2]; /* 1 / link length: tip deflection -> angle */
	struct ring ring;	 /* records to the writer thread */
	struct runlog log;
	bool log_open;
	uint64_t n_ticks; /* planned: duration / period */
	/* kept by the RT thread while it runs */
	uint64_t tick;
	uint64_t overruns, ring_waits;
	struct hist lat, comp;
	struct loop_err err;
	uint64_t ramp_ticks, ramp_left; /* stop ramp */
	double ramp_from_V[2];
	int end;		 /* enum exp_end */
	int fault_code;		 /* -errno of what ended it, 0 if none */
	uint32_t fault_flags;	 /* HAL_FAULT_* */
	const char *fault_where; /* "read", "write", "observer", "supervisor" */
	char fault_msg[192];	 /* why, in a person's words */
	int64_t wall_start_ns, wall_end_ns;
};

#define SV_HIST 5 /* ticks over which the supervisor differentiates hub angles */

/*
 * One signal's swings, for the oscillation trip: the side of its band it
 * was last beyond (-1, +1; 0 = neither yet) and the ticks of its latest
 * swings from one side to the other, a ring.
 */
struct sv_swing {
	int side;
	int n;
	uint64_t at[CFG_OSC_REVERSALS_MAX];
};

/* The safety supervisor's memory (RT-owned; supervise.c alone touches it). */
struct supervisor {
	bool enabled;
	uint64_t n;		  /* ticks seen since start or reset */
	double theta[SV_HIST][2]; /* recent hub angles */
	int64_t last_counts[2];
	double last_bridge[2];
	int enc_same[2], bridge_same[2];
	int stale_ticks; /* safety.stale_s in ticks; 0 = never */
	int overruns_in_a_row;
	int osc_ticks;		  /* safety.oscillation_s in ticks; 0 = never */
	struct sv_swing swing[4]; /* the commands, then the estimated tips, this experiment's */
};

struct loop {
	const struct cfg *cfg;		      /* the rig's config; outlives the loop */
	_Atomic(const struct cfg *) cfg_next; /* a reloaded one, taken when idle */
	struct hal hal;
	int64_t period_ns;
	bool virtual_clock;
	double stop_ramp_s;
	uint64_t loop_tick;
	bool quit; /* RT-owned: a shutdown was asked for */
	uint64_t overruns;
	uint64_t idle_overruns;		/* of those, with no experiment: counted, never a trip */
	struct hist lat, comp;		/* the whole life of the loop */
	struct exp *cur;		/* RT-owned: the experiment running */
	_Atomic(struct exp *) pending;	/* control -> RT: the next experiment */
	_Atomic(struct exp *) finished; /* RT -> control: one that ended */
	_Atomic int cmd;		/* enum loop_cmd */
	_Atomic int state;		/* enum loop_state */
	struct telem telem;		/* every tick's record, for subscribers */
	struct status_pub status;
	struct supervisor sv;
	int trip_code;
	uint32_t trip_flags;
	const char *trip_where;
	char trip_msg[192];   /* why the rig tripped, in a person's words */
	/*
	 * Where an experiment's control plugin may come from: NULL, any path
	 * (flexrig run, the user's own process); in service mode the rig
	 * config's daemon.plugin_dirs, and only from there (plugin_open).
	 */
	const char *plugin_dirs;
	bool pinned;	      /* loop.cpu on the real clock: that CPU is the RT thread's */
	cpu_set_t other_cpus; /* then: every other thread's CPUs */
};

/* ---- the loop's init and teardown (setup.c) ---- */

/*
 * loop_init - the CPU placement (loop.cpu: checked against the CPUs this
 * process may use, and the calling thread moved off that CPU, so that
 * what it starts from here on is too), then the HAL from the rig config
 * @c (DACs at 0 V) and the publication buffers.  Context: init, on the
 * thread that will be the RT thread.
 * Return: 0 or -errno with @err set (-EINVAL: a loop.cpu or
 * loop.other_cpus this process may not use).
 */
int loop_init(struct loop *l, const struct cfg *c, char *err, size_t errlen);

/*
 * loop_init_unwatched - loop_init for a loop that nobody can subscribe to
 * (flexrig run, flexrigd --once: there is no socket): no
 * telemetry ring, so the ticks publish nothing into it (a run's 500
 * records touched 39 fresh pages of it, ~0.4 ms of the paper run, and
 * mapping its 1.3 MB 0.2 ms more); the status snapshot stays.
 * Context: init, as loop_init.  Return: as loop_init.
 */
int loop_init_unwatched(struct loop *l, const struct cfg *c, char *err, size_t errlen);

/*
 * loop_rt_setup - on the real clock: mlockall, prefault the stack, pin
 * the calling thread to loop.cpu, SCHED_FIFO at the configured priority.
 * Nothing on the virtual clock, which has no deadline to keep.  What
 * cannot be had is a warning on @warn, not a failure.
 * Context: init, on the RT thread.
 */
void loop_rt_setup(struct loop *l, FILE *warn);

/* loop_fini - outputs safe, HAL closed, buffers freed.  Context: init. */
void loop_fini(struct loop *l);

/* ---- CPU placement (cpus.c) ---- */

/*
 * loop_other_cpus - the CPUs every thread but the RT thread is to run on
 * (thread_start), or NULL when loop.cpu pins nothing.  Context: any.
 */
const cpu_set_t *loop_other_cpus(const struct loop *l);

/* ---- the RT loop (loop.c) ---- */

/*
 * loop_run - tick until LOOP_CMD_SHUTDOWN or *@stop, or, with @once,
 * until the submitted experiment has ended.  Outputs are at 0 V when it
 * returns.  Context: the RT thread.  Return: 0.
 */
int loop_run(struct loop *l, const volatile sig_atomic_t *stop, bool once);

/* exp_end_name - "completed", "stopped", ...  Context: any. */
const char *exp_end_name(int end);

/* loop_state_name - "idle", "running", ...  Context: any. */
const char *loop_state_name(int state);

/* Monotonic time in ns.  Context: any. */
int64_t loop_now_ns(void);

/* ---- what other threads hand the RT thread, and back (handover.c) ---- */

/* loop_command - ask the RT thread for @cmd at its next tick.  Context: any. */
void loop_command(struct loop *l, enum loop_cmd cmd);

/*
 * loop_submit - hand a prepared experiment to the RT thread.
 * Context: non-RT.  Return: 0, -EBUSY (one is running or waiting to be
 * collected), or -EPERM (tripped: reset first).
 */
int loop_submit(struct loop *l, struct exp *e);

/*
 * loop_reload - have the RT thread take @c as the rig's config at its
 * next tick with no experiment (the safety limits, for one).  @c must have the same
 * backend and period, and stay valid until replaced again.
 * Context: non-RT.  Return: 0, or -EBUSY (an experiment runs or waits, or a
 * reload is pending).
 */
int loop_reload(struct loop *l, const struct cfg *c);

/* loop_collect - an experiment that has ended, or NULL.  Context: non-RT. */
struct exp *loop_collect(struct loop *l);

/* ---- an experiment made ready and finished, off the RT thread (prepare.c) ---- */

/*
 * exp_prepare - an experiment from @c for loop @l: observer,
 * profiles, ring, and the run directory @dir with its writer thread;
 * first, on a loop that ticks, a wait for the arm at rest (the rig's
 * loop.rest_*: over 0.5 s of ticks, for loop.rest_wait_s at most).
 * Context: init (non-RT).  Return: the experiment, or NULL with @err set
 * and *@code = -errno: -EINVAL for a config problem (the observer, a
 * profile), -EAGAIN for an arm not at rest, -ENOMEM, or any other -errno from the run directory (it
 * could not be made or written: an output error).
 */
struct exp *exp_prepare(const struct cfg *c, const struct loop *l, const char *dir, char *err,
			size_t errlen, int *code);

/* Where an experiment's inputs and outputs are, when a client passed them as descriptors. */
struct exp_where {
	const char *dir;  /* the run directory's absolute name, for replies and records */
	const char *base; /* where its files are opened (runlog_open_at) */
	int dir_fd;	  /* the client's run directory (owned by the run log on success), or -1 */
	int csv_fd[CFG_JOINTS]; /* each joint's CSV profile, or -1 */
};

/*
 * exp_prepare_at - exp_prepare into the existing directory @w names, the
 * CSV profiles read from @w's descriptors.  Context: init.  Return: as
 * exp_prepare (on failure @w->dir_fd stays the caller's).
 */
struct exp *exp_prepare_at(const struct cfg *c, const struct loop *l, const struct exp_where *w,
			   char *err, size_t errlen, int *code);

/*
 * exp_check - the checks a config needs beyond config/'s own, as a
 * cfg_load_checked check: the input shaper (shaping_check), and the
 * Kalman filter and the LQR designed as exp_prepare designs them (an LQR
 * unstable or too slow on the observer model is refused at control.lqr).
 * Context: init.  Return: 0 or nonzero with @key and @msg set.
 */
int exp_check(const struct cfg *c, const char **key, char *msg, size_t len);

/*
 * exp_check_plugin - with control.type plugin, the plugin of @c loaded
 * (any path: the caller's own process), its ABI and symbols checked, its
 * init called in a dry run and what it reported (name, version, the
 * parameters it took) printed to @f as '#' lines; nothing otherwise.
 * Context: init.  Return: 0, or -EINVAL / -ENOMEM with @err set.
 */
int exp_check_plugin(const struct cfg *c, FILE *f, char *err, size_t errlen);

/*
 * exp_print_design - the Kalman filter's and the LQR's designs of @c as
 * '#' lines (nothing without estimator.type kalman).  Context: init.
 * Return: 0 or -errno (the design fails: exp_check says why).
 */
int exp_print_design(const struct cfg *c, FILE *f);

/*
 * exp_finish - drain and close the run log (summary.json), fill @st and
 * @reason, free the experiment.  Context: non-RT.  Return: 0 or -errno
 * from the run log, with @err set.
 */
int exp_finish(struct exp *e, const struct loop *l, struct run_stats *st, char *reason,
	       size_t reasonlen, char *err, size_t errlen);

/*
 * exp_absolute_output_dir - a relative output.dir of @c made absolute
 * against the working directory, once, as a service loads its config:
 * its replies and records then name run directories the same from
 * anywhere.  Context: init.  Return: 0 or -errno with @err set.
 */
int exp_absolute_output_dir(struct cfg *c, char *err, size_t errlen);

/*
 * exp_default_dir - make a new run directory PARENT/NAME-YYYYmmdd-HHMMSS,
 * or with -2, -3, ... added when that exists already, and its name into
 * @out.  Made with mkdir(2) (outfile_mkdir_new), so that experiments
 * started at once never pick the same one.  Context: non-RT.
 * Return: 0 or -errno with @err set.
 */
int exp_default_dir(const char *parent, const char *name, char *out, size_t len, char *err,
		    size_t errlen);

#endif
