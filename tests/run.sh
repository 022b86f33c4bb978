#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# run.sh - every test: the unit-test binary, then each shell test of the
# tiers cmd, fault, service and meta (tests/README.md), then the VM tests.
# Prints one line per test and a closing "check: N passed, N failed".
# Usage: tests/run.sh BUILD_DIR
B=${1:-build}
pass=0
fail=0
out=$(mktemp)
trap 'rm -f "$out"' EXIT

# A build with binaries of its own (SANITIZE=1: build-san/flexrig, ...) is
# tested in a tree of links, B/tree: the sources as they are, ./flexrig and
# ./flexrigd that build's, build/ that build's directory.  Every test then
# runs unchanged, with ./flexrig and build/ as everywhere else.
if [ "$B" != build ] && [ -x "$B/flexrig" ] && [ -x "$B/flexrigd" ]; then
	top=$(pwd)
	b=$(cd "$B" && pwd)
	rm -rf "$b/tree"
	mkdir -p "$b/tree"
	for f in "$top"/* "$top"/.[!.]*; do
		n=$(basename "$f")
		case "$n" in
		build | build-* | flexrig | flexrigd | .git) ;;
		*) ln -s "$f" "$b/tree/$n" ;;
		esac
	done
	ln -s "$b/flexrig" "$b/tree/flexrig"
	ln -s "$b/flexrigd" "$b/tree/flexrigd"
	ln -s "$b" "$b/tree/build"
	cd "$b/tree" || exit 1
	B=build
fi

"$B/tests/unit-tests" >"$out" 2>&1
cat "$out"
p=$(sed -n 's/^unit: \([0-9]*\) passed, \([0-9]*\) failed$/\1/p' "$out")
f=$(sed -n 's/^unit: \([0-9]*\) passed, \([0-9]*\) failed$/\2/p' "$out")
if [ -z "$p" ]; then
	echo "FAIL unit-tests (crashed or did not finish)"
	fail=$((fail + 1))
else
	pass=$((pass + p))
	fail=$((fail + f))
fi

# A shell test outside the tiers would never run: one is a failure.
for t in tests/*.sh tests/*/*.sh; do
	case $t in
	tests/run.sh | tests/lib.sh | tests/cmd/* | tests/fault/* | tests/service/* | tests/meta/*) ;;
	tests/vm/* | tests/bench/* | tests/fuzz/*) ;;
	*)
		echo "FAIL $t: not in a tier (tests/README.md says where a test goes)"
		fail=$((fail + 1))
		;;
	esac
done

for t in tests/cmd/*.sh tests/fault/*.sh tests/service/*.sh tests/meta/*.sh; do
	[ -e "$t" ] || continue
	name=${t#tests/}
	name=${name%.sh}
	if sh "$t" "$B" >"$out" 2>&1; then
		echo "ok   $name"
		pass=$((pass + 1))
	else
		echo "FAIL $name"
		sed 's/^/    /' "$out"
		fail=$((fail + 1))
	fi
done

# Real-kernel tests: Debian's kernel under QEMU (tests/vm/run.sh), one
# line per check.  FLEXRIG_VM=0 skips them, and says so.
if [ "${FLEXRIG_VM:-1}" = 0 ]; then
	echo "skip vm (FLEXRIG_VM=0)"
else
	sh tests/vm/run.sh "$B" >"$out" 2>&1
	grep -v '^vm: [0-9]* passed, [0-9]* failed$' "$out"
	p=$(sed -n 's/^vm: \([0-9]*\) passed, \([0-9]*\) failed$/\1/p' "$out")
	f=$(sed -n 's/^vm: \([0-9]*\) passed, \([0-9]*\) failed$/\2/p' "$out")
	if [ -z "$p" ]; then
		echo "FAIL vm (tests/vm/run.sh did not finish)"
		fail=$((fail + 1))
	else
		pass=$((pass + p))
		fail=$((fail + f))
	fi
fi

# The installed service on a whole Debian system with systemd as PID 1,
# under QEMU (tests/vm/systemd.sh), one line per check.  It needs the
# Debian mirror once, for debootstrap; a machine that cannot build the
# image fails here, loudly, rather than skip the only test of the unit.
if [ "${FLEXRIG_VM:-1}" = 0 ]; then
	echo "skip vm-systemd (FLEXRIG_VM=0)"
else
	sh tests/vm/systemd.sh "$B" >"$out" 2>&1
	grep -v '^vm-systemd: [0-9]* passed, [0-9]* failed$' "$out"
	p=$(sed -n 's/^vm-systemd: \([0-9]*\) passed, \([0-9]*\) failed$/\1/p' "$out")
	f=$(sed -n 's/^vm-systemd: \([0-9]*\) passed, \([0-9]*\) failed$/\2/p' "$out")
	if [ -z "$p" ]; then
		echo "FAIL vm-systemd (tests/vm/systemd.sh did not finish)"
		fail=$((fail + 1))
	else
		pass=$((pass + p))
		fail=$((fail + f))
	fi
fi
echo "check: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
