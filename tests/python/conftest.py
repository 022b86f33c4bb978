# SPDX-License-Identifier: GPL-3.0-or-later
"""Fixtures of the Python tests (tests/service/python.sh runs them).

The flexrig package is imported from the source tree (python/ first on
sys.path), the binaries are the build's (FLEXRIG_BIN_DIR, default the
top of the tree), and every daemon runs on a scratch socket of its own.
"""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

TOP = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
sys.path.insert(0, os.path.join(TOP, "python"))
BIN = os.path.abspath(os.environ.get("FLEXRIG_BIN_DIR", TOP))
FLEXRIG = os.path.join(BIN, "flexrig")
FLEXRIGD = os.path.join(BIN, "flexrigd")
PAPER = os.path.join(TOP, "config", "paper.yaml")


def flexrig(*args, **kw):
    """Run ./flexrig ARGS; the CompletedProcess (text, output captured)."""
    return subprocess.run([FLEXRIG, *map(str, args)], capture_output=True, text=True, **kw)


def run_experiment(out, *sets, config=PAPER):
    """`flexrig run CONFIG --out OUT --set ...` on the virtual clock, checked."""
    args = ["run", config, "--out", out, "--quiet"]
    for s in sets:
        args += ["--set", s]
    p = flexrig(*args)
    assert p.returncode == 0, p.stderr
    return out


@pytest.fixture
def scratch():
    """A directory others may enter (for the tests' unprivileged users), removed after."""
    d = tempfile.mkdtemp(prefix="flexrig-py-")
    os.chmod(d, 0o755)
    yield d
    shutil.rmtree(d, ignore_errors=True)


@pytest.fixture(scope="session")
def paper_run():
    """The paper preset run once (500 ticks), with its metrics.json (flexrig report)."""
    d = tempfile.mkdtemp(prefix="flexrig-py-run-")
    os.chmod(d, 0o755)
    out = run_experiment(os.path.join(d, "paper"))
    p = flexrig("report", out, "--quiet")
    assert p.returncode == 0, p.stderr
    yield out
    shutil.rmtree(d, ignore_errors=True)


class Daemon:
    """flexrigd on a scratch socket, on the sim backend and the real clock, at
    SCHED_FIFO 80 like the shell tests (a shared machine's load must not
    delay its ticks) and not tripped by overruns (unless sets say so)."""

    def __init__(self, dir, config=PAPER, sets=()):
        self.dir = dir
        self.socket = os.path.join(dir, "flexrigd.sock")
        self.runs = os.path.join(dir, "runs")
        self.log_path = os.path.join(dir, "daemon.log")
        args = [FLEXRIGD, "-c", config, "--socket", self.socket, "--set",
                f"output.dir={self.runs}", "--set", "loop.priority=80", "--set",
                "safety.max_consecutive_overruns=0",
                # a start from rest is service/start-rest.sh's: these stop
                # in mid-move and start again at once
                "--set", "loop.rest_rate_rad_per_s=1e4",
                "--set", "loop.rest_deflection_m=10"]
        for s in sets:
            args += ["--set", s]
        self.log = open(self.log_path, "w")
        self.proc = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT)
        for _ in range(100):
            if os.path.exists(self.socket) or self.proc.poll() is not None:
                break
            time.sleep(0.05)
        if not os.path.exists(self.socket):
            self.stop()
            raise AssertionError(f"flexrigd made no socket: {self.read_log()}")

    def read_log(self):
        with open(self.log_path) as f:
            return f.read()

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.close()


@pytest.fixture
def daemon(scratch):
    d = Daemon(scratch)
    yield d
    d.stop()


@pytest.fixture
def start_daemon(scratch):
    """A factory of daemons (a rig file, --set overrides), all stopped after."""
    made = []

    def make(config=PAPER, sets=(), name=None):
        sub = os.path.join(scratch, name or f"d{len(made)}")
        os.makedirs(sub, mode=0o755)
        d = Daemon(sub, config, sets)
        made.append(d)
        return d

    yield make
    for d in made:
        d.stop()
