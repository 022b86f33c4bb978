# SPDX-License-Identifier: GPL-3.0-or-later
# valgrind memcheck on the end-to-end run: `flexrig run` of the paper
# preset (config, sim backend, observer, RT loop, writer thread, run.csv
# read back, summary.json) with no memory error and no leak.  Under
# SANITIZE=1 ASan does this job, and the two do not mix: skipped.
. tests/lib.sh

if ldd ./flexrig | grep -q libasan; then
	echo "valgrind: skipped in the ASan build (ASan checks the same run)"
	exit 0
fi
command -v valgrind >/dev/null || fail "valgrind is not installed (tools/apt-packages.txt)"
valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect \
	--show-leak-kinds=definite,indirect ./flexrig run config/paper.yaml --out "$T/r" --quiet \
	--set loop.duration_s=1 >"$T/out" 2>&1
code=$?
[ $code -eq 0 ] || { cat "$T/out"; fail "valgrind: exit $code"; }
[ -s "$T/out" ] && { cat "$T/out"; fail "valgrind printed something"; }
jq -e '.end_reason == "completed" and .ticks == 100' "$T/r/summary.json" >/dev/null ||
	fail "the run under valgrind: $(jq -c '[.end_reason, .ticks]' "$T/r/summary.json")"
echo "valgrind: flexrig run of the paper preset (100 ticks): no error, no leak"
