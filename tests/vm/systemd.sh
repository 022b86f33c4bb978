#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# systemd.sh - the installed service on a whole Debian system: a root
# file system made with debootstrap (cached under BUILD_DIR/vm/debian),
# booted as the initramfs of Debian's packaged kernel under QEMU with
# systemd as PID 1, comedi_test loaded at boot, and the package of `make
# deb` in it.  The guest (tests/vm/guest-systemd/run.sh, run by a test
# unit) installs both packages with `apt-get install ./flexrig_*.deb
# ./python3-flexrig_*.deb` (no network: the root file system holds their
# Depends already) and checks that flexrigd.service is enabled and not
# started, reaches READY, runs experiments, leaves the DACs at 0 V after
# kill -9 (ExecStopPost, read back through AO -> AI) and is restarted,
# that a stalled loop is killed by the watchdog, that flexrig-web.service
# serves the daemon's metrics; that an unprivileged member of group
# flexrig, against the service user's daemon, runs its own 0600 file, gets
# a run into its group-writable directory and nothing where it may not
# write, no byte of a file it cannot read, runs docs/python.md's snippet
# with the installed Python package, and builds a control plugin against
# the installed header that the service runs once root installs it (and
# not before); and that remove keeps /var/lib/flexrig and purge removes it.
# Prints "ok   vm-systemd/NAME" / "FAIL vm-systemd/NAME" lines and closes
# with "vm-systemd: N passed, N failed".  A machine that cannot build the
# image fails loudly as vm-systemd/prepare.  Facts behind the choices:
# docs/service.md, "What the full-system guest relies on".
# Usage: tests/vm/systemd.sh BUILD_DIR
B=${1:-build}
. tests/vm/lib.sh
SD=$VM/systemd
mkdir -p "$SD/bin"
# one run at a time in a tree: the image cache and $SD are shared
exec 9>"$VM/systemd.lock"
flock 9

prep_fail() {
	echo "FAIL vm-systemd/prepare: $*"
	echo "    (the full-system service test did not run: this machine could not build its image)"
	echo "vm-systemd: 0 passed, 1 failed"
	exit 1
}

# Debian packages of the shared libraries a binary needs: the guest gets
# them from the archive, as an installation would, not copied from here.
lib_packages() {
	for f in "$@"; do
		ldd "$f" | awk '{ for (i = 1; i <= NF; i++) if ($i ~ /^\//) print $i }'
	done | sort -u | while read -r lib; do
		dpkg -S "$lib" 2>/dev/null || dpkg -S "$(readlink -f "$lib")" 2>/dev/null
	done | sed 's/:.*//' | sort -u | tr '\n' ',' | sed 's/,$//'
}

# The package's Depends as debootstrap's list: each first alternative,
# without its version.
deb_depends() {
	dpkg-deb -f "$1" Depends | tr ',' '\n' | sed -e 's/|.*//' -e 's/(.*//' -e 's/:any//' -e 's/ //g' |
		grep . | sort -u | tr '\n' ',' | sed 's/,$//'
}

