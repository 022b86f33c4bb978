# SPDX-License-Identifier: GPL-3.0-or-later
"""The flexrig Python client against live sim daemons on scratch sockets:
a scripted batch of three payload runs started, waited for and loaded; a
subscription that sees every tick of a run, equal to its run.csv; and
every error path raising the right exception with the daemon's words."""

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import flexrig
from conftest import PAPER, TOP

PRESETS = [(os.path.join(TOP, "config", f), m) for f, m in
           (("paper.yaml", 0.0), ("paper-payload-0.05.yaml", 0.05),
            ("paper-payload-0.1.yaml", 0.1))]


def wait_running(c):
    """Until the experiment just started is in the loop (it is picked up at
    the next tick; a safe or stop sent before that does not reach it)."""
    for _ in range(200):
        if c.status()["state"] == "running":
            return
        time.sleep(0.01)
    raise AssertionError("the experiment did not start")


def test_batch_of_three_payload_runs(start_daemon):
    # A daemon's rig is fixed while it runs (an experiment must match it),
    # so each payload is a simulated rig of its own, as each mounted
    # payload is a rig file of its own on the real one (docs/python.md).
    rigs = [(start_daemon(f, name=f"m{m}"), f, m) for f, m in PRESETS]
    clients, starts = [], []
    for d, f, m in rigs:
        c = flexrig.Client(d.socket)
        clients.append(c)
        rep = c.start(f, set={"loop.duration_s": 1.5})
        assert rep["ticks"] == 150 and rep["dir"].startswith(d.runs)
        starts.append(rep)
    for c in clients:
        assert c.status()["state"] in ("running", "stopping", "idle")
    ends = [c.wait(timeout=30) for c in clients]
    assert [e["end_reason"] for e in ends] == ["completed"] * 3
    runs = [flexrig.load_run(s["dir"]) for s in starts]
    for run, (d, f, m) in zip(runs, rigs):
        assert run.source == "run.csv" and len(run) == 150
        assert run.config["rig"]["payload"]["mass_kg"] == m
        assert run.summary["end_reason"] == "completed" and run.summary["clock"] == "real"
        assert np.array_equal(run["tick"], np.arange(150))
    # each rig moved as its payload makes it: the observer, which models
    # the run's own payload, follows it far closer than the runs agree
    rms = lambda x: float(np.sqrt(np.mean(np.square(x))))  # noqa: E731
    apart = min(rms(a["theta2_rad"] - b["theta2_rad"])
                for i, a in enumerate(runs) for b in runs[i + 1:])
    follow = max(rms(r["err_theta2_rad"]) for r in runs)
    print(f"payload runs apart by {apart:.4g} rad RMS, observer within {follow:.4g}")
    assert follow < 0.25 * apart, (follow, apart)
    for c in clients:
        c.close()


def test_subscribe_sees_every_tick_of_a_run(daemon):
    with flexrig.Client(daemon.socket) as c:
        sub = c.subscribe()
        rep = c.start(PAPER, set={"loop.duration_s": 1})
        recs = list(sub)
        assert sub.end_reason == "experiment ended"
        assert sub.gaps == 0
        assert [r["tick"] for r in recs] == list(range(100))
        lt = [r["loop_tick"] for r in recs]
        assert lt == list(range(lt[0], lt[0] + 100))
        assert {r["state"] for r in recs} == {"running"}
        c.wait(timeout=10)
    run = flexrig.load_run(rep["dir"])
    cols = flexrig.to_columns(recs)
    assert np.array_equal(cols["tick"], run["tick"])
    assert np.array_equal(cols["t_s"], run["t_s"])
    assert set(run["state"]) == {1.0}  # running, as the records say
    for name in run.names:
        if name in cols and name not in ("tick", "t_s", "state"):
            # JSON carries 10 significant digits, run.csv 9 (or exact)
            assert np.allclose(cols[name], run[name], rtol=1e-8, atol=1e-13), name


