# SPDX-License-Identifier: GPL-3.0-or-later
# The rooms' dependencies point one way (README.md, "Source layout"): each
# room's sources include headers of the rooms it may use and of no other.
# A new #include "room/..." across a forbidden edge fails here, naming
# the file, the line and the rule.
. tests/lib.sh

# room: the rooms its C files may include from (besides its own); every
# room may include include/, the public headers (the plugin ABI), which
# include nothing of the project
rules='config:include
model:config include
hal:config model include
daemon:config model hal include
analysis:config model hal include
cli:config model hal daemon analysis include
web:config model hal cli include'

echo "$rules" | while IFS=: read -r room may; do
	ls "$room"/*.c "$room"/*.h >/dev/null 2>&1 || { echo "no sources in $room/"; exit 1; }
	grep -Hn '^#include "[a-z]*/' "$room"/*.c "$room"/*.h |
		while IFS= read -r hit; do
			dep=$(printf '%s\n' "$hit" | sed 's/.*#include "\([a-z]*\)\/.*/\1/')
			[ "$dep" = "$room" ] && continue
			case " $may " in *" $dep "*) continue ;; esac
			echo "$hit: $room/ may not include $dep/ (it may use: ${may:-nothing})"
		done
done >"$T/violations"
# include/: system headers alone, so that a plugin builds against it out of tree
grep -Hn '^#include "' include/*/*.h >>"$T/violations"
[ -s "$T/violations" ] && { cat "$T/violations"; fail "include rules broken"; }

# every C source of the project lives in one of the rooms above (or tests/, tools/)
git ls-files '*.c' '*.h' 2>/dev/null | grep -Ev '^(config|model|hal|daemon|analysis|cli|web|include|examples|tests|tools)/' >"$T/stray"
[ -s "$T/stray" ] && { cat "$T/stray"; fail "C sources outside the rooms"; }

# the two mains are where the README says
[ -e daemon/flexrigd.c ] && [ -e cli/flexrig.c ] || fail "the mains moved: update README.md's Source layout"
echo "layout: include rules hold in $(echo "$rules" | wc -l) rooms"
exit 0
