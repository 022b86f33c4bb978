/*
 * loop.c - the RT loop and the life of an experiment.  Everything a tick
 * touches is prepared by loop_init or exp_prepare; a tick only reads the
 * HAL, evaluates profiles, writes the HAL, steps the observer, pushes and
 * publishes records and samples the clock.  Nothing in a tick allocates,
 * prints, opens files or waits on a lock.
 */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>

#include "config/outfile.h"
#include "daemon/loop.h"
#include "model/shaping.h"
#include "hal/clock.h"

#define RT_STACK_PREFAULT (256 * 1024)
#define STATUS_QUANTILE_EVERY 50 /* ticks between latency percentiles for status */

int64_t loop_now_ns(void)
{
	return mono_ns();
}

/* safety.stale_s in ticks of @period_ns; 0 = never. */
static int stale_ticks(const struct cfg *c, int64_t period_ns)
{
	return (int)ceil(c->safety.stale_s * 1e9 / (double)period_ns);
}

static struct timespec ts_of(int64_t ns)
{
	struct timespec t = {.tv_sec = ns / 1000000000, .tv_nsec = ns % 1000000000};
	return t;
}

const char *loop_state_name(int state)
{
	static const char *const names[] = {"idle", "running", "stopping", "tripped", "exited"};
	return state >= 0 && state <= LOOP_EXITED ? names[state] : "?";
}

const char *exp_end_name(int end)
{
	static const char *const names[] = {"running", "completed", "stopped",
					    "safe",    "fault",     "shutdown"};
	return end >= 0 && end <= EXP_SHUTDOWN ? names[end] : "?";
}

/* @set as a CPU list, "0-2,5", into @s. */
static void cpu_list(const cpu_set_t *set, char *s, size_t size)
{
	size_t n = 0;

	s[0] = '\0';
	for (int cpu = 0; cpu < CPU_SETSIZE && n < size; cpu++) {
		int last = cpu;

		if (!CPU_ISSET(cpu, set))
			continue;
		while (last + 1 < CPU_SETSIZE && CPU_ISSET(last + 1, set))
			last++;
		n += (size_t)snprintf(s + n, size - n, last > cpu ? "%s%d-%d" : "%s%d",
				      n ? "," : "", cpu, last);
		cpu = last;
	}
	if (!s[0])
		snprintf(s, size, "none");
}

/*
 * loop.cpu on the real clock: that CPU and loop.other_cpus (or every
 * other CPU of the process) must be ones this process may run on, and
 * the calling thread moves to the others now, so that every thread
 * started from here on (by libraries too) stays off the RT thread's CPU.
 */
static int cpus_init(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	cpu_set_t allowed;
	char have[256];
	int cpu = c->loop.cpu, ret;

	if (cpu < 0 || c->loop.clock != CFG_CLOCK_REAL)
		return 0;
	if (sched_getaffinity(0, sizeof(allowed), &allowed)) {
		ret = -errno;
		snprintf(err, errlen, "loop.cpu: sched_getaffinity: %s", strerror(-ret));
		return ret;
	}
	cpu_list(&allowed, have, sizeof(have));
	if (!CPU_ISSET(cpu, &allowed)) {
		snprintf(err, errlen,
			 "loop.cpu = %d: this process may not run on CPU %d (its CPUs: %s); an "
			 "isolated CPU must be in its affinity (taskset, the unit's CPUAffinity=)",
			 cpu, cpu, have);
		return -EINVAL;
	}
	if (c->loop.other_cpus[0]) {
		if (cfg_cpu_list_parse(c->loop.other_cpus, &l->other_cpus))
			return -EINVAL; /* cfg_load has checked it */
		for (int k = 0; k < CPU_SETSIZE; k++) {
			if (CPU_ISSET(k, &l->other_cpus) && !CPU_ISSET(k, &allowed)) {
				snprintf(err, errlen,
					 "loop.other_cpus = '%s': this process may not run on CPU "
					 "%d (its CPUs: %s)",
					 c->loop.other_cpus, k, have);
				return -EINVAL;
			}
		}
	} else {
		l->other_cpus = allowed;
		CPU_CLR(cpu, &l->other_cpus);
		if (CPU_COUNT(&l->other_cpus) == 0) {
			snprintf(err, errlen,
				 "loop.cpu = %d leaves no CPU for flexrigd's other threads (this "
				 "process may run on CPU %s only): give it more CPUs, or set "
				 "loop.cpu to -1",
				 cpu, have);
			return -EINVAL;
		}
	}
	ret = pthread_setaffinity_np(pthread_self(), sizeof(l->other_cpus), &l->other_cpus);
	if (ret) {
		snprintf(err, errlen, "loop.other_cpus: pthread_setaffinity_np: %s", strerror(ret));
		return -ret;
	}
	l->pinned = true;
	return 0;
}

const cpu_set_t *loop_other_cpus(const struct loop *l)
{
	return l->pinned ? &l->other_cpus : NULL;
}

static int init(struct loop *l, const struct cfg *c, bool watched, char *err, size_t errlen)
{
	int ret;

	memset(l, 0, sizeof(*l));
	l->cfg = c;
	l->period_ns = (int64_t)llround(c->loop.period_ms * 1e6);
	l->virtual_clock = c->loop.clock == CFG_CLOCK_VIRTUAL;
	l->stop_ramp_s = c->loop.stop_ramp_s;
	ret = cpus_init(l, c, err, errlen);
	if (ret)
		return ret;
	hist_reset(&l->lat);
	hist_reset(&l->comp);
	if (watched && telem_init(&l->telem)) {
		snprintf(err, errlen, "out of memory for the telemetry ring");
		return -ENOMEM;
	}
	ret = hal_open(&l->hal, c, err, errlen);
	if (ret)
		goto err_telem;
	/* a recording cannot be harmed: only a rig is supervised */
	l->sv.enabled = c->backend.type != CFG_BACKEND_REPLAY;
	l->sv.stale_ticks = stale_ticks(c, l->period_ns);
	return 0;

err_telem:
	telem_free(&l->telem);
	return ret;
}

