/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * service.h - flexrigd's service mode (daemon/service.c).
 */
#ifndef FLEXRIG_SERVICE_H
#define FLEXRIG_SERVICE_H

/* service_main - flexrigd -c RIG.yaml [--socket PATH].  Context: a whole program.
 * Return: the exit code: 0 after shutdown or SIGTERM, 64 usage, 78 bad config, 1 else. */
int service_main(int argc, char **argv);

#endif
