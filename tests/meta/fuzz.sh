# SPDX-License-Identifier: GPL-3.0-or-later
# A short run of every libFuzzer harness (tests/fuzz/): the kept regression
# inputs once, then FUZZ_CHECK_SECONDS (default 4) of fuzzing each.  make
# fuzz runs them for longer.  Under SANITIZE=1 they are not rebuilt: they
# are ASan+UBSan builds already, and the plain make check runs them.
. tests/lib.sh

if ! ls "$1"/fuzz/fuzz_* >/dev/null 2>&1; then
	echo "fuzz: no harnesses in $1/fuzz (SANITIZE=1 leaves them to the plain make check)"
	exit 0
fi
sh tests/fuzz/run.sh "$1" "${FUZZ_CHECK_SECONDS:-4}" >"$T/out" 2>&1
code=$?
cat "$T/out"
[ $code -eq 0 ] || fail "a harness found a crash"
n=$(grep -c '^ok   fuzz/' "$T/out")
[ "$n" -eq 5 ] || fail "$n of 5 harnesses ran"