int loop_init(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	return init(l, c, true, err, errlen);
}

int loop_init_unwatched(struct loop *l, const struct cfg *c, char *err, size_t errlen)
{
	return init(l, c, false, err, errlen);
}

void loop_rt_setup(struct loop *l, FILE *warn)
{
	volatile char stack[RT_STACK_PREFAULT];

	/* a virtual clock has no deadline: locking every mapped page would
	 * only cost time (a few ms) and memory (its peak RSS tripled) */
	if (l->virtual_clock)
		return;
	if (mlockall(MCL_CURRENT | MCL_FUTURE))
		fprintf(warn, "flexrig: warning: mlockall: %s (page faults may delay ticks)\n",
			strerror(errno));
	memset((char *)stack, 0, sizeof(stack)); /* touch the stack the loop will use */
	if (l->pinned) {
		cpu_set_t one;
		int ret;

		CPU_ZERO(&one);
		CPU_SET(l->cfg->loop.cpu, &one);
		ret = pthread_setaffinity_np(pthread_self(), sizeof(one), &one);
		if (ret)
			fprintf(warn,
				"flexrig: warning: loop.cpu %d: %s; the RT thread runs on the "
				"other threads' CPUs\n",
				l->cfg->loop.cpu, strerror(ret));
	}
	if (l->cfg->loop.priority <= 0)
		return;
	struct sched_param sp = {.sched_priority = l->cfg->loop.priority};
	if (sched_setscheduler(0, SCHED_FIFO, &sp))
		fprintf(warn,
			"flexrig: warning: SCHED_FIFO priority %d: %s; running at normal "
			"priority (grant CAP_SYS_NICE or LimitRTPRIO= to fix)\n",
			l->cfg->loop.priority, strerror(errno));
}

void loop_command(struct loop *l, enum loop_cmd cmd)
{
	atomic_store_explicit(&l->cmd, cmd, memory_order_release);
}

int loop_submit(struct loop *l, struct exp *e)
{
	struct exp *none = NULL;
	int stop = LOOP_CMD_STOP, safe = LOOP_CMD_SAFE;

	if (atomic_load(&l->state) == LOOP_TRIPPED)
		return -EPERM;
	if (atomic_load(&l->finished))
		return -EBUSY;
	if (atomic_load(&l->state) != LOOP_IDLE)
		return -EBUSY;
	/* a stop or safe not yet taken was for what ran before (nothing: the
	 * loop is idle, at 0 V): it must not cancel this experiment */
	atomic_compare_exchange_strong(&l->cmd, &stop, LOOP_CMD_NONE);
	atomic_compare_exchange_strong(&l->cmd, &safe, LOOP_CMD_NONE);
	if (!atomic_compare_exchange_strong(&l->pending, &none, e))
		return -EBUSY;
	return 0;
}

int loop_reload(struct loop *l, const struct cfg *c)
{
	const struct cfg *none = NULL;

	int st = atomic_load(&l->state);

	if ((st != LOOP_IDLE && st != LOOP_TRIPPED) || atomic_load(&l->pending))
		return -EBUSY;
	if (!atomic_compare_exchange_strong(&l->cfg_next, &none, c))
		return -EBUSY;
	return 0;
}

struct exp *loop_collect(struct loop *l)
{
	return atomic_exchange(&l->finished, NULL);
}

/* Context: RT.  The experiment leaves the RT thread here. */
static void end_exp(struct loop *l, int end)
{
	struct exp *e = l->cur;

	if (!e)
		return;
	e->end = end;
	e->wall_end_ns = loop_now_ns();
	l->cur = NULL;
	atomic_store_explicit(&l->finished, e, memory_order_release);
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
	if (f & HAL_FAULT_IO)
		return "device error";
	return NULL;
}

static void publish_names(struct loop *l, const char *name, const char *dir, const char *reason);

/*
 * Context: RT.  Outputs to 0 V and the tripped state.  @msg says why, in
 * a person's words: a static string, or l->trip_msg filled by the caller.
 */
static void trip(struct loop *l, const char *where, int code, uint32_t flags, const char *msg)
{
	char reason[sizeof(l->trip_msg) + 32];

	hal_safe(&l->hal);
	if (!msg)
		msg = fault_text(flags);
	if (!msg)
		msg = code ? strerror(-code) : "fault";
	l->trip_where = where;
	l->trip_code = code;
	l->trip_flags = flags;
	if (msg != l->trip_msg)
		snprintf(l->trip_msg, sizeof(l->trip_msg), "%s", msg);
	if (l->cur) {
		l->cur->fault_where = where;
		l->cur->fault_code = code;
		l->cur->fault_flags = flags;
		snprintf(l->cur->fault_msg, sizeof(l->cur->fault_msg), "%s", l->trip_msg);
		end_exp(l, EXP_FAULT);
	}
	snprintf(reason, sizeof(reason), "%s: %s", where, l->trip_msg);
	publish_names(l, NULL, NULL, reason);
	atomic_store(&l->state, LOOP_TRIPPED);
}

/*
 * Context: RT.  The supervisor's trip: the message from @fmt into
 * l->trip_msg, then trip().  Return: true, so a check can `return sv_trip(...)`.
 */
static bool __attribute__((format(printf, 3, 4)))
sv_trip(struct loop *l, uint32_t flags, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(l->trip_msg, sizeof(l->trip_msg), fmt, ap);
	va_end(ap);
	trip(l, "supervisor", 0, flags, l->trip_msg);
	return true;
}

