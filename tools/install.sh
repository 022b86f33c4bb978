#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# install.sh - `make install` and `make uninstall`: binaries, the systemd
# units (flexrigd, flexrig-web), sysusers.d / tmpfiles.d / udev files, /etc/flexrig/rig.yaml (the
# paper preset set up for the service) with the presets as examples, man
# pages and docs, the controller plugin header (INCLUDEDIR/flexrig/), the
# example plugins' sources (DOCDIR/examples/controllers/) and, built, in
# PLUGINDIR, the daemon's trusted plugin directory, which rig.yaml names
# beside /etc/flexrig/controllers.  Directories come from the environment (the Makefile
# passes them, and BINSRC, the directory of the built binaries); every
# path is prefixed with $DESTDIR.  Config files an
# administrator has changed are never overwritten or removed.
# Usage: tools/install.sh install|uninstall|rig-yaml FILE
set -eu
cd "$(dirname "$0")/.."
: "${DESTDIR:=}" "${PREFIX:=/usr/local}" "${SYSCONFDIR:=/etc}"
: "${BINDIR:=$PREFIX/bin}" "${MANDIR:=$PREFIX/share/man}" "${DOCDIR:=$PREFIX/share/doc/flexrig}"
: "${SYSTEMDLIB:=$PREFIX/lib}" "${BINSRC:=.}"
: "${UNITDIR:=$SYSTEMDLIB/systemd/system}" "${SYSUSERSDIR:=$SYSTEMDLIB/sysusers.d}"
: "${TMPFILESDIR:=$SYSTEMDLIB/tmpfiles.d}" "${UDEVRULESDIR:=$SYSTEMDLIB/udev/rules.d}"
: "${INCLUDEDIR:=$PREFIX/include}" "${PLUGINDIR:=$PREFIX/lib/flexrig/controllers}"
: "${PLUGINSRC:=build/examples/controllers}"
ETC=$SYSCONFDIR/flexrig
D=$DESTDIR
VERSION=$(cat VERSION)
MANPAGES="man1/flexrig.1 man5/flexrig.yaml.5 man8/flexrigd.8"

say() { echo "  $*"; }

# rig_yaml OUT: config/paper.yaml set up for the service: runs under the
# unit's StateDirectory, the socket in its RuntimeDirectory, the RT thread
# at SCHED_FIFO 80 (within the unit's LimitRTPRIO=90).  Checked by loading it.
rig_yaml() {
	{
		echo "# /etc/flexrig/rig.yaml - the rig flexrigd drives (flexrigd.service)."
		echo "# Installed from config/paper.yaml with the service's settings added"
		echo "# (loop.priority, output, daemon); edit the backend: section for the"
		echo "# real rig (docs/hal.md).  'flexrig check' this file after every edit."
		echo "#"
		sed -e '/^loop:[[:space:]]*$/a\
  priority: 80                        # SCHED_FIFO for the RT thread alone (LimitRTPRIO=90)\
  # cpu: 3                            # the RT thread alone on CPU 3 (docs/performance.md)' \
			config/paper.yaml
		cat <<-EOF

		# The service: runs go to the unit's StateDirectory, the socket
		# into its RuntimeDirectory (docs/service.md).
		output:
		  dir: /var/lib/flexrig/runs
		daemon:
		  socket_path: /run/flexrig/flexrigd.sock
		  group: flexrig                    # members may start, stop, reset
		  # the only places a client's control plugin may come from (root's)
		  plugin_dirs: "$PLUGINDIR:$ETC/controllers"
		EOF
	} >"$1"
	"$BINSRC/flexrig" check "$1" >"$1.check" || {
		cat "$1.check" >&2
		echo "install: the generated rig.yaml does not load" >&2
		exit 1
	}
	for want in 'dir: "*/var/lib/flexrig/runs' 'socket_path: "*/run/flexrig/flexrigd.sock' \
		'priority: 80' "plugin_dirs: \"$PLUGINDIR:$ETC/controllers\""; do
		grep -q "$want" "$1.check" || {
			echo "install: rig.yaml lost '$want' (has config/paper.yaml changed shape?)" >&2
			exit 1
		}
	done
	rm -f "$1.check"
}

# unit NAME: systemd/NAME.in with the paths filled in
unit() {
	sed -e "s|@BINDIR@|$BINDIR|g" -e "s|@SYSCONFDIR@|$SYSCONFDIR|g" "systemd/$1.in"
}

# A config file: installed if absent or unchanged; otherwise the new one
# goes beside it as FILE.new.
install_conf() {
	if [ -e "$2" ] && ! cmp -s "$1" "$2"; then
		install -m 644 "$1" "$2.new"
		say "kept $2 (yours differs); the new one is $2.new"
	else
		install -m 644 "$1" "$2"
	fi
}

