/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * peer.h - who is at the other end of a Unix socket: the uid, gid and
 * groups the kernel vouches for (SO_PEERCRED, SO_PEERGROUPS), and what
 * they grant there: the right to command the daemon, the right to have
 * it write into a directory they passed.
 */
#ifndef FLEXRIG_PEER_H
#define FLEXRIG_PEER_H

#include <stdbool.h>
#include <sys/stat.h>
#include <sys/types.h>

#define PEER_GROUPS_MAX 64

struct peer {
	uid_t uid;
	gid_t gid, groups[PEER_GROUPS_MAX];
	int n_groups;
};

/* peer_cred - the credentials of @fd's peer into @p.  Context: non-RT.  Return: false if none. */
bool peer_cred(struct peer *p, int fd);

/*
 * peer_privileged - may @p command the daemon: root, the daemon's own
 * uid, or a member of @group ((gid_t)-1: no group).  Context: any.
 */
bool peer_privileged(const struct peer *p, gid_t group);

/*
 * peer_may_write_dir - could @p make files in the directory @st is of
 * (fstat of a descriptor it passed, never a path): root, or its write and
 * search bits.  ACLs are not consulted: a directory writable only through
 * one is refused.  Context: any.
 */
bool peer_may_write_dir(const struct peer *p, const struct stat *st);

#endif
