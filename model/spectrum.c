/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * spectrum.c - windowed, zero-padded amplitude spectrum (FFTW3) and
 * resonance peak picking with Gaussian interpolation.  No I/O.  Used
 * after a run, never in a tick.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <fftw3.h>

#include "model/spectrum.h"

struct spectrum_opts spectrum_default_opts(void)
{
	return (struct spectrum_opts){
	    .window = SPECTRUM_RECT,
	    .pad_factor = 8,
	    .fmin_hz = 2.0,
	    .rel_threshold = 0.01,
	    .min_prominence = 2.0,
	    .min_snr = 5.0,
	};
}

const char *spectrum_window_name(enum spectrum_window w)
{
	return w == SPECTRUM_HANN ? "Hann" : "rectangular";
}

static size_t next_pow2(size_t n)
{
	size_t p = 1;

	while (p < n)
		p <<= 1;
	return p;
}

/* Window value i of n (the symmetric Hann: zero at both ends). */
static double window(enum spectrum_window w, size_t i, size_t n)
{
	if (w == SPECTRUM_RECT)
		return 1.0;
	return 0.5 - 0.5 * cos(2.0 * M_PI * (double)i / (double)(n - 1));
}

/*
 * spectrum_compute - amp[k] = 2 |X_k| / sum(w) (k > 0; amp[0] = |X_0| /
 * sum(w)), so a sine of amplitude a at a grid frequency reads a whatever
 * the window and the padding.  Context: init.
 */
int spectrum_compute(const double *y, size_t n, double dt_s, const struct spectrum_opts *o,
		     struct spectrum *s)
{
	double mean = 0, wsum = 0, *in;
	fftw_complex *out;
	fftw_plan plan;
	size_t nfft;

	memset(s, 0, sizeof(*s));
	if (!y || !o || n < 4 || !(dt_s > 0) || o->pad_factor < 1)
		return -EINVAL;
	nfft = next_pow2(n) * (size_t)o->pad_factor;
	in = fftw_alloc_real(nfft);
	out = fftw_alloc_complex(nfft / 2 + 1);
	s->amp = malloc((nfft / 2 + 1) * sizeof(*s->amp));
	if (!in || !out || !s->amp)
		goto err_free;
	/* planned before the input is written: only FFTW_ESTIMATE leaves it alone */
	plan = fftw_plan_dft_r2c_1d((int)nfft, in, out, FFTW_ESTIMATE);
	if (!plan)
		goto err_free;

	for (size_t i = 0; i < n; i++)
		mean += y[i];
	mean /= (double)n;
	for (size_t i = 0; i < n; i++) {
		double w = window(o->window, i, n);

		in[i] = (y[i] - mean) * w;
		wsum += w;
	}
	for (size_t i = n; i < nfft; i++)
		in[i] = 0.0;
	fftw_execute(plan);
	fftw_destroy_plan(plan);

	s->n = n;
	s->nfft = nfft;
	s->nbins = nfft / 2 + 1;
	s->dt_s = dt_s;
	s->df_hz = 1.0 / ((double)nfft * dt_s);
	s->resolution_hz = 1.0 / ((double)n * dt_s);
	for (size_t k = 0; k < s->nbins; k++) {
		double mag = hypot(out[k][0], out[k][1]) / wsum;

		s->amp[k] = (k == 0 || (k == nfft / 2)) ? mag : 2.0 * mag;
	}
	fftw_free(in);
	fftw_free(out);
	return 0;

err_free:
	fftw_free(in);
	fftw_free(out);
	free(s->amp);
	memset(s, 0, sizeof(*s));
	return -ENOMEM;
}

/*
 * The higher of the two valley floors between native bin @k and higher
 * ground on each side; @a is read every @step bins.
 */
static double key_col(const double *a, size_t nb, size_t step, size_t k)
{
	double top = a[k * step], lmin = top, rmin = top;

	for (size_t i = k; i-- > 0;) {
		if (a[i * step] > top)
			break;
		if (a[i * step] < lmin)
			lmin = a[i * step];
	}
	for (size_t i = k + 1; i * step < nb; i++) {
		if (a[i * step] > top)
			break;
		if (a[i * step] < rmin)
			rmin = a[i * step];
	}
	return lmin > rmin ? lmin : rmin;
}

/*
 * Gaussian interpolation: a parabola through the logs of the three
 * amplitudes around a local maximum of the padded grid.  A windowed
 * sinusoid's main lobe (and a decay's Lorentzian top) is close to a
 * Gaussian there, so its log is close to a parabola.
 */
static struct spectrum_peak refine(const struct spectrum *s, size_t k)
{
	struct spectrum_peak p = {.hz = (double)k * s->df_hz, .amp = s->amp[k]};
	double a, b, c, den, d;

