/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * interpose.c - an LD_PRELOAD library for the tests: it stands between the
 * program and the C library's allocator, opens and reads, to count and to
 * break them.  Not part of flexrig; built as $(B)/preload/libinterpose.so.
 *
 * Counting: per thread, malloc/calloc/realloc/free and the aligned
 * allocators, between interpose_count_arm() and interpose_count_read() on
 * that thread (tests/tools/alloccount.c arms it on the RT thread).
 *
 * Fault injection (SQLite's way): FLEXRIG_FAULT=CLASS:N makes the Nth call
 * of CLASS fail, once, counting every thread from the library's
 * constructor on.  CLASS is
 *   alloc  malloc, calloc, realloc (NULL, ENOMEM)
 *   open   open, openat, fopen, fdopen, socket (-1 / NULL, EMFILE)
 *   read   fread, fgets, getline, getdelim, read and pread of a regular file
 *          (0 / NULL / -1, EIO, and the stream's error flag set)
 * FLEXRIG_FAULT_TRACE=1 names the caller of the failed call on stderr.
 * FLEXRIG_FAULT_PROG=NAME limits that to the program called NAME (so not
 * valgrind's launcher, say).
 * FLEXRIG_FAULT_REPORT=FILE gets, at exit, "calls C hit H" for that class:
 * a driver raises N until H is 0, i.e. until no call is left to break.
 * In-process drivers use interpose_fault_set() and friends instead.
 *
 * The real functions are found with dlsym(RTLD_NEXT), so this works in
 * front of glibc, of valgrind's allocator and of ASan's (with
 * ASAN_OPTIONS=verify_asan_link_order=0).
 */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#include "tests/preload/interpose.h"

#define EXPORT __attribute__((visibility("default")))
#define TLS __thread __attribute__((tls_model("initial-exec")))

/* ---- the real functions ---- */

static void *(*real_malloc)(size_t);
static void *(*real_calloc)(size_t, size_t);
static void *(*real_realloc)(void *, size_t);
static void (*real_free)(void *);
static int (*real_posix_memalign)(void **, size_t, size_t);
static void *(*real_aligned_alloc)(size_t, size_t);
static void *(*real_memalign)(size_t, size_t);
static int (*real_open)(const char *, int, ...);
static int (*real_open64)(const char *, int, ...);
static int (*real_openat)(int, const char *, int, ...);
static FILE *(*real_fopen)(const char *, const char *);
static FILE *(*real_fopen64)(const char *, const char *);
static FILE *(*real_fdopen)(int, const char *);
static int (*real_socket)(int, int, int);
static int (*real_pthread_create)(pthread_t *, const pthread_attr_t *, void *(*)(void *), void *);
static size_t (*real_fread)(void *, size_t, size_t, FILE *);
static char *(*real_fgets)(char *, int, FILE *);
static ssize_t (*real_getline)(char **, size_t *, FILE *);
static ssize_t (*real_getdelim)(char **, size_t *, int, FILE *);
static ssize_t (*real_read)(int, void *, size_t);
static ssize_t (*real_pread)(int, void *, size_t, off_t);

/* dlsym may allocate before real_calloc is known: serve it from here */
static char boot_heap[64 * 1024] __attribute__((aligned(16)));
static size_t boot_used;
static TLS int resolving;

static bool in_boot_heap(const void *p)
{
	return (const char *)p >= boot_heap && (const char *)p < boot_heap + sizeof(boot_heap);
}

static void *boot_alloc(size_t n)
{
	size_t at = (boot_used + 15) & ~(size_t)15;

	if (at + n > sizeof(boot_heap))
		return NULL;
	boot_used = at + n;
	return boot_heap + at;
}

static void resolve(void)
{
	if (real_free)
		return;
	resolving = 1;
	real_malloc = dlsym(RTLD_NEXT, "malloc");
	real_calloc = dlsym(RTLD_NEXT, "calloc");
	real_realloc = dlsym(RTLD_NEXT, "realloc");
	real_posix_memalign = dlsym(RTLD_NEXT, "posix_memalign");
	real_aligned_alloc = dlsym(RTLD_NEXT, "aligned_alloc");
	real_memalign = dlsym(RTLD_NEXT, "memalign");
	real_open = dlsym(RTLD_NEXT, "open");
	real_open64 = dlsym(RTLD_NEXT, "open64");
	real_openat = dlsym(RTLD_NEXT, "openat");
	real_fopen = dlsym(RTLD_NEXT, "fopen");
	real_fopen64 = dlsym(RTLD_NEXT, "fopen64");
	real_fdopen = dlsym(RTLD_NEXT, "fdopen");
	real_socket = dlsym(RTLD_NEXT, "socket");
	real_fread = dlsym(RTLD_NEXT, "fread");
	real_fgets = dlsym(RTLD_NEXT, "fgets");
	real_getline = dlsym(RTLD_NEXT, "getline");
	real_getdelim = dlsym(RTLD_NEXT, "getdelim");
	real_read = dlsym(RTLD_NEXT, "read");
	real_pread = dlsym(RTLD_NEXT, "pread");
	real_pthread_create = dlsym(RTLD_NEXT, "pthread_create");
	real_free = dlsym(RTLD_NEXT, "free");
	resolving = 0;
}

/* ---- counting, per thread ---- */

static TLS bool count_armed;
static TLS struct interpose_counts counts;

EXPORT void interpose_count_arm(void)
{
	memset(&counts, 0, sizeof(counts));
	count_armed = true;
}

EXPORT struct interpose_counts interpose_count_read(void)
{
	count_armed = false;
	return counts;
}

/* ---- fault injection ---- */

static _Atomic int fault_class = -1;       /* enum interpose_class, -1 none */
static _Atomic long fault_nth;             /* the call that fails, from 1 */
static _Atomic long fault_calls;           /* calls of the class so far */
static _Atomic long fault_hits;            /* failures injected */
static _Atomic bool fault_on;              /* counting has started */
static bool trace;                         /* FLEXRIG_FAULT_TRACE set */
static const char *const class_names[] = {"alloc", "open", "read"};

EXPORT void interpose_fault_set(int cls, long nth)
{
	atomic_store(&fault_on, false);
	atomic_store(&fault_class, cls);
	atomic_store(&fault_nth, nth);
	atomic_store(&fault_calls, 0);
	atomic_store(&fault_hits, 0);
	atomic_store(&fault_on, cls >= 0);
}

EXPORT long interpose_fault_calls(void)
{
	return atomic_load(&fault_calls);
}

EXPORT long interpose_fault_hits(void)
{
	return atomic_load(&fault_hits);
}

/*
 * Calls a thread makes before its start routine runs are not the
 * program's to handle: ASan sets each new thread up by asking
 * pthread_getattr_np for its stack, which allocates, and a CHECK in ASan
 * fails if it cannot.  Such calls are neither counted nor failed: a
 * thread's calls count from its start routine on (pthread_create below),
 * the main thread's from this library's constructor.
 */
static TLS bool in_user_code;

struct start {
	void *(*fn)(void *);
	void *arg;
};

static void *trampoline(void *p)
{
	struct start st = *(struct start *)p;

	real_free(p);
	in_user_code = true;
	return st.fn(st.arg);
}

/* true if this call of @cls (returning to @ret) is the one to fail */
static bool fail_at(int cls, const void *ret)
{
	if (!atomic_load_explicit(&fault_on, memory_order_relaxed) || resolving ||
	    atomic_load_explicit(&fault_class, memory_order_relaxed) != cls)
		return false;
	if (!in_user_code)
		return false;
	if (atomic_fetch_add(&fault_calls, 1) + 1 != atomic_load(&fault_nth))
		return false;
	atomic_fetch_add(&fault_hits, 1);
	if (trace) { /* FLEXRIG_FAULT_TRACE: who got the failure */
		Dl_info di;
		char buf[256];
		int k = snprintf(buf, sizeof(buf), "interpose: failing call %ld of %s, from %s (%s)\n",
				 atomic_load(&fault_nth), class_names[cls],
				 ret && dladdr(ret, &di) && di.dli_sname ? di.dli_sname : "?",
				 ret && dladdr(ret, &di) && di.dli_fname ? di.dli_fname : "?");
		if (write(2, buf, (size_t)k) < 0)
			k = 0;
	}
	return true;
}

#define fail_now(cls) fail_at((cls), __builtin_return_address(0))

__attribute__((constructor)) static void interpose_init(void)
{
	const char *f = getenv("FLEXRIG_FAULT"), *prog = getenv("FLEXRIG_FAULT_PROG");

	resolve();
	trace = getenv("FLEXRIG_FAULT_TRACE") != NULL;
	in_user_code = true;
	/* only in the program meant, not in a launcher (valgrind) or a shell before it */
	if (!f || (prog && strcmp(prog, program_invocation_short_name)))
		return;
	for (int c = 0; c < 3; c++) {
		size_t n = strlen(class_names[c]);
		if (!strncmp(f, class_names[c], n) && f[n] == ':') {
			interpose_fault_set(c, strtol(f + n + 1, NULL, 10));
			return;
		}
	}
}

__attribute__((destructor)) static void interpose_fini(void)
{
	const char *path = getenv("FLEXRIG_FAULT_REPORT");
	char buf[96];
	int fd, n;

	if (!path || !atomic_load(&fault_on))
		return;
	fd = real_open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
	if (fd < 0)
		return;
	n = snprintf(buf, sizeof(buf), "calls %ld hit %ld\n", atomic_load(&fault_calls),
		     atomic_load(&fault_hits));
	if (write(fd, buf, (size_t)n) != n)
		n = -1;
	close(fd);
}

/* ---- the allocator ---- */

EXPORT void *malloc(size_t n)
{
	if (!real_malloc) {
		if (resolving)
			return boot_alloc(n);
		resolve();
	}
	if (count_armed)
		counts.malloc++;
	if (fail_now(INTERPOSE_ALLOC)) {
		errno = ENOMEM;
		return NULL;
	}
	return real_malloc(n);
}

EXPORT void *calloc(size_t n, size_t size)
{
	if (!real_calloc) {
		if (resolving) {
			void *p = n && size > SIZE_MAX / n ? NULL : boot_alloc(n * size);
			return p ? memset(p, 0, n * size) : NULL;
		}
		resolve();
	}
	if (count_armed)
		counts.calloc++;
	if (fail_now(INTERPOSE_ALLOC)) {
		errno = ENOMEM;
		return NULL;
	}
	return real_calloc(n, size);
}

EXPORT void *realloc(void *p, size_t n)
{
	if (!real_realloc)
		resolve();
	if (count_armed)
		counts.realloc++;
	if (in_boot_heap(p)) {
		void *q = real_malloc(n);
		if (q)
			memcpy(q, p, n); /* the boot heap is never shrunk: over-reading is safe */
		return q;
	}
	if (fail_now(INTERPOSE_ALLOC)) {
		errno = ENOMEM;
		return NULL;
	}
	return real_realloc(p, n);
}

EXPORT void free(void *p)
{
	if (!p || in_boot_heap(p))
		return;
	if (!real_free)
		resolve();
	if (count_armed)
		counts.free++;
	real_free(p);
}

EXPORT int posix_memalign(void **out, size_t align, size_t n)
{
	if (!real_posix_memalign)
		resolve();
	if (count_armed)
		counts.aligned++;
	return real_posix_memalign(out, align, n);
}

EXPORT void *aligned_alloc(size_t align, size_t n)
{
	if (!real_aligned_alloc)
		resolve();
	if (count_armed)
		counts.aligned++;
	return real_aligned_alloc(align, n);
}

void *memalign(size_t align, size_t n);
EXPORT void *memalign(size_t align, size_t n)
{
	if (!real_memalign)
		resolve();
	if (count_armed)
		counts.aligned++;
	return real_memalign(align, n);
}

/* ---- opens ---- */

#define OPEN_BODY(real, ...)                                                                       \
	do {                                                                                       \
		mode_t mode = 0;                                                                   \
		if (flags & (O_CREAT | O_TMPFILE)) {                                               \
			va_list ap;                                                                \
			va_start(ap, flags);                                                       \
			mode = va_arg(ap, mode_t);                                                 \
			va_end(ap);                                                                \
		}                                                                                  \
		if (!real)                                                                         \
			resolve();                                                                 \
		if (fail_now(INTERPOSE_OPEN)) {                                                    \
			errno = EMFILE;                                                            \
			return -1;                                                                 \
		}                                                                                  \
		return real(__VA_ARGS__, mode);                                                    \
	} while (0)

EXPORT int open(const char *path, int flags, ...)
{
	OPEN_BODY(real_open, path, flags);
}

EXPORT int open64(const char *path, int flags, ...)
{
	OPEN_BODY(real_open64, path, flags);
}

EXPORT int openat(int dfd, const char *path, int flags, ...)
{
	OPEN_BODY(real_openat, dfd, path, flags);
}

EXPORT FILE *fopen(const char *path, const char *mode)
{
	if (!real_fopen)
		resolve();
	if (fail_now(INTERPOSE_OPEN)) {
		errno = EMFILE;
		return NULL;
	}
	return real_fopen(path, mode);
}

EXPORT FILE *fopen64(const char *path, const char *mode)
{
	if (!real_fopen64)
		resolve();
	if (fail_now(INTERPOSE_OPEN)) {
		errno = EMFILE;
		return NULL;
	}
	return real_fopen64(path, mode);
}

EXPORT FILE *fdopen(int fd, const char *mode)
{
	if (!real_fdopen)
		resolve();
	if (fail_now(INTERPOSE_OPEN)) {
		errno = EMFILE;
		return NULL;
	}
	return real_fdopen(fd, mode);
}

EXPORT int socket(int domain, int type, int proto)
{
	if (!real_socket)
		resolve();
	if (fail_now(INTERPOSE_OPEN)) {
		errno = EMFILE;
		return -1;
	}
	return real_socket(domain, type, proto);
}

/* ---- reads ---- */

/* glibc's flag for ferror(); what a failing read(2) underneath would set */
#define STREAM_ERROR 0x0020

static void stream_error(FILE *f)
{
	f->_flags |= STREAM_ERROR;
	errno = EIO;
}

EXPORT size_t fread(void *buf, size_t size, size_t n, FILE *f)
{
	if (!real_fread)
		resolve();
	if (fail_now(INTERPOSE_READ)) {
		stream_error(f);
		return 0;
	}
	return real_fread(buf, size, n, f);
}

EXPORT char *fgets(char *s, int n, FILE *f)
{
	if (!real_fgets)
		resolve();
	if (fail_now(INTERPOSE_READ)) {
		stream_error(f);
		return NULL;
	}
	return real_fgets(s, n, f);
}

EXPORT ssize_t getdelim(char **line, size_t *cap, int delim, FILE *f)
{
	if (!real_getdelim)
		resolve();
	if (fail_now(INTERPOSE_READ)) {
		stream_error(f);
		return -1;
	}
	return real_getdelim(line, cap, delim, f);
}

EXPORT ssize_t getline(char **line, size_t *cap, FILE *f)
{
	if (!real_getline)
		resolve();
	if (fail_now(INTERPOSE_READ)) {
		stream_error(f);
		return -1;
	}
	return real_getline(line, cap, f);
}

/*
 * Whether this read(2) or pread(2) of @fd is the one to break (errno set):
 * only regular files, a socket's or a pipe's read is not a "read of a file".
 */
static bool fail_file_read(int fd)
{
	struct stat st;

	if (atomic_load_explicit(&fault_on, memory_order_relaxed) &&
	    atomic_load_explicit(&fault_class, memory_order_relaxed) == INTERPOSE_READ &&
	    !fstat(fd, &st) && S_ISREG(st.st_mode) && fail_now(INTERPOSE_READ)) {
		errno = EIO;
		return true;
	}
	return false;
}

EXPORT ssize_t read(int fd, void *buf, size_t n)
{
	if (!real_read)
		resolve();
	return fail_file_read(fd) ? -1 : real_read(fd, buf, n);
}

/* the config loader reads a descriptor it was given with pread */
EXPORT ssize_t pread(int fd, void *buf, size_t n, off_t off)
{
	if (!real_pread)
		resolve();
	return fail_file_read(fd) ? -1 : real_pread(fd, buf, n, off);
}

/* ---- threads: their calls count from their start routine on ---- */

EXPORT int pthread_create(pthread_t *t, const pthread_attr_t *attr, void *(*fn)(void *), void *arg)
{
	struct start *st;
	int ret;

	if (!real_pthread_create)
		resolve();
	st = real_malloc(sizeof(*st)); /* not counted, never failed */
	if (!st)
		return EAGAIN;
	st->fn = fn;
	st->arg = arg;
	ret = real_pthread_create(t, attr, trampoline, st);
	if (ret)
		real_free(st);
	return ret;
}