/* Joint @j's hub angle, gauge deflection and command against their limits.  Context: RT. */
static bool sv_limits(struct loop *l, int j, const struct hal_in *in, const double *cmd_V)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	double th = in->theta_rad[j], d = in->defl_m[j];

	if (fabs(th) > sf->theta_limit_rad[j])
		return sv_trip(l, 0, "hub %d at %.4g rad, beyond the limit of +/-%.4g rad", j + 1, th,
			       sf->theta_limit_rad[j]);
	if (fabs(d) > sf->deflection_limit_m[j])
		return sv_trip(l, 0, "link %d deflects %.4g mm at its gauge, beyond +/-%.4g mm",
			       j + 1, d * 1e3, sf->deflection_limit_m[j] * 1e3);
	if (cmd_V && fabs(cmd_V[j]) > sf->dac_limit_V[j])
		return sv_trip(l, 0, "joint %d commanded %.4g V, beyond the limit of +/-%.4g V",
			       j + 1, cmd_V[j], sf->dac_limit_V[j]);
	return false;
}

/*
 * Joint @j's encoder: a jump in one tick, and the hub rate over the last
 * SV_HIST ticks.  Context: RT.
 */
static bool sv_motion(struct loop *l, int j, double th)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	const struct supervisor *sv = &l->sv;

	if (sv->n > 0) {
		double step = th - sv->theta[(sv->n - 1) % SV_HIST][j];
		if (fabs(step) > sf->encoder_jump_rad)
			return sv_trip(l, HAL_FAULT_ENCODER,
				       "encoder %d jumped %.4g rad in one tick (more than %.4g): "
				       "implausible",
				       j + 1, step, sf->encoder_jump_rad);
	}
	if (sv->n >= SV_HIST) {
		double rate = (th - sv->theta[sv->n % SV_HIST][j]) /
			      ((double)SV_HIST * (double)l->period_ns * 1e-9);
		if (fabs(rate) > sf->rate_limit_rad_per_s[j])
			return sv_trip(l, 0, "hub %d turns at %.4g rad/s, beyond the limit of %.4g rad/s",
				       j + 1, rate, sf->rate_limit_rad_per_s[j]);
	}
	return false;
}

/*
 * Joint @j's sensors frozen: a bridge repeating its exact reading, or an
 * encoder not moving while its joint is driven.  Context: RT.
 */
static bool sv_stale(struct loop *l, int j, const struct hal_in *in, const double *cmd_V)
{
	const struct cfg_safety *sf = &l->cfg->safety;
	struct supervisor *sv = &l->sv;
	bool driven = cmd_V && fabs(cmd_V[j]) >= sf->stale_min_V;

	sv->bridge_same[j] =
		sv->n && in->bridge_V[j] == sv->last_bridge[j] ? sv->bridge_same[j] + 1 : 0;
	sv->last_bridge[j] = in->bridge_V[j];
	sv->enc_same[j] =
		driven && sv->n && in->enc_counts[j] == sv->last_counts[j] ? sv->enc_same[j] + 1 : 0;
	sv->last_counts[j] = in->enc_counts[j];
	if (!sv->stale_ticks ||
	    (sv->bridge_same[j] < sv->stale_ticks && sv->enc_same[j] < sv->stale_ticks))
		return false;
	return sv_trip(l, HAL_FAULT_STALE, "%s %d has not changed for %.3g s: frozen",
		       sv->bridge_same[j] >= sv->stale_ticks ? "bridge" : "encoder", j + 1,
		       sf->stale_s);
}

/*
 * The Kalman estimate lost: an innovation beyond estimator.divergence_sigma
 * of its own sigma on every tick for estimator.divergence_s.  Context: RT.
 */
static bool sv_estimate(struct loop *l, const struct estimator *est)
{
	if (!estimator_diverged(est))
		return false;
	return sv_trip(l, 0,
		       "the estimate diverged: %s's innovation beyond %.3g sigma for %d ticks "
		       "(%.3g sigma at worst)",
		       estimator_signal_name(est->worst), est->diverge_sigma, est->over_ticks,
		       est->worst_sigma);
}

/*
 * Stage 5, supervise: the configured limits on what the rig reads (@in)
 * and what it is about to be told (@cmd_V, NULL when no experiment drives
 * it), and the estimate of experiment @e.  Context: RT.  Return: true if
 * it tripped the rig.
 */
static bool supervise(struct loop *l, const struct exp *e, const struct hal_in *in,
		      const double *cmd_V)
{
	struct supervisor *sv = &l->sv;

	if (!sv->enabled)
		return false;
	if (e && e->kalman && sv_estimate(l, &e->est))
		return true;
	for (int j = 0; j < 2; j++) {
		if (sv_limits(l, j, in, cmd_V) || sv_motion(l, j, in->theta_rad[j]) ||
		    sv_stale(l, j, in, cmd_V))
			return true;
		sv->theta[sv->n % SV_HIST][j] = in->theta_rad[j];
	}
	sv->n++;
	return false;
}

/* Context: RT.  The stop command: ramp the outputs down, or cut them now without a ramp. */
static void stop_exp(struct loop *l)
{
	struct exp *e = l->cur;

	e->ramp_ticks = (uint64_t)llround(l->stop_ramp_s * 1e9 / (double)l->period_ns);
	if (!e->ramp_ticks) {
		hal_safe(&l->hal);
		end_exp(l, EXP_STOPPED);
		atomic_store(&l->state, LOOP_IDLE);
		return;
	}
	e->ramp_left = e->ramp_ticks;
	e->ramp_from_V[0] = l->hal.last.dac_V[0];
	e->ramp_from_V[1] = l->hal.last.dac_V[1];
	atomic_store(&l->state, LOOP_STOPPING);
}

