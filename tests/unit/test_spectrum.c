/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * test_spectrum.c - the amplitude spectrum and its peak picking against
 * signals with known answers: a sine's amplitude, two damped sines at
 * known frequencies, noise alone, and the peaks below fmin.
 */
#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>

#include "model/spectrum.h"
#include "test.h"

#define N_SAMPLES 500
#define DT_S	  0.01 /* the paper's record: 5 s at 10 ms */

static double y[N_SAMPLES];

/* a1 e^(-z1 w1 t) sin(wd1 t) + a2 e^(-z2 w2 t) sin(wd2 t + 1), wd = w sqrt(1 - z^2) */
static void two_damped_sines(double f1, double z1, double a1, double f2, double z2, double a2)
{
	double w1 = 2 * M_PI * f1 / sqrt(1 - z1 * z1), w2 = 2 * M_PI * f2 / sqrt(1 - z2 * z2);

	for (int i = 0; i < N_SAMPLES; i++) {
		double t = i * DT_S;

		y[i] = a1 * exp(-z1 * w1 * t) * sin(2 * M_PI * f1 * t) +
		       a2 * exp(-z2 * w2 * t) * sin(2 * M_PI * f2 * t + 1.0);
	}
}

/* A deterministic standard normal (Box-Muller on a 64-bit LCG). */
static double gauss(unsigned long long *s)
{
	double u1, u2;

	*s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
	u1 = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
	*s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
	u2 = ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
	return sqrt(-2 * log(u1)) * cos(2 * M_PI * u2);
}

TEST(spectrum_grid_and_resolution)
{
	struct spectrum_opts o = spectrum_default_opts();
	struct spectrum s;

	for (int i = 0; i < N_SAMPLES; i++)
		y[i] = sin(2 * M_PI * 10.0 * i * DT_S);
	CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
	/* 500 samples -> 512, x8 -> 4096 */
	CHECK(s.nfft == 4096);
	CHECK(s.nbins == 2049);
	CHECK_NEAR(s.df_hz, 100.0 / 4096, 1e-12);
	CHECK_NEAR(s.resolution_hz, 0.2, 1e-12);
	spectrum_free(&s);
	CHECK(s.amp == NULL);
}

TEST(spectrum_sine_amplitude_reads_back)
{
	/* a sine on the grid reads its amplitude, with either window */
	const double f = 1024 * (100.0 / 4096); /* 25 Hz, bin 1024 */
	enum spectrum_window w[2] = {SPECTRUM_RECT, SPECTRUM_HANN};

	for (int i = 0; i < N_SAMPLES; i++)
		y[i] = 3e-3 * sin(2 * M_PI * f * i * DT_S) + 5.0; /* the mean is removed */
	for (int k = 0; k < 2; k++) {
		struct spectrum_opts o = spectrum_default_opts();
		struct spectrum_peak pk[4];
		struct spectrum s;
		int n;

		o.window = w[k];
		CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
		n = spectrum_peaks(&s, &o, pk, 4);
		CHECK_MSG(n >= 1, "%s: %d peaks", spectrum_window_name(w[k]), n);
		if (n >= 1) {
			CHECK_NEAR(pk[0].hz, f, 0.5 * s.df_hz);
			/* 500 samples are not a whole number of periods: within 2 % */
			CHECK_NEAR(pk[0].amp, 3e-3, 6e-5);
		}
		spectrum_free(&s);
	}
}

TEST(spectrum_two_damped_sines_recovered_within_one_bin)
{
	/*
	 * Two modes of a free decay, like a gauge after the input stops, off
	 * the grid on purpose.  Each is recovered to within one bin of the
	 * record (its true resolution, 1/T = 0.2 Hz); light, well-separated
	 * modes to within one bin of the zero-padded grid (0.024 Hz).  Close
	 * or heavier-damped modes bias each other through their overlapping
	 * tails, and a damped mode's spectral peak sits a little below its
	 * frequency (by a factor sqrt(1 - 2 z^2) / sqrt(1 - z^2)).
	 */
	static const struct {
		double f1, z1, a1, f2, z2, a2;
		bool fine; /* light and well separated */
	} cases[] = {
	    {11.37, 0.02, 1.0, 33.81, 0.02, 0.3, true},
	    {7.83, 0.01, 2e-3, 27.13, 0.015, 1e-3, true}, /* the paper's 0.1 kg simulation, in m */
	    {8.05, 0.05, 1.0, 16.24, 0.05, 0.9, false},	  /* near flexrig's 0.1 kg model */
	    {13.70, 0.02, 1.0, 15.60, 0.02, 0.8, false},  /* 1.9 Hz apart */
	};

	for (size_t c = 0; c < sizeof(cases) / sizeof(cases[0]); c++) {
		struct spectrum_opts o = spectrum_default_opts();
		struct spectrum_peak pk[4];
		struct spectrum s;
		double tol;
		int n;

		two_damped_sines(cases[c].f1, cases[c].z1, cases[c].a1, cases[c].f2, cases[c].z2,
				 cases[c].a2);
		CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
		tol = cases[c].fine ? s.df_hz : s.resolution_hz;
		n = spectrum_peaks(&s, &o, pk, 4);
		CHECK_MSG(n == 2, "case %zu: %d peaks", c, n);
		if (n >= 2) {
			CHECK_NEAR(pk[0].hz, cases[c].f1, tol);
			CHECK_NEAR(pk[1].hz, cases[c].f2, tol);
		}
		spectrum_free(&s);
	}
}

