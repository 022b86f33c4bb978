/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * experiment.c - one experiment from a YAML file to a run directory:
 * `flexrig run FILE --out DIR` and `flexrigd --once FILE --out DIR`.
 * The main thread becomes the RT thread; a progress thread prints, the
 * run log's writer thread writes.  Every exit path leaves the DACs at 0 V.
 */
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/cmdline.h"
#include "config/exitcode.h"
#include "daemon/experiment.h"
#include "daemon/loop.h"
#include "daemon/runlog.h"
#include "daemon/thread.h"
#include "hal/clock.h"
#include "model/shaping.h"

#define OVERRIDES_MAX 64

static volatile sig_atomic_t stop_flag; /* the one mutable file-scope state */

static void on_signal(int sig)
{
	(void)sig;
	stop_flag = 1;
}

#define PROGRESS_EVERY_NS 200000000 /* the progress line five times a second */

/* The progress line on a terminal; without one, no thread at all. */
struct progress {
	struct loop *loop;
	uint64_t total;
	pthread_t thread;
	bool started;
	pthread_mutex_t lock;
	pthread_cond_t wake; /* done: the run has ended, the line goes at once */
	bool done;	     /* under lock */
};

/* Non-RT: a progress line, five times a second until the run ends. */
static void *progress_main(void *arg)
{
	struct progress *p = arg;
	const struct loop *l = p->loop;
	int64_t next_ns = mono_ns();

	pthread_mutex_lock(&p->lock);
	while (!p->done) {
		struct timespec until;
		struct loop_status ls;

		next_ns += PROGRESS_EVERY_NS;
		until.tv_sec = next_ns / 1000000000;
		until.tv_nsec = next_ns % 1000000000;
		while (!p->done && pthread_cond_timedwait(&p->wake, &p->lock, &until) != ETIMEDOUT)
			;
		if (p->done)
			break;
		pthread_mutex_unlock(&p->lock); /* a terminal may block; progress_stop must not */
		status_read(&l->status, &ls);
		uint64_t t = ls.exp_tick;
		double sim_s = (double)t * (double)l->period_ns * 1e-9;
		fprintf(stderr, "\r  %s: t = %6.2f / %.2f s  tick %llu / %llu  ", l->cfg->name,
			sim_s, l->cfg->loop.duration_s, (unsigned long long)t,
			(unsigned long long)p->total);
		fflush(stderr);
		pthread_mutex_lock(&p->lock);
	}
	pthread_mutex_unlock(&p->lock);
	fprintf(stderr, "\r%-78s\r", "");
	return NULL;
}

/* Start the progress line's thread, off the RT thread's CPU.  Context: init. */
static void progress_start(struct progress *p, struct loop *l, uint64_t total)
{
	pthread_condattr_t ca;

	p->loop = l;
	p->total = total;
	pthread_mutex_init(&p->lock, NULL);
	pthread_condattr_init(&ca);
	pthread_condattr_setclock(&ca, CLOCK_MONOTONIC);
	pthread_cond_init(&p->wake, &ca);
	pthread_condattr_destroy(&ca);
	p->started = !thread_start(&p->thread, "flexrig-prog", THREAD_STACK_SMALL,
				   loop_other_cpus(l), progress_main, p);
	if (!p->started) { /* no progress line, nothing else lost */
		pthread_cond_destroy(&p->wake);
		pthread_mutex_destroy(&p->lock);
	}
}

/* End it: woken, not waited for.  Context: init. */
static void progress_stop(struct progress *p)
{
	if (!p->started)
		return;
	pthread_mutex_lock(&p->lock);
	p->done = true;
	pthread_cond_signal(&p->wake);
	pthread_mutex_unlock(&p->lock);
	pthread_join(p->thread, NULL);
	pthread_cond_destroy(&p->wake);
	pthread_mutex_destroy(&p->lock);
	p->started = false;
}

/* @prog's usage, for struct cmdline */
static void usage(char *out, size_t len, const char *prog)
{
	snprintf(out, len,
		 "%s FILE [--out DIR] [--set KEY=VALUE]... [--clock virtual|real] [--quiet]\n"
		 "  runs one experiment and writes DIR/run.csv, DIR/summary.json, DIR/config.yaml",
		 prog);
}

