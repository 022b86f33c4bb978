/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * loop.c - the RT loop: the tick's stages, tick() that runs them in
 * order, and loop_run that ticks on absolute deadlines (or a virtual
 * clock); with them the trip to 0 V and the status the ticks publish.
 * Everything a tick touches is prepared by loop_init (daemon/setup.c) or
 * exp_prepare (daemon/prepare.c); a tick only reads the HAL, evaluates
 * profiles, writes the HAL, steps the observer, pushes and publishes
 * records and samples the clock.  Nothing in a tick allocates, prints,
 * opens files or waits on a lock.  What the other threads hand the loop
 * arrives through daemon/handover.c; the safety checks are
 * daemon/supervise.c's.
 */
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "daemon/loop.h"
#include "daemon/loop_internal.h"
#include "hal/clock.h"

#define STATUS_QUANTILE_EVERY 50 /* ticks between latency percentiles for status */

int64_t loop_now_ns(void)
{
	return mono_ns();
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
					    "safe",    "fault",	    "shutdown"};
	return end >= 0 && end <= EXP_SHUTDOWN ? names[end] : "?";
}

/* ---- the status the ticks publish (seqlocked: daemon/telem.h) ---- */

/*
 * Context: RT.  This tick's record @r, the loop's counters and, every
 * STATUS_QUANTILE_EVERY ticks, its latency percentiles, at @now_ns.
 */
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

/* ---- an experiment's end, and the trip ---- */

/* Context: RT.  The experiment leaves the RT thread here. */
void loop_end_exp(struct loop *l, int end)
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

/*
 * Context: RT.  Outputs to 0 V and the tripped state.  @msg says why, in
 * a person's words: a static string, or l->trip_msg filled by the caller.
 */
void loop_trip(struct loop *l, const char *where, int code, uint32_t flags, const char *msg)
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
		loop_end_exp(l, EXP_FAULT);
	}
	snprintf(reason, sizeof(reason), "%s: %s", where, l->trip_msg);
	publish_names(l, NULL, NULL, reason);
	atomic_store(&l->state, LOOP_TRIPPED);
}

/* ---- the tick's stages, in the order tick() runs them ---- */

/*
 * Stage 1, command and life cycle: the command the socket thread left;
 * an experiment that has run all its ticks ends (at the deadline after
 * its last period, so its last command is held a whole period like every
 * other); with none running, a reloaded rig config is taken and a pending
 * experiment starts.  Context: RT.  Return: the loop state for this tick.
 */
static int lifecycle(struct loop *l, int64_t wake_ns)
{
	struct exp *e;
	int state;

	loop_take_command(l);
	if (l->cur && l->cur->tick >= l->cur->n_ticks) {
		loop_end_exp(l, EXP_DONE);
		atomic_store(&l->state, LOOP_IDLE);
	}
	state = atomic_load_explicit(&l->state, memory_order_relaxed);
	if (l->cur || (state != LOOP_IDLE && state != LOOP_TRIPPED))
		return state;
	if (atomic_load_explicit(&l->cfg_next, memory_order_relaxed)) {
		l->cfg = atomic_exchange_explicit(&l->cfg_next, NULL, memory_order_acquire);
		sv_reload(l);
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
		loop_end_exp(l, EXP_DONE);
		atomic_store(&l->state, LOOP_IDLE);
		return SENSE_END;
	}
	if ((ret || in->faults) && state != LOOP_TRIPPED) {
		loop_trip(l, "read", ret, in->faults, NULL);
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
			profile_rate(p, t_s + (i - 1) * h - 1e-3)) /
		       2e-3;
	sp[2] = a[1];
	sp[3] = (a[2] - a[0]) / (2 * h);
}

/*
 * The plugin's inputs for this tick (its setpoints into @setpoint_rad),
 * then its step into @out.  Context: RT.  Return: true if it must trip
 * the rig, with @msg (@len bytes) saying why.
 */
static bool control_plugin(const struct loop *l, struct exp *e, const struct hal_in *in,
			   const double tip_rad[2], double t_s, double setpoint_rad[2],
			   struct hal_out *out, char *msg, size_t len)
{
	struct flexrig_ctl_input *pi = &e->plug.in;
	double sp[2][4], period_s = (double)l->period_ns * 1e-9;