# $VM/debian.cpio.gz: a minimal bookworm with systemd, udev and what
# flexrig's package depends on, trimmed, /init = systemd.  Rebuilt when
# its package list (the package's Depends included) or the number in its
# key changes.
vm_debian() {
	cc -O2 -o "$SD/bin/comedi-peek" tests/vm/comedi_peek.c -lcomedi || return 1
	libs=$(lib_packages "$SD/bin/comedi-peek")
	# procps: /bin/kill, the unit's ExecReload (every real system has it);
	# gcc and libc6-dev: a member builds a control plugin against the
	# installed header (docs/controllers.md)
	pkgs="systemd,systemd-sysv,udev,dbus,kmod,procps,gcc,libc6-dev,$(deb_depends "$DEB"),$(deb_depends "$PYDEB"),$libs"
	key="rootfs 3: $pkgs" # bump the number when vm_debian changes
	if [ -s "$VM/debian.cpio.gz" ] && [ "$(cat "$VM/debian.key" 2>/dev/null)" = "$key" ]; then
		return 0
	fi
	mirror=$(sed -n 's/^URIs: *\([^ ]*\).*/\1/p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -1)
	[ -n "$mirror" ] || mirror=$(awk '$1 == "deb" && $3 == "bookworm" { print $2; exit }' /etc/apt/sources.list 2>/dev/null)
	[ -n "$mirror" ] || mirror=http://deb.debian.org/debian
	# a directory of its own: two test runs in one tree must not share it
	ROOT=$(mktemp -d "$VM/debian.XXXXXX")
	trap 'rm -rf "$ROOT"' EXIT
	vm_log "debootstrap bookworm from $mirror (once; cached in $VM/debian.cpio.gz)"
	chmod 755 "$ROOT"
	debootstrap --variant=minbase --include="$pkgs" bookworm "$ROOT" "$mirror" \
		>"$VM/debootstrap.log" 2>&1 || {
		tail -5 "$VM/debootstrap.log" >&2
		return 1
	}
	# trim what a test boot never reads: the archive halves
	rm -rf "$ROOT"/var/cache/apt/archives/*.deb "$ROOT"/var/lib/apt/lists/* \
		"$ROOT"/usr/share/doc "$ROOT"/usr/share/man "$ROOT"/usr/share/info \
		"$ROOT"/usr/share/locale "$ROOT"/usr/share/i18n "$ROOT"/usr/share/zoneinfo
	ln -sf /lib/systemd/systemd "$ROOT/init"
	ln -sf /lib/systemd/system/multi-user.target "$ROOT/etc/systemd/system/default.target"
	for u in getty@tty1.service serial-getty@ttyS0.service apt-daily.timer \
		apt-daily-upgrade.timer dpkg-db-backup.timer e2scrub_all.timer fstrim.timer \
		systemd-timesyncd.service; do
		ln -sf /dev/null "$ROOT/etc/systemd/system/$u"
	done
	echo flexrig-vm >"$ROOT/etc/hostname"
	: >"$ROOT/etc/machine-id"
	: >"$ROOT/etc/fstab"
	(cd "$ROOT" && find . | cpio -o -H newc --quiet | gzip -1) >"$ROOT.cpio.gz" &&
		mv "$ROOT.cpio.gz" "$VM/debian.cpio.gz" || return 1
	echo "$key" >"$VM/debian.key"
	# only the archive is kept: the tree's many *.d directories would be
	# read as make dependency files (the Makefile includes build/**/*.d)
	rm -rf "$ROOT"
}

