/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * comedi.c - a Comedi DAQ card as the rig's I/O, through libcomedi: the
 * strain-gauge bridges on analogue inputs, the motor commands on analogue
 * outputs, the quadrature encoders on the general-purpose counters.
 * Written for the NI PCI-6221 (ni_pcimio), whose layout is the default;
 * every subdevice, channel, range, reference and PFI line comes from
 * backend.comedi.  Not a driver: the kernel's comedi drivers are.
 */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <comedilib.h>

#include "config/errmsg.h"
#include "hal/comedi.h"
#include "hal/hal.h"
#include "hal/unwrap.h"

#define CM_SAMPLES_MAX 16 /* backend.comedi.ai_samples' upper bound */
#define CM_READ_INSNS (2 * HAL_JOINTS)

/* One analogue channel, its range and its volts <-> code polynomials. */
struct cm_chan {
	unsigned subdev, chan, range, aref;
	lsampl_t maxdata;
	comedi_polynomial_t to_V;   /* code -> volts */
	comedi_polynomial_t from_V; /* volts -> code (outputs only) */
	const char *cal;            /* "software", "hardware" or "nominal" */
};

struct cm_enc {
	bool present;
	unsigned subdev;
	struct hal_unwrap uw;
};

struct cm {
	comedi_t *dev;
	char path[CFG_PATH_MAX];
	comedi_calibration_t *cal;      /* parsed softcal file, or NULL */
	struct cm_chan ai[HAL_JOINTS];
	struct cm_chan ao[HAL_JOINTS];
	struct cm_enc enc[HAL_JOINTS];
	int ai_samples;
	bool per_insn;                  /* the driver refused a list: one call per insn */
	/* the tick's instructions, prepared at open */
	comedi_insn rd[CM_READ_INSNS];
	comedi_insnlist rd_list;
	lsampl_t ai_data[HAL_JOINTS][CM_SAMPLES_MAX];
	lsampl_t enc_data[HAL_JOINTS];
	comedi_insn wr[HAL_JOINTS];
	comedi_insnlist wr_list;
	lsampl_t ao_data[HAL_JOINTS];
	comedi_insn zero[HAL_JOINTS];
	comedi_insnlist zero_list;
	lsampl_t zero_data[HAL_JOINTS];
};

static const unsigned aref_of[] = {
	[CFG_AREF_DIFF] = AREF_DIFF,
	[CFG_AREF_GROUND] = AREF_GROUND,
	[CFG_AREF_COMMON] = AREF_COMMON,
	[CFG_AREF_OTHER] = AREF_OTHER,
};
static const unsigned aref_flag[] = {
	[CFG_AREF_DIFF] = SDF_DIFF,
	[CFG_AREF_GROUND] = SDF_GROUND,
	[CFG_AREF_COMMON] = SDF_COMMON,
	[CFG_AREF_OTHER] = SDF_OTHER,
};
static const char *const aref_name[] = {"diff", "ground", "common", "other"};

/* comedilib's -1 + comedi_errno() as text, at the library boundary. */
static const char *cm_strerror(void)
{
	return comedi_strerror(comedi_errno());
}

/* errno after a failed call, never 0. */
static int cm_errno(void)
{
	return errno ? errno : EIO;
}

/* The polynomial at a fractional code (an average of samples).  Context: RT. */
static double poly_eval(const comedi_polynomial_t *p, double x)
{
	double y = 0, t = 1, d = x - p->expansion_origin;

	for (unsigned i = 0; i <= p->order && i < COMEDI_MAX_NUM_POLYNOMIAL_COEFFICIENTS; i++) {
		y += p->coefficients[i] * t;
		t *= d;
	}
	return y;
}

/* Volts to a code of @c, rounded and clamped to the converter.  Context: RT. */
static lsampl_t volts_to_code(const struct cm_chan *c, double v)
{
	double code = nearbyint(poly_eval(&c->from_V, v));

	return code <= 0 ? 0 : code >= (double)c->maxdata ? c->maxdata : (lsampl_t)code;
}

/* The nominal straight line of a range, when comedilib offers no converter. */
static void nominal_poly(const comedi_range *r, lsampl_t maxdata,
			 enum comedi_conversion_direction dir, comedi_polynomial_t *p)
{
	double span = r->max - r->min;

