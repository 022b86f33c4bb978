/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * spectrum.h - amplitude spectrum of a sampled signal (FFTW3) and its
 * resonance peaks: the paper's frequency-domain characterisation (§4,
 * Table 3).  Pure maths on arrays, no I/O; shared by `flexrig report`,
 * `flexrig sweep` and the tests.
 */
#ifndef FLEXRIG_SPECTRUM_H
#define FLEXRIG_SPECTRUM_H

#include <stddef.h>

enum spectrum_window { SPECTRUM_HANN, SPECTRUM_RECT };

/* How a spectrum is taken and read; spectrum_default_opts() gives the report's. */
struct spectrum_opts {
	enum spectrum_window window;
	int pad_factor;	      /* nfft = (next power of two >= n) * pad_factor; >= 1 */
	double fmin_hz;	      /* peaks below this are not resonances (the commanded motion) */
	double rel_threshold; /* a peak must reach this fraction of the largest one above fmin_hz */
	double min_prominence; /* a peak must stand this many times above its key col: the
				* higher of the two valley floors between it and higher
				* ground (or the end of the spectrum) on either side */
	double min_snr;	       /* and this many times the noise floor: the median amplitude
				* from fmin_hz to the Nyquist frequency */
};

/* A one-sided amplitude spectrum on the zero-padded grid. */
struct spectrum {
	size_t n;	      /* samples used */
	size_t nfft;	      /* FFT length after zero-padding */
	size_t nbins;	      /* nfft / 2 + 1 */
	double dt_s;	      /* sample interval */
	double df_hz;	      /* grid spacing, 1 / (nfft dt) */
	double resolution_hz; /* the record's true resolution, 1 / (n dt) */
	double *amp;	      /* nbins amplitudes, in the signal's unit (a sine of amplitude
			       * a shows a peak of a), window gain corrected */
};

struct spectrum_peak {
	double hz;  /* interpolated frequency */
	double amp; /* interpolated amplitude */
};

/*
 * The report's options: rectangular window (a free decay needs none),
 * zero-padded x8, fmin 2 Hz, 1 % of the largest peak, prominence 2,
 * 5 x the noise floor.  Context: any.
 */
struct spectrum_opts spectrum_default_opts(void);

/*
 * spectrum_compute - the mean is removed, the window applied, the record
 * zero-padded to nfft and transformed (FFTW r2c, FFTW_ESTIMATE).
 * @y: n samples at interval @dt_s.  @s is filled and owns s->amp.
 * Context: init (allocates; FFTW's planner is not thread-safe).
 * Return: 0, -EINVAL (n < 4, dt <= 0, pad < 1) or -ENOMEM.
 */
int spectrum_compute(const double *y, size_t n, double dt_s, const struct spectrum_opts *o,
		     struct spectrum *s);

/*
 * spectrum_peaks - the resonance peaks of @s in ascending frequency, at
 * most @max: local maxima at or above o->fmin_hz that reach
 * o->rel_threshold of the largest such maximum and o->min_snr times the
 * noise floor, and stand out by o->min_prominence; each is refined by fitting a parabola to the log
 * amplitude of the three grid points around it (Gaussian interpolation).
 * Context: init (allocates for the median).  Return: the number found
 * (0..max), or -ENOMEM.
 */
int spectrum_peaks(const struct spectrum *s, const struct spectrum_opts *o,
		   struct spectrum_peak *pk, int max);

/*
 * spectrum_band_rms - the RMS of @y (n samples at @dt_s, mean removed) in
 * @rms, and in @band_rms[b] the RMS of its part in [band_hz[b][0],
 * band_hz[b][1]) Hz: by Parseval from one unwindowed, unpadded FFT, so the
 * bands' powers add up to the total's.  Context: init (allocates).
 * Return: 0, -EINVAL or -ENOMEM.
 */
int spectrum_band_rms(const double *y, size_t n, double dt_s, const double (*band_hz)[2],
		      int n_bands, double *rms, double *band_rms);

/* spectrum_free - release s->amp; safe on a zeroed struct.  Context: init. */
void spectrum_free(struct spectrum *s);

/* The window's name as the report states it ("Hann", "rectangular").  Context: any. */
const char *spectrum_window_name(enum spectrum_window w);

#endif
