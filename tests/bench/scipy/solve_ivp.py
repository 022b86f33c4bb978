#!/usr/bin/python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""solve_ivp.py - make bench's reference for the end-to-end figures: what a
lab would script instead of flexrig, SciPy's solve_ivp (RK45) on the same
nonlinear model, the experiment's observer (2 modes per link for the paper
preset), from the same experiment file, with the same input (each joint's
profile held over each loop period).

Two right-hand sides, in interleaved rounds:
  - numpy: the lab's script, the equations transcribed into NumPy
    (model_np.py, beside this file): the headline reference;
  - c: the same with flexrig's own model_deriv, through model_ref.c built
    as a shared object, which favours SciPy (the derivative costs a C call).
Prints, for each, the wall time per simulated run (median of REPEATS),
the steps and derivative calls and the end state, beside the run.csv of
a flexrig run of the same file, to show it is the same model.

Usage: solve_ivp.py LIBMODELREF.so FILE [RUN_CSV] [REPEATS]
"""
import ctypes
import os
import statistics
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_np  # noqa: E402

RTOL = 1e-6
ATOL = 1e-9  # m and rad: the modal amplitudes are ~1e-4 m


def c_rhs(lib_path, file):
    """flexrig's model_deriv at the profile's volts, x0 and the duration."""
    lib = ctypes.CDLL(lib_path)
    dptr = ctypes.POINTER(ctypes.c_double)
    lib.ref_init.argtypes = [ctypes.c_char_p]
    lib.ref_state.argtypes = [dptr, ctypes.c_int]
    lib.ref_deriv.argtypes = [ctypes.c_double, dptr, dptr]
    lib.ref_duration_s.restype = ctypes.c_double
    n = lib.ref_init(file.encode())
    if n <= 0:
        sys.exit("solve_ivp.py: cannot load the model")
    x0 = np.zeros(n)
    lib.ref_state(x0.ctypes.data_as(dptr), n)

    def f(t, x):
        x = np.ascontiguousarray(x, dtype=np.float64)
        xdot = np.empty(n)
        if lib.ref_deriv(t, x.ctypes.data_as(dptr), xdot.ctypes.data_as(dptr)):
            raise FloatingPointError("model_deriv: diverged")
        return xdot

    return f, x0, lib.ref_duration_s()


def numpy_rhs(file):
    """The lab's own: model_np.py's derivative at the profile's volts."""
    cfg = model_np.load(file)
    arm = model_np.Arm(cfg)
    volts = model_np.profile(cfg)
    return (lambda t, x: arm.deriv(x, volts(t))), np.zeros(2 * arm.N)


def observer_end(run_csv):
    """flexrig's observer at the run's last tick: theta1, theta2 (as text)."""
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
    return v["model_theta1_rad"], v["model_theta2_rad"]


def main():
    lib_path, file = sys.argv[1], sys.argv[2]
    run_csv = sys.argv[3] if len(sys.argv) > 3 else None
    repeats = int(sys.argv[4]) if len(sys.argv) > 4 else 3
    fc, x0c, t_end = c_rhs(lib_path, file)
    fn, x0n = numpy_rhs(file)
    calls = {"numpy": 0, "c": 0}
    rhs = {"numpy": (fn, x0n), "c": (fc, x0c)}
    walls = {"numpy": [], "c": []}
    sols = {}
    for _ in range(repeats):
        for name, (f, x0) in rhs.items():
            counted = [0]

            def g(t, x, f=f, counted=counted):
                counted[0] += 1
                return f(t, x)

            t0 = time.perf_counter()
            sol = solve_ivp(g, (0.0, t_end), x0, method="RK45", rtol=RTOL, atol=ATOL)
            walls[name].append(time.perf_counter() - t0)
            if not sol.success:
                sys.exit("solve_ivp.py: " + sol.message)
            sols[name], calls[name] = sol, counted[0]
    what = {"numpy": "the lab's script, the model in NumPy (model_np.py)",
            "c": "the same with flexrig's own derivative (libmodelref.so), which favours SciPy"}
    print("bench scipy: solve_ivp RK45 (rtol %g, atol %g), %d-state model of %s, %.1f s "
          "simulated, median of %d:" % (RTOL, ATOL, len(x0c), file, t_end, repeats))
    for name in ("numpy", "c"):
        w = walls[name]
        print("  %-76s %6.2f s wall (min %.2f, max %.2f), %d steps, %d calls"
              % (what[name], statistics.median(w), min(w), max(w), len(sols[name].t) - 1,
                 calls[name]))
    line = "  end state: NumPy %.6f, %.6f rad; C %.6f, %.6f rad" % (
        sols["numpy"].y[0, -1], sols["numpy"].y[1, -1], sols["c"].y[0, -1], sols["c"].y[1, -1])
    if run_csv:
        line += "; flexrig's observer at its last tick %s, %s rad" % observer_end(run_csv)
    print(line)
    print("wall_s_numpy %.6f" % statistics.median(walls["numpy"]))
    print("wall_s_c %.6f" % statistics.median(walls["c"]))


if __name__ == "__main__":
    main()
