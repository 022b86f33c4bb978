# SPDX-License-Identifier: GPL-3.0-or-later
# guest/lib.sh - functions shared by the guest scripts (busybox sh, inside the VM).
# Each check prints "VMTEST ok NAME" or "VMTEST FAIL NAME: why"; the host
# counts them.
cd /flexrig
ok() { echo "VMTEST ok $1"; }
bad() {
	n=$1
	shift
	echo "VMTEST FAIL $n: $*"
	[ -s /tmp/out ] && sed 's/^/    /' /tmp/out | tail -20
}
# col FILE NAME: the column number of NAME in run.csv's header
col() {
	grep -v '^#' "$1" | head -1 | tr ',' '\n' | grep -nx "$2" | cut -d: -f1
}
# json FILE KEY: a top-level string or number of summary.json (no jq here)
json() {
	tr -d '\n' <"$1" | sed -n "s/.*\"$2\": *\"\{0,1\}\([^\",}]*\).*/\1/p"
}
# wait_for FILE REGEX SECONDS
wait_for() {
	i=0
	while ! grep -Eq "$2" "$1" 2>/dev/null; do
		i=$((i + 1))
		[ "$i" -gt $(($3 * 10)) ] && return 1
		sleep 0.1
	done
}