	memset(p, 0, sizeof(*p));
	p->order = 1;
	if (dir == COMEDI_TO_PHYSICAL) {
		p->coefficients[0] = r->min;
		p->coefficients[1] = span / maxdata;
	} else {
		p->coefficients[0] = 0;
		p->coefficients[1] = maxdata / span;
		p->expansion_origin = r->min;
	}
}

/*
 * Subdevice @want (or, for -1, the first of @type), checked for its type.
 * Return: the subdevice or -errno with @err set.
 */
static int cm_subdevice(struct cm *m, int want, int type, const char *what, const char *key,
			char *err, size_t errlen)
{
	int s = want;

	if (s < 0) {
		s = comedi_find_subdevice_by_type(m->dev, type, 0);
		if (s < 0) {
			errmsg(err, errlen, "comedi: %s (%s) has no %s subdevice (%s)", m->path,
			       comedi_get_board_name(m->dev), what, key);
			return -ENODEV;
		}
		return s;
	}
	if (s >= comedi_get_n_subdevices(m->dev) || comedi_get_subdevice_type(m->dev, s) != type) {
		errmsg(err, errlen, "comedi: %s: subdevice %d is not an %s subdevice (%s)", m->path,
		       s, what, key);
		return -ENODEV;
	}
	return s;
}

/*
 * Channel @j of an analogue subdevice: range, maxdata and the conversion
 * polynomials, from the softcal file where it has them.  @warn gathers
 * the channels that fell back, for one warning per subdevice.
 */
static int cm_chan_setup(struct cm *m, struct cm_chan *c, int subdev, int chan, double range_V,
			 enum cfg_aref aref, bool output, const char *key, char *err,
			 size_t errlen)
{
	comedi_range *r;
	int ri, flags;

	c->subdev = (unsigned)subdev;
	c->chan = (unsigned)chan;
	if (chan >= comedi_get_n_channels(m->dev, c->subdev)) {
		errmsg(err, errlen, "comedi: %s: %s.channel %d: subdevice %d has %d channels",
		       m->path, key, chan, subdev, comedi_get_n_channels(m->dev, c->subdev));
		return -EINVAL;
	}
	flags = comedi_get_subdevice_flags(m->dev, c->subdev);
	if (flags >= 0 && !(flags & (int)aref_flag[aref])) {
		errmsg(err, errlen, "comedi: %s: %s.aref %s: subdevice %d does not offer it",
		       m->path, key, aref_name[aref], subdev);
		return -EINVAL;
	}
	c->aref = aref_of[aref];
	ri = comedi_find_range(m->dev, c->subdev, c->chan, UNIT_volt, -range_V, range_V);
	if (ri < 0) {
		errmsg(err, errlen,
		       "comedi: %s: %s.range_V %g: no range of subdevice %d channel %d covers "
		       "+/-%g V (flexrig probe lists them)",
		       m->path, key, range_V, subdev, chan, range_V);
		return -EINVAL;
	}
	c->range = (unsigned)ri;
	c->maxdata = comedi_get_maxdata(m->dev, c->subdev, c->chan);
	r = comedi_get_range(m->dev, c->subdev, c->chan, c->range);
	if (!r || !c->maxdata) {
		errmsg(err, errlen, "comedi: %s: %s: cannot read range %d: %s", m->path, key, ri,
		       cm_strerror());
		return -EIO;
	}
	for (int d = 0; d < (output ? 2 : 1); d++) {
		enum comedi_conversion_direction dir = d ? COMEDI_FROM_PHYSICAL : COMEDI_TO_PHYSICAL;
		comedi_polynomial_t *p = d ? &c->from_V : &c->to_V;

		if (m->cal && !comedi_get_softcal_converter(c->subdev, c->chan, c->range, dir,
							    m->cal, p)) {
			c->cal = "software";
		} else if (!comedi_get_hardcal_converter(m->dev, c->subdev, c->chan, c->range, dir,
							 p)) {
			c->cal = "hardware";
		} else {
			nominal_poly(r, c->maxdata, dir, p);
			c->cal = "nominal";
		}
	}
	return 0;
}

