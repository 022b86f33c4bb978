/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commission.h - `flexrig commission FILE --out DIR`: from a rig file to a
 * calibrated one.  Designed excitation experiments within the file's
 * safety limits (commission.c), each an ordinary `flexrig run` child
 * under DIR (commissionrun.c); the unknowns identified over them together
 * by fit's least squares, refused where the experiments do not determine
 * them, and checked on a held-back experiment (commissionfit.c); then
 * DIR/commissioned.yaml, commission.json and commission.html, and a
 * closed-loop step run on commissioned.yaml to confirm it
 * (commissionout.c).  The command is cli/cmd_commission.c;
 * docs/commission.md.
 */
#ifndef FLEXRIG_COMMISSION_H
#define FLEXRIG_COMMISSION_H

#include <stdbool.h>
#include <stddef.h>

#include "analysis/fit.h"
#include "analysis/tracking.h"
#include "config/cfg.h"
#include "model/lqgdesign.h"

#define COMM_EXPS_MAX	4
#define COMM_SETS_MAX	64
#define COMM_PARAMS_MAX FIT_PARAMS_MAX

/* One excitation experiment: a run directory under DIR. */
struct comm_exp {
	char name[32];		/* "excite-joint1", ... */
	char dir[CFG_PATH_MAX]; /* DIR/NAME */
	bool drive[CFG_JOINTS]; /* which joints it excites */
	unsigned seed;		/* of its pulse widths */
	bool held_back;		/* the validation experiment, not fitted */
	double duration_s;
	double amp_V[CFG_JOINTS]; /* its amplitude per joint (0: not driven) */
	double peak_rad[CFG_JOINTS], peak_rate[CFG_JOINTS], peak_defl_m[CFG_JOINTS]; /* predicted */
	int status; /* the child's exit: 0 ran, -1 not run, 128+sig killed */
	double wall_s;
	double rms_valid[FIT_SIGNALS]; /* held back: identified model - rig, RMS */
	double rms_file[FIT_SIGNALS];  /* held back: the file's model - rig, RMS */
};

struct commission {
	const char *file;
	char out[CFG_PATH_MAX];
	struct cfg_override sets[COMM_SETS_MAX];
	int n_sets;
	char *params_arg; /* --params, or NULL: the defaults */
	bool quiet, tty;
	double max_volts; /* excitation amplitude at most (--max-volts) */
	double max_corr;  /* refusal limits */
	double max_rel_sigma;
	double max_residual; /* misfit RMS over the sensor's noise, at most */
	int id_modes;	     /* the identification's modes per link (--modes) */
	char id_modes_arg[16];
	struct cfg base;	  /* FILE with --set */
	double amp_V[CFG_JOINTS]; /* each joint's amplitude in its own experiment */
	int n_exp;
	struct comm_exp exp[COMM_EXPS_MAX];
	int interrupted; /* the signal that stopped it, 0 none */
	struct fit *fit; /* the identification */
	int fit_code;	 /* 0 identified, else the exit code of the refusal or failure */
	char refusal[1200];
	double fit_wall_s;
	/* the start from the gauges' spectra (commissionseed.c): the distance
	 * at the file's values and at the start, model runs, wall time */
	double seed_d0, seed_d, seed_wall_s;
	int seed_evals;
	/* the held-back experiment: measured, predicted identified, predicted by the file */
	size_t v_n;
	double v_period_s;
	double *v_meas, *v_pred, *v_file; /* v_n x FIT_SIGNALS */
	/* the sim's hidden knobs re-expressed in commissioned.yaml: what they could not keep */
	/* the LQG designed on commissioned.yaml (model/lqgdesign.c): its margins
	 * at the plant inputs (valid false: the file has no LQR), or why the
	 * design refused it (the file's control.lqr.max_pole_radius, min_*) */
	struct lqg_margins margins;
	char design_err[CFG_ERR_MAX];
	/* the confirming step */
	bool confirm_ran;
	int confirm_status;
	char confirm_dir[CFG_PATH_MAX];
	struct tracking trk;
	char confirm_note[256];
	double wall_s;
};

/*
 * comm_plan - FILE with --set into @c->base, then the experiments: their
 * excitation amplitudes chosen on the file's model so that each stays
 * within half the safety limits.  Context: init.  Return: 0, or an exit
 * code (EXIT_CONFIG: the file does not load, or its limits leave no room
 * to excite a joint) with the reason on stderr.
 */
int comm_plan(struct commission *c);

/*
 * comm_excitation - experiment @e's command for joint @j at time @t_s
 * (amplitude @amp_V).  Context: any.
 */
double comm_excitation(const struct comm_exp *e, int j, double amp_V, double t_s);

/*
 * comm_write_experiment - DIR/NAME/excite.yaml (the file's rig and
 * backend, open loop, the excitation as csv profiles) and its csv files.
 * Context: init.  Return: 0 or -errno with the reason on stderr.
 */
int comm_write_experiment(const struct commission *c, const struct comm_exp *e);

/*
 * comm_run_child - `flexrig run CONFIG --out DIR --quiet --set
 * loop.duration_s=RIG_S` as a child, its
 * output in DIR/run.log, waited for; SIGINT and SIGTERM reach it (it puts
 * the outputs at 0 V and ends its record) and are remembered in
 * c->interrupted.  Context: init.  Return: the child's exit status (0
 * ran), 128+sig, or -errno (it could not start).
 */
int comm_run_child(struct commission *c, const char *config, const char *dir, const char *label,
		   double rig_s, double *wall_s);

/* comm_run_all - every experiment in turn, with the progress.  Return: 0, or an exit code. */
int comm_run_all(struct commission *c);

/*
 * comm_identify - the fit over the experiments not held back, the
 * refusals, then the held-back experiment predicted.  Context: init.
 * Return: 0, or the exit code (EXIT_DATAERR: refused, c->refusal says why).
 */
int comm_identify(struct commission *c);

/*
 * comm_seed - the start of @f's search for the links' EI and the payload's
 * mass and inertia, those of them @f fits: grid searches for the values
 * whose model gauge spectra over the runs match the rig's best (each
 * parameter's guess); the distances in @c.  Context: init.  Return: 0 or
 * -errno (the file's model has no modes, out of memory).
 */
int comm_seed(struct commission *c, struct fit *f);

/*
 * comm_write_yaml - DIR/commissioned.yaml: the file with its --set, each
 * identified value in place with its sigma; on the sim, its hidden knobs
 * re-expressed so that the plant stays the one commissioned.
 * Context: init.  Return: 0 or EXIT_IOERR.
 */
int comm_write_yaml(struct commission *c);

/*
 * comm_confirm - the closed-loop step: `flexrig run DIR/commissioned.yaml`
 * into DIR/confirm, its tracking measured against the targets.  A file
 * without a controller has none (said in c->confirm_note).
 * Context: init.  Return: 0, or an exit code (1: the step missed a target).
 */
int comm_confirm(struct commission *c);

/*
 * comm_write_report - DIR/commission.json (whatever the outcome) and,
 * once identified, DIR/commission.html.  Context: init.
 * Return: 0 or an exit code.
 */
int comm_write_report(struct commission *c, int code);

void comm_free(struct commission *c);

#endif
