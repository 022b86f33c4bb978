# SPDX-License-Identifier: GPL-3.0-or-later
"""flexrig export read back with Debian's h5py: every run.csv cell to the
last printed digit, the units, the config against an independent YAML
reader (PyYAML), summary.json and metrics.json; and every error path with
its message, leaving no half run.h5 and no temporary file behind."""

import json
import os
import re
import resource
import shutil
import signal
import subprocess

import h5py
import numpy as np
import yaml

from conftest import FLEXRIG, FLEXRIGD, PAPER, flexrig, run_experiment


def read_csv(path):
    """run.csv by hand: its '# key: value' header, column names, and each
    column as the decimal strings it printed."""
    header, names, cells = {}, None, []
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("#"):
                k, _, v = line[1:].strip().partition(":")
                header[k.strip()] = v.strip()
            elif names is None:
                names = line.split(",")
            else:
                cells.append(line.split(","))
    cols = {n: [row[i] for row in cells] for i, n in enumerate(names)}
    return header, names, cols


def export(run_dir, *args):
    p = flexrig("export", run_dir, *args)
    assert p.returncode == 0, p.stderr
    return os.path.join(run_dir, "run.h5")


def leftovers(d):
    return sorted(n for n in os.listdir(d) if n.startswith("run.h5"))


def test_every_column_equals_run_csv_to_the_last_digit(paper_run):
    h5 = export(paper_run)
    header, names, cols = read_csv(os.path.join(paper_run, "run.csv"))
    # the legend of the units run.csv explains: "s = seconds, V = volts, ..."
    legend = set(re.findall(r"(\w+) = ", header["units"]))
    assert {"s", "V", "counts", "rad", "m", "ns"} <= legend
    version = flexrig("--version").stdout.split()[1]
    with h5py.File(h5, "r") as f:
        assert list(f.attrs["columns"]) == names
        assert f.attrs["rows"] == len(cols["tick"]) == 500
        assert f.attrs["config_hash"] == header["config_hash"]
        assert f.attrs["name"] == header["name"] == "paper"
        assert f.attrs["start_time"] == header["start_time"]
        assert f.attrs["flexrig_version"] == version
        assert f.attrs["layout_version"] == 1
        assert list(f.attrs["sources"]) == ["run.csv", "config.yaml", "summary.json",
                                            "metrics.json"]
        assert sorted(f["data"]) == sorted(names) and len(names) == 39
        for i, n in enumerate(names):
            d = f["data"][n]
            want = np.array([float(s) for s in cols[n]])
            got = d[...]
            assert got.dtype == np.float64 and got.shape == want.shape, n
            # bit for bit: the double nearest to the printed decimal
            assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), n
            assert d.attrs["column"] == i
            assert d.compression == "gzip" and d.shuffle and d.chunks == (500,), n
            unit = d.attrs["units"]
            if n in ("tick", "faults", "state", "nis"):
                assert unit == "1", n
            else:
                assert n.endswith("_" + unit) and unit in legend, (n, unit)
            assert len(d.attrs["description"]) > 10, n
        assert f["data/theta1_rad"].attrs["units"] == "rad"
        assert f["data/cmd2_V"].attrs["units"] == "V"
        assert f["data/defl1_m"].attrs["units"] == "m"
        assert f["data/enc1_counts"].attrs["units"] == "counts"
        assert f["data/latency_ns"].attrs["units"] == "ns"
        assert f["data/t_s"].attrs["units"] == "s"