/*
 * Context: RT.  An experiment handed over but not yet started ends as
 * @end without a tick: a stop or safe that reaches the loop before the
 * experiment it follows is for that experiment (loop_submit has dropped
 * any that came before it).
 */
static void cancel_pending(struct loop *l, int end)
{
	struct exp *e = atomic_exchange_explicit(&l->pending, NULL, memory_order_acquire);

	if (!e)
		return;
	l->cur = e;
	e->wall_start_ns = loop_now_ns();
	end_exp(l, end);
}

/* Context: RT.  The command the control thread left, if any. */
static void take_command(struct loop *l)
{
	int cmd = atomic_exchange_explicit(&l->cmd, LOOP_CMD_NONE, memory_order_acquire);
	int state = atomic_load_explicit(&l->state, memory_order_relaxed);

	switch (cmd) {
	case LOOP_CMD_STOP:
		if (l->cur && state == LOOP_RUNNING)
			stop_exp(l);
		else if (!l->cur)
			cancel_pending(l, EXP_STOPPED);
		break;
	case LOOP_CMD_SAFE:
		hal_safe(&l->hal);
		if (l->cur) {
			end_exp(l, EXP_SAFE);
			atomic_store(&l->state, LOOP_IDLE);
		} else {
			cancel_pending(l, EXP_SAFE);
		}
		break;
	case LOOP_CMD_SHUTDOWN:
		l->quit = true; /* loop_run leaves after this tick */
		break;
	case LOOP_CMD_RESET:
		if (state == LOOP_TRIPPED) {
			hal_reset(&l->hal, l->cfg); /* the sim's stand-in for the hands */
			l->sv.n = 0; /* fresh history: the rig may have been moved by hand */
			l->trip_code = 0;
			l->trip_flags = 0;
			l->trip_where = NULL;
			atomic_store(&l->state, LOOP_IDLE);
		}
		break;
	default:
		break;
	}
}

static void publish_status(struct loop *l, const struct tick_record *r, int64_t now_ns)
{
	struct loop_status *s = status_begin(&l->status);
	const struct exp *e = l->cur;

	s->state = atomic_load_explicit(&l->state, memory_order_relaxed);
	s->loop_tick = l->loop_tick;
	s->overruns = l->overruns;
	s->idle_overruns = l->idle_overruns;
	s->last = *r;
	s->heartbeat_ns = now_ns;
	s->hist_count = l->lat.count;
	s->latency_sum_ns = l->lat.sum_ns;
	s->compute_sum_ns = l->comp.sum_ns;
	/* the two histograms' scans on different ticks: no tick does both */
	if (l->loop_tick % STATUS_QUANTILE_EVERY == 0) {
		s->latency_p50_ns = hist_quantile(&l->lat, 0.5);
		s->latency_p99_ns = hist_quantile(&l->lat, 0.99);
		s->latency_max_ns = l->lat.max_ns;
	} else if (l->loop_tick % STATUS_QUANTILE_EVERY == STATUS_QUANTILE_EVERY / 2) {
		s->compute_p50_ns = hist_quantile(&l->comp, 0.5);
		s->compute_p99_ns = hist_quantile(&l->comp, 0.99);
		s->compute_max_ns = l->comp.max_ns;
	}
	if (e) {
		s->exp_dropped = atomic_load_explicit(&e->ring.dropped, memory_order_relaxed);
		s->exp_tick = e->tick;
		s->exp_ticks = e->n_ticks;
		for (int k = 0; k < 4; k++) {
			s->err_rms[k] = e->err.n ? sqrt(e->err.sum_sq[k] / (double)e->err.n) : 0;
			s->err_max[k] = e->err.max_abs[k];
		}
	}
	status_end(&l->status);
}

/* Strings change only when an experiment starts or ends: off the tick's hot path. */
static void publish_names(struct loop *l, const char *name, const char *dir, const char *reason)
{
	struct loop_status *s = status_begin(&l->status);

	if (name) {
		snprintf(s->exp_name, sizeof(s->exp_name), "%s", name);
		snprintf(s->exp_dir, sizeof(s->exp_dir), "%s", dir);
	}
	if (reason)
		snprintf(s->trip_reason, sizeof(s->trip_reason), "%s", reason);
	status_end(&l->status);
}

/*
 * An experiment taken: published at once, state included, so that a
 * status read between here and the tick's end already says running.
 */
static void publish_start(struct loop *l, const struct exp *e)
{
	struct loop_status *s = status_begin(&l->status);

	s->state = LOOP_RUNNING;
	snprintf(s->exp_name, sizeof(s->exp_name), "%s", e->cfg.name);
	snprintf(s->exp_dir, sizeof(s->exp_dir), "%s", e->log.dir);
	s->trip_reason[0] = '\0';
	s->exp_tick = 0;
	s->exp_ticks = e->n_ticks;
	memset(s->err_rms, 0, sizeof(s->err_rms));
	memset(s->err_max, 0, sizeof(s->err_max));
	status_end(&l->status);
}

/* ---- the tick's stages, in the order tick() runs them ---- */

/*
 * Stage 1, command and life cycle: the command the control thread left;
 * an experiment that has run all its ticks ends (at the deadline after
 * its last period, so its last command is held a whole period like every
 * other); with none running, a reloaded rig config is taken and a pending
 * experiment starts.  Context: RT.  Return: the loop state for this tick.
 */
