/* SPDX-License-Identifier: GPL-3.0-or-later */
/*
 * runcols.c - the table of run.csv's columns (runcols.h): names in the
 * order the run log writes them, units and descriptions, and the table
 * printed as Python and as Markdown.  A new column is a new row here; the
 * writer, export, the Python package and the docs follow from it.
 */
#include <stdbool.h>
#include <string.h>

#include "hal/runcols.h"

const struct runcol runcols[RUNCOLS_N] = {
    {"tick", "1", "experiment tick: loop periods since the experiment started, from 0"},
    {"t_s", "s", "experiment time of the tick's sensor read"},
    {"cmd1_V", "V", "motor command of joint 1 written to the DAC, after clamping"},
    {"cmd2_V", "V", "motor command of joint 2 written to the DAC, after clamping"},
    {"enc1_counts", "counts", "raw hub encoder count of joint 1"},
    {"enc2_counts", "counts", "raw hub encoder count of joint 2"},
    {"bridge1_V", "V", "raw strain-gauge bridge voltage of link 1, after the amplifier"},
    {"bridge2_V", "V", "raw strain-gauge bridge voltage of link 2, after the amplifier"},
    {"theta1_rad", "rad", "measured hub angle of joint 1"},
    {"theta2_rad", "rad", "measured hub angle of joint 2, relative to the tangent of link 1's tip"},
    {"defl1_m", "m", "measured deflection of link 1 at its strain gauge"},
    {"defl2_m", "m", "measured deflection of link 2 at its strain gauge"},
    {"model_theta1_rad", "rad", "observer model's hub angle of joint 1, same instant"},
    {"model_theta2_rad", "rad", "observer model's hub angle of joint 2, same instant"},
    {"model_defl1_m", "m", "observer model's deflection of link 1 at its strain gauge"},
    {"model_defl2_m", "m", "observer model's deflection of link 2 at its strain gauge"},
    {"err_theta1_rad", "rad", "observer error of hub angle 1: rig minus model"},
    {"err_theta2_rad", "rad", "observer error of hub angle 2: rig minus model"},
    {"err_defl1_m", "m", "observer error of gauge deflection 1: rig minus model"},
    {"err_defl2_m", "m", "observer error of gauge deflection 2: rig minus model"},
    {"latency_ns", "ns", "wake-up latency of the tick (real clock; 0 on the virtual clock)"},
    {"compute_ns", "ns", "time the tick's work took"},
    {"faults", "1", "HAL_FAULT_* bits of the tick's read and write (hal/hal.h)"},
    {"state", "1", "loop state during the tick: 0 idle, 1 running, 2 stopping, 3 tripped"},
    {"setpoint1_rad", "rad", "closed loop's hub-angle setpoint of joint 1 (0 in open loop)"},
    {"setpoint2_rad", "rad", "closed loop's hub-angle setpoint of joint 2 (0 in open loop)"},
    {"tip1_rad", "rad",
     "tip estimate of link 1: hub angle plus the observer's tip deflection over the link length"},
    {"tip2_rad", "rad",
     "tip estimate of link 2: hub angle plus the observer's tip deflection over the link length"},
    {"est_tip1_rad", "rad",
     "Kalman estimate of link 1's tip angle (nan without estimator.type kalman)"},
    {"est_tip2_rad", "rad",
     "Kalman estimate of link 2's tip angle (nan without estimator.type kalman)"},
    {"innov_theta1_rad", "rad", "Kalman innovation of hub angle 1: measured minus predicted"},
    {"innov_theta2_rad", "rad", "Kalman innovation of hub angle 2: measured minus predicted"},
    {"innov_defl1_m", "m", "Kalman innovation of gauge deflection 1: measured minus predicted"},
    {"innov_defl2_m", "m", "Kalman innovation of gauge deflection 2: measured minus predicted"},
    {"nis", "1", "normalised innovation squared of the tick (expected value 4, the measurements)"},
    {"true_theta1_rad", "rad", "the simulated rig's true hub angle 1 (nan on a real rig)"},
    {"true_theta2_rad", "rad", "the simulated rig's true hub angle 2 (nan on a real rig)"},
    {"true_tip1_rad", "rad", "the simulated rig's true tip angle of link 1 (nan on a real rig)"},
    {"true_tip2_rad", "rad", "the simulated rig's true tip angle of link 2 (nan on a real rig)"},
};

const struct runcol *runcols_find(const char *name)
{
	for (size_t i = 0; i < RUNCOLS_N; i++)
		if (!strcmp(name, runcols[i].name))
			return &runcols[i];
	return NULL;
}

/* Whether @unit is one that some column of the table has (not "1"). */
static bool known_unit(const char *unit)
{
	for (size_t i = 0; i < RUNCOLS_N; i++)
		if (strcmp(runcols[i].unit, "1") && !strcmp(unit, runcols[i].unit))
			return true;
	return false;
}

void runcols_meta(const char *name, const char **unit, const char **description)
{
	const struct runcol *c = runcols_find(name);
	const char *us = strrchr(name, '_');

	if (c) {
		*unit = c->unit;
		*description = c->description;
		return;
	}
	*unit = us && known_unit(us + 1) ? us + 1 : "";
	*description = "";
}

/* @s in double quotes, as a Python string literal. */
static void put_py_str(FILE *out, const char *s)
{
	fputc('"', out);
	for (; *s; s++) {
		if (*s == '"' || *s == '\\')
			fputc('\\', out);
		fputc(*s, out);
	}
	fputc('"', out);
}

static void print_python(FILE *out)
{
	fprintf(out, "# SPDX-License-Identifier: GPL-3.0-or-later\n"
		     "\"\"\"COLUMNS: run.csv's columns in the order flexrig writes them, each as\n"
		     "(name, unit, what it holds).  Generated from hal/runcols.c by\n"
		     "tools/gen-columns.sh, and a unit test holds the two equal: do not edit.\n"
		     "\"\"\"\n\n"
		     "COLUMNS = (\n");
	for (size_t i = 0; i < RUNCOLS_N; i++) {
		fprintf(out, "    (");
		put_py_str(out, runcols[i].name);
		fprintf(out, ", ");
		put_py_str(out, runcols[i].unit);
		fprintf(out, ",\n     ");
		put_py_str(out, runcols[i].description);
		fprintf(out, "),\n");
	}
	fprintf(out, ")\n");
}

/* @s with '|' escaped, for a Markdown table cell. */
static void put_md_cell(FILE *out, const char *s)
{
	for (; *s; s++) {
		if (*s == '|')
			fputc('\\', out);
		fputc(*s, out);
	}
}

static void print_markdown(FILE *out)
{
	fprintf(out, "| column | unit | what it holds |\n|---|---|---|\n");
	for (size_t i = 0; i < RUNCOLS_N; i++) {
		fprintf(out, "| `%s` | %s | ", runcols[i].name, runcols[i].unit);
		put_md_cell(out, runcols[i].description);
		fprintf(out, " |\n");
	}
}

void runcols_print(FILE *out, enum runcols_form form)
{
	if (form == RUNCOLS_PYTHON)
		print_python(out);
	else
		print_markdown(out);
}