TEST(spectrum_hann_on_a_steady_record)
{
	/* two undamped sines over the whole record: the Hann window's case */
	struct spectrum_opts o = spectrum_default_opts();
	struct spectrum_peak pk[4];
	struct spectrum s;
	int n;

	o.window = SPECTRUM_HANN;
	two_damped_sines(12.34, 0, 1.0, 31.17, 0, 0.1);
	CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
	n = spectrum_peaks(&s, &o, pk, 4);
	CHECK_MSG(n == 2, "%d peaks", n);
	if (n >= 2) {
		CHECK_NEAR(pk[0].hz, 12.34, s.df_hz);
		CHECK_NEAR(pk[1].hz, 31.17, s.df_hz);
		CHECK_NEAR(pk[0].amp, 1.0, 0.02);
		CHECK_NEAR(pk[1].amp, 0.1, 0.002);
	}
	spectrum_free(&s);
}

TEST(spectrum_noise_alone_has_no_peaks)
{
	unsigned long long seed = 42;
	int total = 0;

	for (int rep = 0; rep < 20; rep++) {
		struct spectrum_opts o = spectrum_default_opts();
		struct spectrum_peak pk[4];
		struct spectrum s;

		for (int i = 0; i < N_SAMPLES; i++)
			y[i] = 1e-6 * gauss(&seed);
		CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
		total += spectrum_peaks(&s, &o, pk, 4);
		spectrum_free(&s);
	}
	CHECK_MSG(total == 0, "%d false peaks in 20 records of white noise", total);
}

TEST(spectrum_decay_in_noise_is_found)
{
	/* one mode, peak 0.3 mm, in 6 um RMS noise (the sim's gauge 2) */
	unsigned long long seed = 7;
	struct spectrum_opts o = spectrum_default_opts();
	struct spectrum_peak pk[4];
	struct spectrum s;
	int n;

	two_damped_sines(12.4, 0.05, 3e-4, 40.0, 0.05, 0);
	for (int i = 0; i < N_SAMPLES; i++)
		y[i] += 6e-6 * gauss(&seed);
	CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
	n = spectrum_peaks(&s, &o, pk, 4);
	CHECK_MSG(n == 1, "%d peaks", n);
	if (n >= 1)
		CHECK_NEAR(pk[0].hz, 12.4, 2 * s.df_hz);
	spectrum_free(&s);
}

TEST(spectrum_fmin_hides_slow_motion)
{
	/* a 1 Hz swing is the commanded motion, not a resonance */
	struct spectrum_opts o = spectrum_default_opts();
	struct spectrum_peak pk[4];
	struct spectrum s;
	int n;

	o.window = SPECTRUM_HANN; /* steady signals: a rectangular window would leak */
	two_damped_sines(1.0, 0, 5.0, 20.0, 0, 0.5);
	CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == 0);
	n = spectrum_peaks(&s, &o, pk, 4);
	CHECK_MSG(n == 1, "%d peaks", n);
	if (n >= 1)
		CHECK_NEAR(pk[0].hz, 20.0, s.df_hz);
	o.fmin_hz = 0.5;
	n = spectrum_peaks(&s, &o, pk, 4);
	CHECK_MSG(n == 2, "fmin 0.5 Hz: %d peaks", n);
	if (n >= 2)
		CHECK_NEAR(pk[0].hz, 1.0, s.df_hz);
	spectrum_free(&s);
}

TEST(spectrum_rejects_bad_input)
{
	struct spectrum_opts o = spectrum_default_opts();
	struct spectrum s;

	CHECK(spectrum_compute(y, 3, DT_S, &o, &s) == -EINVAL);
	CHECK(spectrum_compute(y, N_SAMPLES, 0, &o, &s) == -EINVAL);
	o.pad_factor = 0;
	CHECK(spectrum_compute(y, N_SAMPLES, DT_S, &o, &s) == -EINVAL);
	CHECK(s.amp == NULL);
	spectrum_free(&s); /* safe on what a failed compute leaves */
}
