# SPDX-License-Identifier: GPL-3.0-or-later
"""The observer model transcribed into NumPy (tests/bench/scipy/model_np.py,
make bench's SciPy reference) against flexrig's C model: the derivative at
random states and volts through libmodelref.so (model_ref.c's
ref_deriv_volts), for the paper and payload presets and for every model
option; the mode frequencies and roots as `flexrig modes --json` prints
them; and the profile's volts as the loop holds them.

Tolerance: the acceleration (the derivative's second half) may differ by
1e-9 of its norm.  The two sides share no code: other quadratures (48
against 96 Gauss-Legendre points), other root finders, other algebra (the
point masses' Jacobians here, closed-form sums there), so they can only
agree to rounding amplified by M's condition: at these states cond(M) is
at most 4.5e4 with 2 modes per link and 7.2e5 with 4, times eps 1.1e-16,
5e-12 and 8e-11 (measured: 4e-13 and 4e-12).  1e-9 is above that and far
below what a wrong term does: the test checks that leaving out the
foreshortening, a term second order in the deflection, moves the
derivative by at least 1e-5 of its norm at the median state (0.2-0.5
measured).
"""

import copy
import ctypes
import json
import os
import sys

import numpy as np
import pytest
import yaml

from conftest import TOP, flexrig

sys.path.insert(0, os.path.join(TOP, "tests", "bench", "scipy"))
import model_np  # noqa: E402

LIB = os.environ.get("FLEXRIG_MODELREF", os.path.join(TOP, "build", "bench", "libmodelref.so"))
TOL = 1e-9
STATES = 200
PRESETS = ["paper.yaml", "paper-payload-0.05.yaml", "paper-payload-0.1.yaml"]
# every model option away from its default, on the paper preset
VARIANTS = {
    "first-order": {"model": {"foreshortening": False}},
    "1-mode": {"model": {"modes_per_link": 1}},
    "3-modes": {"model": {"modes_per_link": 3}},
    "4-modes-0.1kg": {"model": {"modes_per_link": 4},
                      "rig": {"payload": {"mass_kg": 0.1, "inertia_kgm2": 0.5e-3}}},
    "paper-K-D": {"model": {"stiffness": "paper", "damping": "paper"}},
    "pose-zeta": {"model": {"pose_theta2_rad": 1.0, "damping_ratio": 0.05}},
    "friction": {"rig": {"drive": [
        {"gain_Nm_per_V": 1.3, "viscous_Nms_per_rad": 0.01, "coulomb_Nm": 0.02,
         "back_emf_Vs_per_rad": 0.05},
        {"gain_Nm_per_V": 0.6, "viscous_Nms_per_rad": 0.003, "coulomb_Nm": 0.004,
         "back_emf_Vs_per_rad": 0.02}]},
        "model": {"coulomb_smoothing_rad_per_s": 0.5}},
}


class CModel:
    """flexrig's observer model of one experiment file, through ctypes."""

    def __init__(self, path):
        if not os.path.exists(LIB):
            pytest.fail(f"{LIB} is missing: make build/bench/libmodelref.so")
        self.lib = ctypes.CDLL(LIB)
        self.dp = ctypes.POINTER(ctypes.c_double)
        self.lib.ref_init.argtypes = [ctypes.c_char_p]
        self.lib.ref_deriv.argtypes = [ctypes.c_double, self.dp, self.dp]
        self.lib.ref_deriv_volts.argtypes = [self.dp, self.dp, self.dp]
        self.nx = self.lib.ref_init(path.encode())
        assert self.nx > 0, f"model_ref could not load {path}"

    def _call(self, f, *args):
        arrays = [np.ascontiguousarray(a, dtype=np.float64) for a in args]
        out = np.empty(self.nx)
        assert f(*[a.ctypes.data_as(self.dp) for a in arrays],
                 out.ctypes.data_as(self.dp)) == 0, "model_deriv: M not positive definite"
        return out

    def deriv(self, x, volts):
        return self._call(self.lib.ref_deriv_volts, x, volts)

    def deriv_at(self, t, x):
        """At the volts of the file's profile at time t."""
        x = np.ascontiguousarray(x, dtype=np.float64)
        out = np.empty(self.nx)
        assert self.lib.ref_deriv(t, x.ctypes.data_as(self.dp), out.ctypes.data_as(self.dp)) == 0
        return out


def merge(a, b):
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(a.get(k), dict):
            merge(a[k], v)
        else:
            a[k] = v


def experiment(tmp_path, name):
    """The path of a preset, or of the paper preset with a variant's keys."""
    if name in VARIANTS:
        with open(os.path.join(TOP, "config", "paper.yaml")) as f:
            cfg = yaml.safe_load(f)
        merge(cfg, copy.deepcopy(VARIANTS[name]))
        path = str(tmp_path / f"{name}.yaml")
        with open(path, "w") as f:
            yaml.safe_dump(cfg, f)
        return path
    return os.path.join(TOP, "config", name)


