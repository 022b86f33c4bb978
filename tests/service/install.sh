# SPDX-License-Identifier: GPL-3.0-or-later
# make install / uninstall into a DESTDIR: every file where it belongs;
# rig.yaml is the paper preset set up for the service and loads; both units
# (flexrigd, flexrig-web) pass `systemd-analyze verify` and rate at most
# 2.5 ("OK") in `systemd-analyze security --offline`; the man pages format
# without warnings, carry the version of the file VERSION (as both
# binaries' --version do) and flexrig(1) has every subcommand of `flexrig --help`;
# the controller plugin header, the example plugins' sources and, built,
# in the trusted plugin directory rig.yaml names: a plugin builds against
# the installed header alone and loads;
# uninstall removes everything but a config file that was changed.
. tests/lib.sh

R=$T/root
expect_exit 0 make -s install DESTDIR="$R" PREFIX=/usr
for f in usr/bin/flexrigd usr/bin/flexrig usr/lib/systemd/system/flexrigd.service \
	usr/lib/systemd/system/flexrig-web.service \
	usr/lib/sysusers.d/flexrig.conf usr/lib/tmpfiles.d/flexrig.conf \
	usr/lib/udev/rules.d/95-flexrig.rules etc/flexrig/rig.yaml \
	etc/flexrig/examples/paper.yaml usr/share/man/man1/flexrig.1 \
	usr/share/man/man5/flexrig.yaml.5 usr/share/man/man8/flexrigd.8 \
	usr/share/doc/flexrig/service.md usr/share/doc/flexrig/safety.md \
	usr/include/flexrig/controller.h usr/share/doc/flexrig/controllers.md \
	usr/share/doc/flexrig/examples/controllers/pd_strain.c \
	usr/share/doc/flexrig/examples/controllers/lqr.c \
	usr/lib/flexrig/controllers/pd_strain.so usr/lib/flexrig/controllers/lqr.so; do
	[ -f "$R/$f" ] || fail "make install did not install /$f"
done
[ -x "$R/usr/bin/flexrigd" ] || fail "flexrigd not executable"
grep -q '^ExecStart=/usr/bin/flexrigd -c /etc/flexrig/rig.yaml$' "$R/usr/lib/systemd/system/flexrigd.service" ||
	fail "ExecStart not filled in for PREFIX=/usr"
grep -q '^ExecStopPost=/usr/bin/flexrig safe /etc/flexrig/rig.yaml$' "$R/usr/lib/systemd/system/flexrigd.service" ||
	fail "ExecStopPost not filled in"
grep -q '^ExecStart=/usr/bin/flexrig web --listen ${FLEXRIG_WEB_LISTEN}$' \
	"$R/usr/lib/systemd/system/flexrig-web.service" || fail "flexrig-web ExecStart not filled in"

# one version: VERSION, both binaries, every man page's .TH line
v=$(cat VERSION)
[ "$("$R/usr/bin/flexrig" --version)" = "flexrig $v" ] || fail "flexrig --version: $("$R/usr/bin/flexrig" --version)"
[ "$("$R/usr/bin/flexrigd" --version)" = "flexrigd $v" ] || fail "flexrigd --version: $("$R/usr/bin/flexrigd" --version)"
for m in man1/flexrig.1 man5/flexrig.yaml.5 man8/flexrigd.8; do
	grep -q "^\.TH [A-Z.]* [158] [0-9]* \"flexrig $v\" " "$R/usr/share/man/$m" ||
		fail "$m: .TH does not carry version $v: $(grep '^\.TH' "$R/usr/share/man/$m")"
done

# rig.yaml: the paper preset, with the service's places
expect_exit 0 ./flexrig check "$R/etc/flexrig/rig.yaml"
expect_out '^name: "?paper'
expect_out 'dir: "/var/lib/flexrig/runs"'
expect_out 'socket_path: "/run/flexrig/flexrigd.sock"'
expect_out 'priority: 80'
expect_out 'plugin_dirs: "/usr/lib/flexrig/controllers:/etc/flexrig/controllers"'
[ -d "$R/etc/flexrig/controllers" ] || fail "no /etc/flexrig/controllers"
# a plugin from the installed example's source and header alone, as docs/controllers.md builds one
cc -shared -fPIC -O2 -Wall -Werror -I"$R/usr/include/flexrig" -o "$T/pd.so" \
	"$R/usr/share/doc/flexrig/examples/controllers/pd_strain.c" || fail "the installed example does not build"
expect_exit 0 ./flexrig check config/paper-pid.yaml --set control.type=plugin --set control.plugin.path="$T/pd.so"
expect_out '^# plugin: pd-strain, version 1.0, controller ABI 1'
./flexrig check config/paper.yaml | sed -n '/^rig:/,/^loop:/p' >"$T/paper.rig"
sed -n '/^rig:/,/^loop:/p' "$T/out" >"$T/installed.rig"
cmp -s "$T/paper.rig" "$T/installed.rig" || fail "installed rig: section differs from config/paper.yaml"