def check_yaml(group, value, path):
    """The HDF5 group holds exactly the YAML mapping value (PyYAML's reading)."""
    want_attrs, want_groups = {}, {}
    for k, v in value.items():
        if isinstance(v, dict):
            want_groups[k] = v
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            want_groups[k] = {str(i): x for i, x in enumerate(v)}
        elif v is not None:
            want_attrs[k] = v
    assert list(group.attrs) == list(want_attrs), path  # in the file's order
    assert [k for k in group if k != "yaml"] == list(want_groups), path
    for k, v in want_attrs.items():
        got = group.attrs[k]
        if isinstance(v, bool):
            assert got.dtype == np.int8 and int(got) == int(v), (path, k)
        elif isinstance(v, list):
            assert np.array_equal(np.asarray(got, dtype=float), np.asarray(v, dtype=float)), \
                (path, k)
        elif isinstance(v, str) and isinstance(got, str):
            assert got == v, (path, k)
        elif isinstance(v, str):
            # PyYAML (YAML 1.1) reads 1e-05 as a string; it is a number
            assert float(v) == got, (path, k, v, got)
        elif isinstance(v, int):
            assert not isinstance(got, str) and got == int(got) and int(got) == v, (path, k)
        else:
            assert not isinstance(got, str) and float(got) == v, (path, k, v, got)
    for k, v in want_groups.items():
        check_yaml(group[k], v, f"{path}/{k}")


def test_config_is_config_yaml_text_and_values(paper_run, scratch):
    # a segments profile (a matrix), strings with quotes and '#', a 64-bit seed
    out = run_experiment(os.path.join(scratch, "seg"), "loop.duration_s=0.2",
                         "profile.joints.1.type=segments",
                         "profile.joints.1.points=[[0, 0.5], [0.1, -0.5], [0.15, 0]]",
                         "backend.sim.seed=18446744073709551615",
                         "backend.comedi.device='/dev/odd \"name\" # here'")
    for run in (paper_run, out):
        h5 = export(run)
        with open(os.path.join(run, "config.yaml")) as f:
            text = f.read()
        with h5py.File(h5, "r") as f:
            assert f["config/yaml"].asstr()[()] == text
            check_yaml(f["config"], yaml.safe_load(text), "/config")
            assert f["config/rig/links/1"].attrs["mass_kg"] == 0.05  # link 2, 0-based
            assert list(f["config/safety"].attrs["rate_limit_rad_per_s"]) == [20, 40]
            assert f["config/backend"].attrs["type"] == "sim"
    with h5py.File(os.path.join(out, "run.h5"), "r") as f:
        pts = f["config/profile/joints/1"].attrs["points"]
        assert pts.shape == (3, 2) and pts[1].tolist() == [0.1, -0.5]
        seed = f["config/backend/sim"].attrs["seed"]
        assert seed.dtype == np.uint64 and int(seed) == 2**64 - 1
        assert '/dev/odd "name" # here' in f["config/backend/comedi"].attrs["device"]


def check_json(group, value, path):
    want_attrs = {k: v for k, v in value.items()
                  if v is not None and not isinstance(v, dict) and
                  not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))}
    assert list(group.attrs) == list(want_attrs), path
    for k, v in want_attrs.items():
        got = group.attrs[k]
        if isinstance(v, bool):
            assert got.dtype == np.int8 and int(got) == int(v), (path, k)
        elif isinstance(v, list):
            want = np.array([np.nan if x is None else x for x in v], dtype=float)
            assert np.array_equal(np.asarray(got, dtype=float), want, equal_nan=True), (path, k)
        elif isinstance(v, str):
            assert got == v, (path, k)
        else:
            assert got == v and type(v)(got) == v, (path, k)
    for k, v in value.items():
        if isinstance(v, dict):
            check_json(group[k], v, f"{path}/{k}")
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                check_json(group[k][str(i)], x, f"{path}/{k}/{i}")


def test_summary_and_metrics(paper_run):
    h5 = export(paper_run)
    with h5py.File(h5, "r") as f:
        for name in ("summary", "metrics"):
            with open(os.path.join(paper_run, f"{name}.json")) as j:
                text = j.read()
            assert f[f"{name}/json"].asstr()[()] == text
            check_json(f[name], json.loads(text), "/" + name)
        assert f["summary"].attrs["rows_written"] == 500
        assert f["summary"].attrs["end_reason"] == "completed"
        assert f["summary/rig/links/0"].attrs["settled"] == 1


def test_a_run_without_summary_exports_with_a_warning(paper_run, scratch):
    run = os.path.join(scratch, "crashed")
    shutil.copytree(paper_run, run)
    for n in ("summary.json", "metrics.json", "run.h5"):
        if os.path.exists(os.path.join(run, n)):
            os.unlink(os.path.join(run, n))
    p = flexrig("export", run)
    assert p.returncode == 0, p.stderr
    assert "has no summary.json" in p.stderr
    with h5py.File(os.path.join(run, "run.h5"), "r") as f:
        assert "summary" not in f and "metrics" not in f
        assert list(f.attrs["sources"]) == ["run.csv", "config.yaml"]


