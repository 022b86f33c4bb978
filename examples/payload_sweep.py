#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""payload_sweep.py - the paper's experiment at three payloads, run on a
live flexrigd from Python, loaded and plotted with matplotlib.

A daemon drives one rig, and an experiment must describe that rig: a
payload is part of the rig.  So each payload is its own rig here:

  simulated (the default): for each payload preset a scratch flexrigd on
  the sim backend with that payload mounted, on a socket of its own;

  the real rig (--socket PATH): one running flexrigd; before each payload
  the script waits for you to mount it, set rig.payload in the rig's file
  and reload the daemon (systemctl reload flexrigd).

    python3 examples/payload_sweep.py [--out DIR] [--duration S]
    python3 examples/payload_sweep.py --socket /run/flexrig/flexrigd.sock

Writes DIR/payload-sweep.png (hub angles and gauge deflections against
time, one colour per payload) and prints each run's figures.  Run it from
the top of the tree, or with the package installed (pip install ./python).
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
# the tree above examples/, as named (not through a symlinked examples/'s target)
TOP = os.path.normpath(os.path.join(HERE, ".."))
sys.path.insert(0, os.path.join(TOP, "python"))  # the package, uninstalled

import flexrig  # noqa: E402

PRESETS = [("config/paper.yaml", 0.0), ("config/paper-payload-0.05.yaml", 0.05),
           ("config/paper-payload-0.1.yaml", 0.1)]


def sim_daemon(flexrigd, rig_file, workdir):
    """A scratch flexrigd on the sim backend driving rig_file's rig; (process, socket)."""
    sock = os.path.join(workdir, "flexrigd.sock")
    # SCHED_FIFO 80, as the service runs: a busy machine must not delay the
    # real-time ticks (without the right to it, flexrigd warns and runs on)
    proc = subprocess.Popen([flexrigd, "-c", rig_file, "--socket", sock,
                             "--set", f"output.dir={workdir}/runs", "--set", "loop.priority=80"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    for _ in range(100):
        if os.path.exists(sock):
            return proc, sock
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.kill()
    sys.exit(f"payload_sweep: flexrigd did not start: {proc.stderr.read()}")


def runs_done(proc, wait_s=10):
    """True once proc has exited by itself (after a shutdown), within wait_s."""
    try:
        proc.wait(wait_s)
        return True
    except subprocess.TimeoutExpired:
        return False


def run_one(client, exp_file, duration_s):
    """Start exp_file on the daemon, wait for it, and load its run directory."""
    started = client.start(exp_file, set={"loop.duration_s": duration_s})
    print(f"  {started['experiment']}: {started['ticks']} ticks into {started['dir']}")
    client.wait()  # raises RunFailed for a fault, a stop, a run log that lost rows
    return flexrig.load_run(started["dir"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--socket", help="a running flexrigd driving the real rig")
    ap.add_argument("--out", default=None, help="where the figure goes (default: a temp dir)")
    ap.add_argument("--duration", type=float, default=5.0, help="seconds per run")
    ap.add_argument("--flexrigd", default=os.path.join(TOP, "flexrigd"),
                    help="the flexrigd binary for the simulated rigs")
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="payload-sweep-")
    os.makedirs(out, exist_ok=True)
    top = TOP

    runs = []
    for rel, mass in PRESETS:
        exp_file = os.path.join(top, rel)
        print(f"payload {mass:g} kg")
        try:
            if args.socket:
                input(f"  mount {mass:g} kg, set rig.payload in the rig's file to {rel}'s, "
                      "`systemctl reload flexrigd`, then press Enter ")
                with flexrig.Client(args.socket) as c:
                    runs.append((mass, run_one(c, exp_file, args.duration)))
                continue
            work = os.path.join(out, f"rig-{mass:g}")
            os.makedirs(work, exist_ok=True)
            proc, sock = sim_daemon(args.flexrigd, exp_file, work)
            try:
                with flexrig.Client(sock) as c:
                    runs.append((mass, run_one(c, exp_file, args.duration)))
                    c.shutdown()
            finally:
                if proc.poll() is None and not runs_done(proc):
                    proc.terminate()  # the run failed before the shutdown
                proc.wait(10)
        except flexrig.ConfigError as e:
            sys.exit(f"payload_sweep: {e}")  # e.g. the rig's file not yet changed
        except flexrig.FlexrigError as e:
            sys.exit(f"payload_sweep: {type(e).__name__}: {e}")

    print(f"\n{'payload':>8} {'settling 1 (s)':>15} {'settling 2 (s)':>15} "
          f"{'overshoot 2 (%)':>16} {'max defl 1 (mm)':>16}")
    def settling(link):
        # a settling time that is only the record's length is none: say so
        return "not settled" if link["settled"] is False else f"{link['settling_time_s']:.3f}"

    for mass, run in runs:
        links = run.summary["rig"]["links"]
        print(f"{mass:>6g}kg {settling(links[0]):>15} {settling(links[1]):>15} "
              f"{links[1]['overshoot_pct']:>16.2f} {links[0]['max_deflection_mm']:>16.3f}")

    try:
        import matplotlib
    except ImportError:
        print("\nno figure: matplotlib is not installed (apt-get install python3-matplotlib)")
        return
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for mass, run in runs:
        label = f"{mass:g} kg"
        for j in (0, 1):
            axes[0][j].plot(run.t, run[f"theta{j + 1}_rad"], label=label)
            axes[1][j].plot(run.t, 1e3 * run[f"defl{j + 1}_m"], label=label)
    for j in (0, 1):
        axes[0][j].set_title(f"hub angle {j + 1} ({runs[0][1].units[f'theta{j + 1}_rad']})")
        axes[1][j].set_title(f"link {j + 1} deflection at the gauge (mm)")
        axes[1][j].set_xlabel("t (s)")
        for row in axes:
            row[j].grid(True, alpha=0.3)
    axes[0][0].legend(title="payload")
    fig.tight_layout()
    png = os.path.join(out, "payload-sweep.png")
    fig.savefig(png, dpi=100)
    print(f"\n{png}")


if __name__ == "__main__":
    main()
