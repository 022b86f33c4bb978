/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runchild.c - `flexrig run` as a child process of an offline command:
 * the run directory made, the child spawned with its output in
 * DIR/run.log (analysis/runchild.h).
 */
#include <fcntl.h>
#include <spawn.h>
#include <stdio.h>
#include <unistd.h>

#include "analysis/runchild.h"
#include "config/cfg.h"
#include "config/outfile.h"

extern char **environ;

int run_child_spawn(char *const argv[], const char *dir, pid_t *pid)
{
	char log[CFG_PATH_MAX + 16];
	posix_spawn_file_actions_t fa;
	int ret = outfile_mkdir_p(dir, NULL, 0);

	if (ret)
		return ret;
	snprintf(log, sizeof(log), "%s/run.log", dir);
	/* each action allocates: one not added would send the run's messages to ours */
	ret = -posix_spawn_file_actions_init(&fa);
	if (!ret)
		ret =
		    -posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
	if (!ret)
		ret = -posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log,
							O_WRONLY | O_CREAT | O_TRUNC, 0644);
	if (!ret)
		ret = -posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
	if (!ret)
		ret = -posix_spawn(pid, "/proc/self/exe", &fa, NULL, argv, environ);
	posix_spawn_file_actions_destroy(&fa);
	return ret;
}