def test_out_elsewhere_and_again(paper_run, scratch):
    target = os.path.join(scratch, "elsewhere.h5")
    for _ in range(2):  # again: the file is replaced
        p = flexrig("export", paper_run, "--out", target, "--format", "hdf5")
        assert p.returncode == 0, p.stderr
        assert p.stdout.startswith(f"{target}: 500 rows x 39 columns, config, summary, metrics")
    with h5py.File(target, "r") as f:
        assert f.attrs["rows"] == 500
    assert sorted(os.listdir(scratch)) == ["elsewhere.h5"]


# ---- errors: the message, the exit code, and nothing half written ----

def copy_run(paper_run, scratch, name):
    run = os.path.join(scratch, name)
    shutil.copytree(paper_run, run)
    if os.path.exists(os.path.join(run, "run.h5")):
        os.unlink(os.path.join(run, "run.h5"))
    return run


def test_usage_errors():
    p = flexrig("export")
    assert p.returncode == 64
    assert "which run? give its directory (RUNDIR)" in p.stderr
    p = flexrig("export", "a", "b")
    assert p.returncode == 64 and "usage: flexrig export RUNDIR" in p.stderr
    p = flexrig("export", "x", "--format", "csv")
    assert p.returncode == 64 and "--format is hdf5 (the only one), not 'csv'" in p.stderr


def test_missing_run_directory_and_run_csv(scratch):
    p = flexrig("export", os.path.join(scratch, "nope"))
    assert p.returncode == 66
    assert p.stderr == f"flexrig export: {scratch}/nope: No such file or directory\n"
    os.mkdir(os.path.join(scratch, "empty"))
    p = flexrig("export", os.path.join(scratch, "empty"))
    assert p.returncode == 66
    assert "empty/run.csv: No such file or directory (not a run directory?)" in p.stderr
    assert os.listdir(os.path.join(scratch, "empty")) == []


def test_torn_run_csv_is_refused(paper_run, scratch):
    run = copy_run(paper_run, scratch, "torn")
    csv = os.path.join(run, "run.csv")
    size = os.path.getsize(csv)
    with open(csv, "r+b") as f:
        f.truncate(size - 7)  # mid-line, as a crash leaves it
    p = flexrig("export", run)
    assert p.returncode == 65, p.stderr
    assert re.search(r"torn/run\.csv:510: the last line is torn .*to export the 499 whole rows "
                     r"before it, delete that line first", p.stderr), p.stderr
    assert leftovers(run) == []


def test_run_csv_cut_at_a_row_is_refused(paper_run, scratch):
    run = copy_run(paper_run, scratch, "cut")
    csv = os.path.join(run, "run.csv")
    with open(csv) as f:
        lines = f.readlines()
    with open(csv, "w") as f:
        f.writelines(lines[:-3])
    p = flexrig("export", run)
    assert p.returncode == 65
    assert "cut/run.csv has 497 rows, but summary.json says 500 were written" in p.stderr
    assert leftovers(run) == []


def test_bad_config_and_json_are_refused(paper_run, scratch):
    run = copy_run(paper_run, scratch, "badjson")
    with open(os.path.join(run, "metrics.json"), "a") as f:
        f.write("{")
    p = flexrig("export", run)
    assert p.returncode == 65 and re.search(r"badjson/metrics\.json:\d+:\d+: ", p.stderr)
    run = copy_run(paper_run, scratch, "badyaml")
    with open(os.path.join(run, "config.yaml"), "a") as f:
        f.write("rig: [1, 2\n")
    p = flexrig("export", run)
    assert p.returncode == 65 and re.search(r"badyaml/config\.yaml:\d+:\d+: ", p.stderr)
    os.unlink(os.path.join(run, "config.yaml"))
    p = flexrig("export", run)
    assert p.returncode == 66
    assert "badyaml/config.yaml: cannot open: No such file or directory" in p.stderr
    assert leftovers(run) == []