/* One warning per subdevice whose channels are not software calibrated. */
static void cm_warn_cal(const struct cm *m, const struct cm_chan *ch, const char *what,
			const char *calpath)
{
	int flags = comedi_get_subdevice_flags(m->dev, ch[0].subdev);
	bool soft = flags >= 0 && (flags & SDF_SOFT_CALIBRATED);

	for (int j = 0; j < HAL_JOINTS; j++)
		if (strcmp(ch[j].cal, "software")) {
			fprintf(stderr,
				"flexrig: warning: comedi: %s channels %u, %u (subdevice %u): no "
				"software calibration%s%s%s; using the %s linear conversion%s\n",
				what, ch[0].chan, ch[1].chan, ch[0].subdev, calpath ? " in " : "",
				calpath ? calpath : "", m->cal ? "" : " (file missing or unreadable)",
				ch[j].cal, soft ? " (this board needs comedi_soft_calibrate)" : "");
			return;
		}
}

/* The calibration file: the configured one, or comedilib's default for the board. */
static void cm_load_cal(struct cm *m, const struct cfg_comedi *cc, char *path, size_t len)
{
	struct stat st;
	char *def = NULL;

	if (strcmp(cc->calibration, "auto")) {
		snprintf(path, len, "%s", cc->calibration);
	} else {
		def = comedi_get_default_calibration_path(m->dev);
		snprintf(path, len, "%s", def ? def : "");
		free(def);
	}
	/* comedi_parse_calibration_file complains on stderr about a missing file */
	if (path[0] && !stat(path, &st) && S_ISREG(st.st_mode))
		m->cal = comedi_parse_calibration_file(path);
}

/* Open the device and set up both outputs (nothing written yet). */
static int cm_open_outputs(struct cm *m, const struct cfg *cfg, char *calpath, size_t callen,
			   char *err, size_t errlen)
{
	const struct cfg_comedi *cc = &cfg->backend.comedi;
	char key[64];
	int s, ret;

	snprintf(m->path, sizeof(m->path), "%s", cc->device);
	m->dev = comedi_open(m->path);
	if (!m->dev) {
		errmsg(err, errlen, "comedi: cannot open %s (backend.comedi.device): %s", m->path,
		       cm_strerror());
		return errno == ENOENT || errno == ENODEV ? -ENODEV : -cm_errno();
	}
	cm_load_cal(m, cc, calpath, callen);
	s = cm_subdevice(m, cc->ao_subdevice, COMEDI_SUBD_AO, "analogue-output",
			 "backend.comedi.ao_subdevice", err, errlen);
	if (s < 0)
		return s;
	for (int j = 0; j < HAL_JOINTS; j++) {
		snprintf(key, sizeof(key), "backend.comedi.ao[%d]", j);
		ret = cm_chan_setup(m, &m->ao[j], s, cc->ao[j].channel, cc->ao[j].range_V,
				    cc->ao[j].aref, true, key, err, errlen);
		if (ret)
			return ret;
		m->zero_data[j] = volts_to_code(&m->ao[j], 0.0);
		m->zero[j] = (comedi_insn){.insn = INSN_WRITE, .n = 1, .data = &m->zero_data[j],
					   .subdev = m->ao[j].subdev,
					   .chanspec = CR_PACK(m->ao[j].chan, m->ao[j].range,
							       m->ao[j].aref)};
		m->wr[j] = m->zero[j];
		m->wr[j].data = &m->ao_data[j];
	}
	m->zero_list = (comedi_insnlist){.n_insns = HAL_JOINTS, .insns = m->zero};
	m->wr_list = (comedi_insnlist){.n_insns = HAL_JOINTS, .insns = m->wr};
	return 0;
}

/* Run a prepared list, as one call or instruction by instruction.  Context: RT. */
static int cm_run(struct cm *m, comedi_insnlist *l)
{
	if (!m->per_insn) {
		if (comedi_do_insnlist(m->dev, l) == (int)l->n_insns)
			return 0;
		return -cm_errno();
	}
	for (unsigned i = 0; i < l->n_insns; i++)
		if (comedi_do_insn(m->dev, &l->insns[i]) < 0)
			return -cm_errno();
	return 0;
}

