/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * plot.c - gnuplot as a child process: posix_spawnp with the script on
 * its standard input and its messages in a file of the temporary
 * directory.  The figures are SVG, drawn by gnuplot; nothing here draws.
 */
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "analysis/page.h"
#include "analysis/plot.h"
#include "config/outfile.h"

#define PLOT_PATH_MAX 1024 /* a kept figure's path */

extern char **environ;

int plot_begin(struct plot *p, char *err, size_t errlen)
{
	const char *tmp = getenv("TMPDIR");

	memset(p, 0, sizeof(*p));
	snprintf(p->dir, sizeof(p->dir), "%s/flexrig-plot-XXXXXX", tmp && *tmp ? tmp : "/tmp");
	if (!mkdtemp(p->dir)) {
		int e = errno;

		errmsg(err, errlen, "%s: %s", p->dir, strerror(e));
		p->dir[0] = '\0';
		return -e;
	}
	p->gp = page_stream(&p->script, &p->script_len); /* a lost line fails plot_run */
	if (!p->gp) {
		errmsg(err, errlen, "out of memory");
		rmdir(p->dir);
		p->dir[0] = '\0';
		return -ENOMEM;
	}
	fprintf(p->gp, "# flexrig figures\n"
		       "set encoding utf8\n"
		       /* linetypes survive `reset`, which each figure starts with */
		       "set linetype 1 lc rgb '" PLOT_RIG_COLOR "' lw 1.6 dt 1 pt 7 ps 0.9\n"
		       "set linetype 2 lc rgb '" PLOT_MODEL_COLOR "' lw 1.6 dt 2 pt 9 ps 1.0\n"
		       "set linetype 3 lc rgb '" PLOT_PAPER_SIM_COLOR "' lw 1.6 dt 1 pt 6 ps 1.4\n"
		       "set linetype 4 lc rgb '" PLOT_PAPER_EXP_COLOR "' lw 1.6 dt 1 pt 4 ps 1.4\n"
		       "set linetype 5 lc rgb '#9467bd' lw 1.6 dt 1 pt 5 ps 0.9\n"
		       "set linetype 6 lc rgb '#ff7f0e' lw 1.6 dt 3 pt 11 ps 1.0\n"
		       "set linetype 7 lc rgb '#7f7f7f' lw 1.0 dt 3 pt 1 ps 1.0\n");
	return 0;
}

int plot_figure(struct plot *p, const char *name, int w, int h)
{
	char path[sizeof(p->path[0])];

	if (p->n >= PLOT_MAX)
		return -ENOSPC;
	snprintf(path, sizeof(path), "%s/%02d-%s.svg", p->dir, p->n, name);
	memcpy(p->path[p->n], path, sizeof(path));
	snprintf(p->name[p->n], sizeof(p->name[p->n]), "%s", name);
	fprintf(p->gp,
		"\nreset\n"
		"set terminal svg size %d,%d font 'DejaVu Sans,13' linewidth 1 "
		"background rgb 'white'\n"
		"set output '%s'\n"
		"set grid lc rgb '#dddddd' lw 1\n"
		"set border lc rgb '#444444'\n"
		"set key box spacing 1.2 noenhanced\n",
		w, h, p->path[p->n]);
	return p->n++;
}

/* Write all of @buf to @fd.  Return: 0 or -errno (-EPIPE if gnuplot quit). */
static int write_all(int fd, const char *buf, size_t len)
{
	while (len) {
		ssize_t n = write(fd, buf, len);

		if (n < 0 && errno == EINTR)
			continue;
		if (n <= 0)
			return n < 0 ? -errno : -EIO;
		buf += n;
		len -= (size_t)n;
	}
	return 0;
}

/* The first line or so of gnuplot's messages, for an error. */
static void read_messages(const char *path, char *out, size_t len)
{
	FILE *f = fopen(path, "re");
	size_t n;

	out[0] = '\0';
	if (!f)
		return;
	n = fread(out, 1, len - 1, f);
	out[n] = '\0';
	fclose(f);
	for (char *q = out; *q; q++)
		if (*q == '\n' && q[1] == '\0')
			*q = '\0';
}