static int lifecycle(struct loop *l, int64_t wake_ns)
{
	struct exp *e;
	int state;

	take_command(l);
	if (l->cur && l->cur->tick >= l->cur->n_ticks) {
		end_exp(l, EXP_DONE);
		atomic_store(&l->state, LOOP_IDLE);
	}
	state = atomic_load_explicit(&l->state, memory_order_relaxed);
	if (l->cur || (state != LOOP_IDLE && state != LOOP_TRIPPED))
		return state;
	if (atomic_load_explicit(&l->cfg_next, memory_order_relaxed)) {
		l->cfg = atomic_exchange_explicit(&l->cfg_next, NULL, memory_order_acquire);
		l->sv.stale_ticks = stale_ticks(l->cfg, l->period_ns);
	}
	if (state != LOOP_IDLE)
		return state;
	e = atomic_exchange_explicit(&l->pending, NULL, memory_order_acquire);
	if (!e)
		return state;
	l->cur = e;
	e->wall_start_ns = wake_ns;
	atomic_store(&l->state, LOOP_RUNNING);
	publish_start(l, e);
	return LOOP_RUNNING;
}

enum sense_result { SENSE_OK, SENSE_TRIPPED, SENSE_END };

/*
 * Stage 2, sense: both encoders and both bridges through the HAL into @in,
 * at experiment @e's time (0 with none).  A read error or a sensor fault
 * trips the rig; a recording that has run out completes the experiment.
 * Context: RT.  Return: SENSE_OK, SENSE_TRIPPED, or SENSE_END (the tick
 * ends there).
 */
static enum sense_result sense(struct loop *l, const struct exp *e, int state, struct hal_in *in)
{
	int ret;

	memset(in, 0, sizeof(*in));
	ret = hal_read(&l->hal, e ? (int64_t)e->tick * l->period_ns : 0, in);
	if (in->faults & HAL_FAULT_END) {
		hal_safe(&l->hal);
		end_exp(l, EXP_DONE);
		atomic_store(&l->state, LOOP_IDLE);
		return SENSE_END;
	}
	if ((ret || in->faults) && state != LOOP_TRIPPED) {
		trip(l, "read", ret, in->faults, NULL);
		return SENSE_TRIPPED;
	}
	return SENSE_OK;
}

/*
 * Stage 3, estimate: the observer's outputs @mo at this instant (it was
 * stepped here at the end of the last tick; at tick 0 it starts where the
 * rig is, at rest: rates and modes unknown, taken as 0) and the tip
 * estimate, the measured hub angle plus the observer's tip deflection
 * over the link's length.  With estimator.type kalman the filter takes
 * this tick's measurements after predicting with the volts held since
 * the last (daemon/estimator.c); the open-loop observer is untouched by
 * it.  Context: RT.
 */
static void estimate(const struct loop *l, struct exp *e, const struct hal_in *in,
		     struct model_out *mo, double tip_rad[2])
{
	if (e->tick == 0) {
		e->obs.x[0] = in->theta_rad[0];
		e->obs.x[1] = in->theta_rad[1];
	}
	model_outputs(&e->obs, e->obs.x, mo);
	for (int j = 0; j < 2; j++)
		tip_rad[j] = in->theta_rad[j] + mo->tip_defl_m[j] * e->inv_len_per_m[j];
	if (e->kalman) {
		double y[LQG_NY] = {in->theta_rad[0], in->theta_rad[1], in->defl_m[0],
				    in->defl_m[1]};

		if (e->tick == 0)
			estimator_reset(&e->est);
		estimator_step(&e->est, y, l->hal.last.dac_V);
	}
}

/* The setpoint of joint @j at @t_s: angle, rate, acceleration, jerk.  Context: RT. */
static void setpoint_derivs(struct profile *p, double t_s, double period_s, double sp[4])
{
	double h = 0.5 * period_s, a[3];

	sp[0] = profile_volts(p, t_s);
	sp[1] = profile_rate(p, t_s);
	if (p->kind != CFG_PROFILE_TRAPEZOID && p->kind != CFG_PROFILE_MINJERK) {
		sp[2] = sp[3] = 0;
		return;
	}
	/* central differences of the planned curve, over half a period either side */
	for (int i = 0; i < 3; i++)
		a[i] = (profile_rate(p, t_s + (i - 1) * h + 1e-3) -
			profile_rate(p, t_s + (i - 1) * h - 1e-3)) / 2e-3;
	sp[2] = a[1];
	sp[3] = (a[2] - a[0]) / (2 * h);
}

/*
 * Stage 4, control: both joints' volts @out.  Open loop, the profiles;
 * closed loop, each servo on its setpoint profile (@setpoint_rad out),
 * fed back the hub angle or the tip estimate; while stopping, the ramp to
 * 0 V.  A recording supplies the volts that were commanded then.
 * Context: RT.
 */
static void control(const struct loop *l, struct exp *e, int state, const struct hal_in *in,
		    const double tip_rad[2], double setpoint_rad[2], struct hal_out *out)
{
	double t_s = (double)e->tick * (double)l->period_ns * 1e-9;

	if (e->closed && e->tick == 0) {
		for (int j = 0; j < 2; j++) {
			double tip = e->lqr ? e->est.tip_rad[j] : tip_rad[j];

			servo_reset(&e->servo[j]);
			profile_set_origin(&e->prof[j], e->tip_feedback ? tip : in->theta_rad[j]);
		}
		if (e->lqr)
			lqr_reset(&e->lqr_ctl);
	}
	if (state == LOOP_STOPPING) {
		double f = (double)(e->ramp_left - 1) / (double)e->ramp_ticks;
		out->dac_V[0] = e->ramp_from_V[0] * f;
		out->dac_V[1] = e->ramp_from_V[1] * f;
	} else if (e->lqr) {
		double sp[2][4], period_s = (double)l->period_ns * 1e-9;

		for (int j = 0; j < 2; j++) {
			setpoint_derivs(&e->prof[j], t_s, period_s, sp[j]);
			setpoint_rad[j] = sp[j][0];
		}
		lqr_step(&e->lqr_ctl, e->est.x, l->hal.last.dac_V, sp, out->dac_V);
	} else if (e->closed) {
		for (int j = 0; j < 2; j++) {
			setpoint_rad[j] = profile_volts(&e->prof[j], t_s);
			out->dac_V[j] = servo_step(&e->servo[j], setpoint_rad[j],
						   profile_rate(&e->prof[j], t_s),
						   e->tip_feedback ? tip_rad[j] : in->theta_rad[j],
						   in->theta_rad[j], in->defl_m[j]);
		}
	} else {
		for (int j = 0; j < 2; j++)
			out->dac_V[j] = profile_volts(&e->prof[j], t_s);
	}
	if (in->have_cmd)
		memcpy(out->dac_V, in->cmd_V, sizeof(out->dac_V));
}