static double jnum(json_t *o, const char *path)
{
	/* "a.b.c" or "a.b[1].c"-free: dotted keys with integer segments for arrays */
	char buf[128], *save = NULL, *tok;
	json_t *cur = o;

	snprintf(buf, sizeof(buf), "%s", path);
	for (tok = strtok_r(buf, ".", &save); tok && cur; tok = strtok_r(NULL, ".", &save)) {
		if (json_is_array(cur))
			cur = json_array_get(cur, (size_t)atoi(tok));
		else
			cur = json_object_get(cur, tok);
	}
	return cur && json_is_number(cur) ? json_number_value(cur) : NAN;
}

/* Column @c of the summary's table (rig 1, model 1, rig 2, model 2) has "settled": false. */
static bool not_settled(json_t *s, int c)
{
	json_t *side = json_object_get(s, c % 2 ? "model" : "rig");
	json_t *link = json_array_get(json_object_get(side, "links"), (size_t)(c / 2));

	return json_is_false(json_object_get(link, "settled"));
}

int experiment_print_summary(const char *dir, FILE *f)
{
	char path[CFG_PATH_MAX + 32];
	json_error_t jerr;
	json_t *s;

	snprintf(path, sizeof(path), "%s/summary.json", dir);
	s = json_load_file(path, 0, &jerr);
	if (!s) {
		fprintf(f, "flexrig: cannot read %s: %s\n", path, jerr.text);
		return -1;
	}
	fprintf(f,
		"%s: %s, %.0f ticks, %.0f overruns, %.0f dropped records (%s clock, %.3f s wall)\n",
		json_string_value(json_object_get(s, "name")),
		json_string_value(json_object_get(s, "end_reason")), jnum(s, "ticks"),
		jnum(s, "overruns"), jnum(s, "dropped_records"),
		json_string_value(json_object_get(s, "clock")), jnum(s, "wall_s"));
	fprintf(f, "\n                     link 1              link 2\n");
	fprintf(f, "                     rig      model      rig      model\n");
	static const struct {
		const char *label, *key;
		double scale;
	} rows[] = {
	    {"steady state (rad)", "steady_state_rad", 1},
	    {"settling time (s)", "settling_time_s", 1},
	    {"overshoot (%)", "overshoot_pct", 1},
	    {"max deflection (mm)", "max_deflection_mm", 1},
	};
	bool unsettled = false;

	for (size_t i = 0; i < sizeof(rows) / sizeof(rows[0]); i++) {
		char k[4][96], cell[4][32];

		for (int j = 0; j < 2; j++) {
			snprintf(k[2 * j], sizeof(k[0]), "rig.links.%d.%s", j, rows[i].key);
			snprintf(k[2 * j + 1], sizeof(k[0]), "model.links.%d.%s", j, rows[i].key);
		}
		for (int c = 0; c < 4; c++) {
			bool late = i == 1 && not_settled(s, c);

			/* a settling time that is only the record's length is no settling time */
			snprintf(cell[c], sizeof(cell[c]), "%s%.3f", late ? ">" : "",
				 jnum(s, k[c]));
			unsettled |= late;
		}
		fprintf(f, "  %-19s %8s %8s   %8s %8s\n", rows[i].label, cell[0], cell[1], cell[2],
			cell[3]);
	}
	if (unsettled)
		fprintf(f,
			"  (>: not settled within the record, which ends outside the 2 %% band)\n");
	fprintf(f, "\n  observer error (rig - model)   link 1      link 2\n");
	fprintf(f, "  angle RMS (mrad)            %9.3f   %9.3f\n",
		1e3 * jnum(s, "observer.rms_angle_error_rad.0"),
		1e3 * jnum(s, "observer.rms_angle_error_rad.1"));
	fprintf(f, "  angle max (mrad)            %9.3f   %9.3f\n",
		1e3 * jnum(s, "observer.max_angle_error_rad.0"),
		1e3 * jnum(s, "observer.max_angle_error_rad.1"));
	fprintf(f, "  deflection RMS (mm)         %9.4f   %9.4f\n",
		jnum(s, "observer.rms_deflection_error_mm.0"),
		jnum(s, "observer.rms_deflection_error_mm.1"));
	const char *clk = json_string_value(json_object_get(s, "clock"));
	if (clk && !strcmp(clk, "real"))
		fprintf(f,
			"\n  loop: period %.1f ms, wake-up latency p50 %.1f us, p99 %.1f us, "
			"max %.1f us\n",
			jnum(s, "loop.period_ns") * 1e-6, jnum(s, "loop.latency_ns.p50") * 1e-3,
			jnum(s, "loop.latency_ns.p99") * 1e-3,
			jnum(s, "loop.latency_ns.max") * 1e-3);
	else
		fprintf(f,
			"\n  loop: period %.1f ms on the virtual clock; tick work p50 %.1f us, "
			"p99 %.1f us\n",
			jnum(s, "loop.period_ns") * 1e-6, jnum(s, "loop.compute_ns.p50") * 1e-3,
			jnum(s, "loop.compute_ns.p99") * 1e-3);
	fprintf(f, "  files: %s/run.csv, %s/summary.json, %s/config.yaml\n", dir, dir, dir);
	json_decref(s);
	return 0;
}

