#!/usr/bin/python3
"""solve_ivp.py - make bench's reference for the end-to-end figures: what a
lab would script instead of flexrig, SciPy's solve_ivp (RK45) on the same
nonlinear model, the experiment's observer (2 modes per link for the paper
preset), from the same experiment file, with the same input (each joint's
profile held over each loop period).  The state derivative is flexrig's
own model_deriv, through model_ref.c built as a shared object: the same
equations, and faster than a NumPy transcription would be, so the
comparison favours SciPy.  Prints the wall time per simulated run (median
of several), the steps and derivative calls, and the end state beside the
run.csv of a flexrig run of the same file, to show it is the same model.

Usage: solve_ivp.py LIBMODELREF.so FILE [RUN_CSV] [REPEATS]
"""
import ctypes
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-6
ATOL = 1e-9  # m and rad: the modal amplitudes are ~1e-4 m


def main():
    lib = ctypes.CDLL(sys.argv[1])
    file = sys.argv[2].encode()
    run_csv = sys.argv[3] if len(sys.argv) > 3 else None
    repeats = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    dptr = ctypes.POINTER(ctypes.c_double)
    lib.ref_init.argtypes = [ctypes.c_char_p]
    lib.ref_state.argtypes = [dptr, ctypes.c_int]
    lib.ref_deriv.argtypes = [ctypes.c_double, dptr, dptr]
    lib.ref_period_s.restype = ctypes.c_double
    lib.ref_duration_s.restype = ctypes.c_double
    n = lib.ref_init(file)
    if n <= 0:
        sys.exit("solve_ivp.py: cannot load the model")
    x0 = np.zeros(n)
    lib.ref_state(x0.ctypes.data_as(dptr), n)
    t_end = lib.ref_duration_s()
    calls = [0]

    def f(t, x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        xdot = np.empty(n)
        if lib.ref_deriv(t, x.ctypes.data_as(dptr), xdot.ctypes.data_as(dptr)):
            raise FloatingPointError("model_deriv: diverged")
        calls[0] += 1
        return xdot

    walls = []
    sol = None
    for _ in range(repeats):
        calls[0] = 0
        t0 = time.perf_counter()
        sol = solve_ivp(f, (0.0, t_end), x0, method="RK45", rtol=RTOL, atol=ATOL)
        walls.append(time.perf_counter() - t0)
        if not sol.success:
            sys.exit("solve_ivp.py: " + sol.message)
    wall = statistics.median(walls)
    print("bench scipy: solve_ivp RK45 (rtol %g, atol %g), %d-state model of %s, %.1f s "
          "simulated: median %.2f s wall (min %.2f, max %.2f; %d runs), %d steps, %d calls"
          % (RTOL, ATOL, n, sys.argv[2], t_end, wall, min(walls), max(walls), repeats,
             len(sol.t) - 1, calls[0]))
    end = sol.y[:, -1]
    line = "  end state: theta1 %.6f rad, theta2 %.6f rad" % (end[0], end[1])
    if run_csv:
        cols, last = None, None
        with open(run_csv) as fh:
            for row in fh:
                if row.startswith("#"):
                    continue
                if cols is None:
                    cols = row.strip().split(",")
                    continue
                last = row
        v = dict(zip(cols, last.strip().split(",")))
        line += "; flexrig's observer at its last tick: %s rad, %s rad" % (
            v["model_theta1_rad"], v["model_theta2_rad"])
    print(line)
    print("wall_s %.6f" % wall)


if __name__ == "__main__":
    main()
