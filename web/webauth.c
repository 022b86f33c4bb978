/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * webauth.c - who is behind an HTTP request, and may they command the
 * arm.  The peer's user comes from the kernel (NETLINK_SOCK_DIAG exact
 * lookup of the peer's own TCP socket), never from anything the request
 * says about itself; the rule is flexrigd's.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <grp.h>
#include <linux/inet_diag.h>
#include <linux/netlink.h>
#include <linux/sock_diag.h>
#include <netinet/in.h>
#include <pwd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/time.h>
#include <unistd.h>

#include "config/errmsg.h"
#include "web/webauth.h"

/* An IPv4-mapped IPv6 address as the IPv4 address it is; others as they are. */
static void unmap(const struct sockaddr *in, struct sockaddr_storage *out)
{
	const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)in;

	memset(out, 0, sizeof(*out));
	if (in->sa_family == AF_INET6 && IN6_IS_ADDR_V4MAPPED(&s6->sin6_addr)) {
		struct sockaddr_in *s4 = (struct sockaddr_in *)out;
		s4->sin_family = AF_INET;
		s4->sin_port = s6->sin6_port;
		memcpy(&s4->sin_addr, &s6->sin6_addr.s6_addr[12], 4);
	} else if (in->sa_family == AF_INET6) {
		memcpy(out, in, sizeof(struct sockaddr_in6));
	} else if (in->sa_family == AF_INET) {
		memcpy(out, in, sizeof(struct sockaddr_in));
	} else {
		out->ss_family = in->sa_family;
	}
}

bool webauth_is_loopback(const struct sockaddr *sa)
{
	struct sockaddr_storage u;

	unmap(sa, &u);
	if (u.ss_family == AF_INET)
		return (ntohl(((struct sockaddr_in *)&u)->sin_addr.s_addr) >> 24) == 127;
	if (u.ss_family == AF_INET6)
		return IN6_IS_ADDR_LOOPBACK(&((struct sockaddr_in6 *)&u)->sin6_addr);
	return false;
}

/* Address and port of @sa into the diag id's @addr / *@port. */
static void put_end(const struct sockaddr_storage *sa, __be32 *addr, __be16 *port)
{
	if (sa->ss_family == AF_INET) {
		const struct sockaddr_in *s4 = (const struct sockaddr_in *)sa;
		addr[0] = s4->sin_addr.s_addr;
		*port = s4->sin_port;
	} else {
		const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)sa;
		memcpy(addr, &s6->sin6_addr, 16);
		*port = s6->sin6_port;
	}
}

int webauth_peer_uid(const struct sockaddr *peer, const struct sockaddr *local, uid_t *uid)
{
	struct sockaddr_storage p, l;
	struct sockaddr_nl nl = {.nl_family = AF_NETLINK};
	struct {
		struct nlmsghdr nlh;
		struct inet_diag_req_v2 r;
	} req;
	union {
		struct nlmsghdr nlh;
		char buf[8192];
	} rep;
	struct timeval tv = {.tv_sec = 1, .tv_usec = 0};
	int fd, ret = -ENOENT;
	ssize_t n;

	unmap(peer, &p);
	unmap(local, &l);
	if ((p.ss_family != AF_INET && p.ss_family != AF_INET6) || p.ss_family != l.ss_family)
		return -EAFNOSUPPORT;
	memset(&req, 0, sizeof(req));
	req.nlh.nlmsg_len = sizeof(req);
	req.nlh.nlmsg_type = SOCK_DIAG_BY_FAMILY;
	req.nlh.nlmsg_flags = NLM_F_REQUEST; /* exact lookup, not a dump */
	req.nlh.nlmsg_seq = 1;
	req.r.sdiag_family = (__u8)p.ss_family;
	req.r.sdiag_protocol = IPPROTO_TCP;
	req.r.idiag_states = ~0U;
	/* the peer's socket: its local end is their address, its remote end ours */
	put_end(&p, req.r.id.idiag_src, &req.r.id.idiag_sport);
	put_end(&l, req.r.id.idiag_dst, &req.r.id.idiag_dport);
	req.r.id.idiag_cookie[0] = INET_DIAG_NOCOOKIE;
	req.r.id.idiag_cookie[1] = INET_DIAG_NOCOOKIE;

	fd = socket(AF_NETLINK, SOCK_DGRAM | SOCK_CLOEXEC, NETLINK_SOCK_DIAG);
	if (fd < 0)
		return -errno;
	setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
	if (sendto(fd, &req, sizeof(req), 0, (struct sockaddr *)&nl, sizeof(nl)) < 0) {
		ret = -errno;
		goto out;
	}
	n = recv(fd, rep.buf, sizeof(rep.buf), 0);
	if (n < 0) {
		ret = -errno;
		goto out;
	}
	for (struct nlmsghdr *h = &rep.nlh; NLMSG_OK(h, (size_t)n); h = NLMSG_NEXT(h, n)) {
		if (h->nlmsg_type == NLMSG_ERROR) {
			const struct nlmsgerr *e = NLMSG_DATA(h);
			ret = e->error ? e->error : -ENOENT;
			break;
		}
		if (h->nlmsg_type == SOCK_DIAG_BY_FAMILY) {
			const struct inet_diag_msg *m = NLMSG_DATA(h);
			*uid = m->idiag_uid;
			ret = 0;
			break;
		}
	}
out:
	close(fd);
	return ret;
}