# $SD/payload.cpio.gz: the package, the comedi modules (depmod'ed, loaded
# at boot), the test unit and its script.
vm_systemd_payload() {
	P=$SD/payload
	rm -rf "$P" "$SD/snip"
	mkdir -p "$P"
	ver=$(sed 's/^linux-image-//' "$VM"/kernel/*.ok)
	md=$P/usr/lib/modules/$ver/kernel/drivers/comedi
	mkdir -p "$md/drivers"
	cp "$VM/kernel/modules/comedi.ko" "$md/"
	cp "$VM/kernel/modules/comedi_test.ko" "$md/drivers/"
	# (it warns that modules.order and modules.builtin are missing: harmless)
	depmod -b "$P/usr" "$ver" 2>"$SD/depmod.log" || { cat "$SD/depmod.log" >&2; return 1; }
	mkdir -p "$P/etc/modules-load.d" "$P/etc/systemd/system/multi-user.target.wants" \
		"$P/flexrig-test"
	echo comedi_test >"$P/etc/modules-load.d/comedi_test.conf"
	cp tests/vm/guest-systemd/run.sh "$SD/bin/comedi-peek" "$DEB" "$PYDEB" "$P/flexrig-test/"
	# docs/python.md's first Python snippet, as tools/snippets.py extracts it
	python3 tools/snippets.py write "$SD/snip" docs/python.md || return 1
	py=$(awk -F'\t' '$1 ~ /\.py$/ && $3 == "" { print $1; exit }' "$SD/snip/index")
	[ -n "$py" ] || return 1
	cp "$SD/snip/$py" "$P/flexrig-test/python-snippet.py"
	awk -F'\t' -v f="$py" '$1 == f { print $2 }' "$SD/snip/index" >"$P/flexrig-test/python-snippet.where"
	cat >"$P/etc/systemd/system/flexrig-vmtest.service" <<-'EOF'
	[Unit]
	Description=flexrig full-system test
	After=multi-user.target
	SuccessAction=poweroff-force
	FailureAction=poweroff-force
	[Service]
	Type=simple
	ExecStart=/bin/sh /flexrig-test/run.sh
	StandardOutput=tty
	StandardError=tty
	TTYPath=/dev/ttyS0
	RuntimeMaxSec=840
	[Install]
	WantedBy=multi-user.target
	EOF
	ln -s /etc/systemd/system/flexrig-vmtest.service \
		"$P/etc/systemd/system/multi-user.target.wants/flexrig-vmtest.service"
	(cd "$P" && find . | cpio -o -H newc --quiet | gzip -1) >"$SD/payload.cpio.gz" || return 1
	cat "$VM/debian.cpio.gz" "$SD/payload.cpio.gz" >"$SD/initrd.gz"
}

t0=$(date +%s.%N)
mkdir -p "$VM"
vm_kernel || prep_fail "no kernel (see messages above)"
command -v debootstrap >/dev/null || prep_fail "no debootstrap (tools/apt-packages.txt)"
# the package (make deb reuses the last one when nothing changed)
make -s deb >"$SD/deb.log" 2>&1 || { cat "$SD/deb.log"; prep_fail "make deb failed"; }
DEB=$(ls "$B"/deb/flexrig_"$(cat VERSION)"_*.deb 2>/dev/null | head -1)
[ -s "$DEB" ] || prep_fail "make deb made no $B/deb/flexrig_$(cat VERSION)_*.deb"
PYDEB=$(ls "$B"/deb/python3-flexrig_"$(cat VERSION)"_all.deb 2>/dev/null | head -1)
[ -s "$PYDEB" ] || prep_fail "make deb made no $B/deb/python3-flexrig_$(cat VERSION)_all.deb"
vm_debian || prep_fail "debootstrap or packing the root file system failed ($VM/debootstrap.log)"
vm_systemd_payload || prep_fail "the payload failed"
t1=$(date +%s.%N)
log=$SD/console.log
accel=tcg
[ -w /dev/kvm ] && accel=kvm
boot() {
	timeout 900 qemu-system-x86_64 -M pc -accel $accel -m 2048 -smp 2 -nographic -nic none \
		-no-reboot -kernel "$VM/kernel/vmlinuz" -initrd "$SD/initrd.gz" \
		-append "console=ttyS0 quiet panic=-1 systemd.show_status=0" </dev/null >"$log" 2>&1
}
boot
code=$?
# Software emulation on a busy host can hang a guest in its own kernel
# (soft lockups before any test ran): that is the emulator, not flexrig,
# so such a boot is tried once more, and said so.  A guest that ran a
# test and then failed is never retried.
if ! tr -d '\r' <"$log" | grep -q '^VMTEST ' && tr -d '\r' <"$log" | grep -q 'soft lockup'; then
	echo "vm-systemd: note: the guest hung in its kernel before any test (soft lockup," \
		"QEMU exit $code); booting it once more"
	boot
	code=$?
fi
t2=$(date +%s.%N)

pass=$(tr -d '\r' <"$log" | grep -c '^VMTEST ok ')
fail=$(tr -d '\r' <"$log" | grep -c '^VMTEST FAIL ')
tr -d '\r' <"$log" | awk '
	/^VMTEST ok /   { print "ok   vm-systemd/" $3; next }
	/^VMTEST NOTE / { sub(/^VMTEST NOTE /, ""); print "vm-systemd: note: " $0; next }
	/^VMTEST FAIL / { sub(/^VMTEST FAIL /, ""); print "FAIL vm-systemd/" $0; show = 1; next }
	/^VMTEST /      { show = 0; next }
	show            { print "    " $0 }'
if ! tr -d '\r' <"$log" | grep -q '^VMTEST DONE'; then
	echo "FAIL vm-systemd/boot: no DONE line (QEMU exit $code); the console's last lines:"
	tr -d '\r' <"$log" | tail -25 | sed 's/^/    /'
	fail=$((fail + 1))
fi
tr -d '\r' <"$log" | sed -n 's/^VMTEST TIME /vm-systemd: /p'
awk -v a="$t0" -v b="$t1" -v c="$t2" 'BEGIN {
	printf "vm-systemd: prepared in %.1f s; QEMU ran %.1f s (boot, tests, power-off)\n", b - a, c - b }'
echo "vm-systemd: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
