/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * peer.c - a socket peer's credentials and what they grant: the right to
 * command (root, the daemon's uid, its group) and the right to have the
 * daemon write into a directory the peer passed as a descriptor.
 */
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include "daemon/peer.h"

bool peer_cred(struct peer *p, int fd)
{
	struct ucred cr;
	socklen_t len = sizeof(cr), glen = sizeof(p->groups);

	p->n_groups = 0;
	if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len))
		return false;
	p->uid = cr.uid;
	p->gid = cr.gid;
	/* more groups than fit: the test below sees only these, which errs
	 * on the side of refusing */
	if (!getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, p->groups, &glen))
		p->n_groups = (int)(glen / sizeof(gid_t));
	return true;
}

static bool peer_in_group(const struct peer *p, gid_t g)
{
	if (p->gid == g)
		return true;
	for (int i = 0; i < p->n_groups; i++)
		if (p->groups[i] == g)
			return true;
	return false;
}

bool peer_privileged(const struct peer *p, gid_t group)
{
	if (p->uid == 0 || p->uid == geteuid())
		return true;
	return group != (gid_t)-1 && peer_in_group(p, group);
}

/* The mode bits @st grants the peer (owner, group or other): rwx as 4, 2, 1. */
static unsigned peer_bits(const struct peer *p, const struct stat *st)
{
	if (st->st_uid == p->uid)
		return (st->st_mode >> 6) & 7;
	if (peer_in_group(p, st->st_gid))
		return (st->st_mode >> 3) & 7;
	return st->st_mode & 7;
}

bool peer_may_write_dir(const struct peer *p, const struct stat *st)
{
	return p->uid == 0 || (peer_bits(p, st) & 3) == 3;
}