def test_subscribe_decimated(daemon):
    with flexrig.Client(daemon.socket) as c:
        sub = c.subscribe(decimate=10)
        assert sub.decimation == 10 and sub.period_s == 0.01
        c.start(PAPER, set={"loop.duration_s": 0.5})
        recs = list(sub)
        assert 4 <= len(recs) <= 6 and sub.gaps == 0
        assert all(r["loop_tick"] % 10 == 0 for r in recs)
        c.wait(timeout=10)


def test_subscribe_ends_cleanly_when_the_daemon_goes_away(daemon):
    c = flexrig.Client(daemon.socket)
    sub = c.subscribe(until=None)
    n = 0
    for rec in sub:
        n += 1
        if n == 5:
            daemon.proc.kill()
    assert sub.end_reason == "daemon went away"
    assert n >= 5
    assert list(sub) == []


def test_daemon_gone(daemon, scratch):
    with pytest.raises(flexrig.DaemonGone) as e:
        flexrig.Client(os.path.join(scratch, "nothing.sock")).status()
    assert str(e.value) == f"flexrigd is not running (no socket at {scratch}/nothing.sock)"
    assert isinstance(e.value, ConnectionError)
    c = flexrig.Client(daemon.socket)
    c.start(PAPER, set={"loop.duration_s": 30})
    daemon.proc.kill()
    daemon.proc.wait()
    with pytest.raises(flexrig.DaemonGone) as e:
        c.wait()
    # the C client's words, for whichever of send or receive noticed first
    assert str(e.value) in ("flexrigd closed the connection", "lost the connection to flexrigd")
    with pytest.raises(flexrig.DaemonGone) as e:
        c.status()  # the socket file is left behind by kill -9
    assert str(e.value) == f"no flexrigd answers on {daemon.socket} (a stale socket)"


def test_config_errors_carry_file_line_col(daemon, scratch):
    bad = os.path.join(scratch, "bad.yaml")
    with open(bad, "w") as f:
        f.write("rig: 3\n")
    with flexrig.Client(daemon.socket) as c:
        with pytest.raises(flexrig.ConfigError) as e:
            c.start(bad)
        assert (e.value.file, e.value.line, e.value.col, e.value.key) == (bad, 1, 6, "rig")
        assert str(e.value).startswith(f"{bad}:1:6: rig: ")
        with pytest.raises(flexrig.ConfigError) as e:
            c.start(PRESETS[2][0])
        assert "rig.payload.mass_kg: 0.1 here, 0 in the running rig's" in str(e.value)
        with pytest.raises(flexrig.ConfigError) as e:
            c.start(PAPER, set={"loop.duration_s": -1})
        assert e.value.key == "loop.duration_s" and e.value.line is None
        assert e.value.reason == "must be in (0, 86400] s, got -1"
        with pytest.raises(flexrig.ConfigError) as e:
            c.start(os.path.join(scratch, "missing.yaml"))
        assert "missing.yaml" in str(e.value) and e.value.line is None
        assert c.status()["state"] == "idle"


def test_refusals(daemon):
    with flexrig.Client(daemon.socket) as c:
        with pytest.raises(flexrig.FlexrigError) as e:
            c.reset()
        assert str(e.value) == "the rig is not tripped: nothing to reset"
        c.start(PAPER, set={"loop.duration_s": 30})
        with pytest.raises(flexrig.FlexrigError) as e:
            c.start(PAPER)
        assert str(e.value) == "an experiment is running: `flexrig stop` it first"
        with pytest.raises(flexrig.Timeout) as e:
            c.wait(timeout=0.2)
        assert isinstance(e.value, TimeoutError)
        wait_running(c)
        st = c.stop()
        assert st["state"] == "idle" and st["last"]["cmd_V"] == [0.0, 0.0]
        with pytest.raises(flexrig.RunFailed) as e:
            c.wait()
        assert e.value.end_reason.startswith("stopped at tick")
        assert c.wait(check=False)["end_reason"].startswith("stopped")
        c.start(PAPER, set={"loop.duration_s": 30})
        wait_running(c)
        c.safe()
        assert c.wait(check=False, timeout=5)["end_reason"].startswith("safe")
        with pytest.raises(flexrig.FlexrigError) as e:
            flexrig.Client(daemon.socket).wait()
        assert "this client started nothing" in str(e.value)