bool webauth_uid_may_control(uid_t uid, uid_t daemon_uid, gid_t group)
{
	struct passwd pw, *res = NULL;
	char buf[4096];
	gid_t groups[256];
	int n = 256;

	if (uid == 0 || uid == daemon_uid)
		return true;
	if (group == (gid_t)-1)
		return false;
	if (getpwuid_r(uid, &pw, buf, sizeof(buf), &res) || !res)
		return false;
	if (pw.pw_gid == group)
		return true;
	if (getgrouplist(pw.pw_name, pw.pw_gid, groups, &n) < 0)
		return false; /* more than 256 groups: refuse rather than guess */
	for (int i = 0; i < n; i++)
		if (groups[i] == group)
			return true;
	return false;
}

bool webauth_host_is_local(const char *host)
{
	char name[256];
	const char *end;
	struct in_addr a4;
	struct in6_addr a6;
	size_t len;

	if (!host || !host[0])
		return false;
	if (host[0] == '[') { /* [v6]:port */
		end = strchr(host, ']');
		if (!end || (end[1] && end[1] != ':'))
			return false;
		len = (size_t)(end - host - 1);
		if (len >= sizeof(name))
			return false;
		memcpy(name, host + 1, len);
		name[len] = '\0';
		return inet_pton(AF_INET6, name, &a6) == 1 && IN6_IS_ADDR_LOOPBACK(&a6);
	}
	end = strchr(host, ':');
	len = end ? (size_t)(end - host) : strlen(host);
	if (len >= sizeof(name))
		return false;
	memcpy(name, host, len);
	name[len] = '\0';
	if (!strcasecmp(name, "localhost"))
		return true;
	return inet_pton(AF_INET, name, &a4) == 1 && (ntohl(a4.s_addr) >> 24) == 127;
}

static void addr_str(const struct sockaddr *sa, char *buf, size_t len)
{
	struct sockaddr_storage u;
	char ip[INET6_ADDRSTRLEN] = "?";

	unmap(sa, &u);
	if (u.ss_family == AF_INET) {
		const struct sockaddr_in *s4 = (const struct sockaddr_in *)&u;
		inet_ntop(AF_INET, &s4->sin_addr, ip, sizeof(ip));
		snprintf(buf, len, "%s:%u", ip, ntohs(s4->sin_port));
	} else if (u.ss_family == AF_INET6) {
		const struct sockaddr_in6 *s6 = (const struct sockaddr_in6 *)&u;
		inet_ntop(AF_INET6, &s6->sin6_addr, ip, sizeof(ip));
		snprintf(buf, len, "[%s]:%u", ip, ntohs(s6->sin6_port));
	} else {
		snprintf(buf, len, "(address family %d)", u.ss_family);
	}
}

int webauth_check(const struct webauth_req *r, uid_t *uid, char *why, size_t whylen)
{
	char peer[80], origin[300];
	int ret;

	if (!r->control_enabled) {
		errmsg(why, whylen,
		       "flexrig web is read-only here (it was started without "
		       "--allow-control)");
		return -EPERM;
	}
	if (!r->content_type || strncasecmp(r->content_type, "application/json", 16) ||
	    (r->content_type[16] && r->content_type[16] != ';' && r->content_type[16] != ' ')) {
		errmsg(why, whylen, "a command is a POST with Content-Type: application/json");
		return -EPERM;
	}
	if (!webauth_host_is_local(r->host)) {
		errmsg(why, whylen,
		       "commands are taken only from a page opened as http://localhost:PORT/ or "
		       "http://127.0.0.1:PORT/ (this one came for host '%.100s')",
		       r->host ? r->host : "");
		return -EPERM;
	}
	snprintf(origin, sizeof(origin), "http://%.250s", r->host);
	if (r->origin && strcasecmp(r->origin, origin)) {
		errmsg(why, whylen, "refused a command from another page (Origin '%.100s')",
		       r->origin);
		return -EPERM;
	}
	addr_str(r->peer, peer, sizeof(peer));
	if (!webauth_is_loopback(r->peer)) {
		errmsg(why, whylen,
		       "commands are taken only from this machine, not from %s (from elsewhere: "
		       "ssh -L PORT:127.0.0.1:PORT to it)",
		       peer);
		return -EPERM;
	}
	ret = webauth_peer_uid(r->peer, r->local, uid);
	if (ret) {
		errmsg(why, whylen, "cannot tell which user is at %s (%s), so no command", peer,
		       strerror(-ret));
		return -EPERM;
	}
	if (!r->daemon_known) {
		errmsg(why, whylen, "flexrigd is not running");
		return -EAGAIN;
	}
	if (!webauth_uid_may_control(*uid, r->daemon_uid, r->group)) {
		struct passwd pw, *res = NULL;
		char buf[1024];
		const char *name =
		    getpwuid_r(*uid, &pw, buf, sizeof(buf), &res) || !res ? "?" : pw.pw_name;
		snprintf(
		    why, whylen,
		    "permission denied: user %s (uid %u, at %s) may not command flexrigd; only "
		    "root, the daemon's user and members of group '%s' may",
		    name, (unsigned)*uid, peer, r->group_name ? r->group_name : "flexrig");
		return -EPERM;
	}
	return 0;
}
