#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# gen-config-doc.sh - regenerate the key tables of docs/config.md from the
# loader's own table (`flexrig check --schema`), between the markers.
set -eu
cd "$(dirname "$0")/.."
tmp=$(mktemp)
./flexrig check --schema >"$tmp"
awk -v gen="$tmp" '
	/<!-- BEGIN cfg_schema_print -->/ { print; while ((getline l < gen) > 0) print l; skip = 1; next }
	/<!-- END cfg_schema_print -->/ { skip = 0 }
	!skip { print }
' docs/config.md >"$tmp.md"
mv "$tmp.md" docs/config.md
rm -f "$tmp"