def test_a_trip_ends_the_run_and_the_subscription(start_daemon):
    d = start_daemon(sets=["safety.deflection_limit_m=[0.001, 0.05]"])
    with flexrig.Client(d.socket) as c:
        sub = c.subscribe()
        rep = c.start(PAPER, set={"loop.duration_s": 5})
        recs = list(sub)
        assert sub.end_reason == "experiment ended" and 0 < len(recs) < 500
        assert {r["state"] for r in recs} == {"running"}
        with pytest.raises(flexrig.RunFailed) as e:
            c.wait(timeout=10)
        assert e.value.end_reason.startswith("fault at tick")
        assert "link 1 deflects" in str(e.value)
        # the subscription saw exactly the ticks the run log holds
        run = flexrig.load_run(rep["dir"])
        assert [r["tick"] for r in recs] == run["tick"].tolist() == list(range(len(recs)))
        assert c.status()["state"] == "tripped"
        with pytest.raises(flexrig.FlexrigError) as e:
            c.start(PAPER)
        assert "the rig is tripped" in str(e.value)
        # while the link rings beyond the limit a reset trips again at once
        for _ in range(50):
            try:
                c.reset()
                break
            except flexrig.FlexrigError as err:
                assert "tripped again at once: supervisor: link 1 deflects" in str(err)
                time.sleep(0.2)
        assert c.status()["state"] == "idle"


PROBE = r"""
import json, sys
sys.path.insert(0, sys.argv[1])
import flexrig
out = {}
c = flexrig.Client(sys.argv[2])
for cmd in ("status", "start", "stop", "safe", "reset", "shutdown"):
    try:
        r = c.start(sys.argv[3]) if cmd == "start" else getattr(c, cmd)()
        out[cmd] = ["ok", r.get("state")]
    except flexrig.FlexrigError as e:
        out[cmd] = [type(e).__name__, str(e), isinstance(e, PermissionError)]
sub = None
try:
    sub = c.subscribe(until=None)
    out["subscribe"] = ["ok", next(sub)["state"]]
    sub.close()
except flexrig.FlexrigError as e:
    out["subscribe"] = [type(e).__name__, str(e), isinstance(e, PermissionError)]
print(json.dumps(out))
"""


@pytest.fixture
def outsider():
    """A user made for the test, in no group of the daemon's; removed after."""
    if os.geteuid() != 0:
        pytest.fail("needs root: it creates a user")
    name = f"frp{os.getpid()}o"
    subprocess.run(["useradd", "-M", "-N", "-g", "nogroup", "-s", "/usr/sbin/nologin", name],
                   check=True)
    yield name
    subprocess.run(["userdel", name], check=False)


def test_unprivileged_user_is_refused(daemon, scratch, outsider):
    pkg = os.path.join(scratch, "py")
    shutil.copytree(os.path.join(TOP, "python", "flexrig"), os.path.join(pkg, "flexrig"),
                    ignore=shutil.ignore_patterns("__pycache__"))
    exp = os.path.join(scratch, "paper.yaml")
    shutil.copy(PAPER, exp)
    for root, dirs, files in os.walk(scratch):
        for n in dirs:
            os.chmod(os.path.join(root, n), 0o755)
        for n in files:
            if not n.endswith(".sock"):
                os.chmod(os.path.join(root, n), 0o644)
    probe = os.path.join(scratch, "probe.py")
    with open(probe, "w") as f:
        f.write(PROBE)

    def as_outsider():
        p = subprocess.run(["setpriv", f"--reuid={outsider}", "--regid=nogroup",
                            "--clear-groups", sys.executable, probe, pkg, daemon.socket, exp],
                           capture_output=True, text=True,
                           env={"PATH": os.environ.get("PATH", ""),
                                "PYTHONDONTWRITEBYTECODE": "1"})
        assert p.returncode == 0, p.stderr
        return json.loads(p.stdout)

    # the socket is 0660: the file system keeps the outsider out
    out = as_outsider()
    for cmd in ("status", "start", "subscribe"):
        name, msg, is_perm = out[cmd]
        assert name == "PermissionDenied" and is_perm, out
        assert msg == f"permission denied on {daemon.socket}: ask to be added to group 'flexrig'"
    # opened to all: reading yes, commanding no, in the daemon's own words
    os.chmod(daemon.socket, 0o666)
    out = as_outsider()
    assert out["status"] == ["ok", "idle"]
    assert out["subscribe"] == ["ok", "idle"]
    for cmd in ("start", "stop", "safe", "reset", "shutdown"):
        name, msg, is_perm = out[cmd]
        assert name == "PermissionDenied" and is_perm, (cmd, out[cmd])
        assert msg.startswith(f"permission denied: '{cmd}' moves the arm or changes the daemon; "
                              "only root and members of group"), msg
        assert msg.endswith("(you may: status, subscribe)")
    with flexrig.Client(daemon.socket) as c:
        st = c.status()
        assert st["state"] == "idle" and st["experiments"] == 0
    assert daemon.proc.poll() is None