do_install() {
	tmp=$(mktemp -d)
	trap 'rm -rf "$tmp"' EXIT
	rig_yaml "$tmp/rig.yaml"
	unit flexrigd.service >"$tmp/flexrigd.service"
	unit flexrig-web.service >"$tmp/flexrig-web.service"
	install -d "$D$BINDIR" "$D$UNITDIR" "$D$SYSUSERSDIR" "$D$TMPFILESDIR" "$D$UDEVRULESDIR" \
		"$D$ETC/examples" "$D$MANDIR/man1" "$D$MANDIR/man5" "$D$MANDIR/man8" "$D$DOCDIR" \
		"$D$INCLUDEDIR/flexrig" "$D$DOCDIR/examples/controllers" "$D$PLUGINDIR" "$D$ETC/controllers"
	install -m 755 "$BINSRC/flexrigd" "$BINSRC/flexrig" "$D$BINDIR/"
	install -m 644 include/flexrig/controller.h "$D$INCLUDEDIR/flexrig/"
	install -m 644 examples/controllers/*.c "$D$DOCDIR/examples/controllers/"
	for f in examples/controllers/*.c; do
		so=$(basename "$f" .c).so
		[ -f "$PLUGINSRC/$so" ] || { echo "install: no $PLUGINSRC/$so (make builds it)" >&2; exit 1; }
		install -m 644 "$PLUGINSRC/$so" "$D$PLUGINDIR/"
	done
	install -m 644 "$tmp/flexrigd.service" "$tmp/flexrig-web.service" "$D$UNITDIR/"
	install -m 644 systemd/flexrig.sysusers "$D$SYSUSERSDIR/flexrig.conf"
	install -m 644 systemd/flexrig.tmpfiles "$D$TMPFILESDIR/flexrig.conf"
	install -m 644 systemd/95-flexrig.rules "$D$UDEVRULESDIR/95-flexrig.rules"
	install_conf "$tmp/rig.yaml" "$D$ETC/rig.yaml"
	install -m 644 config/*.yaml "$D$ETC/examples/"
	# the .TH line carries the version as written in the tree (tests/meta/man.sh)
	for m in $MANPAGES; do
		install -m 644 "docs/man/${m#*/}" "$D$MANDIR/$m"
	done
	install -m 644 docs/*.md "$D$DOCDIR/"
	say "installed into ${D:-/}: $BINDIR/flexrigd, $BINDIR/flexrig, $UNITDIR/flexrigd.service, $ETC/rig.yaml"
	# on the live system, tell systemd and udev; into a DESTDIR, nothing runs
	if [ -z "$D" ] && [ -d /run/systemd/system ]; then
		systemd-sysusers "$SYSUSERSDIR/flexrig.conf"
		systemd-tmpfiles --create "$TMPFILESDIR/flexrig.conf"
		udevadm control --reload 2>/dev/null && udevadm trigger --subsystem-match=comedi || true
		systemctl daemon-reload
		say "user flexrig, tmpfiles and udev rules applied; 'systemctl enable --now flexrigd' starts it," \
			"'systemctl enable --now flexrig-web' its page and metrics"
	fi
}

# A file removed only if it is what install put there.
remove_conf() {
	if [ -e "$2" ] && ! cmp -s "$1" "$2"; then
		say "kept $2 (changed since install)"
	else
		rm -f "$2"
	fi
	rm -f "$2.new"
}

do_uninstall() {
	tmp=$(mktemp -d)
	trap 'rm -rf "$tmp"' EXIT
	rig_yaml "$tmp/rig.yaml"
	rm -f "$D$BINDIR/flexrigd" "$D$BINDIR/flexrig" "$D$UNITDIR/flexrigd.service" \
		"$D$UNITDIR/flexrig-web.service" "$D$SYSUSERSDIR/flexrig.conf" \
		"$D$TMPFILESDIR/flexrig.conf" "$D$UDEVRULESDIR/95-flexrig.rules"
	for m in $MANPAGES; do
		rm -f "$D$MANDIR/$m"
	done
	for f in config/*.yaml; do
		rm -f "$D$ETC/examples/$(basename "$f")"
	done
	for f in docs/*.md; do
		rm -f "$D$DOCDIR/$(basename "$f")"
	done
	rm -f "$D$INCLUDEDIR/flexrig/controller.h"
	for f in examples/controllers/*.c; do
		rm -f "$D$DOCDIR/examples/controllers/$(basename "$f")" \
			"$D$PLUGINDIR/$(basename "$f" .c).so"
	done
	rmdir "$D$INCLUDEDIR/flexrig" "$D$DOCDIR/examples/controllers" "$D$DOCDIR/examples" \
		"$D$PLUGINDIR" "$D$ETC/controllers" 2>/dev/null || true
	rmdir "$(dirname "$D$PLUGINDIR")" 2>/dev/null || true
	remove_conf "$tmp/rig.yaml" "$D$ETC/rig.yaml"
	rmdir "$D$ETC/examples" "$D$ETC" "$D$DOCDIR" 2>/dev/null || true
	say "removed flexrig from ${D:-/}; runs in /var/lib/flexrig and the user flexrig are left alone"
	if [ -z "$D" ] && [ -d /run/systemd/system ]; then
		systemctl daemon-reload
	fi
}

case "${1:-}" in
install) do_install ;;
uninstall) do_uninstall ;;
rig-yaml) rig_yaml "$2" ;;
*)
	echo "usage: tools/install.sh install|uninstall|rig-yaml FILE" >&2
	exit 64
	;;
esac
