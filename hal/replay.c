/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * replay.c - a recording as a rig: `backend: replay` feeds a recorded run
 * through the same loop and observer, so the model can be checked against
 * any recording.  A flexrig run.csv replays exactly: its raw counts and
 * bridge volts go through the config's calibration like live readings,
 * and its commanded volts drive the observer.  Another system's CSV names
 * its angle, deflection and (optionally) command columns in the config; a
 * time column (t_s or time_s), if there is one, must step by the period.
 * The whole file is read at open; a read is an array lookup.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/errmsg.h"
#include "hal/hal.h"
#include "hal/runcsv.h"

struct replay {
	struct runcsv csv;
	int64_t period_ns;
	bool raw;            /* a flexrig run.csv: counts and volts */
	int c_theta[2], c_defl[2], c_cmd[2], c_enc[2], c_bridge[2], c_t;
};

static int col(const struct runcsv *r, const char *configured, const char *own)
{
	return runcsv_col(r, configured[0] ? configured : own);
}

static int replay_open(const struct cfg *cfg, void **priv, char *err, size_t errlen)
{
	const struct cfg_replay *rc = &cfg->backend.replay;
	struct replay *p;
	int ret;

	if (!rc->file[0]) {
		errmsg(err, errlen, "backend: replay needs backend.replay.file, the recording");
		return -EINVAL;
	}
	p = calloc(1, sizeof(*p));
	if (!p) {
		errmsg(err, errlen, "out of memory");
		return -ENOMEM;
	}
	p->period_ns = (int64_t)llround(cfg->loop.period_ms * 1e6);
	ret = runcsv_load(rc->file, &p->csv, err, errlen);
	if (ret)
		goto err_free;
	if (p->csv.rows < 1) {
		errmsg(err, errlen, "%s: no rows to replay", rc->file);
		ret = -EINVAL;
		goto err_csv;
	}
	p->c_t = runcsv_col(&p->csv, "t_s");
	if (p->c_t < 0)
		p->c_t = runcsv_col(&p->csv, "time_s");
	for (int j = 0; j < 2; j++) {
		static const char *const th[] = {"theta1_rad", "theta2_rad"},
					 *df[] = {"defl1_m", "defl2_m"},
					 *cm[] = {"cmd1_V", "cmd2_V"},
					 *en[] = {"enc1_counts", "enc2_counts"},
					 *br[] = {"bridge1_V", "bridge2_V"};
		p->c_theta[j] = col(&p->csv, rc->col_theta[j], th[j]);
		p->c_defl[j] = col(&p->csv, rc->col_defl[j], df[j]);
		p->c_cmd[j] = col(&p->csv, rc->col_cmd[j], cm[j]);
		p->c_enc[j] = runcsv_col(&p->csv, en[j]);
		p->c_bridge[j] = runcsv_col(&p->csv, br[j]);
	}
	/* raw when the file is flexrig's own and no column map overrides it */
	p->raw = p->c_enc[0] >= 0 && p->c_enc[1] >= 0 && p->c_bridge[0] >= 0 &&
		 p->c_bridge[1] >= 0 && !rc->col_theta[0][0] && !rc->col_theta[1][0] &&
		 !rc->col_defl[0][0] && !rc->col_defl[1][0];
	for (int j = 0; j < 2 && !p->raw; j++) {
		const char *missing = p->c_theta[j] < 0 ? "hub angle" : p->c_defl[j] < 0 ? "deflection" : NULL;
		if (missing) {
			errmsg(err, errlen,
			       "%s: no %s column for joint %d: name it in "
			       "backend.replay.%s%d_column",
			       rc->file, missing, j + 1, p->c_theta[j] < 0 ? "theta" : "deflection",
			       j + 1);
			ret = -EINVAL;
			goto err_csv;
		}
	}
	/* a recording made at another rate would replay in the wrong time */
	if (p->c_t >= 0 && p->csv.rows >= 2) {
		double dt = runcsv_get(&p->csv, 1, p->c_t) - runcsv_get(&p->csv, 0, p->c_t);
		if (fabs(dt * 1e9 - (double)p->period_ns) > 1e-3 * (double)p->period_ns) {
			errmsg(err, errlen,
			       "%s: recorded every %.6g ms, but the loop runs every %.6g ms: set "
			       "loop.period_ms to match",
			       rc->file, dt * 1e3, (double)p->period_ns * 1e-6);
			ret = -EINVAL;
			goto err_csv;
		}
	}
	*priv = p;
	return 0;

err_csv:
	runcsv_free(&p->csv);
err_free:
	free(p);
	return ret;
}

/* Row = experiment time / period: idle ticks (t = 0) do not use the recording up. */
static int replay_read(void *priv, int64_t now_ns, struct hal_in *in)
{
	struct replay *p = priv;
	size_t row = (size_t)((now_ns + p->period_ns / 2) / p->period_ns);

	in->t_ns = now_ns;
	if (row >= p->csv.rows) {
		in->faults |= HAL_FAULT_END;
		return 0;
	}
	for (int j = 0; j < 2; j++) {
		if (p->raw) {
			in->enc_counts[j] = llround(runcsv_get(&p->csv, row, p->c_enc[j]));
			in->bridge_V[j] = runcsv_get(&p->csv, row, p->c_bridge[j]);
		} else {
			in->theta_rad[j] = runcsv_get(&p->csv, row, p->c_theta[j]);
			in->defl_m[j] = runcsv_get(&p->csv, row, p->c_defl[j]);
		}
	}
	in->converted = !p->raw;
	in->have_cmd = p->c_cmd[0] >= 0 && p->c_cmd[1] >= 0;
	for (int j = 0; in->have_cmd && j < 2; j++)
		in->cmd_V[j] = runcsv_get(&p->csv, row, p->c_cmd[j]);
	return 0;
}

static int replay_write(void *priv, const struct hal_out *out)
{
	return 0; /* a recording has no actuators */
}

static void replay_safe(void *priv)
{
}

static void replay_close(void *priv)
{
	struct replay *p = priv;

	runcsv_free(&p->csv);
	free(p);
}

const struct hal_ops hal_replay_ops = {
	.name = "replay",
	.open = replay_open,
	.read = replay_read,
	.write = replay_write,
	.safe = replay_safe,
	.close = replay_close,
};