def random_states(n, rng):
    """States the arm can reach and then some: any hub angles, modal
    amplitudes to 5 cm (a tip bent by up to a tenth of the link), hub rates
    to 10 rad/s, modal rates to 2 m/s; and the drives' volts to 1 V."""
    for _ in range(STATES):
        x = np.concatenate([rng.uniform(-np.pi, np.pi, 2), rng.uniform(-0.05, 0.05, n - 2),
                            rng.uniform(-10, 10, 2), rng.uniform(-2, 2, n - 2)])
        yield x, rng.uniform(-1, 1, 2)


def worst_difference(arm, ref, rng):
    """The largest |acc_numpy - acc_c| / |acc_c| over the states, and its state."""
    n, worst = arm.N, (0.0, None)
    for x, v in random_states(n, rng):
        got, want = arm.deriv(x, v), ref.deriv(x, v)
        assert np.array_equal(got[:n], want[:n])  # the rates, copied by both
        d = np.linalg.norm(got[n:] - want[n:]) / np.linalg.norm(want[n:])
        if not d <= worst[0]:
            worst = (d, (x, v, got[n:], want[n:]))
    return worst


def report(name, d, state):
    x, v, got, want = state
    np.set_printoptions(precision=6, linewidth=150)
    return (f"{name}: the NumPy model's acceleration differs from flexrig's by {d:.3g} of its "
            f"norm (tolerance {TOL:g})\n  state {x}\n  volts {v}\n  NumPy {got}\n  C     {want}")


@pytest.mark.parametrize("name", PRESETS + list(VARIANTS))
def test_derivative_matches_c_model(tmp_path, name):
    path = experiment(tmp_path, name)
    ref, arm = CModel(path), model_np.Arm(model_np.load(path))
    assert ref.nx == 2 * arm.N
    d, state = worst_difference(arm, ref, np.random.default_rng(1))
    assert d <= TOL, report(name, d, state)


@pytest.mark.parametrize("name", PRESETS)
def test_tolerance_sees_the_foreshortening(tmp_path, name):
    """The test is not trivially true: the NumPy model without axial
    foreshortening is far outside the tolerance against the C model with it."""
    path = experiment(tmp_path, name)
    ref, cfg = CModel(path), model_np.load(path)
    assert cfg["model"]["foreshortening"] is True
    cfg["model"]["foreshortening"] = False
    arm = model_np.Arm(cfg)
    diffs = []
    for x, v in random_states(arm.N, np.random.default_rng(2)):
        want = ref.deriv(x, v)[arm.N:]
        diffs.append(np.linalg.norm(arm.deriv(x, v)[arm.N:] - want) / np.linalg.norm(want))
    assert np.median(diffs) >= 1e4 * TOL, np.median(diffs)


@pytest.mark.parametrize("name", PRESETS + ["3-modes", "4-modes-0.1kg", "pose-zeta"])
def test_mode_frequencies_match_flexrig_modes(tmp_path, name):
    """Roots of (22), clamped frequencies (23) and the coupled modes with the
    hubs free, against `flexrig modes --json` (10 significant digits)."""
    path = experiment(tmp_path, name)
    p = flexrig("modes", path, "--json")
    assert p.returncode == 0, p.stderr
    modes = json.loads(p.stdout)
    cfg = model_np.load(path)
    arm = model_np.Arm(cfg)
    np.testing.assert_allclose(arm.coupled_hz(float(cfg["model"]["pose_theta2_rad"])),
                               modes["coupled_hz"], rtol=1e-8, err_msg=f"{name}: coupled Hz")
    for link, printed in zip((arm.link1, arm.link2), modes["links"]):
        np.testing.assert_allclose(link.beta, printed["beta_per_m"], rtol=1e-8,
                                   err_msg=f"{name}: beta")
        np.testing.assert_allclose(link.clamped_hz, printed["clamped_hz"], rtol=1e-8,
                                   err_msg=f"{name}: clamped Hz")


def test_profile_volts_as_the_loop_holds_them():
    """model_np.profile against ref_deriv's volts (daemon/profile.c, held from
    each tick) at the paper's switching edges and between ticks."""
    path = os.path.join(TOP, "config", "paper.yaml")
    ref, cfg = CModel(path), model_np.load(path)
    arm, volts = model_np.Arm(cfg), model_np.profile(cfg)
    x = np.zeros(2 * arm.N)
    seen = set()
    for t in [0, 0.004, 0.41, 0.419999, 0.42, 0.4200001, 0.425, 0.839, 0.84, 0.845, 4.99]:
        want = ref.deriv_at(t, x)
        np.testing.assert_allclose(arm.deriv(x, volts(t)), want, rtol=1e-12, atol=1e-12,
                                   err_msg=f"t = {t} s")
        seen.add(tuple(volts(t)))
    assert seen == {(-0.15, -0.03), (0.15, 0.03), (0.0, 0.0)}, seen