/*
 * Stage 6, actuate: @out to the DACs (idle and tripped ticks hold 0 V).
 * A failed write trips the rig.  Context: RT.  Return: true if it tripped.
 */
static bool actuate(struct loop *l, int state, const struct hal_out *out)
{
	int ret = hal_write(&l->hal, out);

	if (!ret || state == LOOP_TRIPPED)
		return false;
	trip(l, "write", ret, HAL_FAULT_DAC, NULL);
	return true;
}

/*
 * The tick's record @r from its signals: what the rig read (@in), what
 * the DACs hold, what the observer predicted (@mo), rig minus model while
 * experiment @e runs, the setpoints and the tip estimate.  Context: RT.
 */
static void make_record(const struct loop *l, const struct exp *e, int state,
			const struct hal_in *in, const struct model_out *mo,
			const double setpoint_rad[2], const double tip_rad[2], int64_t latency_ns,
			struct tick_record *r)
{
	memset(r, 0, sizeof(*r));
	r->loop_tick = l->loop_tick;
	r->faults = in->faults;
	r->state = (uint32_t)state;
	r->latency_ns = latency_ns;
	r->t_ns = e ? (int64_t)e->tick * l->period_ns : 0;
	r->tick = e ? e->tick : 0;
	for (int j = 0; j < 2; j++) {
		r->cmd_V[j] = l->hal.last.dac_V[j];
		r->enc_counts[j] = in->enc_counts[j];
		r->bridge_V[j] = in->bridge_V[j];
		r->theta_rad[j] = in->theta_rad[j];
		r->defl_m[j] = in->defl_m[j];
		r->model_theta_rad[j] = mo->theta_rad[j];
		r->model_defl_m[j] = mo->gauge_defl_m[j];
		r->err_theta_rad[j] = e ? in->theta_rad[j] - mo->theta_rad[j] : 0;
		r->err_defl_m[j] = e ? in->defl_m[j] - mo->gauge_defl_m[j] : 0;
		r->setpoint_rad[j] = setpoint_rad[j];
		r->tip_rad[j] = tip_rad[j];
		r->est_tip_rad[j] = e && e->kalman ? e->est.tip_rad[j] : NAN;
		r->true_theta_rad[j] = in->have_truth ? in->true_theta_rad[j] : NAN;
		r->true_tip_rad[j] = in->have_truth ? in->true_tip_rad[j] : NAN;
	}
	for (int k = 0; k < 4; k++)
		r->innov[k] = e && e->kalman ? e->est.innov[k] : NAN;
	r->nis = e && e->kalman ? e->est.nis : NAN;
}

/* Context: RT.  The observer error's running RMS and maximum, from record @r. */
static void add_error(struct loop_err *err, const struct tick_record *r)
{
	double ev[4] = {r->err_theta_rad[0], r->err_theta_rad[1], r->err_defl_m[0],
			r->err_defl_m[1]};

	for (int k = 0; k < 4; k++) {
		err->sum_sq[k] += ev[k] * ev[k];
		if (fabs(ev[k]) > err->max_abs[k])
			err->max_abs[k] = fabs(ev[k]);
	}
	err->n++;
}

/*
 * Stage 7, record: the error statistics; the observer stepped with the
 * volts just written; record @r to the writer's ring and the subscribers;
 * the experiment's clock advanced (and a finished stop ramp ended).
 * Context: RT.
 */
static void record(struct loop *l, struct exp *e, int state, struct tick_record *r,
		   int64_t wake_ns)
{
	if (e) {
		add_error(&e->err, r);
		if (model_step(&e->obs, l->hal.last.dac_V)) {
			trip(l, "observer", -EDOM, 0, "the observer model diverged");
			e = NULL;
		}
	}
	r->compute_ns = loop_now_ns() - wake_ns;
	if (e) {
		if (l->virtual_clock) {
			/* simulated time has no deadline: wait for the writer, drop nothing */
			if (!ring_free_slots(&e->ring))
				e->ring_waits++;
			while (!ring_free_slots(&e->ring))
				sched_yield();
		}
		ring_push(&e->ring, r); /* real clock: never blocks, a full ring counts */
		hist_add(&e->comp, r->compute_ns);
		hist_add(&e->lat, r->latency_ns);
		e->tick++;
		if (state == LOOP_STOPPING && --e->ramp_left == 0) {
			hal_safe(&l->hal);
			end_exp(l, EXP_STOPPED);
			atomic_store(&l->state, LOOP_IDLE);
		}
	}
	hist_add(&l->comp, r->compute_ns);
	hist_add(&l->lat, r->latency_ns);
	telem_publish(&l->telem, r);
	publish_status(l, r, wake_ns);
	l->loop_tick++;
}

/*
 * One tick, woken at @wake_ns, @latency_ns after its deadline: the control
 * loop's block diagram, one stage a line.  A stage that trips the rig
 * leaves the later ones idle (no experiment, 0 V).  Context: RT.
 */
