/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webauth.h - may this HTTP request command the arm?  flexrigd decides
 * by the credentials of the process at the other end of its Unix socket;
 * an HTTP request has none, so `flexrig web --allow-control` finds the
 * local user that owns the peer's TCP socket (the kernel's sock_diag, as
 * `ss -e` does) and applies the daemon's own rule to that user.  Peers
 * that are not on this machine are never allowed.  No HTTP library here.
 */
#ifndef FLEXRIG_WEBAUTH_H
#define FLEXRIG_WEBAUTH_H

#include <stdbool.h>
#include <stddef.h>
#include <sys/socket.h>
#include <sys/types.h>

/*
 * webauth_peer_uid - the uid owning the local socket at the far end of a
 * TCP connection whose ends are @peer (theirs) and @local (ours).
 * Context: any.  Return: 0 with *@uid set; -ENOENT if no socket on this
 * machine has that address (a remote peer); -EAFNOSUPPORT for anything
 * but TCP over IPv4/IPv6; -errno from the netlink socket otherwise.
 */
int webauth_peer_uid(const struct sockaddr *peer, const struct sockaddr *local, uid_t *uid);

/* true if @sa is 127.0.0.0/8, ::1 or an IPv4-mapped 127.x address.  Context: any. */
bool webauth_is_loopback(const struct sockaddr *sa);

/*
 * webauth_uid_may_control - flexrigd's rule (peer_privileged, daemon/peer.c), for a
 * user rather than a process: root, the daemon's own user, or a member
 * of @group (primary or supplementary, as /etc/group says).
 * @group (gid_t)-1: root and the daemon's user only.  Context: any.
 */
bool webauth_uid_may_control(uid_t uid, uid_t daemon_uid, gid_t group);

/*
 * webauth_host_is_local - the request's Host header names this machine
 * by a loopback name (localhost, 127.x.x.x, [::1]; any port).  A page
 * served under another name (DNS rebinding) must not send commands.
 * Context: any.
 */
bool webauth_host_is_local(const char *host);

/* What a control request brings.  Strings may be NULL (header absent). */
struct webauth_req {
	bool control_enabled;	      /* started with --allow-control */
	const struct sockaddr *peer;  /* the TCP peer */
	const struct sockaddr *local; /* our end */
	const char *host;	      /* Host header */
	const char *origin;	      /* Origin header */
	const char *content_type;     /* Content-Type header */
	bool daemon_known;	      /* connected to flexrigd, daemon_uid valid */
	uid_t daemon_uid;
	gid_t group;		/* the daemon's control group, (gid_t)-1 if none */
	const char *group_name; /* for messages */
};

/*
 * webauth_check - every condition for forwarding a start or stop:
 * control enabled; a loopback peer whose socket's user flexrigd would
 * accept; a local Host; an Origin, if sent, of that same host; and a
 * JSON body (a cross-site form cannot send one without a CORS preflight,
 * which flexrig web never grants).
 * Context: any.  Return: 0 with *@uid the peer's user, or -EPERM (or
 * -EAGAIN: the daemon is not connected) with the reason in @why.
 */
int webauth_check(const struct webauth_req *r, uid_t *uid, char *why, size_t whylen);

#endif