/* Both outputs to 0 V.  Context: RT. */
static void cm_safe(void *priv)
{
	struct cm *m = priv;

	if (cm_run(m, &m->zero_list)) {
		/* one instruction may still go through where the list did not */
		for (int j = 0; j < HAL_JOINTS; j++)
			comedi_do_insn(m->dev, &m->zero[j]);
	}
}

/* NI general-purpose counter @e as a quadrature decoder (comedilib's gpct_encoder demo). */
static int cm_enc_setup(struct cm *m, int j, const struct cfg_comedi_encoder *ce, int subdev,
			char *err, size_t errlen)
{
	static const unsigned mode_bits[] = {
		[CFG_COUNTING_X4] = NI_GPCT_COUNTING_MODE_QUADRATURE_X4_BITS,
		[CFG_COUNTING_X2] = NI_GPCT_COUNTING_MODE_QUADRATURE_X2_BITS,
		[CFG_COUNTING_X1] = NI_GPCT_COUNTING_MODE_QUADRATURE_X1_BITS,
	};
	const int pfi[3] = {ce->pfi_a, ce->pfi_b, ce->pfi_z};
	const unsigned other[3] = {NI_GPCT_SOURCE_ENCODER_A, NI_GPCT_SOURCE_ENCODER_B,
				   NI_GPCT_SOURCE_ENCODER_Z};
	unsigned s = (unsigned)subdev, mode;
	const char *step;

	step = "reset";
	if (comedi_reset(m->dev, s) < 0)
		goto err;
	/* count, load A and load B registers (channels 0..2) all start at 0 */
	step = "load initial count";
	for (unsigned ch = 0; ch < 3; ch++)
		if (comedi_data_write(m->dev, s, ch, 0, 0, 0) < 0)
			goto err;
	step = "disable gates";
	if (comedi_set_gate_source(m->dev, s, 0, 0, NI_GPCT_DISABLED_GATE_SELECT) < 0 ||
	    comedi_set_gate_source(m->dev, s, 0, 1, NI_GPCT_DISABLED_GATE_SELECT) < 0)
		goto err;
	step = "route PFI lines to A/B/Z";
	for (int i = 0; i < 3; i++) {
		if (pfi[i] < 0 && i < 2)
			continue; /* A and B: the counter's own default pins */
		if (comedi_set_other_source(m->dev, s, 0, other[i],
					    pfi[i] < 0 ? NI_GPCT_DISABLED_OTHER_SELECT
						       : NI_GPCT_PFI_OTHER_SELECT(pfi[i])) < 0)
			goto err;
	}
	mode = mode_bits[ce->counting] | NI_GPCT_COUNTING_DIRECTION_HW_UP_DOWN_BITS;
	if (ce->pfi_z >= 0)
		mode |= NI_GPCT_INDEX_ENABLE_BIT | NI_GPCT_INDEX_PHASE_HIGH_A_HIGH_B_BITS;
	step = "set quadrature counting mode";
	if (comedi_set_counter_mode(m->dev, s, 0, mode) < 0)
		goto err;
	step = "arm";
	if (comedi_arm(m->dev, s, NI_GPCT_ARM_IMMEDIATE) < 0)
		goto err;
	return 0;

err:
	errmsg(err, errlen,
	       "comedi: %s: encoder %d on counter subdevice %d: %s failed: %s "
	       "(backend.comedi.encoders[%d]; the set-up is that of NI general-purpose counters)",
	       m->path, j + 1, subdev, step, cm_strerror(), j);
	return -EIO;
}

