/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * commissionrun.c - the runs of `flexrig commission`: each experiment a
 * `flexrig run` child (posix_spawn of /proc/self/exe, its output in
 * DIR/NAME/run.log), one at a time, the rig at rest between them, the
 * progress on stderr from the rows the child has written.  SIGINT and
 * SIGTERM go on to the child, which stops its experiment at 0 V and
 * closes its record; no experiment starts after one.
 */
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "analysis/commission.h"
#include "analysis/runchild.h"
#include "config/exitcode.h"
#include "hal/clock.h"

static volatile sig_atomic_t got_signal;
static volatile pid_t child_pid;

static void on_signal(int sig)
{
	got_signal = sig;
	if (child_pid > 0)
		kill(child_pid, sig);
}

/*
 * A rig of hardware (comedi, can): its experiments run in real time
 * whatever the file's loop.clock says, since the excitation's response is
 * the rig's in real time (on the virtual clock the loop would drive the
 * card as fast as it answers).
 */
static bool hardware(const struct cfg *c)
{
	return c->backend.type == CFG_BACKEND_COMEDI || c->backend.type == CFG_BACKEND_CAN;
}

static int spawn(const char *config, const char *dir, double rig_s, bool real, pid_t *pid)
{
	char dur[64], clk[] = "loop.clock=real";
	char *argv[] = {"flexrig", "run", (char *)config, "--out", (char *)dir, "--quiet",
			"--set",   dur,	  "--set",	  clk,	   NULL};

	snprintf(dur, sizeof(dur), "loop.duration_s=%.17g", rig_s);
	if (!real)
		argv[8] = NULL; /* the file's own loop.clock */
	return run_child_spawn(argv, dir, pid);
}

/* New lines of DIR/run.csv since *@off, counted into *@rows. */
static void count_rows(const char *dir, long *off, long *rows)
{
	char path[CFG_PATH_MAX + 16], buf[65536];
	FILE *f;
	size_t n;

	snprintf(path, sizeof(path), "%s/run.csv", dir);
	f = fopen(path, "re");
	if (!f)
		return;
	if (!fseek(f, *off, SEEK_SET))
		while ((n = fread(buf, 1, sizeof(buf), f)) > 0) {
			for (size_t i = 0; i < n; i++)
				*rows += buf[i] == '\n';
			*off += (long)n;
		}
	fclose(f);
}

int comm_run_child(struct commission *c, const char *config, const char *dir, const char *label,
		   double rig_s, double *wall_s)
{
	struct sigaction sa = {.sa_handler = on_signal}, old_int, old_term;
	double t0 = mono_s(), ticks = rig_s / (c->base.loop.period_ms * 1e-3);
	long off = 0, rows = 0;
	int status = 0, ret;
	pid_t pid;

	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, &old_int);
	sigaction(SIGTERM, &sa, &old_term);
	ret = got_signal ? -EINTR : spawn(config, dir, rig_s, hardware(&c->base), &pid);
	if (!ret)
		child_pid = pid;
	while (!ret) {
		struct timespec ts = {0, 100 * 1000 * 1000};
		pid_t w = waitpid(pid, &status, WNOHANG);

		if (w == pid)
			break;
		if (w < 0 && errno != EINTR) {
			ret = -errno;
			break;
		}
		if (c->tty && !c->quiet) {
			count_rows(dir, &off, &rows);
			/* the first line is the header, the next the columns */
			fprintf(stderr, "\r  %-16s %5.1f of %.1f s rig time, %.1f s  ", label,
				rows > 2 ? (double)(rows - 2) / ticks * rig_s : 0.0, rig_s,
				mono_s() - t0);
		}
		nanosleep(&ts, NULL);
	}
	child_pid = 0;
	sigaction(SIGINT, &old_int, NULL);
	sigaction(SIGTERM, &old_term, NULL);
	if (got_signal)
		c->interrupted = got_signal;
	*wall_s = mono_s() - t0;
	if (ret)
		return ret;
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/* The last line of DIR/run.log (the run's own words on how it ended), "" if none. */
static void last_line(const char *dir, char *out, size_t len)
{
	char path[CFG_PATH_MAX + 16], line[512];
	FILE *f;

	out[0] = '\0';
	snprintf(path, sizeof(path), "%s/run.log", dir);
	f = fopen(path, "re");
	if (!f)
		return;
	while (fgets(line, sizeof(line), f))
		if (line[0] != '\n')
			snprintf(out, len, "%s", line);
	fclose(f);
	out[strcspn(out, "\n")] = '\0';
}

int comm_run_all(struct commission *c)
{
	double rig = 0;

	for (int i = 0; i < c->n_exp; i++)
		rig += c->exp[i].duration_s;
	if (!c->quiet)
		fprintf(stderr,
			"commission: %d excitation experiments, %.0f s of rig time, at most %.3g V "
			"(joint 1) and %.3g V (joint 2)\n",
			c->n_exp, rig, c->amp_V[0], c->amp_V[1]);
	for (int i = 0; i < c->n_exp; i++) {
		struct comm_exp *e = &c->exp[i];
		char cfgpath[CFG_PATH_MAX + 16], label[64];

		snprintf(label, sizeof(label), "[%d/%d] %s", i + 1, c->n_exp, e->name);
		if (comm_write_experiment(c, e))
			return EXIT_IOERR;
		snprintf(cfgpath, sizeof(cfgpath), "%s/excite.yaml", e->dir);
		e->status = comm_run_child(c, cfgpath, e->dir, label, e->duration_s, &e->wall_s);
		if (!c->quiet)
			fprintf(stderr, "%s  %-16s %s, %.1f s of rig time in %.2f s   \n",
				c->tty ? "\r" : "", label,
				e->status == 0	? "done"
				: e->status < 0 ? "could not start"
						: "FAILED",
				e->duration_s, e->wall_s);
		if (c->interrupted) {
			fprintf(stderr,
				"flexrig: commission: interrupted by signal %d during %s: the "
				"outputs are at 0 V; the experiments so far are kept in %s\n",
				c->interrupted, e->name, c->out);
			return 128 + c->interrupted;
		}
		if (e->status) {
			char last[512];

			last_line(e->dir, last, sizeof(last));
			fprintf(
			    stderr,
			    "flexrig: commission: experiment %s failed (exit %d)%s%s; see "
			    "%s/run.log; the outputs are at 0 V, the experiments so far are kept\n",
			    e->name, e->status, last[0] ? ": " : "", last, e->dir);
			return 1;
		}
	}
	return 0;
}
