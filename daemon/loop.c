/*
 * loop.c - the RT loop.  Everything it touches is prepared by loop_init;
 * a tick only reads the HAL, evaluates profiles, writes the HAL, steps
 * the observer, pushes a record and samples the clock.  Nothing in a tick
 * allocates, prints, opens files or waits on a lock.
 */
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>

#include "daemon/loop.h"

#define RT_STACK_PREFAULT (256 * 1024)

int64_t loop_now_ns(void)
{
	struct timespec t;

	clock_gettime(CLOCK_MONOTONIC, &t);
	return (int64_t)t.tv_sec * 1000000000 + t.tv_nsec;
}

static struct timespec ts_of(int64_t ns)
{
	struct timespec t = {.tv_sec = ns / 1000000000, .tv_nsec = ns % 1000000000};
	return t;
}

int loop_init(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	int ret;

	memset(l, 0, sizeof(*l));
	l->cfg = c;
	l->period_ns = (int64_t)llround(c->loop.period_ms * 1e6);
	l->n_ticks = (uint64_t)llround(c->loop.duration_s * 1e9 / (double)l->period_ns);
	l->virtual_clock = c->loop.clock == CFG_CLOCK_VIRTUAL;
	hist_reset(&l->lat);
	hist_reset(&l->comp);

	ret = model_init(&l->obs, &c->rig, &c->model, (double)l->period_ns * 1e-9, err, errlen);
	if (ret)
		return ret;
	for (int j = 0; j < 2; j++) {
		ret = profile_init(&l->prof[j], c, j, err, errlen);
		if (ret)
			goto err_profiles;
	}
	ret = ring_init(&l->ring, (size_t)c->loop.ring_records);
	if (ret) {
		snprintf(err, errlen, "out of memory for a ring of %d records", c->loop.ring_records);
		goto err_profiles;
	}
	/* the hardware last, so a bad profile never touched it */
	ret = hal_open(&l->hal, c, err, errlen);
	if (ret)
		goto err_ring;
	return 0;

err_ring:
	ring_free(&l->ring);
err_profiles:
	for (int j = 0; j < 2; j++)
		profile_free(&l->prof[j]);
	return ret;
}

void loop_rt_setup(struct loop *l, FILE *warn)
{
	volatile char stack[RT_STACK_PREFAULT];

	if (mlockall(MCL_CURRENT | MCL_FUTURE))
		fprintf(warn, "flexrig: warning: mlockall: %s (page faults may delay ticks)\n",
			strerror(errno));
	memset((char *)stack, 0, sizeof(stack)); /* touch the stack the loop will use */
	if (l->virtual_clock || l->cfg->loop.priority <= 0)
		return;
	struct sched_param sp = {.sched_priority = l->cfg->loop.priority};
	if (sched_setscheduler(0, SCHED_FIFO, &sp))
		fprintf(warn,
			"flexrig: warning: SCHED_FIFO priority %d: %s; running at normal "
			"priority (grant CAP_SYS_NICE or LimitRTPRIO= to fix)\n",
			l->cfg->loop.priority, strerror(errno));
}

static void fault(struct loop *l, const char *where, int code, uint32_t flags)
{
	if (!l->fault_code && !l->fault_flags) {
		l->fault_where = where;
		l->fault_code = code;
		l->fault_flags = flags;
	}
}

/* One tick at nominal time @t_ns.  Context: RT.  Return: false to end the run. */
static bool tick(struct loop *l, int64_t t_ns, int64_t wake_ns, int64_t latency_ns)
{
	struct tick_record r;
	struct hal_in in;
	struct hal_out out;
	struct model_out mo;
	double t_s = (double)t_ns * 1e-9;
	int ret;

	memset(&in, 0, sizeof(in));
	ret = hal_read(&l->hal, t_ns, &in);
	if (ret || in.faults) {
		hal_safe(&l->hal);
		fault(l, "read", ret, in.faults);
		return false;
	}
	/* the observer was stepped to this instant at the end of the last tick */
	model_outputs(&l->obs, l->obs.x, &mo);
	for (int j = 0; j < 2; j++)
		out.dac_V[j] = profile_volts(&l->prof[j], t_s);
	ret = hal_write(&l->hal, &out);
	if (ret) {
		hal_safe(&l->hal);
		fault(l, "write", ret, HAL_FAULT_DAC);
		return false;
	}

	r.tick = l->tick;
	r.t_ns = t_ns;
	r.faults = in.faults;
	r.state = LOOP_RUNNING;
	r.latency_ns = latency_ns;
	for (int j = 0; j < 2; j++) {
		r.cmd_V[j] = l->hal.last.dac_V[j];
		r.enc_counts[j] = in.enc_counts[j];
		r.bridge_V[j] = in.bridge_V[j];
		r.theta_rad[j] = in.theta_rad[j];
		r.defl_m[j] = in.defl_m[j];
		r.model_theta_rad[j] = mo.theta_rad[j];
		r.model_defl_m[j] = mo.gauge_defl_m[j];
		r.err_theta_rad[j] = in.theta_rad[j] - mo.theta_rad[j];
		r.err_defl_m[j] = in.defl_m[j] - mo.gauge_defl_m[j];
	}
	double e[4] = {r.err_theta_rad[0], r.err_theta_rad[1], r.err_defl_m[0], r.err_defl_m[1]};
	for (int k = 0; k < 4; k++) {
		l->err.sum_sq[k] += e[k] * e[k];
		if (fabs(e[k]) > l->err.max_abs[k])
			l->err.max_abs[k] = fabs(e[k]);
	}
	l->err.n++;

	/* the observer follows the same commanded volts */
	if (model_step(&l->obs, l->hal.last.dac_V)) {
		hal_safe(&l->hal);
		fault(l, "observer", -EDOM, 0);
		return false;
	}
	r.compute_ns = loop_now_ns() - wake_ns;
	if (l->virtual_clock) {
		/* simulated time has no deadline: wait for the writer, drop nothing */
		if (!ring_free_slots(&l->ring))
			l->ring_waits++;
		while (!ring_free_slots(&l->ring))
			sched_yield();
		ring_push(&l->ring, &r); /* single producer: the slot is still free */
	} else {
		ring_push(&l->ring, &r); /* never blocks; a full ring counts a drop */
	}
	hist_add(&l->comp, r.compute_ns);
	hist_add(&l->lat, latency_ns);
	return true;
}