static int cm_encoders(struct cm *m, const struct cfg *cfg, char *err, size_t errlen)
{
	const struct cfg_comedi *cc = &cfg->backend.comedi;
	int next = 0; /* where the search for the next counter starts */

	for (int j = 0; j < HAL_JOINTS; j++) {
		const struct cfg_comedi_encoder *ce = &cc->encoders[j];
		const struct cfg_encoder *e = &cfg->backend.encoders[j];
		int s = ce->subdevice, bits, ret;
		double step;

		if (ce->counting == CFG_COUNTING_NONE)
			continue;
		if (s < 0) {
			s = comedi_find_subdevice_by_type(m->dev, COMEDI_SUBD_COUNTER, (unsigned)next);
			if (s < 0) {
				errmsg(err, errlen,
				       "comedi: %s (%s) has no %scounter subdevice for encoder %d "
				       "(backend.comedi.encoders[%d]); on a card without counters "
				       "set its counting: none",
				       m->path, comedi_get_board_name(m->dev),
				       next ? "second " : "", j + 1, j);
				return -ENODEV;
			}
			next = s + 1;
		} else if (s >= comedi_get_n_subdevices(m->dev) ||
			   comedi_get_subdevice_type(m->dev, (unsigned)s) != COMEDI_SUBD_COUNTER) {
			errmsg(err, errlen,
			       "comedi: %s: subdevice %d is not a counter "
			       "(backend.comedi.encoders[%d].subdevice)",
			       m->path, s, j);
			return -ENODEV;
		}
		bits = hal_unwrap_bits(comedi_get_maxdata(m->dev, (unsigned)s, 0));
		if (!bits) {
			errmsg(err, errlen, "comedi: %s: counter subdevice %d: odd maxdata %u",
			       m->path, s, comedi_get_maxdata(m->dev, (unsigned)s, 0));
			return -EINVAL;
		}
		ret = cm_enc_setup(m, j, ce, s, err, errlen);
		if (ret)
			return ret;
		step = cc->max_speed_rad_per_s * cfg->loop.period_ms * 1e-3 * e->counts_per_rev /
		       (2 * M_PI);
		m->enc[j].present = true;
		m->enc[j].subdev = (unsigned)s;
		hal_unwrap_init(&m->enc[j].uw, bits, (int64_t)ceil(step) + 1);
	}
	return 0;
}

/* The read list: each bridge (ai_samples conversions), then each counter. */
static void cm_build_read(struct cm *m)
{
	unsigned n = 0;

	for (int j = 0; j < HAL_JOINTS; j++)
		m->rd[n++] = (comedi_insn){.insn = INSN_READ, .n = (unsigned)m->ai_samples,
					   .data = m->ai_data[j], .subdev = m->ai[j].subdev,
					   .chanspec = CR_PACK(m->ai[j].chan, m->ai[j].range,
							       m->ai[j].aref)};
	for (int j = 0; j < HAL_JOINTS; j++)
		if (m->enc[j].present)
			m->rd[n++] = (comedi_insn){.insn = INSN_READ, .n = 1,
						   .data = &m->enc_data[j],
						   .subdev = m->enc[j].subdev,
						   .chanspec = CR_PACK(0, 0, 0)};
	m->rd_list = (comedi_insnlist){.n_insns = n, .insns = m->rd};
}

static void cm_free(struct cm *m)
{
	if (m->cal)
		comedi_cleanup_calibration(m->cal);
	if (m->dev)
		comedi_close(m->dev);
	free(m);
}

