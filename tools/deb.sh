#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# deb.sh - `make deb`: flexrig_VERSION_ARCH.deb and python3-flexrig_VERSION_all.deb
# with Debian's own tooling.
# The tree's files (as git lists them) are copied into BUILD_DIR/deb/src,
# keeping that copy's build/ from the last time so that only what changed
# is rebuilt; debian/changelog is written there from NEWS.md (whose newest
# entry must be VERSION's); dpkg-buildpackage -b -us -uc builds the
# packages (debian/rules runs the Makefile), and lintian must find no error
# and no warning in either.  They end up in BUILD_DIR/deb/.
# Usage: tools/deb.sh BUILD_DIR
set -eu
cd "$(dirname "$0")/.."
B=${1:-build}
V=$(cat VERSION)
OUT=$B/deb
SRC=$OUT/src/flexrig

# NEWS.md -> debian/changelog: "## VERSION (YYYY-MM-DD)" starts an entry,
# "- " a line of it (indented lines continue it)
changelog() {
	maint=$(sed -n 's/^Maintainer: *//p' debian/control)
	top=$(sed -n 's/^## \([^ ]*\) (.*/\1/p' NEWS.md | head -1)
	[ "$top" = "$V" ] || {
		echo "deb: NEWS.md's newest entry is '$top', VERSION says '$V': add an entry for $V" >&2
		return 1
	}
	awk -v maint="$maint" '
		# NEWS.md gives days only: versions of one day are a minute apart,
		# the newest latest (dpkg and lintian want each entry newer than the
		# one below it)
		function close_entry() {
			if (ver == "") return
			cmd = "date -u -R -d \"" date " 12:00 UTC " (n + 0) " minutes ago\" 2>/dev/null"
			cmd | getline rfc
			close(cmd)
			n++
			printf "\n -- %s  %s\n\n", maint, rfc
		}
		/^## / {
			close_entry()
			ver = $2
			date = $3
			gsub(/[()]/, "", date)
			printf "flexrig (%s) unstable; urgency=medium\n\n", ver
			next
		}
		ver != "" && /^- / { sub(/^- /, ""); printf "  * %s\n", $0; next }
		ver != "" && /^  [^ ]/ { sub(/^ +/, ""); printf "    %s\n", $0; next }
		END { close_entry() }' NEWS.md | wrap
}

# lines of an entry to 80 columns at most (lintian: debian-changelog-line-too-long),
# a wrapped item's lines indented under its text
wrap() {
	awk '
		length($0) <= 80 || !/^  [ *] / { print; next }
		{
			pre = substr($0, 1, 4); rest = substr($0, 5); w = 80 - 4
			while (length(rest) > w) {
				cut = w
				while (cut > 0 && substr(rest, cut + 1, 1) != " ") cut--
				if (cut == 0) break
				print pre substr(rest, 1, cut)
				rest = substr(rest, cut + 2); pre = "    "
			}
			print pre rest
		}'
}

# the tree's files
files() {
	if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
		git ls-files -co --exclude-standard
	else
		find . \( -path ./build -o -path './build-*' -o -path ./.git \) -prune -o -type f -print
	fi | while read -r f; do [ -f "$f" ] && echo "$f"; done
}

arch=$(dpkg-architecture -qDEB_HOST_ARCH)
deb=flexrig_${V}_$arch.deb
pydeb=python3-flexrig_${V}_all.deb
mkdir -p "$SRC"
# nothing changed since the last package (names, sizes, times): keep it
stamp=$(files | xargs stat -c '%n %s %Y' | md5sum | cut -d' ' -f1)
if [ -s "$OUT/$deb" ] && [ -s "$OUT/$pydeb" ] && [ "$(cat "$OUT/stamp" 2>/dev/null)" = "$stamp" ]; then
	echo "deb: $OUT/$deb and $OUT/$pydeb are up to date"
	exit 0
fi
rm -f "$OUT/stamp" "$OUT/src/$deb" "$OUT/$deb" "$OUT/src/$pydeb" "$OUT/$pydeb"
# the copy: every file but its build/, anew
find "$SRC" -mindepth 1 -maxdepth 1 ! -name build -exec rm -rf {} +
files | cpio -pdm --quiet "$SRC"
changelog >"$SRC/debian/changelog"
# a make above this one (make deb SANITIZE=1, -j) must not reach the package's
unset MAKEFLAGS MFLAGS MAKELEVEL
echo "deb: dpkg-buildpackage -b -us -uc in $SRC (log: $OUT/build.log)"
(cd "$SRC" && dpkg-buildpackage -b -us -uc -J2) >"$OUT/build.log" 2>&1 || {
	tail -30 "$OUT/build.log" >&2
	echo "deb: dpkg-buildpackage failed (the whole log: $OUT/build.log)" >&2
	exit 1
}
mv "$OUT/src/$deb" "$OUT/$deb"
mv "$OUT/src/$pydeb" "$OUT/$pydeb"
# lintian: no error, no warning; the notes it may give are overridden in
# debian/flexrig.lintian-overrides, each with its reason
lintian --fail-on error,warning --display-info "$OUT/$deb" "$OUT/$pydeb" >"$OUT/lintian.txt" 2>&1 || {
	cat "$OUT/lintian.txt" >&2
	echo "deb: lintian found errors or warnings in $OUT/$deb or $OUT/$pydeb" >&2
	exit 1
}
grep -v 'running with root privileges' "$OUT/lintian.txt" | sed 's/^/  lintian: /'
echo "$stamp" >"$OUT/stamp"
echo "deb: $OUT/$deb ($(dpkg-deb -f "$OUT/$deb" Version), Depends: $(dpkg-deb -f "$OUT/$deb" Depends))"
echo "deb: $OUT/$pydeb (Depends: $(dpkg-deb -f "$OUT/$pydeb" Depends))"
echo "deb: install both, from here: apt-get install ./$OUT/$deb ./$OUT/$pydeb"