static void tick(struct loop *l, int64_t wake_ns, int64_t latency_ns)
{
	struct hal_in in;
	struct model_out mo;
	struct hal_out out = {{0, 0}};
	double setpoint_rad[2] = {0, 0}, tip_rad[2] = {0, 0};
	struct tick_record r;
	int state = lifecycle(l, wake_ns);
	struct exp *e = l->cur;

	memset(&mo, 0, sizeof(mo));
	switch (sense(l, e, state, &in)) {
	case SENSE_END:
		return;
	case SENSE_TRIPPED:
		state = LOOP_TRIPPED, e = NULL;
		break;
	case SENSE_OK:
		break;
	}
	if (e) {
		estimate(l, e, &in, &mo, tip_rad);
		control(l, e, state, &in, tip_rad, setpoint_rad, &out);
	}
	if (state != LOOP_TRIPPED && supervise(l, e, &in, e ? out.dac_V : NULL)) {
		state = LOOP_TRIPPED, e = NULL;
		out = (struct hal_out){{0, 0}};
	}
	if (actuate(l, state, &out))
		state = LOOP_TRIPPED, e = NULL;
	make_record(l, e, state, &in, &mo, setpoint_rad, tip_rad, latency_ns, &r);
	record(l, e, state, &r, wake_ns);
}

int loop_run(struct loop *l, const volatile sig_atomic_t *stop, bool once)
{
	int64_t start = loop_now_ns() + l->period_ns, k = 0;
	bool started = false;

	for (;; k++) {
		int64_t next = start + k * l->period_ns, wake, lat = 0;

		if (*stop || l->quit)
			break;
		if (l->virtual_clock) {
			wake = loop_now_ns();
		} else {
			struct timespec ts = ts_of(next);
			while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
				if (*stop)
					break;
			wake = loop_now_ns();
			lat = wake - next;
		}
		tick(l, wake, lat);
		/* an overrun: this tick's work ended past the next deadline */
		if (!l->virtual_clock && loop_now_ns() > next + l->period_ns) {
			l->overruns++;
			if (l->cur) {
				l->cur->overruns++;
			} else {
				l->idle_overruns++; /* counted; the control thread logs them */
				l->sv.overruns_in_a_row = 0;
			}
			int lim = l->cfg->safety.max_consecutive_overruns;
			/* late ticks endanger a driven arm only: an idle loop holds 0 V */
			if (l->cur && ++l->sv.overruns_in_a_row > lim && lim > 0 && l->sv.enabled &&
			    atomic_load(&l->state) != LOOP_TRIPPED) {
				sv_trip(l, 0, "%d ticks in a row overran the %.3g ms period",
					l->sv.overruns_in_a_row, (double)l->period_ns * 1e-6);
			}
		} else {
			l->sv.overruns_in_a_row = 0;
		}
		if (once) {
			if (l->cur || atomic_load(&l->pending))
				started = true;
			else if (started || atomic_load(&l->state) == LOOP_TRIPPED)
				break;
		}
	}
	/* leaving: the running experiment ends here, the outputs at 0 V */
	hal_safe(&l->hal);
	end_exp(l, *stop ? EXP_STOPPED : EXP_SHUTDOWN);
	cancel_pending(l, *stop ? EXP_STOPPED : EXP_SHUTDOWN); /* one handed over too late */
	struct hal_out zero = {{0, 0}};
	hal_write(&l->hal, &zero); /* also advances a simulated plant: harmless on hardware */
	atomic_store(&l->state, LOOP_EXITED);
	return 0;
}

void loop_fini(struct loop *l)
{
	hal_close(&l->hal);
	telem_free(&l->telem);
}

/* ---- experiments, off the RT thread ---- */

int exp_default_dir(const char *parent, const char *name, char *out, size_t len, char *err,
		    size_t errlen)
{
	time_t now = time(NULL);
	struct tm tm;
	char stamp[32], base[CFG_NAME_MAX + 32];

	gmtime_r(&now, &tm);
	strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", &tm);
	snprintf(base, sizeof(base), "%s-%s", name, stamp);
	/* made here, by mkdir: two experiments started at once never share one */
	return outfile_mkdir_new(parent, base, out, len, err, errlen);
}

/*
 * The Kalman filter and the LQR of @e's config, on the design model
 * (the observer's, with control.lqr.payload_margin taken off the
 * payload); the LQR is checked on the observer itself.  Context: init.
 */
static int exp_design(struct exp *e, double period_s, char *err, size_t errlen)
{
	const struct cfg *c = &e->cfg;
	struct model *dm;
	int ret;

	e->kalman = c->estimator.type == CFG_ESTIMATOR_KALMAN;
	e->lqr = c->control.type == CFG_CONTROL_LQR;
	if (!e->kalman)
		return 0;
	dm = malloc(sizeof(*dm));
	if (!dm) {
		snprintf(err, errlen, "out of memory for the design model");
		return -ENOMEM;
	}
	ret = lqg_design_model_init(dm, c, period_s, err, errlen);
	if (!ret)
		ret = estimator_init(&e->est, dm, c, period_s, err, errlen);
	if (!ret && e->lqr)
		ret = lqr_init(&e->lqr_ctl, &e->est.k, dm, &e->obs, c, err, errlen);
	free(dm);
	/* a design refused is the config's problem */
	return ret == -EDOM ? -EINVAL : ret;
}

/* The designs of @c in a scratch experiment @*ep (freed by the caller), at the config's period. */
static int scratch_design(const struct cfg *c, struct exp **ep, const char **key, char *msg,
			  size_t len)
{
	struct exp *e;
	int ret;

	*ep = e = calloc(1, sizeof(*e));
	if (!e) {
		snprintf(msg, len, "out of memory");
		*key = "estimator";
		return -ENOMEM;
	}
	e->cfg = *c;
	ret = model_init(&e->obs, &e->cfg.rig, &e->cfg.model, c->loop.period_ms * 1e-3, msg, len);
	if (ret) {
		*key = "model";
	} else {
		ret = exp_design(e, c->loop.period_ms * 1e-3, msg, len);
		if (ret)
			*key = c->control.type == CFG_CONTROL_LQR ? "control.lqr" : "estimator";
	}
	*ep = e;
	return ret;
}

