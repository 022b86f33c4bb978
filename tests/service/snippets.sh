#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# The docs' snippets run as written: every ```sh and ```python block of
# README.md and docs/*.md (tools/snippets.py extracts them), in the order
# of each file, in a scratch directory per file that has the tree's
# config/, examples/ and python/ and its ./flexrig and ./flexrigd (also on
# PATH), against a flexrigd this test starts ($FLEXRIG_SOCKET names it;
# PYTHONPATH=python as docs/python.md says).  A block the docs mark
# <!-- snippet: skip REASON --> (the hardware, root, another machine) is
# skipped and named with its reason; any other that fails fails the test.
# And no command escapes it: an indented code block, a fenced block with
# no info string, or shell or Python marked otherwise (```bash,
# ```console, ...) fails the test, named (tools/snippets.py check).
. tests/lib.sh

python3 tools/snippets.py check >"$T/check" 2>&1 ||
	fail "code blocks this test would not run or could not tell from output:
$(sed 's/^/  /' "$T/check")"

top=$(pwd)
S=$T/flexrigd.sock
start_daemon config/paper.yaml --set loop.priority=80 --set safety.max_consecutive_overruns=0
export FLEXRIG_SOCKET="$S" MPLBACKEND=Agg
# Debian's python3, which has the python3-* packages of tools/apt-packages.txt
# (a python3 earlier on PATH may be another one)
PY=${FLEXRIG_PYTHON:-/usr/bin/python3}
mkdir "$T/bin"
ln -s "$top/flexrig" "$top/flexrigd" "$T/bin/"
ln -s "$PY" "$T/bin/python3"
PATH=$T/bin:$PATH
python3 tools/snippets.py write "$T/snip" || fail "tools/snippets.py failed"

ran=0
skipped=""
while IFS="$(printf '\t')" read -r fn name skip; do
	doc=${name%%:*}
	dir=$T/scratch/$(basename "$doc" .md)
	if [ ! -d "$dir" ]; then
		mkdir -p "$dir"
		ln -s "$top/config" "$top/examples" "$top/python" "$top/flexrig" "$top/flexrigd" "$dir/"
	fi
	if [ -n "$skip" ]; then
		skipped="$skipped
  $name: $skip"
		continue
	fi
	case $fn in
	*.sh) run="sh -eu $T/snip/$fn" ;;
	*.py) run="python3 $T/snip/$fn" ;;
	esac
	(cd "$dir" && PYTHONPATH=python timeout 120 $run) >"$T/out" 2>&1 ||
		fail "$name: the snippet fails as written:
$(sed 's/^/    /' "$T/snip/$fn")
  its output:
$(sed 's/^/    /' "$T/out")"
	ran=$((ran + 1))
done <"$T/snip/index"
[ "$ran" -gt 0 ] || fail "no snippet ran"
echo "snippets: $ran ran; skipped:${skipped:- none}"
exit 0