def test_start_wait_writes_run_h5_when_the_experiment_asks(daemon):
    from conftest import flexrig as run_flexrig
    with flexrig.Client(daemon.socket) as c:
        rep = c.start(PAPER, set={"loop.duration_s": 0.3})
        assert rep["hdf5"] is False
        c.wait(timeout=10)
        assert not os.path.exists(os.path.join(rep["dir"], "run.h5"))
    p = run_flexrig("start", PAPER, "--socket", daemon.socket, "--wait",
                    "--set", "loop.duration_s=0.3", "--set", "output.hdf5=true")
    assert p.returncode == 0, p.stderr
    with flexrig.Client(daemon.socket) as c:
        d = c.status()["last_experiment"]["dir"]
    assert f"{d}/run.h5: 30 rows x 39 columns, config, summary;" in p.stdout
    run = flexrig.load_run(d)
    assert run.source == "run.h5" and len(run) == 30
    assert run.config["output"]["hdf5"] is True


def test_start_passes_the_file_profiles_and_run_directory(daemon, scratch, monkeypatch):
    # The daemon opens no path of the client's: the client opens the
    # experiment file, its CSV profiles and --out and passes them; a
    # relative path in set= is the caller's directory's, as for check.
    work = os.path.join(scratch, "work")
    os.makedirs(work)
    with open(os.path.join(work, "p.csv"), "w") as f:
        f.write("time_s,volts\n0,0\n0.2,0.5\n0.4,0\n")
    with open(PAPER) as f:
        head = f.read().split("\nprofile:")[0]
    exp = os.path.join(scratch, "csv.yaml")
    with open(exp, "w") as f:
        f.write(head + "\nprofile:\n  joints:\n    - { type: csv, file: work/p.csv }\n"
                "    - { type: zero }\n")
    monkeypatch.chdir(work)
    c = flexrig.Client(daemon.socket)
    rep = c.start(exp, out="out1", set={"loop.duration_s": 0.3})
    assert rep["dir"] == os.path.join(work, "out1")
    assert c.wait(timeout=20)["end_reason"] == "completed"
    assert os.path.exists(os.path.join(work, "out1", "summary.json"))
    rep = c.start(exp, set={"loop.duration_s": 0.3, "profile.joints[0].file": "p.csv"})
    assert os.path.isabs(rep["dir"])
    c.wait(timeout=20)
    # a second run into the same directory is refused, its first run untouched
    with open(os.path.join(work, "out1", "config.yaml")) as f:
        before = f.read()
    with pytest.raises(flexrig.FlexrigError) as e:
        c.start(exp, out="out1", set={"loop.duration_s": 0.4})
    assert f"{work}/out1/run.csv: exists" in str(e.value)
    with open(os.path.join(work, "out1", "config.yaml")) as f:
        assert f.read() == before
    with pytest.raises(flexrig.ConfigError) as e:
        c.start(os.path.join(scratch, "nothere.yaml"))
    assert "cannot open" in str(e.value)
