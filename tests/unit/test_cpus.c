/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_cpus.c - the RT thread's CPU: loop.cpu and loop.other_cpus as the
 * config reads and checks them (cfg_cpu_list_parse, the cross-key check),
 * and loop_init's placement against the CPUs the process may use, each
 * case on a thread of its own so that the moves it makes stay there.
 * Which thread lands where in a running flexrigd: tests/service/cpus.sh.
 */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>

#include "config/cfg.h"
#include "daemon/loop.h"
#include "test.h"

/* cfg_cpu_list_parse(@s) is @want (a list of CPUs ending in -1), or fails with -EINVAL. */
static void check_list(const char *file, int line, const char *s, const int *want)
{
	cpu_set_t set, exp;
	int ret = cfg_cpu_list_parse(s, &set);

	if (!want) {
		if (ret != -EINVAL)
			test_fail(file, line, "'%s' parsed (%d), want -EINVAL", s, ret);
		return;
	}
	CPU_ZERO(&exp);
	for (int i = 0; want[i] >= 0; i++)
		CPU_SET(want[i], &exp);
	if (ret)
		test_fail(file, line, "'%s': %d", s, ret);
	else if (!CPU_EQUAL(&set, &exp))
		test_fail(file, line, "'%s': %d CPUs, want %d", s, CPU_COUNT(&set),
			  CPU_COUNT(&exp));
}
#define LIST(s, ...) check_list(__FILE__, __LINE__, s, (const int[]){__VA_ARGS__, -1})
#define BAD(s)	     check_list(__FILE__, __LINE__, s, NULL)

TEST(cpus_list_parse)
{
	cpu_set_t set;

	CHECK(cfg_cpu_list_parse("", &set) == 0 && CPU_COUNT(&set) == 0);
	LIST("0", 0);
	LIST("3", 3);
	LIST("0-2,5", 0, 1, 2, 5);
	LIST("1, 3", 1, 3);
	LIST("2-2", 2);
	LIST("1023", 1023);
	BAD("2-0");
	BAD("a");
	BAD("1,");
	BAD(",1");
	BAD("1-");
	BAD("-1");
	BAD("1 2");
	BAD("1024");
	BAD("0-1024");
	BAD("99999999999999999999");
}

/* Load the paper preset with @n overrides; 0, or -EINVAL with @err containing @msg. */
static void check_cfg(const char *file, int line, const struct cfg_override *over, int n,
		      const char *msg)
{
	static struct cfg c;
	char err[CFG_ERR_MAX] = "";
	int ret = cfg_load("config/paper.yaml", over, n, &c, err, sizeof(err));

	if (!msg && ret)
		test_fail(file, line, "cfg_load: %s", err);
	else if (msg && (ret != -EINVAL || !strstr(err, msg)))
		test_fail(file, line, "cfg_load returned %d '%s', want -EINVAL with '%s'", ret, err,
			  msg);
}

TEST(cpus_config_keys)
{
	static const struct cfg_override pair[] = {{"loop.cpu", "1"}, {"loop.other_cpus", "0"}};
	static const struct cfg_override self[] = {{"loop.cpu", "1"}, {"loop.other_cpus", "0-1"}};
	static const struct cfg_override alone[] = {{"loop.other_cpus", "0"}};
	static const struct cfg_override bad[] = {{"loop.cpu", "1"}, {"loop.other_cpus", "0-"}};
	static const struct cfg_override low[] = {{"loop.cpu", "-2"}};
	static struct cfg c;
	char err[CFG_ERR_MAX];

	CHECK(cfg_load("config/paper.yaml", NULL, 0, &c, err, sizeof(err)) == 0);
	CHECK(c.loop.cpu == -1 && c.loop.other_cpus[0] == '\0'); /* no pinning by default */
	check_cfg(__FILE__, __LINE__, pair, 2, NULL);
	check_cfg(__FILE__, __LINE__, self, 2,
		  "loop.other_cpus=0-1: must not contain loop.cpu (1): that CPU is the RT "
		  "thread's alone");
	check_cfg(__FILE__, __LINE__, alone, 1, "takes effect with loop.cpu only");
	check_cfg(__FILE__, __LINE__, bad, 2, "must be a CPU list such as 0-2,5");
	check_cfg(__FILE__, __LINE__, low, 1, "must be in [-1, 1023], got -2");
}

