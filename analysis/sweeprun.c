/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * sweeprun.c - a sweep's runs: each a `flexrig run` child process
 * (posix_spawn of /proc/self/exe, its output in DIR/run.log), as many at
 * a time as --jobs, each read back and its metrics.json written as it
 * ends, with the progress on stderr.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "analysis/report.h"
#include "analysis/runchild.h"
#include "analysis/sweep.h"
#include "analysis/sweep_internal.h"
#include "hal/clock.h"

/* `flexrig run FILE --out DIR --quiet --set ...` as a child (run_child_spawn). */
static int spawn_run(struct sweep *s, struct sweep_run *r)
{
	char kv[SWEEP_OVERRIDES_MAX][2][SWEEP_KV_LEN],
	    sets[SWEEP_OVERRIDES_MAX][2 * SWEEP_KV_LEN + 10];
	char *argv[8 + 2 * SWEEP_OVERRIDES_MAX];
	int n = sweep_run_overrides(s, r, kv), a = 0;

	argv[a++] = "flexrig";
	argv[a++] = "run";
	argv[a++] = (char *)s->file;
	argv[a++] = "--out";
	argv[a++] = r->dir;
	argv[a++] = "--quiet";
	for (int k = 0; k < n; k++) {
		snprintf(sets[k], sizeof(sets[k]), "%.159s=%.159s", kv[k][0], kv[k][1]);
		argv[a++] = "--set";
		argv[a++] = sets[k];
	}
	argv[a] = NULL;
	return run_child_spawn(argv, r->dir, &r->pid);
}

static void progress(const struct sweep *s, int done, int running, int failed, double t0,
		     const char *last)
{
	if (s->quiet)
		return;
	if (s->tty) {
		fprintf(stderr, "\r  sweep: %d/%d done, %d running, %d failed, %.1f s  ", done,
			s->n_runs, running, failed, mono_s() - t0);
		if (done == s->n_runs)
			fputc('\n', stderr);
	} else if (last) {
		fprintf(stderr, "sweep: %d/%d done (%s), %d running, %d failed, %.2f s\n", done,
			s->n_runs, last, running, failed, mono_s() - t0);
	}
}

/*
 * Read run @r back and write its metrics.json.  Return: 0, or 1 (a
 * failure, said on stderr).
 */
static int load_run(struct sweep_run *r)
{
	char err[CFG_ERR_MAX + 256];

	r->rep = malloc(sizeof(*r->rep));
	if (!r->rep || report_load(r->rep, r->dir, err, sizeof(err)) ||
	    report_write_metrics(r->rep, err, sizeof(err))) {
		fprintf(stderr, "flexrig: sweep %s: %s\n", r->label, r->rep ? err : "no memory");
		if (r->rep)
			report_free(r->rep);
		free(r->rep);
		r->rep = NULL;
		return 1;
	}
	runrec_warn(stderr, r->dir, &r->rep->rec); /* a partial record says so */
	return 0;
}

/* Where sweep_run_all is: runs started, running, ended; when each started. */
struct jobs {
	int next, running, done, failed;
	double t0, started[SWEEP_RUNS_MAX];
};

/* Start runs until s->jobs run at once or none is left. */
static void fill_slots(struct sweep *s, struct jobs *j)
{
	while (j->running < s->jobs && j->next < s->n_runs) {
		struct sweep_run *r = &s->runs[j->next];
		int ret = spawn_run(s, r);

		j->started[j->next++] = mono_s();
		if (ret) {
			fprintf(stderr, "\nflexrig: sweep %s: cannot start: %s\n", r->label,
				strerror(-ret));
			r->status = -1;
			j->done++;
			j->failed++;
			continue;
		}
		j->running++;
	}
}

/*
 * Each run is read back as it ends while its successor runs: the cores
 * stay busy, and no pass over all the runs is left for after the last one.
 */
int sweep_run_all(struct sweep *s)
{
	struct jobs j = {.t0 = mono_s()};
	int unread = 0;

	progress(s, 0, 0, 0, j.t0, NULL);
	fill_slots(s, &j);
	while (j.done < s->n_runs) {
		struct sweep_run *r = NULL;
		int status, i;
		pid_t pid;

		if (!j.running) {
			fill_slots(s, &j);
			continue;
		}
		pid = waitpid(-1, &status, 0);
		if (pid < 0) {
			if (errno == EINTR)
				continue;
			break;
		}
		for (i = 0; i < s->n_runs && !r; i++)
			if (s->runs[i].pid == pid)
				r = &s->runs[i];
		if (!r)
			continue;
		r->pid = 0;
		r->wall_s = mono_s() - j.started[r - s->runs];
		r->status = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
		j.running--;
		j.done++;
		if (r->status) {
			j.failed++;
			fprintf(stderr, "%sflexrig: sweep %s: exit %d; see %s/run.log\n",
				s->tty && !s->quiet ? "\n" : "", r->label, r->status, r->dir);
		}
		progress(s, j.done, j.running, j.failed, j.t0, r->label);
		fill_slots(s, &j); /* its successor first, then read it back meanwhile */
		if (!r->status)
			unread += load_run(r);
	}
	s->wall_s = mono_s() - j.t0;
	return j.failed + unread;
}