int exp_check(const struct cfg *c, const char **key, char *msg, size_t len)
{
	struct exp *e = NULL;
	int ret = shaping_check(c, key, msg, len);

	if (ret || c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return ret;
	ret = scratch_design(c, &e, key, msg, len);
	free(e);
	return ret;
}

int exp_print_design(const struct cfg *c, FILE *f)
{
	struct exp *e = NULL;
	const char *key;
	char msg[CFG_ERR_MAX];
	int ret;

	if (c->estimator.type != CFG_ESTIMATOR_KALMAN)
		return 0;
	ret = scratch_design(c, &e, &key, msg, sizeof(msg));
	if (!ret) {
		lqg_est_print(&e->est.k, f);
		if (e->lqr)
			lqg_ctl_print(&e->lqr_ctl.g, f);
	}
	free(e);
	return ret;
}

struct exp *exp_prepare(const struct cfg *c, const struct loop *l, const char *dir, char *err,
			size_t errlen, int *code)
{
	struct exp *e = calloc(1, sizeof(*e));
	uint64_t most;
	size_t ring_cap;
	int ret;

	if (!e) {
		snprintf(err, errlen, "out of memory");
		*code = -ENOMEM;
		return NULL;
	}
	e->cfg = *c;
	e->n_ticks = (uint64_t)llround(c->loop.duration_s * 1e9 / (double)l->period_ns);
	hist_reset(&e->lat);
	hist_reset(&e->comp);
	/* what fails before the run log is the config's (or memory): -EINVAL */
	ret = model_init(&e->obs, &e->cfg.rig, &e->cfg.model, (double)l->period_ns * 1e-9, err,
			 errlen);
	if (ret) {
		ret = ret == -ENOMEM ? ret : -EINVAL;
		goto err_free;
	}
	for (int j = 0; j < 2; j++) {
		ret = profile_init(&e->prof[j], &e->cfg, j, err, errlen);
		if (ret) {
			ret = ret == -ENOMEM ? ret : -EINVAL;
			goto err_profiles;
		}
	}
	e->closed = c->control.type == CFG_CONTROL_PID || c->control.type == CFG_CONTROL_LQR;
	e->tip_feedback = c->control.feedback == CFG_FEEDBACK_TIP;
	ret = exp_design(e, (double)l->period_ns * 1e-9, err, errlen);
	if (ret)
		goto err_profiles;
	for (int j = 0; j < 2; j++) {
		servo_init(&e->servo[j], &e->cfg, j, (double)l->period_ns * 1e-9);
		e->inv_len_per_m[j] = 1.0 / c->rig.links[j].length_m;
	}
	/* no more slots than the experiment can push (its ticks and a stop
	 * ramp): a short run does not allocate and prefault a long one's ring */
	most = e->n_ticks + (uint64_t)ceil(c->loop.stop_ramp_s * 1e9 / (double)l->period_ns) + 2;
	ring_cap = most < (uint64_t)c->loop.ring_records ? (size_t)most
							 : (size_t)c->loop.ring_records;
	ret = ring_init(&e->ring, ring_cap);
	if (ret) {
		snprintf(err, errlen, "out of memory for a ring of %zu records", ring_cap);
		ret = -ENOMEM;
		goto err_profiles;
	}
	ret = runlog_open(&e->log, &e->cfg, dir, &e->ring, loop_other_cpus(l), err, errlen);
	if (ret)
		goto err_ring;
	e->log_open = true;
	return e;

err_ring:
	ring_free(&e->ring);
err_profiles:
	for (int j = 0; j < 2; j++)
		profile_free(&e->prof[j]);
err_free:
	free(e);
	*code = ret;
	return NULL;
}


int exp_finish(struct exp *e, const struct loop *l, struct run_stats *st, char *reason,
	       size_t reasonlen, char *err, size_t errlen)
{
	int ret = 0;

	memset(st, 0, sizeof(*st));
	st->ticks = e->tick;
	st->overruns = e->overruns;
	st->dropped_records = atomic_load(&e->ring.dropped);
	st->period_ns = l->period_ns;
	st->latency_p50_ns = hist_quantile(&e->lat, 0.5);
	st->latency_p99_ns = hist_quantile(&e->lat, 0.99);
	st->latency_p999_ns = hist_quantile(&e->lat, 0.999);
	st->latency_max_ns = e->lat.max_ns;
	st->compute_p50_ns = hist_quantile(&e->comp, 0.5);
	st->compute_p99_ns = hist_quantile(&e->comp, 0.99);
	st->compute_p999_ns = hist_quantile(&e->comp, 0.999);
	st->compute_max_ns = e->comp.max_ns;
	st->wall_s = (double)(e->wall_end_ns - e->wall_start_ns) * 1e-9;
	st->clock = l->virtual_clock ? "virtual" : "real";
	if (e->end == EXP_FAULT) {
		snprintf(reason, reasonlen, "fault at tick %llu: %s: %s",
			 (unsigned long long)e->tick, e->fault_where ? e->fault_where : "?",
			 e->fault_msg);
	} else if (e->end == EXP_DONE) {
		snprintf(reason, reasonlen, "completed");
	} else {
		snprintf(reason, reasonlen, "%s at tick %llu", exp_end_name(e->end),
			 (unsigned long long)e->tick);
	}
	st->end_reason = reason;
	if (e->log_open)
		ret = runlog_close(&e->log, st, err, errlen);
	ring_free(&e->ring);
	for (int j = 0; j < 2; j++)
		profile_free(&e->prof[j]);
	free(e);
	return ret;
}