/* One loop_init on a thread of its own, restricted to @mask first (NULL: as it is). */
struct placement {
	const cpu_set_t *mask;
	struct cfg cfg;
	int ret;
	char err[CFG_ERR_MAX];
	bool others_null;
	cpu_set_t others, after; /* loop_other_cpus; the thread's own CPUs after loop_init */
};

static void *place_main(void *arg)
{
	struct placement *p = arg;
	static struct loop l;

	if (p->mask)
		pthread_setaffinity_np(pthread_self(), sizeof(*p->mask), p->mask);
	p->ret = loop_init(&l, &p->cfg, p->err, sizeof(p->err));
	pthread_getaffinity_np(pthread_self(), sizeof(p->after), &p->after);
	if (!p->ret) {
		p->others_null = !loop_other_cpus(&l);
		if (!p->others_null)
			p->others = *loop_other_cpus(&l);
		loop_fini(&l);
	}
	return NULL;
}

static void place(struct placement *p, const cpu_set_t *mask, const char *clock, int cpu,
		  const char *others)
{
	char cpu_s[16];
	struct cfg_override over[3] = {
	    {"loop.clock", clock}, {"loop.cpu", cpu_s}, {"loop.other_cpus", others}};
	pthread_t t;

	snprintf(cpu_s, sizeof(cpu_s), "%d", cpu);
	memset(p, 0, sizeof(*p));
	p->mask = mask;
	if (cfg_load("config/paper.yaml", over, others ? 3 : 2, &p->cfg, p->err, sizeof(p->err))) {
		p->ret = -1000;
		return;
	}
	if (pthread_create(&t, NULL, place_main, p)) {
		p->ret = -1001;
		return;
	}
	pthread_join(t, NULL);
}

TEST(cpus_loop_placement)
{
	static struct placement p;
	cpu_set_t allowed, one, want;
	char msg[256];
	int last = -1, first = -1;

	CHECK(sched_getaffinity(0, sizeof(allowed), &allowed) == 0);
	for (int k = 0; k < CPU_SETSIZE; k++)
		if (CPU_ISSET(k, &allowed)) {
			if (first < 0)
				first = k;
			last = k;
		}
	CHECK(!CPU_ISSET(1023, &allowed)); /* a CPU nobody here has */

	/* not among the process's CPUs: an error that says which it has */
	place(&p, NULL, "real", 1023, NULL);
	CHECK_MSG(p.ret == -EINVAL, "loop_init returned %d: %s", p.ret, p.err);
	CHECK_MSG(strstr(p.err, "loop.cpu = 1023: this process may not run on CPU 1023 (its "
				"CPUs: "),
		  "%s", p.err);

	/* the only CPU left to the thread: nothing for the others */
	CPU_ZERO(&one);
	CPU_SET(last, &one);
	place(&p, &one, "real", last, NULL);
	snprintf(msg, sizeof(msg), "loop.cpu = %d leaves no CPU for flexrigd's other threads",
		 last);
	CHECK_MSG(p.ret == -EINVAL && strstr(p.err, msg), "%d: %s", p.ret, p.err);

	/* the virtual clock pins nothing, whatever loop.cpu says */
	place(&p, NULL, "virtual", 1023, NULL);
	CHECK_MSG(p.ret == 0 && p.others_null, "%d: %s", p.ret, p.err);
	CHECK(CPU_EQUAL(&p.after, &allowed));

	if (first == last) {
		printf("    one CPU: the placement itself is not tested\n");
		return;
	}
	/* the RT thread's CPU is left out of everything else's */
	place(&p, NULL, "real", last, NULL);
	CHECK_MSG(p.ret == 0 && !p.others_null, "%d: %s", p.ret, p.err);
	want = allowed;
	CPU_CLR(last, &want);
	CHECK(CPU_EQUAL(&p.others, &want));
	CHECK(CPU_EQUAL(&p.after, &want)); /* the caller moved off it, until loop_rt_setup */

	/* a configured set: exactly that */
	snprintf(msg, sizeof(msg), "%d", first);
	place(&p, NULL, "real", last, msg);
	CPU_ZERO(&want);
	CPU_SET(first, &want);
	CHECK_MSG(p.ret == 0 && !p.others_null, "%d: %s", p.ret, p.err);
	CHECK(CPU_EQUAL(&p.others, &want) && CPU_EQUAL(&p.after, &want));

	/* ... whose CPUs the process must have */
	place(&p, NULL, "real", last, "1023");
	CHECK_MSG(p.ret == -EINVAL && strstr(p.err, "loop.other_cpus = '1023': this process may "
						    "not run on CPU 1023"),
		  "%d: %s", p.ret, p.err);
}