int plot_run(struct plot *p, char *err, size_t errlen)
{
	char *argv[] = {"gnuplot", NULL}, msgs[1024], errpath[300];
	posix_spawn_file_actions_t fa;
	struct sigaction ign = {.sa_handler = SIG_IGN}, old;
	int fds[2], ret, status;
	pid_t pid;

	fprintf(p->gp, "unset output\n");
	if (fflush(p->gp) || ferror(p->gp)) { /* a line of data or script was lost */
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	snprintf(errpath, sizeof(errpath), "%s/gnuplot.err", p->dir);
	if (pipe2(fds, O_CLOEXEC)) {
		ret = -errno;
		errmsg(err, errlen, "pipe: %s", strerror(-ret));
		return ret;
	}
	/* each action allocates: one not added would leave gnuplot our stdin or stderr */
	ret = -posix_spawn_file_actions_init(&fa);
	if (!ret)
		ret = -posix_spawn_file_actions_adddup2(&fa, fds[0], STDIN_FILENO);
	if (!ret)
		ret = -posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
	if (!ret)
		ret = -posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, errpath,
							 O_WRONLY | O_CREAT | O_TRUNC, 0600);
	if (!ret)
		ret = -posix_spawnp(&pid, "gnuplot", &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	close(fds[0]);
	if (ret == -ENOMEM) {
		close(fds[1]);
		errmsg(err, errlen, "out of memory");
		return ret;
	}
	if (ret) {
		close(fds[1]);
		errmsg(err, errlen, "cannot run gnuplot: %s (Debian: apt-get install gnuplot-nox)",
			strerror(-ret));
		return ret == -ENOENT ? -ENOENT : ret;
	}
	/* if gnuplot dies early, a write must fail with EPIPE, not kill us */
	sigaction(SIGPIPE, &ign, &old);
	ret = write_all(fds[1], p->script, p->script_len);
	close(fds[1]);
	sigaction(SIGPIPE, &old, NULL);
	while (waitpid(pid, &status, 0) < 0 && errno == EINTR)
		;
	read_messages(errpath, msgs, sizeof(msgs));
	if (ret || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
		errmsg(err, errlen, "gnuplot failed (%s): %s",
			WIFEXITED(status) ? "exit status" : "killed",
			msgs[0] ? msgs : "no message");
		return -EIO;
	}
	for (int i = 0; i < p->n; i++) {
		struct stat st;

		if (stat(p->path[i], &st) || st.st_size == 0) {
			errmsg(err, errlen, "gnuplot wrote no %s: %s", p->path[i],
				msgs[0] ? msgs : "no message");
			return -EIO;
		}
	}
	return 0;
}

int plot_keep(const struct plot *p, const char *dir, char *err, size_t errlen)
{
	for (int i = 0; i < p->n; i++) {
		char dest[PLOT_PATH_MAX], *data = NULL;
		size_t len = 0;
		FILE *in, *mem;
		char buf[8192];
		size_t n;
		int ret = 0;

		snprintf(dest, sizeof(dest), "%s/figure-%s.svg", dir, p->name[i]);
		in = fopen(p->path[i], "re");
		if (!in) {
			ret = -errno;
			errmsg(err, errlen, "%s: %s", p->path[i], strerror(-ret));
			return ret;
		}
		/* read whole, then written whole: a full disk leaves no cut figure */
		mem = page_stream(&data, &len);
		if (!mem) {
			fclose(in);
			errmsg(err, errlen, "%s: out of memory", dest);
			return -ENOMEM;
		}
		while ((n = fread(buf, 1, sizeof(buf), in)) > 0)
			if (fwrite(buf, 1, n, mem) != n)
				ret = -ENOMEM;
		if (ferror(in))
			ret = -EIO;
		fclose(in);
		if (fclose(mem) && !ret)
			ret = -ENOMEM;
		if (ret) {
			free(data);
			errmsg(err, errlen, "%s: %s", p->path[i], strerror(-ret));
			return ret;
		}
		ret = outfile_write(dest, data, len, err, errlen);
		free(data);
		if (ret)
			return ret;
	}
	return 0;
}

void plot_end(struct plot *p)
{
	char path[300];

	if (p->gp)
		fclose(p->gp);
	free(p->script);
	if (p->dir[0]) {
		for (int i = 0; i < p->n; i++)
			unlink(p->path[i]);
		snprintf(path, sizeof(path), "%s/gnuplot.err", p->dir);
		unlink(path);
		rmdir(p->dir);
	}
	memset(p, 0, sizeof(*p));
}