static int cm_open(const struct cfg *cfg, void **priv, char *err, size_t errlen)
{
	const struct cfg_comedi *cc = &cfg->backend.comedi;
	char key[64], calpath[CFG_PATH_MAX];
	struct cm *m;
	int s, ret;

	m = calloc(1, sizeof(*m));
	if (!m) {
		errmsg(err, errlen, "comedi: out of memory");
		return -ENOMEM;
	}
	m->ai_samples = cc->ai_samples > CM_SAMPLES_MAX ? CM_SAMPLES_MAX : cc->ai_samples;
	ret = cm_open_outputs(m, cfg, calpath, sizeof(calpath), err, errlen);
	if (ret)
		goto err_free;
	/* the outputs first: whatever else fails, they end at 0 V */
	cm_safe(m);
	s = cm_subdevice(m, cc->ai_subdevice, COMEDI_SUBD_AI, "analogue-input",
			 "backend.comedi.ai_subdevice", err, errlen);
	if (s < 0) {
		ret = s;
		goto err_free;
	}
	for (int j = 0; j < HAL_JOINTS; j++) {
		snprintf(key, sizeof(key), "backend.comedi.ai[%d]", j);
		ret = cm_chan_setup(m, &m->ai[j], s, cc->ai[j].channel, cc->ai[j].range_V,
				    cc->ai[j].aref, false, key, err, errlen);
		if (ret)
			goto err_free;
	}
	ret = cm_encoders(m, cfg, err, errlen);
	if (ret)
		goto err_free;
	cm_warn_cal(m, m->ai, "bridge inputs", calpath[0] ? calpath : NULL);
	cm_warn_cal(m, m->ao, "motor outputs", calpath[0] ? calpath : NULL);
	cm_build_read(m);
	/* one trial read: the list as a whole, else one instruction at a time */
	if (comedi_do_insnlist(m->dev, &m->rd_list) != (int)m->rd_list.n_insns) {
		int e = comedi_errno();

		m->per_insn = true;
		if (cm_run(m, &m->rd_list)) {
			errmsg(err, errlen, "comedi: %s: first read failed: %s", m->path,
			       cm_strerror());
			ret = -EIO;
			goto err_free;
		}
		fprintf(stderr,
			"flexrig: warning: comedi: %s refused an instruction list (%s); reading "
			"one instruction at a time\n",
			m->path, comedi_strerror(e));
	}
	for (int j = 0; j < HAL_JOINTS; j++)
		if (m->enc[j].present)
			hal_unwrap_step(&m->enc[j].uw, m->enc_data[j]);
	cm_safe(m);
	*priv = m;
	return 0;

err_free:
	if (m->dev && m->zero_list.n_insns)
		cm_safe(m);
	cm_free(m);
	return ret;
}

/*
 * One tick's inputs in one instruction list.  A failed read, a bridge at
 * the converter's end or an implausible encoder step puts the outputs at
 * 0 V here already, before the loop sees the fault.  Context: RT.
 */
static int cm_read(void *priv, int64_t now_ns, struct hal_in *in)
{
	struct cm *m = priv;
	int ret;

	in->t_ns = now_ns;
	in->faults = 0;
	ret = cm_run(m, &m->rd_list);
	if (ret) {
		in->faults |= HAL_FAULT_IO;
		cm_safe(m);
		return ret;
	}
	for (int j = 0; j < HAL_JOINTS; j++) {
		const struct cm_chan *c = &m->ai[j];
		int first = m->ai_samples > 1 ? 1 : 0; /* the first conversion settles the mux */
		double sum = 0;

		for (int i = 0; i < m->ai_samples; i++)
			if (m->ai_data[j][i] == 0 || m->ai_data[j][i] >= c->maxdata)
				in->faults |= HAL_FAULT_ADC_SAT;
		for (int i = first; i < m->ai_samples; i++)
			sum += m->ai_data[j][i];
		in->bridge_V[j] = poly_eval(&c->to_V, sum / (m->ai_samples - first));
		if (m->enc[j].present && !hal_unwrap_step(&m->enc[j].uw, m->enc_data[j]))
			in->faults |= HAL_FAULT_ENCODER;
		in->enc_counts[j] = m->enc[j].uw.count;
	}
	if (in->faults) {
		cm_safe(m);
		return -EIO;
	}
	return 0;
}

/* Context: RT. */
static int cm_write(void *priv, const struct hal_out *out)
{
	struct cm *m = priv;
	int ret;

	for (int j = 0; j < HAL_JOINTS; j++)
		m->ao_data[j] = volts_to_code(&m->ao[j], out->dac_V[j]);
	ret = cm_run(m, &m->wr_list);
	if (ret)
		cm_safe(m);
	return ret;
}

static void cm_close(void *priv)
{
	struct cm *m = priv;

	cm_safe(m);
	cm_free(m);
}

const struct hal_ops hal_comedi_ops = {
	.name = "comedi",
	.open = cm_open,
	.read = cm_read,
	.write = cm_write,
	.safe = cm_safe,
	.close = cm_close,
};

