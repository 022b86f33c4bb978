/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * mhd.c - the few libmicrohttpd calls of `flexrig web`, with the library
 * opened (dlopen) at the first of them rather than linked: every other
 * command of flexrig (run, sweep, report, ...) then starts without loading
 * libmicrohttpd and its TLS stack (GnuTLS and eight more libraries, whose
 * loading and initialisation were ~5 ms of CPU at each start of
 * `flexrig run`; docs/performance.md).  Same prototypes as <microhttpd.h>.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>

#include <microhttpd.h>

/* The ABI <microhttpd.h> describes (Debian 12: libmicrohttpd12). */
#define MHD_SONAME "libmicrohttpd.so.12"

static struct {
	struct MHD_Daemon *(*start_daemon_va)(unsigned int, uint16_t, MHD_AcceptPolicyCallback,
					      void *, MHD_AccessHandlerCallback, void *, va_list);
	void (*stop_daemon)(struct MHD_Daemon *);
	struct MHD_Response *(*create_response_from_buffer)(size_t, void *,
							    enum MHD_ResponseMemoryMode);
	struct MHD_Response *(*create_response_from_callback)(uint64_t, size_t,
							      MHD_ContentReaderCallback, void *,
							      MHD_ContentReaderFreeCallback);
	enum MHD_Result (*add_response_header)(struct MHD_Response *, const char *, const char *);
	void (*destroy_response)(struct MHD_Response *);
	enum MHD_Result (*queue_response)(struct MHD_Connection *, unsigned int,
					  struct MHD_Response *);
	const char *(*lookup_connection_value)(struct MHD_Connection *, enum MHD_ValueKind,
					       const char *);
	const union MHD_ConnectionInfo *(*get_connection_info)(struct MHD_Connection *,
							       enum MHD_ConnectionInfoType, ...);
	int (*get_connection_values)(struct MHD_Connection *, enum MHD_ValueKind,
				     MHD_KeyValueIterator, void *);
	bool ok;
} mhd;

static pthread_once_t mhd_once = PTHREAD_ONCE_INIT;

static void mhd_open(void)
{
	void *h = dlopen(MHD_SONAME, RTLD_NOW | RTLD_LOCAL);

	if (!h) {
		fprintf(stderr, "flexrig web: %s\n", dlerror());
		return;
	}
#define SYM(field, name)                                                                           \
	do {                                                                                       \
		*(void **)&mhd.field = dlsym(h, name);                                             \
		if (!mhd.field) {                                                                  \
			fprintf(stderr, "flexrig web: %s: no %s\n", MHD_SONAME, name);             \
			return;                                                                    \
		}                                                                                  \
	} while (0)
	SYM(start_daemon_va, "MHD_start_daemon_va");
	SYM(stop_daemon, "MHD_stop_daemon");
	SYM(create_response_from_buffer, "MHD_create_response_from_buffer");
	SYM(create_response_from_callback, "MHD_create_response_from_callback");
	SYM(add_response_header, "MHD_add_response_header");
	SYM(destroy_response, "MHD_destroy_response");
	SYM(queue_response, "MHD_queue_response");
	SYM(lookup_connection_value, "MHD_lookup_connection_value");
	SYM(get_connection_info, "MHD_get_connection_info");
	SYM(get_connection_values, "MHD_get_connection_values");
#undef SYM
	mhd.ok = true;
}

/* The first call opens the library; it is never closed. */
struct MHD_Daemon *MHD_start_daemon(unsigned int flags, uint16_t port, MHD_AcceptPolicyCallback apc,
				    void *apc_cls, MHD_AccessHandlerCallback dh, void *dh_cls, ...)
{
	struct MHD_Daemon *d;
	va_list ap;

	pthread_once(&mhd_once, mhd_open);
	if (!mhd.ok)
		return NULL;
	va_start(ap, dh_cls);
	d = mhd.start_daemon_va(flags, port, apc, apc_cls, dh, dh_cls, ap);
	va_end(ap);
	return d;
}

/* Everything below is called only once a daemon has started: mhd.ok holds. */
void MHD_stop_daemon(struct MHD_Daemon *daemon)
{
	mhd.stop_daemon(daemon);
}

struct MHD_Response *MHD_create_response_from_buffer(size_t size, void *buffer,
						     enum MHD_ResponseMemoryMode mode)
{
	return mhd.create_response_from_buffer(size, buffer, mode);
}

struct MHD_Response *MHD_create_response_from_callback(uint64_t size, size_t block_size,
						       MHD_ContentReaderCallback crc, void *crc_cls,
						       MHD_ContentReaderFreeCallback crfc)
{
	return mhd.create_response_from_callback(size, block_size, crc, crc_cls, crfc);
}

enum MHD_Result MHD_add_response_header(struct MHD_Response *response, const char *header,
					const char *content)
{
	return mhd.add_response_header(response, header, content);
}

void MHD_destroy_response(struct MHD_Response *response)
{
	mhd.destroy_response(response);
}

enum MHD_Result MHD_queue_response(struct MHD_Connection *connection, unsigned int status_code,
				   struct MHD_Response *response)
{
	return mhd.queue_response(connection, status_code, response);
}

const char *MHD_lookup_connection_value(struct MHD_Connection *connection, enum MHD_ValueKind kind,
					const char *key)
{
	return mhd.lookup_connection_value(connection, kind, key);
}

/* flexrig web asks only for infos that take no further argument (the address, the fd). */
const union MHD_ConnectionInfo *MHD_get_connection_info(struct MHD_Connection *connection,
							enum MHD_ConnectionInfoType info_type, ...)
{
	return mhd.get_connection_info(connection, info_type);
}

int MHD_get_connection_values(struct MHD_Connection *connection, enum MHD_ValueKind kind,
			      MHD_KeyValueIterator iterator, void *iterator_cls)
{
	return mhd.get_connection_values(connection, kind, iterator, iterator_cls);
}
