# SPDX-License-Identifier: GPL-3.0-or-later
"""load_run: a flexrig run directory as numpy arrays and dicts.

A run directory holds run.csv (one row per tick), config.yaml (the
resolved config), summary.json, perhaps metrics.json (flexrig report) and
run.h5 (flexrig export, docs/hdf5.md).  load_run reads run.h5 when it is
there, h5py can be imported and it is at least as new as the other files;
otherwise the files themselves.  Either way the result is the same: the
tests check that it is, value for value.
"""

import io
import json
import os

import numpy as np

from . import _yaml
from .columns import COLUMNS
from .errors import RunFileError

# The run.csv columns flexrig writes, with their units and what each
# holds: columns.py, generated from flexrig's one table (hal/runcols.c).
DESCRIPTIONS = {name: description for name, _unit, description in COLUMNS}
_UNITS = {name: unit for name, unit, _description in COLUMNS}
_UNIT_SUFFIXES = frozenset(_UNITS.values()) - {"1"}  # s, V, counts, rad, m, ns


def column_unit(name):
    """The unit of run.csv column name: its suffix ("theta1_rad" -> "rad"),
    "1" for tick, faults, state and nis, "" when the name does not say."""
    if name in _UNITS:
        return _UNITS[name]
    suffix = name.rpartition("_")[2] if "_" in name else ""
    return suffix if suffix in _UNIT_SUFFIXES else ""


class Run:
    """One run: columns as float64 arrays, with units, config and summary.

    ``run["theta1_rad"]`` is a column; ``run.names`` the column names in
    run.csv's order; ``run.units`` and ``run.descriptions`` map a name to
    its unit and sentence; ``run.config`` is config.yaml as nested dicts
    and lists (``run.config["rig"]["links"][1]["mass_kg"]``),
    ``run.config_yaml`` its text; ``run.summary`` and ``run.metrics`` the
    JSON files as dicts (None when absent); ``run.source`` is "run.h5" or
    "run.csv".
    """

    def __init__(self, dir, source, names, data, units, descriptions, config_yaml, summary,
                 metrics, header):
        self.dir = dir
        self.source = source
        self.names = list(names)
        self.columns = {n: data[n] for n in self.names}
        self.units = dict(units)
        self.descriptions = dict(descriptions)
        self.config_yaml = config_yaml
        try:
            self.config = _yaml.loads(config_yaml)
        except ValueError as e:
            raise RunFileError(f"{dir}/config.yaml: {e}") from None
        self.summary = summary
        self.metrics = metrics
        self.name = header.get("name")
        self.config_hash = header.get("config_hash")
        self.start_time = header.get("start_time")
        self.flexrig_version = header.get("flexrig_version")

    def __getitem__(self, name):
        return self.columns[name]

    def __contains__(self, name):
        return name in self.columns

    def __len__(self):
        return len(self.columns[self.names[0]]) if self.names else 0

    @property
    def t(self):
        """Experiment time, s (the t_s column)."""
        return self.columns["t_s"]

    def __repr__(self):
        return (f"<flexrig.Run {self.name!r} from {self.dir}/{self.source}: {len(self)} rows, "
                f"{len(self.names)} columns>")


def _read_json(path):
    if not os.path.exists(path):
        return None
    with open(path, encoding="utf-8") as f:
        text = f.read()
    try:
        return json.loads(text)
    except json.JSONDecodeError as e:
        raise RunFileError(f"{path}:{e.lineno}:{e.colno}: {e.msg}") from None


def _check_rows(dir, rows, summary):
    """A run.csv cut at a line boundary is caught by summary.json's count."""
    written = summary.get("rows_written") if isinstance(summary, dict) else None
    if isinstance(written, int) and written != rows:
        raise RunFileError(f"{dir}/run.csv has {rows} rows, but summary.json says {written} "
                           "were written: run.csv was cut or changed after the run")