	pi->t_s = t_s;
	pi->tick = e->tick;
	pi->have_estimate = e->kalman;
	pi->xhat = e->kalman ? e->est.x : NULL;
	for (int j = 0; j < 2; j++) {
		setpoint_derivs(&e->prof[j], t_s, period_s, sp[j]);
		setpoint_rad[j] = sp[j][0];
	}
	if (e->plugin_lqr) /* what the built-in LQR would track */
		lqr_shape(&e->lqr_ctl, sp);
	for (int j = 0; j < 2; j++) {
		pi->sp_rad[j] = sp[j][0];
		pi->sp_rate_rad_per_s[j] = sp[j][1];
		pi->sp_acc_rad_per_s2[j] = sp[j][2];
		pi->sp_jerk_rad_per_s3[j] = sp[j][3];
		pi->hub_rad[j] = in->theta_rad[j];
		pi->defl_m[j] = in->defl_m[j];
		pi->tip_rad[j] = tip_rad[j];
		pi->est_tip_rad[j] = e->kalman ? e->est.tip_rad[j] : NAN;
		pi->prev_V[j] = l->hal.last.dac_V[j];
	}
	return plugin_step(&e->plug, out->dac_V, msg, len) != PLUGIN_OK;
}

/*
 * Stage 4, control: both joints' volts @out.  Open loop, the profiles;
 * closed loop, each servo on its setpoint profile (@setpoint_rad out),
 * fed back the hub angle or the tip estimate; while stopping, the ramp to
 * 0 V.  A recording supplies the volts that were commanded then.  A
 * plugin's law that misbehaves (control_plugin) leaves its reason in
 * @msg.  Context: RT.  Return: true if the rig must trip.
 */
static bool control(const struct loop *l, struct exp *e, int state, const struct hal_in *in,
		    const double tip_rad[2], double setpoint_rad[2], struct hal_out *out, char *msg,
		    size_t len)
{
	double t_s = (double)e->tick * (double)l->period_ns * 1e-9;

	if (e->closed && e->tick == 0) {
		for (int j = 0; j < 2; j++) {
			double tip =
			    e->lqr || (e->plugin && e->kalman) ? e->est.tip_rad[j] : tip_rad[j];

			servo_reset(&e->servo[j]);
			profile_set_origin(&e->prof[j], e->tip_feedback ? tip : in->theta_rad[j]);
		}
		if (e->lqr || e->plugin_lqr)
			lqr_reset(&e->lqr_ctl);
		if (e->plugin)
			plugin_reset(&e->plug);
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
		lqr_shape(&e->lqr_ctl, sp);
		lqr_step(&e->lqr_ctl, e->est.x, l->hal.last.dac_V, sp, out->dac_V);
	} else if (e->plugin) {
		if (control_plugin(l, e, in, tip_rad, t_s, setpoint_rad, out, msg, len))
			return true;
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
	return false;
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
	loop_trip(l, "write", ret, HAL_FAULT_DAC, NULL);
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
static void record(struct loop *l, struct exp *e, int state, struct tick_record *r, int64_t wake_ns)
{
	if (e) {
		add_error(&e->err, r);
		if (model_step(&e->obs, l->hal.last.dac_V)) {
			loop_trip(l, "observer", -EDOM, 0, "the observer model diverged");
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
			loop_end_exp(l, EXP_STOPPED);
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
		if (control(l, e, state, &in, tip_rad, setpoint_rad, &out, l->trip_msg,
			    sizeof(l->trip_msg))) {
			loop_trip(l, "plugin", 0, 0, l->trip_msg);
			state = LOOP_TRIPPED, e = NULL;
			out = (struct hal_out){{0, 0}};
		}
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
		sv_overrun(l, !l->virtual_clock && loop_now_ns() > next + l->period_ns);
		if (once) {
			if (l->cur || atomic_load(&l->pending))
				started = true;
			else if (started || atomic_load(&l->state) == LOOP_TRIPPED)
				break;
		}
	}
	/* leaving: the running experiment ends here, the outputs at 0 V */
	hal_safe(&l->hal);
	loop_end_exp(l, *stop ? EXP_STOPPED : EXP_SHUTDOWN);
	loop_cancel_pending(l, *stop ? EXP_STOPPED : EXP_SHUTDOWN); /* one handed over too late */
	struct hal_out zero = {{0, 0}};
	hal_write(&l->hal, &zero); /* also advances a simulated plant: harmless on hardware */
	atomic_store(&l->state, LOOP_EXITED);
	return 0;
}