int comedi_zero_outputs(const struct cfg *c, FILE *out, char *err, size_t errlen)
{
	char calpath[CFG_PATH_MAX];
	struct cm *m;
	int ret;

	m = calloc(1, sizeof(*m));
	if (!m) {
		errmsg(err, errlen, "comedi: out of memory");
		return -ENOMEM;
	}
	ret = cm_open_outputs(m, c, calpath, sizeof(calpath), err, errlen);
	if (ret)
		goto out_free;
	ret = cm_run(m, &m->zero_list);
	if (ret) {
		/* try each output on its own, so one bad channel does not keep the other up */
		int fails = 0;

		for (int j = 0; j < HAL_JOINTS; j++)
			fails += comedi_do_insn(m->dev, &m->zero[j]) < 0;
		if (fails) {
			errmsg(err, errlen, "comedi: %s: writing 0 V failed: %s", m->path,
			       strerror(-ret));
			goto out_free;
		}
		ret = 0;
	}
	for (int j = 0; j < HAL_JOINTS; j++)
		fprintf(out, "%s: subdevice %u channel %u at 0 V (code %u, %s calibration)\n",
			m->path, m->ao[j].subdev, m->ao[j].chan, m->zero_data[j], m->ao[j].cal);
out_free:
	cm_free(m);
	return ret;
}

/* ---------------------------------------------------------------------- */
/* flexrig probe                                                          */
/* ---------------------------------------------------------------------- */

static const char *subd_type_name(int t)
{
	static const char *const names[] = {"unused", "analogue input", "analogue output",
					    "digital input", "digital output", "digital I/O",
					    "counter", "timer", "memory", "calibration",
					    "processor", "serial", "PWM"};

	return t >= 0 && t < (int)(sizeof(names) / sizeof(names[0])) ? names[t] : "?";
}

/* The widest range in volts of (@s, channel 0): what the starting config uses. */
static double widest_V(comedi_t *dev, unsigned s)
{
	double best = 0;
	int n = comedi_get_n_ranges(dev, s, 0);

	for (int r = 0; r < n; r++) {
		comedi_range *rg = comedi_get_range(dev, s, 0, (unsigned)r);

		if (rg && rg->unit == UNIT_volt && rg->max > best && rg->min == -rg->max)
			best = rg->max;
	}
	return best;
}

/* Each subdevice of @dev: type, channels, maxdata, references, ranges. */
static void probe_subdevices(comedi_t *dev, int n, FILE *out)
{
	for (int s = 0; s < n; s++) {
		int t = comedi_get_subdevice_type(dev, (unsigned)s);
		int fl = comedi_get_subdevice_flags(dev, (unsigned)s);
		int nch = comedi_get_n_channels(dev, (unsigned)s);

		fprintf(out, "  subdevice %2d: %s", s, subd_type_name(t));
		if (t == COMEDI_SUBD_UNUSED) {
			fputc('\n', out);
			continue;
		}
		fprintf(out, ", %d channels, maxdata %u", nch, comedi_get_maxdata(dev, (unsigned)s, 0));
		if (fl >= 0) {
			fprintf(out, ", aref:%s%s%s%s", fl & SDF_DIFF ? " diff" : "",
				fl & SDF_GROUND ? " ground" : "", fl & SDF_COMMON ? " common" : "",
				fl & SDF_OTHER ? " other" : "");
			if (fl & SDF_SOFT_CALIBRATED)
				fprintf(out, ", software calibrated");
			if (fl & SDF_CMD)
				fprintf(out, ", commands");
		}
		fputc('\n', out);
		if (t == COMEDI_SUBD_AI || t == COMEDI_SUBD_AO) {
			int nr = comedi_get_n_ranges(dev, (unsigned)s, 0);

			fprintf(out, "      ranges%s:", comedi_range_is_chan_specific(dev, (unsigned)s) > 0
							? " (channel 0; they differ by channel)"
							: "");
			for (int r = 0; r < nr; r++) {
				comedi_range *rg = comedi_get_range(dev, (unsigned)s, 0, (unsigned)r);

				if (rg)
					fprintf(out, " %d:[%g, %g]%s", r, rg->min, rg->max,
						rg->unit == UNIT_volt ? "V" : rg->unit == UNIT_mA ? "mA" : "");
			}
			fputc('\n', out);
		}
	}
}

