# SPDX-License-Identifier: GPL-3.0-or-later
"""flexrig.load_run: the same run from run.h5 and from run.csv, value for
value; config.yaml read as PyYAML reads it; torn and cut runs refused;
and the package imports from the source tree and installs with pip."""

import glob
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

import flexrig
from flexrig import _yaml
from conftest import TOP, flexrig as run_flexrig, run_experiment


def same_yaml(mine, theirs, path="config"):
    """flexrig's reading equals PyYAML's (whose YAML 1.1 reads 1e-05 as a string)."""
    if isinstance(theirs, str) and isinstance(mine, float):
        assert float(theirs) == mine, path
        return
    assert type(mine) is type(theirs), (path, mine, theirs)
    if isinstance(mine, dict):
        assert list(mine) == list(theirs), path
        for k in mine:
            same_yaml(mine[k], theirs[k], f"{path}.{k}")
    elif isinstance(mine, list):
        assert len(mine) == len(theirs), path
        for i, (a, b) in enumerate(zip(mine, theirs)):
            same_yaml(a, b, f"{path}[{i}]")
    else:
        assert mine == theirs, (path, mine, theirs)


def test_config_yaml_reads_as_pyyaml_reads_it(scratch):
    presets = sorted(glob.glob(os.path.join(TOP, "config", "*.yaml")))
    assert len(presets) >= 5
    for i, preset in enumerate(presets):
        p = run_flexrig("check", preset)
        assert p.returncode == 0, p.stderr
        text = p.stdout.split("\n", 1)[1]  # after "FILE: ok"
        same_yaml(_yaml.loads(text), yaml.safe_load(text), os.path.basename(preset))
    out = run_experiment(os.path.join(scratch, "seg"), "loop.duration_s=0.1",
                         "profile.joints.0.type=segments",
                         "profile.joints.0.points=[[0, 1e-3], [0.05, -2.5e-07]]",
                         "name=odd 'name' \"quoted\"",
                         "backend.comedi.calibration=C:\\x #1")
    text = open(os.path.join(out, "config.yaml")).read()
    mine = _yaml.loads(text)
    same_yaml(mine, yaml.safe_load(text))
    assert mine["profile"]["joints"][0]["points"] == [[0, 1e-3], [0.05, -2.5e-07]]
    assert mine["backend"]["comedi"]["calibration"] == "C:\\x #1"
    # a plugin's parameters: {} when there are none, a block mapping else
    out = run_experiment(os.path.join(scratch, "kv"), "loop.duration_s=0.1")
    text = open(os.path.join(out, "config.yaml")).read()
    assert "params: {}" in text
    assert _yaml.loads(text)["control"]["plugin"]["params"] == {}
    assert _yaml.loads("a: {b: 1, 'c d': [1, 2]}\n") == yaml.safe_load("a: {b: 1, 'c d': [1, 2]}\n")
    with pytest.raises(ValueError, match="not the YAML flexrig writes"):
        _yaml.loads("a: {b: 1\n")


def test_h5_and_csv_give_the_same_run(paper_run):
    assert run_flexrig("export", paper_run).returncode == 0
    h5 = flexrig.load_run(paper_run)
    csv = flexrig.load_run(paper_run, prefer="csv")
    assert (h5.source, csv.source) == ("run.h5", "run.csv")
    assert h5.names == csv.names and len(h5) == len(csv) == 500
    for n in h5.names:
        assert h5[n].dtype == np.float64
        assert np.array_equal(h5[n].view(np.uint64), csv[n].view(np.uint64)), n
    assert h5.units == csv.units and h5.units["theta1_rad"] == "rad"
    # both are the one table's (hal/runcols.c): run.h5's from flexrig export,
    # the package's from its generated copy, flexrig/columns.py (the unit
    # test runcols_python_is_generated holds that copy to the table)
    assert h5.descriptions == csv.descriptions
    assert all(h5.descriptions.values())
    assert h5.config == csv.config and h5.config_yaml == csv.config_yaml
    assert h5.config["rig"]["links"][1]["mass_kg"] == 0.05
    assert h5.summary == csv.summary and h5.summary["ticks"] == 500
    assert h5.metrics == csv.metrics and "observer" in h5.metrics
    for k in ("name", "config_hash", "start_time"):
        assert getattr(h5, k) == getattr(csv, k) and getattr(h5, k)
    assert h5.flexrig_version == run_flexrig("--version").stdout.split()[1]
    assert h5.t is h5["t_s"] and np.allclose(h5.t, np.arange(500) * 0.01, rtol=0, atol=1e-12)
    assert "theta1_rad" in h5 and "nope" not in h5


def test_a_stale_run_h5_is_passed_over(paper_run, scratch):
    run = os.path.join(scratch, "stale")
    shutil.copytree(paper_run, run)
    assert run_flexrig("export", run).returncode == 0
    assert flexrig.load_run(run).source == "run.h5"
    t = os.path.getmtime(os.path.join(run, "run.h5"))
    os.utime(os.path.join(run, "metrics.json"), (t + 10, t + 10))  # report ran again
    assert flexrig.load_run(run).source == "run.csv"


def test_torn_cut_and_missing_runs(paper_run, scratch):
    with pytest.raises(FileNotFoundError):
        flexrig.load_run(os.path.join(scratch, "nope"))
    os.mkdir(os.path.join(scratch, "empty"))
    with pytest.raises(FileNotFoundError, match="no run.csv"):
        flexrig.load_run(os.path.join(scratch, "empty"))
    run = os.path.join(scratch, "torn")
    shutil.copytree(paper_run, run, ignore=shutil.ignore_patterns("run.h5"))
    csv = os.path.join(run, "run.csv")
    with open(csv, "r+b") as f:
        f.truncate(os.path.getsize(csv) - 7)
    with pytest.raises(flexrig.RunFileError, match=r"run\.csv:510: the last line is torn"):
        flexrig.load_run(run)
    assert len(flexrig.load_run(run, allow_torn=True)) == 499
    with open(csv) as f:
        lines = f.readlines()
    with open(csv, "w") as f:
        f.writelines(lines[:-3])
    with pytest.raises(flexrig.RunFileError, match="has 497 rows, but summary.json says 500"):
        flexrig.load_run(run)


def test_pip_install_into_a_venv(scratch):
    """pip install ./python (offline: Debian's setuptools, no build isolation)."""
    src = os.path.join(scratch, "src")
    shutil.copytree(os.path.join(TOP, "python"), src,
                    ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
    venv = os.path.join(scratch, "venv")
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv], check=True)
    py = os.path.join(venv, "bin", "python")
    p = subprocess.run([py, "-m", "pip", "install", "-q", "--no-index", "--no-build-isolation",
                        src], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    p = subprocess.run([py, "-c", "import flexrig, sys; print(flexrig.__file__); "
                        "print(flexrig.Client, flexrig.load_run)"],
                       capture_output=True, text=True, cwd="/")
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith(os.path.join(venv, "lib")), p.stdout
