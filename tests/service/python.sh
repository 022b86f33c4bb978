# SPDX-License-Identifier: GPL-3.0-or-later
# The Python tests (tests/python/, pytest): flexrig export read back with
# h5py, the flexrig Python package against live sim daemons (a scripted
# batch, a subscription that sees every tick, every error path), load_run,
# pip install ./python into a venv, and make bench's NumPy transcription
# of the model against the C model (this build's bench/libmodelref.so).
# Debian's python3 runs them, with this build's ./flexrig and ./flexrigd.
# pytest exiting 5 (no tests collected) is a failure, as is any other
# non-zero exit.
. tests/lib.sh

# Debian's interpreter, which has the python3-* packages of
# tools/apt-packages.txt (a python3 earlier on PATH may be another one)
PY=${FLEXRIG_PYTHON:-/usr/bin/python3}
[ -x "$PY" ] || PY=python3
"$PY" -c 'import h5py, numpy, pytest, scipy, yaml' 2>"$T/out" ||
	fail "$PY lacks h5py, numpy, pytest, scipy or yaml (python3-h5py, python3-numpy, python3-pytest, python3-scipy, python3-yaml): $(cat "$T/out")"
REF=$1/bench/libmodelref.so
[ -e "$REF" ] || fail "$REF is missing: make $REF"

PYTHONDONTWRITEBYTECODE=1 FLEXRIG_BIN_DIR=$(pwd) FLEXRIG_MODELREF=$REF \
	"$PY" -m pytest -q -p no:cacheprovider tests/python
code=$?
[ "$code" -eq 5 ] && fail "pytest collected no tests in tests/python"
[ "$code" -eq 0 ] || fail "pytest exited $code"