/* What the command line asks for. */
struct run_args {
	const char *file, *out; /* out NULL: a new directory under output.dir */
	struct cfg_override over[OVERRIDES_MAX];
	int n_over;
	bool quiet;
};

/* What a run's end hands to experiment_main_then's caller (struct cfg is declared there). */
typedef int (*run_after_fn)(const char *prog, const struct cfg *c, const char *dir, bool quiet);

/*
 * Step 1: the command line into @a, --clock as a loop.clock override.
 * Return: -1 to go on, or the exit code (usage, --help).
 */
static int parse_args(const char *prog, int argc, char **argv, struct run_args *a)
{
	static const struct option opts[] = {
	    {"out", required_argument, NULL, 'o'},   {"set", required_argument, NULL, 's'},
	    {"clock", required_argument, NULL, 'k'}, {"quiet", no_argument, NULL, 'q'},
	    {"help", no_argument, NULL, 'h'},	     {0, 0, 0, 0},
	};
	char use[256];
	struct cmdline cl = {
	    .usage = use, .shortopts = "o:s:qh", .longopts = opts, .min_args = 1, .max_args = 1};
	const char *clock_arg = NULL;
	int opt;

	memset(a, 0, sizeof(*a));
	usage(use, sizeof(use), prog);
	while ((opt = cmdline_next(&cl, argc, argv)) != -1) {
		switch (opt) {
		case 'o':
			if (!optarg[0]) {
				fprintf(stderr, "%s: --out needs a directory, got ''\n", prog);
				return cmdline_usage_error(&cl);
			}
			a->out = optarg;
			break;
		case 's':
			if (a->n_over == OVERRIDES_MAX ||
			    cfg_override_parse(optarg, &a->over[a->n_over])) {
				fprintf(stderr, "%s: --set wants KEY=VALUE, got '%s'\n", prog,
					optarg);
				return EXIT_USAGE;
			}
			a->n_over++;
			break;
		case 'k':
			clock_arg = optarg;
			break;
		default: /* 'q' */
			a->quiet = true;
			break;
		}
	}
	if (cl.code >= 0)
		return cl.code;
	a->file = argv[optind];
	if (clock_arg) {
		if (strcmp(clock_arg, "virtual") && strcmp(clock_arg, "real")) {
			fprintf(stderr, "%s: --clock is 'virtual' or 'real', not '%s'\n", prog,
				clock_arg);
			return EXIT_USAGE;
		}
		if (a->n_over == OVERRIDES_MAX)
			return EXIT_USAGE;
		a->over[a->n_over].key = "loop.clock";
		a->over[a->n_over].value = clock_arg;
		a->n_over++;
	}
	return -1;
}

/*
 * Step 2: the config @cfg, checked as exp_prepare will need it (config
 * errors touch no hardware), and the run directory @dir: --out, or one
 * made now under output.dir.  Return: -1 to go on, or the exit code.
 */
static int load_config(const char *prog, const struct run_args *a, struct cfg *cfg, char *dir,
		       size_t len)
{
	char err[CFG_ERR_MAX];

	if (cfg_load_checked(a->file, a->over, a->n_over, exp_check, cfg, err, sizeof(err))) {
		fprintf(stderr, "%s: %s\n", prog, err);
		return EXIT_CONFIG;
	}
	if (a->out && snprintf(dir, len, "%s", a->out) >= (int)len) {
		fprintf(stderr, "%s: run directory name too long\n", prog);
		return EXIT_USAGE;
	}
	if (!a->out && exp_default_dir(cfg->output.dir[0] ? cfg->output.dir : "runs", cfg->name,
				       dir, len, err, sizeof(err))) {
		fprintf(stderr, "%s: %s\n", prog, err);
		return EXIT_IOERR;
	}
	return -1;
}