int loop_run(struct loop *l, const volatile sig_atomic_t *stop)
{
	int64_t start, next;
	int state = LOOP_DONE;

	atomic_store(&l->pub_state, LOOP_RUNNING);
	l->wall_start_ns = loop_now_ns();
	/* first deadline one period out, so tick 0 is on time too */
	start = l->wall_start_ns + l->period_ns;
	for (l->tick = 0; l->tick < l->n_ticks; l->tick++) {
		int64_t t_ns = (int64_t)l->tick * l->period_ns, wake, lat = 0;

		if (*stop) {
			state = LOOP_STOPPED;
			break;
		}
		if (l->virtual_clock) {
			wake = loop_now_ns();
		} else {
			next = start + t_ns;
			struct timespec ts = ts_of(next);
			while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
				if (*stop)
					break;
			wake = loop_now_ns();
			lat = wake - next;
		}
		if (!tick(l, t_ns, wake, lat)) {
			state = LOOP_FAULT;
			break;
		}
		/* an overrun: this tick's work ended past the next deadline */
		if (!l->virtual_clock && loop_now_ns() > start + t_ns + l->period_ns)
			l->overruns++;
		atomic_store_explicit(&l->pub_tick, l->tick + 1, memory_order_release);
	}
	hal_safe(&l->hal);
	/* the last write of 0 V also advances a simulated plant; harmless on hardware */
	struct hal_out zero = {{0, 0}};
	hal_write(&l->hal, &zero);
	l->wall_end_ns = loop_now_ns();
	atomic_store(&l->pub_state, state);
	return state;
}

static const char *fault_text(uint32_t f)
{
	if (f & HAL_FAULT_ENCODER)
		return "implausible encoder reading";
	if (f & HAL_FAULT_ADC_SAT)
		return "bridge ADC saturated";
	if (f & HAL_FAULT_STALE)
		return "sensor stale";
	if (f & HAL_FAULT_TIMEOUT)
		return "read timed out";
	if (f & HAL_FAULT_DAC)
		return "DAC write failed";
	if (f & HAL_FAULT_END)
		return "end of recorded data";
	if (f & HAL_FAULT_IO)
		return "device error";
	return NULL;
}

void loop_stats(const struct loop *l, struct run_stats *st, char *reason, size_t reasonlen)
{
	int state = atomic_load(&l->pub_state);

	memset(st, 0, sizeof(*st));
	st->ticks = atomic_load(&l->pub_tick);
	st->overruns = l->overruns;
	st->dropped_records = atomic_load(&l->ring.dropped);
	st->period_ns = l->period_ns;
	st->latency_p50_ns = hist_quantile(&l->lat, 0.5);
	st->latency_p99_ns = hist_quantile(&l->lat, 0.99);
	st->latency_max_ns = l->lat.max_ns;
	st->compute_p50_ns = hist_quantile(&l->comp, 0.5);
	st->compute_p99_ns = hist_quantile(&l->comp, 0.99);
	st->compute_max_ns = l->comp.max_ns;
	st->wall_s = (double)(l->wall_end_ns - l->wall_start_ns) * 1e-9;
	st->clock = l->virtual_clock ? "virtual" : "real";
	if (state == LOOP_DONE) {
		snprintf(reason, reasonlen, "completed");
	} else if (state == LOOP_STOPPED) {
		snprintf(reason, reasonlen, "stopped at tick %llu",
			 (unsigned long long)st->ticks);
	} else {
		const char *what = fault_text(l->fault_flags);
		snprintf(reason, reasonlen, "fault at tick %llu: %s: %s",
			 (unsigned long long)st->ticks, l->fault_where ? l->fault_where : "?",
			 what ? what : strerror(-l->fault_code));
	}
	st->end_reason = reason;
}

void loop_fini(struct loop *l)
{
	hal_close(&l->hal);
	ring_free(&l->ring);
	for (int j = 0; j < 2; j++)
		profile_free(&l->prof[j]);
}