	if (k == 0 || k + 1 >= s->nbins || s->amp[k - 1] <= 0 || s->amp[k + 1] <= 0)
		return p;
	a = log(s->amp[k - 1]);
	b = log(s->amp[k]);
	c = log(s->amp[k + 1]);
	den = a - 2.0 * b + c;
	if (den >= 0)
		return p;
	d = 0.5 * (a - c) / den; /* in [-0.5, 0.5] for a local maximum */
	p.hz = ((double)k + d) * s->df_hz;
	p.amp = exp(b - 0.25 * (a - c) * d);
	return p;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* The median of the native bins k0..: the noise floor.  Return: 0 or -ENOMEM. */
static int noise_floor(const double *a, size_t nb, size_t step, size_t k0, double *out)
{
	size_t m = 0, cap = (nb + step - 1) / step;
	double *tmp = malloc(cap * sizeof(*tmp));

	if (!tmp)
		return -ENOMEM;
	for (size_t k = k0; k * step < nb; k++)
		tmp[m++] = a[k * step];
	qsort(tmp, m, sizeof(*tmp), cmp_double);
	*out = m == 0 ? 0 : m % 2 ? tmp[m / 2] : 0.5 * (tmp[m / 2 - 1] + tmp[m / 2]);
	free(tmp);
	return 0;
}

static bool native_max(const double *a, size_t nb, size_t step, size_t k)
{
	return (k + 1) * step < nb && a[k * step] > a[(k - 1) * step] &&
	       a[k * step] >= a[(k + 1) * step];
}

/*
 * spectrum_peaks - peaks are found on the native grid (every pad_factor-th
 * bin: the unpadded DFT), where a window's sidelobes fall monotonically
 * away from their main lobe and so are never local maxima; the zero-padded
 * grid is used only to place each peak.  Context: init.
 */
int spectrum_peaks(const struct spectrum *s, const struct spectrum_opts *o,
		   struct spectrum_peak *pk, int max)
{
	size_t step, k0, nb = s->nbins;
	double top = 0, floor_amp;
	int found = 0;

	if (!s->amp || max <= 0 || o->pad_factor < 1)
		return 0;
	step = (size_t)o->pad_factor;
	k0 = (size_t)ceil(o->fmin_hz / (s->df_hz * (double)step));
	if (k0 < 1)
		k0 = 1;
	if ((k0 + 2) * step >= nb)
		return 0;
	if (noise_floor(s->amp, nb, step, k0, &floor_amp))
		return -ENOMEM;
	for (size_t k = k0; (k + 1) * step < nb; k++)
		if (native_max(s->amp, nb, step, k) && s->amp[k * step] > top)
			top = s->amp[k * step];
	if (top <= 0)
		return 0;
	for (size_t k = k0; (k + 1) * step < nb && found < max; k++) {
		double a = s->amp[k * step], col;
		size_t best = k * step;

		if (!native_max(s->amp, nb, step, k))
			continue;
		if (a < o->rel_threshold * top || a < o->min_snr * floor_amp)
			continue;
		col = key_col(s->amp, nb, step, k);
		if (col > 0 && a < o->min_prominence * col)
			continue;
		/* the top of this lobe on the padded grid, within one native bin */
		for (size_t i = (k - 1) * step + 1; i < (k + 1) * step; i++)
			if (s->amp[i] > s->amp[best])
				best = i;
		pk[found++] = refine(s, best);
	}
	return found;
}

void spectrum_free(struct spectrum *s)
{
	free(s->amp);
	memset(s, 0, sizeof(*s));
}

int spectrum_band_rms(const double *y, size_t n, double dt_s, const double (*band_hz)[2],
		      int n_bands, double *rms, double *band_rms)
{
	double mean = 0, *in;
	fftw_complex *out;
	fftw_plan plan;

	if (!y || n < 4 || !(dt_s > 0) || n_bands < 0 || n > (size_t)INT32_MAX)
		return -EINVAL;
	in = fftw_alloc_real(n);
	out = fftw_alloc_complex(n / 2 + 1);
	if (!in || !out) {
		fftw_free(in);
		fftw_free(out);
		return -ENOMEM;
	}
	plan = fftw_plan_dft_r2c_1d((int)n, in, out, FFTW_ESTIMATE);
	if (!plan) {
		fftw_free(in);
		fftw_free(out);
		return -ENOMEM;
	}
	for (size_t i = 0; i < n; i++)
		mean += y[i];
	mean /= (double)n;
	*rms = 0;
	for (size_t i = 0; i < n; i++) {
		in[i] = y[i] - mean;
		*rms += in[i] * in[i];
	}
	*rms = sqrt(*rms / (double)n);
	fftw_execute(plan);
	/* Parseval: sum y^2 = (1/n) sum_k |X_k|^2 over all n bins; bins 1..n/2-1
	 * stand for their mirror images too */
	for (int b = 0; b < n_bands; b++) {
		double e = 0;

		for (size_t k = 1; k <= n / 2; k++) {
			double f = (double)k / ((double)n * dt_s);
			double p = out[k][0] * out[k][0] + out[k][1] * out[k][1];

			if (f < band_hz[b][0] || f >= band_hz[b][1])
				continue;
			e += (2 * k == n) ? p : 2 * p;
		}
		band_rms[b] = sqrt(e) / (double)n;
	}
	fftw_destroy_plan(plan);
	fftw_free(in);
	fftw_free(out);
	return 0;
}