/* Step 3: SIGINT and SIGTERM stop the run (its experiment ends as stopped). */
static void catch_signals(void)
{
	struct sigaction sa;

	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
}

/*
 * Step 4: the loop @l on @cfg and the experiment prepared and handed to
 * it; this thread made the RT thread; the progress line @p started.  A
 * failure leaves no directory made for it behind.  Return: -1 to go on
 * (to loop_run), or the exit code.
 */
static int start_run(const char *prog, const struct run_args *a, const struct cfg *cfg,
		     const char *dir, struct loop *l, struct progress *p)
{
	char err[CFG_ERR_MAX];
	struct exp *exp;
	int ret;

	/* no socket: nobody reads the telemetry */
	ret = loop_init_unwatched(l, cfg, err, sizeof(err));
	if (ret) {
		fprintf(stderr, "%s: %s\n", prog, err);
		if (!a->out)
			rmdir(dir);
		return ret == -EINVAL ? EXIT_CONFIG : EXIT_FAILURE;
	}
	exp = exp_prepare(cfg, l, dir, err, sizeof(err), &ret);
	if (!exp) {
		fprintf(stderr, "%s: %s\n", prog, err);
		loop_fini(l);
		if (!a->out)
			rmdir(dir); /* made above for this run: leave none behind */
		return ret == -EINVAL ? EXIT_CONFIG : exit_for_output(ret);
	}
	loop_submit(l, exp);
	loop_rt_setup(l, stderr);
	if (!a->quiet && isatty(STDERR_FILENO))
		progress_start(p, l, exp->n_ticks);
	return -1;
}

/*
 * Step 5, after loop_run: the device closed, the experiment collected
 * and finished (its run log drained and closed), the loop taken down;
 * how it ended said, the summary printed, and @after run when the config
 * asks for run.h5.  Return: the exit code.
 */
static int finish_run(const char *prog, const struct run_args *a, const struct cfg *cfg,
		      const char *dir, struct loop *l, run_after_fn after)
{
	char err[CFG_ERR_MAX], reason[256];
	struct run_stats st;
	struct exp *exp;
	int ret, end, code = EXIT_SUCCESS;

	hal_close(&l->hal); /* outputs safe and the device closed first */
	exp = loop_collect(l);
	end = exp ? exp->end : EXP_SHUTDOWN;
	ret = exp ? exp_finish(exp, l, &st, reason, sizeof(reason), err, sizeof(err)) : 0;
	loop_fini(l);
	if (ret) {
		fprintf(stderr, "%s: run log: %s\n", prog, err);
		code = exit_for_output(ret); /* outputs incomplete; a fault below says more */
	}
	if (end == EXP_FAULT) {
		fprintf(stderr, "%s: %s; outputs are at 0 V\n", prog, reason);
		code = EXIT_FAILURE;
	} else if (end != EXP_DONE) {
		fprintf(stderr, "%s: %s by signal; outputs are at 0 V\n", prog, reason);
	}
	if (!a->quiet && !ret)
		experiment_print_summary(dir, stdout);
	if (!ret && cfg->output.hdf5) {
		int r = after ? after(prog, cfg, dir, a->quiet) : 0;

		if (!after)
			fprintf(stderr,
				"%s: output.hdf5: run.h5 is written by flexrig run and "
				"flexrig start --wait, not here: `flexrig export %s`\n",
				prog, dir);
		if (r && !code)
			code = r;
	}
	return code;
}

int experiment_main(const char *prog, int argc, char **argv)
{
	return experiment_main_then(prog, argc, argv, NULL);
}

int experiment_main_then(const char *prog, int argc, char **argv, run_after_fn after)
{
	static struct cfg cfg; /* large; and the loop keeps a pointer to it */
	static struct loop loop;
	struct run_args a;
	struct progress prog_thr = {0};
	char dir[CFG_PATH_MAX];
	int code = parse_args(prog, argc, argv, &a);

	if (code < 0)
		code = load_config(prog, &a, &cfg, dir, sizeof(dir));
	if (code >= 0)
		return code;
	catch_signals();
	code = start_run(prog, &a, &cfg, dir, &loop, &prog_thr);
	if (code >= 0)
		return code;

	loop_run(&loop, &stop_flag, true);

	progress_stop(&prog_thr);
	return finish_run(prog, &a, &cfg, dir, &loop, after);
}