# the unit: verify (against the host's own units) and the exposure score
command -v systemd-analyze >/dev/null || fail "no systemd-analyze (tools/apt-packages.txt: systemd)"
mkdir -p "$T/units"
cp -r /lib/systemd/system/. "$T/units/"
cp "$R/usr/lib/systemd/system/flexrigd.service" "$R/usr/lib/systemd/system/flexrig-web.service" \
	"$T/units/"
V=$T/verify
mkdir -p "$V/usr/lib/systemd" "$V/usr/bin"
cp -r "$T/units" "$V/usr/lib/systemd/system"
cp "$R/usr/bin/flexrigd" "$R/usr/bin/flexrig" /bin/kill "$V/usr/bin/"
ln -s usr/bin "$V/bin" # merged /usr, for ExecReload's /bin/kill
for u in flexrigd flexrig-web; do
	systemd-analyze verify --man=no --root="$V" $u.service >"$T/out" 2>&1 ||
		fail "systemd-analyze verify $u: $(cat "$T/out")"
	[ ! -s "$T/out" ] || fail "systemd-analyze verify $u warns: $(cat "$T/out")"
	systemd-analyze security --offline=true --root="$V" --threshold=25 $u.service >"$T/out" 2>&1 ||
		fail "$u exposure above 2.5: $(tail -3 "$T/out")"
	grep -Eq "Overall exposure level for $u.service: [0-2]\.[0-9] OK" "$T/out" ||
		fail "$u exposure: $(tail -1 "$T/out")"
	# the scores are kept for docs/service.md and the report
	sed -n "s/.*Overall exposure level for $u.service: \([0-9.]*\).*/\1/p" "$T/out" \
		>"$1/exposure-$u.txt"
done
cp "$1/exposure-flexrigd.txt" "$1/exposure.txt"

# man pages: clean, and flexrig(1) covers every subcommand
for m in usr/share/man/man1/flexrig.1 usr/share/man/man5/flexrig.yaml.5 \
	usr/share/man/man8/flexrigd.8; do
	w=$(MANWIDTH=80 man --warnings -l "$R/$m" 2>&1 >/dev/null)
	[ -z "$w" ] || fail "$m: $w"
done
./flexrig --help | awk '/^commands:/ { on = 1; next } on && !NF { exit } on { print $1 }' >"$T/cmds"
[ "$(wc -l <"$T/cmds")" -ge 10 ] || fail "could not read the subcommand table"
while read -r c; do
	# roff spells a hyphen \-
	grep -qF ".SS \"$(echo "$c" | sed 's/-/\\-/g') " docs/man/flexrig.1 ||
		fail "flexrig(1) lacks the subcommand '$c'"
done <"$T/cmds"
./flexrig check --schema | sed -n 's/^### //p' | while read -r s; do
	[ "$s" = "Top level" ] && s=name
	grep -q "^\.B $s\$" docs/man/flexrig.yaml.5 || fail "flexrig.yaml(5) lacks the section '$s'"
done || exit 1

# install again over a changed rig.yaml: it is kept, the new one beside it
echo '# mine' >>"$R/etc/flexrig/rig.yaml"
expect_exit 0 make -s install DESTDIR="$R" PREFIX=/usr
expect_out 'kept .*/etc/flexrig/rig.yaml'
grep -q '^# mine$' "$R/etc/flexrig/rig.yaml" || fail "install overwrote a changed rig.yaml"
[ -f "$R/etc/flexrig/rig.yaml.new" ] || fail "no rig.yaml.new"

# uninstall: only the changed rig.yaml stays
expect_exit 0 make -s uninstall DESTDIR="$R" PREFIX=/usr
expect_out 'kept .*/etc/flexrig/rig.yaml'
left=$(cd "$R" && find . -type f | sort | tr '\n' ' ')
[ "$left" = "./etc/flexrig/rig.yaml " ] || fail "left behind: $left"
rm "$R/etc/flexrig/rig.yaml"

# the default PREFIX: /usr/local, config still in /etc
expect_exit 0 make -s install DESTDIR="$R"
[ -x "$R/usr/local/bin/flexrig" ] && [ -f "$R/usr/local/lib/systemd/system/flexrigd.service" ] &&
	[ -f "$R/etc/flexrig/rig.yaml" ] || fail "default PREFIX layout"
grep -q '^ExecStopPost=/usr/local/bin/flexrig safe /etc/flexrig/rig.yaml$' \
	"$R/usr/local/lib/systemd/system/flexrigd.service" || fail "ExecStopPost for /usr/local"
expect_exit 0 make -s uninstall DESTDIR="$R"
[ -z "$(cd "$R" && find . -type f)" ] || fail "uninstall left: $(cd "$R" && find . -type f)"
