/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * plot.h - figures drawn by gnuplot, run as a child process: the caller
 * writes one gnuplot script (data inline as datablocks) with one SVG file
 * per figure into a private temporary directory, plot_run feeds it to
 * gnuplot, and the page embeds the files.  Used by `flexrig report` and
 * `flexrig sweep`, never by the daemon.
 */
#ifndef FLEXRIG_PLOT_H
#define FLEXRIG_PLOT_H

#include <stddef.h>
#include <stdio.h>

#define PLOT_MAX 32

struct plot {
	char dir[256]; /* the temporary directory, removed by plot_end */
	FILE *gp;      /* the script being written (a page_stream) */
	char *script;
	size_t script_len;
	int n;			  /* figures started */
	char path[PLOT_MAX][320]; /* figure i's SVG file */
	char name[PLOT_MAX][64];  /* and its name */
};

/* Colours and styles shared by every figure: rig, model, paper sim, paper exp. */
#define PLOT_RIG_COLOR	     "#1f77b4"
#define PLOT_MODEL_COLOR     "#d62728"
#define PLOT_PAPER_SIM_COLOR "#2ca02c"
#define PLOT_PAPER_EXP_COLOR "#000000"

/*
 * plot_begin - a temporary directory and an empty script with the common
 * settings (SVG, DejaVu Sans, white background, grid).
 * Context: init.  Return: 0 or -errno with @err set.
 */
int plot_begin(struct plot *p, char *err, size_t errlen);

/*
 * plot_figure - start figure @name of @w x @h pixels: the script's next
 * plots go to its SVG file.  Return: the figure's index, or -ENOSPC.
 * Context: init.
 */
int plot_figure(struct plot *p, const char *name, int w, int h);

/*
 * plot_run - run gnuplot (found in PATH) on the script; gnuplot's own
 * messages are returned in @err on failure.  Context: init.
 * Return: 0, -ENOENT (no gnuplot), -EIO (gnuplot failed, or a figure
 * was not written) or -ENOMEM (a line of the script was lost, or gnuplot
 * could not be started for want of memory).
 */
int plot_run(struct plot *p, char *err, size_t errlen);

/*
 * plot_keep - copy every figure to DIR/figure-NAME.svg (NAME as given to
 * plot_figure), for documents that link the files.  Context: init.
 * Return: 0 or -errno with @err set.
 */
int plot_keep(const struct plot *p, const char *dir, char *err, size_t errlen);

/* plot_end - remove the directory and its files, free the script.  Context: init. */
void plot_end(struct plot *p);

#endif
