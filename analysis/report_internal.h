/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * report_internal.h - what the files of `flexrig report` share inside
 * analysis/ and nowhere else: the figures (reportfigs.c) that the page
 * (reportpage.c) draws and embeds.
 */
#ifndef FLEXRIG_REPORT_INTERNAL_H
#define FLEXRIG_REPORT_INTERNAL_H

#include "analysis/plot.h"
#include "analysis/report.h"

/* The report's figures: their indices in struct plot, as report_figures sets them. */
enum report_fig { FIG_INPUT, FIG_ANGLES, FIG_DEFL, FIG_SPECTRA, FIG_ERROR, FIG_TRACK, FIG_N };

/*
 * report_figures - @r's figures as gnuplot script into @p (plot_begin
 * done, plot_run not yet): the data as datablocks, then each figure,
 * its index in @idx (FIG_TRACK only when @r has tracking).  Context: init.
 */
void report_figures(struct plot *p, const struct report_run *r, int idx[FIG_N]);

#endif
