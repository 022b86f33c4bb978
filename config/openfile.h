/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * openfile.h - opening a file that a user named (an experiment or rig
 * file, a CSV profile, a recording, a run directory's files), and reading
 * its lines with a bound.  The open never blocks, whatever the path names
 * (a FIFO with no writer, a terminal, a device), and anything but a
 * regular file is refused with a message that says what it is.
 */
#ifndef FLEXRIG_OPENFILE_H
#define FLEXRIG_OPENFILE_H

#include <stddef.h>
#include <stdio.h>
#include <sys/types.h>

#define OPENFILE_ANY_SIZE 0 /* @max_bytes of openfile_fd / openfile_stream: no limit */

/*
 * openfile_fd - open @path read-only (O_RDONLY | O_CLOEXEC | O_NOCTTY |
 * O_NONBLOCK), fstat() the descriptor and keep it only if it is a regular
 * file of at most @max_bytes (OPENFILE_ANY_SIZE: any size); then clear
 * O_NONBLOCK, so reads block as on any file.  A file of /proc or /sys
 * says 0 bytes and passes the size check: read with a bound anyway.
 * Errors in @err, always starting "PATH: ":
 *   -errno of open(2)        "PATH: cannot open: No such file or directory"
 *   -EINVAL, not regular     "PATH: not a regular file (a FIFO)" (a directory,
 *                            a character device, a block device, a socket)
 *   -EFBIG, too large        "PATH: 35000000 bytes, more than the 4194304 allowed"
 * Context: init (any thread but the RT one).
 * Return: the descriptor (>= 0; the caller closes it), or -errno.
 */
int openfile_fd(const char *path, off_t max_bytes, char *err, size_t errlen);

/*
 * openfile_check_fd - openfile_fd's checks on a descriptor opened
 * elsewhere (one a client passed over a socket): a regular file of at
 * most @max_bytes, named @name in messages.  Nothing is opened.
 * Context: init.  Return: 0, or -EINVAL / -EFBIG / -errno with @err set.
 */
int openfile_check_fd(int fd, const char *name, off_t max_bytes, char *err, size_t errlen);

/*
 * openfile_stream_fd - openfile_check_fd, then a stream of its own on a
 * duplicate of @fd, from the file's start, into *@f (@fd stays the
 * caller's).  Context: init.  Return: as openfile_stream.
 */
int openfile_stream_fd(int fd, const char *name, off_t max_bytes, FILE **f, char *err,
		       size_t errlen);

/*
 * openfile_stream - openfile_fd, then fdopen(fd, "r") into *@f.
 * Context: init.  Return: 0, or -errno (as openfile_fd; -ENOMEM if
 * fdopen fails) with @err set and *@f NULL.
 */
int openfile_stream(const char *path, off_t max_bytes, FILE **f, char *err, size_t errlen);

/*
 * openfile_getline - getline(3) with a bound: the next line of @f into
 * *@line (grown as needed, the caller frees it; *@cap its size), its
 * newline kept and a NUL after it.  A line longer than @max_len bytes
 * (newline included) is not read further: the buffer never grows past
 * @max_len + 1 bytes, however long the line.  NUL bytes inside a line are
 * kept: compare the length returned with strlen() to find them.
 * Context: init.
 * Return: the line's length (> 0), 0 at the end of the file, -E2BIG for a
 * line longer than @max_len, -ENOMEM, or -EIO (-errno) for a read error.
 */
ssize_t openfile_getline(FILE *f, char **line, size_t *cap, size_t max_len);

#endif