def _load_csv(dir, path, allow_torn):
    with open(path, encoding="utf-8", newline="") as f:
        text = f.read()
    if text.startswith("\ufeff"):
        text = text[1:]
    lines = text.split("\n")
    header = {}
    names = None
    start = None
    for i, line in enumerate(lines):
        s = line.rstrip("\r")
        if s.startswith("#"):
            key, sep, value = s[1:].strip().partition(":")
            if sep:
                header[key.strip()] = value.strip()
            continue
        if not s.strip():
            continue
        names = [n.strip().strip('"') for n in s.split(",")]
        start = i + 1
        break
    if names is None:
        raise RunFileError(f"{path}: no column-name line")
    body = lines[start:]
    # the last line: torn when it has no newline, or fewer fields
    last = len(body) - 1
    while last >= 0 and not body[last].strip():
        last -= 1
    torn = last >= 0 and (last == len(body) - 1 or body[last].count(",") + 1 < len(names))
    if torn:
        lineno = start + last + 1
        if not allow_torn:
            raise RunFileError(
                f"{path}:{lineno}: the last line is torn (the run did not end cleanly: a crash, "
                "or a full disk); load_run(..., allow_torn=True) reads the whole rows before it")
        body = body[:last]
    rows = "\n".join(body)
    if not rows.strip():
        data = np.empty((0, len(names)))
    else:
        try:
            data = np.loadtxt(io.StringIO(rows), delimiter=",", comments="#", dtype=np.float64,
                              ndmin=2)
        except ValueError as e:
            raise RunFileError(f"{path}: {e}") from None
        if data.shape[1] != len(names):
            raise RunFileError(f"{path}: {data.shape[1]} fields, the header has {len(names)}")
    cols = {n: np.ascontiguousarray(data[:, k]) for k, n in enumerate(names)}
    return names, cols, header


def _newer_than(path, others):
    t = os.path.getmtime(path)
    return all(not os.path.exists(o) or os.path.getmtime(o) <= t for o in others)


def _load_h5(dir, path):
    import h5py  # optional: only for run.h5

    with h5py.File(path, "r") as f:
        names = [str(n) for n in f.attrs["columns"]]
        cols, units, descs = {}, {}, {}
        for n in names:
            d = f["data"][n]
            cols[n] = d[...].astype(np.float64, copy=False)
            units[n] = d.attrs["units"]
            descs[n] = d.attrs["description"]
        config_yaml = f["config/yaml"].asstr()[()]
        summary = json.loads(f["summary/json"].asstr()[()]) if "summary" in f else None
        metrics = json.loads(f["metrics/json"].asstr()[()]) if "metrics" in f else None
        header = {k: str(f.attrs[k]) for k in ("name", "config_hash", "start_time",
                                               "flexrig_version")}
    return names, cols, units, descs, config_yaml, summary, metrics, header


def load_run(dir, prefer="h5", allow_torn=False):
    """The run in directory dir, as a Run.

    prefer: "h5" reads run.h5 when it is there, h5py imports and the file
    is at least as new as run.csv, config.yaml, summary.json and
    metrics.json; "csv" always reads the files.  allow_torn: read the whole
    rows of a run.csv whose last line is torn (a crash) instead of raising
    RunFileError.  A missing directory or run.csv is FileNotFoundError.
    """
    dir = os.fspath(dir)
    if not os.path.isdir(dir):
        raise FileNotFoundError(2, "no such run directory", dir)
    csv_path = os.path.join(dir, "run.csv")
    h5_path = os.path.join(dir, "run.h5")
    files = [os.path.join(dir, n) for n in ("run.csv", "config.yaml", "summary.json",
                                             "metrics.json")]
    if prefer not in ("h5", "csv"):
        raise ValueError("prefer is 'h5' or 'csv'")
    if prefer == "h5" and os.path.exists(h5_path) and _newer_than(h5_path, files):
        try:
            import h5py  # noqa: F401
        except ImportError:
            pass
        else:
            names, cols, units, descs, yaml_text, summary, metrics, header = _load_h5(dir,
                                                                                       h5_path)
            return Run(dir, "run.h5", names, cols, units, descs, yaml_text, summary, metrics,
                       header)
    if not os.path.exists(csv_path):
        raise FileNotFoundError(2, "no run.csv (not a run directory?)", csv_path)
    names, cols, header = _load_csv(dir, csv_path, allow_torn)
    yaml_path = os.path.join(dir, "config.yaml")
    with open(yaml_path, encoding="utf-8") as f:
        yaml_text = f.read()
    summary = _read_json(os.path.join(dir, "summary.json"))
    metrics = _read_json(os.path.join(dir, "metrics.json"))
    if not allow_torn:
        _check_rows(dir, len(cols[names[0]]) if names else 0, summary)
    units = {n: column_unit(n) for n in names}
    descs = {n: DESCRIPTIONS.get(n, "") for n in names}
    return Run(dir, "run.csv", names, cols, units, descs, yaml_text, summary, metrics, header)
