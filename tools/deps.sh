#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# deps.sh - install the Debian packages listed in tools/apt-packages.txt that
# are missing.  As root it runs apt-get; otherwise it prints the exact command
# and fails.  Usage: tools/deps.sh [LIST]
set -eu
list=${1:-$(dirname "$0")/apt-packages.txt}
missing=""
# names that installed packages provide (NodeSource's nodejs provides npm):
# installing the real package of that name would conflict with its provider
provided=$(dpkg-query -W -f='${db:Status-Abbrev}|${Provides}\n' 2>/dev/null |
	sed -n 's/^ii *|//p' | tr ',' '\n' | sed -e 's/(.*//' -e 's/ //g')
for p in $(sed -e 's/#.*//' "$list"); do
	if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' &&
		! printf '%s\n' "$provided" | grep -qx "$p"; then
		missing="$missing $p"
	fi
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" -ne 0 ]; then
	echo "flexrig: missing Debian packages:$missing" >&2
	echo "flexrig: install them as root with:  apt-get install -y$missing" >&2
	exit 1
fi
echo "flexrig: installing missing packages:$missing"
export DEBIAN_FRONTEND=noninteractive
if ! apt-get install -y -q --no-install-recommends $missing; then
	apt-get update -q
	apt-get install -y -q --no-install-recommends $missing
fi
