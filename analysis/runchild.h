/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runchild.h - `flexrig run` as a child process of an offline command
 * (commission's experiments, sweep's runs), its output in DIR/run.log.
 */
#ifndef FLEXRIG_RUNCHILD_H
#define FLEXRIG_RUNCHILD_H

#include <sys/types.h>

/*
 * run_child_spawn - DIR made (mkdir -p), then posix_spawn of this very
 * program (/proc/self/exe) with @argv, its stdin /dev/null, its stdout and
 * stderr DIR/run.log; not waited for.  Context: init.  Return: 0 with
 * *@pid, or -errno.
 */
int run_child_spawn(char *const argv[], const char *dir, pid_t *pid);

#endif
