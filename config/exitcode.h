/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * exitcode.h - the exit codes every flexrig program uses beyond 0 and 1
 * (sysexits.h's numbers).  In config/ because the first of them is this
 * room's: a bad config is 78 wherever it is found.
 */
#ifndef FLEXRIG_EXITCODE_H
#define FLEXRIG_EXITCODE_H

#define EXIT_CONFIG 78  /* EX_CONFIG: a bad experiment or rig file, no hardware touched */
#define EXIT_USAGE 64   /* EX_USAGE: bad arguments */
#define EXIT_DATAERR 65 /* EX_DATAERR: the input data cannot answer (flexrig fit) */
#define EXIT_NOINPUT 66 /* EX_NOINPUT: no such run (flexrig fit) */
#define EXIT_IOERR 74   /* EX_IOERR: an output file could not be written (full disk, ...) */

#include <errno.h>
#include <stdlib.h>

/*
 * exit_for_output - the exit code of a failure (-errno) to make or write
 * an output file: EXIT_IOERR, but 1 (EXIT_FAILURE) when the process ran
 * out of something of its own (memory, threads, file descriptors), which
 * no other disk would help.  Context: any.
 */
static inline int exit_for_output(int err)
{
	return err == -ENOMEM || err == -EAGAIN || err == -EMFILE || err == -ENFILE ? EXIT_FAILURE
										   : EXIT_IOERR;
}

#endif
