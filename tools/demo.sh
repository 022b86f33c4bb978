#!/bin/sh
# demo.sh - the paper's experiment on the simulated rig: the model's
# modes, then the zero-payload bang-bang run with the observer in
# lockstep, and where the files are.  Run by `make demo`.
set -eu
cd "$(dirname "$0")/.."
out=${DEMO_OUT:-runs/demo-paper}
echo "== flexrig modes config/paper.yaml"
./flexrig modes config/paper.yaml
echo
echo "== flexrig run config/paper.yaml --out $out"
rm -rf "$out"
./flexrig run config/paper.yaml --out "$out"