/* The board's default calibration file: where, and whether it parses. */
static void probe_calibration(comedi_t *dev, FILE *out)
{
	comedi_calibration_t *cal = NULL;
	char *calpath;
	struct stat st;

	calpath = comedi_get_default_calibration_path(dev);
	if (calpath && !stat(calpath, &st) && S_ISREG(st.st_mode))
		cal = comedi_parse_calibration_file(calpath);
	fprintf(out, "calibration: %s: %s\n", calpath ? calpath : "(no default path)",
		cal ? "parsed" : calpath && !stat(calpath, &st) ? "unreadable" : "missing");
	if (cal)
		fprintf(out, "  %u settings for %s %s\n", cal->num_settings, cal->driver_name,
			cal->board_name);
	else
		fprintf(out, "  (run comedi_soft_calibrate on boards marked software calibrated; "
			     "until then the nominal linear conversion is used)\n");
	free(calpath);
	if (cal)
		comedi_cleanup_calibration(cal);
}

/* A starting backend: section for the experiment file, from what the board has. */
static void probe_backend_yaml(comedi_t *dev, const char *device, FILE *out)
{
	int ai, ao, ctr[HAL_JOINTS];

	ai = comedi_find_subdevice_by_type(dev, COMEDI_SUBD_AI, 0);
	ao = comedi_find_subdevice_by_type(dev, COMEDI_SUBD_AO, 0);
	ctr[0] = comedi_find_subdevice_by_type(dev, COMEDI_SUBD_COUNTER, 0);
	ctr[1] = ctr[0] < 0 ? -1 : comedi_find_subdevice_by_type(dev, COMEDI_SUBD_COUNTER,
								 (unsigned)ctr[0] + 1);
	fprintf(out, "\n# a starting point for the experiment file; check channels, ranges "
		     "and PFI lines against the wiring (docs/hal.md)\n");
	fprintf(out, "backend:\n  type: comedi\n  comedi:\n    device: %s\n", device);
	if (ai >= 0) {
		int fl = comedi_get_subdevice_flags(dev, (unsigned)ai);
		const char *aref = fl >= 0 && (fl & SDF_DIFF) ? "diff" : "ground";

		fprintf(out, "    ai_subdevice: %d\n    ai:\n", ai);
		for (int j = 0; j < HAL_JOINTS; j++)
			fprintf(out, "      - { channel: %d, range_V: %g, aref: %s }\n", j,
				widest_V(dev, (unsigned)ai), aref);
	} else {
		fprintf(out, "    # no analogue-input subdevice: the bridges cannot be read\n");
	}
	if (ao >= 0) {
		fprintf(out, "    ao_subdevice: %d\n    ao:\n", ao);
		for (int j = 0; j < HAL_JOINTS; j++)
			fprintf(out, "      - { channel: %d, range_V: %g, aref: ground }\n", j,
				widest_V(dev, (unsigned)ao));
	} else {
		fprintf(out, "    # no analogue-output subdevice: the motors cannot be driven\n");
	}
	fprintf(out, "    encoders:\n");
	for (int j = 0; j < HAL_JOINTS; j++) {
		static const int pfi[HAL_JOINTS][3] = {{8, 10, 9}, {3, 11, 4}};

		if (ctr[j] >= 0)
			fprintf(out,
				"      - { counting: x4, subdevice: %d, pfi_a: %d, pfi_b: %d, "
				"pfi_z: -1 }   # Z would be PFI %d\n",
				ctr[j], pfi[j][0], pfi[j][1], pfi[j][2]);
		else
			fprintf(out, "      - { counting: none }   # no counter for encoder %d\n",
				j + 1);
	}
}

int comedi_probe(const char *device, FILE *out, char *err, size_t errlen)
{
	comedi_t *dev = comedi_open(device);
	int n;

	if (!dev) {
		errmsg(err, errlen, "comedi: cannot open %s: %s", device, cm_strerror());
		return -ENODEV;
	}
	n = comedi_get_n_subdevices(dev);
	fprintf(out, "%s: board %s, driver %s, %d subdevices\n", device, comedi_get_board_name(dev),
		comedi_get_driver_name(dev), n);
	probe_subdevices(dev, n, out);
	probe_calibration(dev, out);
	probe_backend_yaml(dev, device, out);
	comedi_close(dev);
	return 0;
}