def test_unwritable_output(paper_run, scratch):
    run = copy_run(paper_run, scratch, "ro")
    os.chmod(run, 0o755)
    # a user who may read the run but not write into its directory
    binary = os.path.join(scratch, "flexrig")
    shutil.copy(FLEXRIG, binary)
    os.chmod(binary, 0o755)
    p = subprocess.run(["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups",
                        binary, "export", run], capture_output=True, text=True)
    assert p.returncode == 1, p.stderr
    assert f"{run}/run.h5: cannot create it: Permission denied" in p.stderr
    assert "nothing was written" in p.stderr
    assert leftovers(run) == []
    p = flexrig("export", run, "--out", os.path.join(run, "run.csv", "x.h5"))
    assert p.returncode == 1 and "run.csv/x.h5: cannot create it: Not a directory" in p.stderr


def test_disk_full_leaves_the_old_file_and_no_temporary(paper_run, scratch):
    run = copy_run(paper_run, scratch, "full")
    old = os.path.join(run, "run.h5")
    with open(old, "w") as f:
        f.write("the previous export\n")

    def small_files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # write(2) says EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (48 * 1024, 48 * 1024))

    p = subprocess.run([FLEXRIG, "export", run], capture_output=True, text=True,
                       preexec_fn=small_files)
    assert p.returncode == 1, p.stderr
    assert re.search(r"full/run\.h5: .*: File too large", p.stderr), p.stderr
    assert "nothing was written (no run.h5, no temporary file)" in p.stderr
    assert leftovers(run) == ["run.h5"]
    with open(old) as f:
        assert f.read() == "the previous export\n"


# ---- output.hdf5: the client that ran the experiment writes run.h5 ----

def same_file_content(a, b):
    """Two run.h5 hold the same columns and texts."""
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert list(fa.attrs["columns"]) == list(fb.attrs["columns"])
        for n in fa["data"]:
            assert np.array_equal(fa["data"][n][...], fb["data"][n][...], equal_nan=True), n
        for t in ("config/yaml", "summary/json"):
            assert fa[t].asstr()[()] == fb[t].asstr()[()], t


def test_output_hdf5_after_flexrig_run(scratch):
    out = os.path.join(scratch, "r")
    p = flexrig("run", PAPER, "--out", out, "--set", "output.hdf5=true",
                "--set", "loop.duration_s=0.5")
    assert p.returncode == 0, p.stderr
    assert f"{out}/run.h5: 50 rows x 39 columns, config, summary;" in p.stdout
    shutil.copy(os.path.join(out, "run.h5"), os.path.join(scratch, "by-run.h5"))
    export(out)
    same_file_content(os.path.join(scratch, "by-run.h5"), os.path.join(out, "run.h5"))
    # off by default
    out2 = run_experiment(os.path.join(scratch, "r2"), "loop.duration_s=0.1")
    assert not os.path.exists(os.path.join(out2, "run.h5"))


def test_output_hdf5_is_not_flexrigds(scratch):
    flexrigd = FLEXRIGD
    out = os.path.join(scratch, "once")
    p = subprocess.run([flexrigd, "--once", PAPER, "--out", out, "--quiet",
                        "--set", "output.hdf5=true",
                        "--set", "loop.duration_s=0.1"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert ("flexrigd: output.hdf5: run.h5 is written by flexrig run and flexrig start --wait, "
            f"not here: `flexrig export {out}`") in p.stderr
    assert not os.path.exists(os.path.join(out, "run.h5"))
    # flexrigd links no HDF5 at all (it mlockall()s what it maps); flexrig has it
    syms = subprocess.run(["nm", flexrigd], capture_output=True, text=True).stdout
    assert not re.search(r" [TtDdBb] H5", syms)
    syms = subprocess.run(["nm", FLEXRIG], capture_output=True, text=True).stdout
    assert re.search(r" T H5Fcreate$", syms, re.M)
    libs = subprocess.run(["ldd", flexrigd], capture_output=True, text=True).stdout
    assert "hdf5" not in libs
