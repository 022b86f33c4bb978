/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * cmd.h - the `flexrig` subcommands.  Each takes the arguments after its
 * own name (argv[0] is the subcommand) and returns the process exit code.
 * Context: init (these are whole programs).
 */
#ifndef FLEXRIG_CMD_H
#define FLEXRIG_CMD_H

#include <stdbool.h>

#include "config/exitcode.h"

int cmd_check(int argc, char **argv);
int cmd_modes(int argc, char **argv);
int cmd_report(int argc, char **argv);
int cmd_fit(int argc, char **argv);
int cmd_commission(int argc, char **argv);
int cmd_sweep(int argc, char **argv);
int cmd_safe(int argc, char **argv);
int cmd_probe(int argc, char **argv);
int cmd_canrig(int argc, char **argv);
/* talking to a running flexrigd (cli/client.c, cli/watch.c) */
int cmd_status(int argc, char **argv);
int cmd_watch(int argc, char **argv);
int cmd_start(int argc, char **argv);
int cmd_stop(int argc, char **argv);
int cmd_reset(int argc, char **argv);
int cmd_tail(int argc, char **argv);
int cmd_shutdown(int argc, char **argv);
/* live traces in a browser (web/web.c); weak: absent from a build without libmicrohttpd */
int cmd_web(int argc, char **argv) __attribute__((weak));
/* a run as HDF5 (cli/cmd_export.c); weak: absent from a build without libhdf5 */
int cmd_export(int argc, char **argv) __attribute__((weak));
/*
 * export_after_run - output.hdf5 after `flexrig run` or `flexrig start
 * --wait`: DIR/run.h5, with one line on stdout unless @quiet, or the
 * reason on stderr.  Return: 0, or export's exit code.  Weak, as above.
 */
int export_after_run(const char *prog, const char *dir, bool quiet) __attribute__((weak));

#endif
