#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# demo.sh - the paper's experiment on the simulated rig: the model's
# modes, then the zero-payload bang-bang run with the observer in
# lockstep, its report, and the one file to open next (and how to watch
# a run live).  Run by `make demo`.
set -eu
cd "$(dirname "$0")/.."
out=${DEMO_OUT:-runs/demo-paper}
echo "== flexrig modes config/paper.yaml"
./flexrig modes config/paper.yaml
echo
echo "== flexrig run config/paper.yaml --out $out"
rm -rf "$out"
./flexrig run config/paper.yaml --out "$out"
echo
echo "== flexrig report $out"
./flexrig report "$out" >/dev/null
abs=$(cd "$out" && pwd)
echo
echo "Open the report of this run:"
echo "    $abs/report.html"
echo "To watch a run live: start a daemon, the page, then an experiment,"
echo "and open http://127.0.0.1:8080/ (docs/web.md):"
echo "    ./flexrigd -c config/paper.yaml --socket /tmp/flexrigd.sock &"
echo "    ./flexrig web --socket /tmp/flexrigd.sock &"
echo "    ./flexrig start config/paper.yaml --socket /tmp/flexrigd.sock --wait"
