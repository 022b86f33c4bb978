#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# gen-columns.sh - regenerate run.csv's column table where it is copied:
# python/flexrig/columns.py (whole) and docs/hdf5.md (between the markers),
# from the one table, hal/runcols.c (`flexrig --columns python|markdown`).
# The unit tests fail while either differs from the table.
set -eu
cd "$(dirname "$0")/.."
tmp=$(mktemp)
./flexrig --columns python >"$tmp.py"
mv "$tmp.py" python/flexrig/columns.py
./flexrig --columns markdown >"$tmp"
awk -v gen="$tmp" '
	/<!-- BEGIN runcols_print -->/ { print; while ((getline l < gen) > 0) print l; skip = 1; next }
	/<!-- END runcols_print -->/ { skip = 0 }
	!skip { print }
' docs/hdf5.md >"$tmp.md"
mv "$tmp.md" docs/hdf5.md
rm -f "$tmp"
