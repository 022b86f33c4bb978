# SPDX-License-Identifier: GPL-3.0-or-later
# lib.sh - host side of the real-kernel tests: Debian's packaged kernel
# under QEMU with a busybox initramfs.  Sourced, not run.  Everything is
# built under $VM (BUILD_DIR/vm) and the kernel and base archive are cached
# there between runs.  Facts behind the choices: docs/hal.md, "What the
# VM relies on".
set -u
VM=${VM:-${B:-build}/vm}
# load order matters: insmod resolves no dependencies
VM_MODULES="kernel/drivers/comedi/comedi.ko kernel/drivers/comedi/drivers/comedi_test.ko
kernel/net/can/can.ko kernel/net/can/can-raw.ko kernel/drivers/net/can/dev/can-dev.ko
kernel/drivers/net/can/vcan.ko"

vm_log() { echo "vm: $*" >&2; }

# vm_kernel: $VM/kernel/{vmlinuz,modules/*.ko} for the current linux-image-amd64.
vm_kernel() {
	pkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
		awk '/Depends: linux-image-[0-9]/ { print $2; exit }')
	if [ -z "$pkg" ]; then
		apt-get update -q >/dev/null 2>&1 || true
		pkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
			awk '/Depends: linux-image-[0-9]/ { print $2; exit }')
	fi
	[ -n "$pkg" ] || { vm_log "cannot resolve linux-image-amd64 (apt-get update?)"; return 1; }
	if [ -s "$VM/kernel/$pkg.ok" ]; then
		return 0
	fi
	rm -rf "$VM/kernel" "$VM/dl"
	mkdir -p "$VM/dl" "$VM/kernel/modules"
	vm_log "fetching $pkg"
	(cd "$VM/dl" && apt-get download -q -o APT::Sandbox::User=root "$pkg" >/dev/null) || {
		vm_log "apt-get download $pkg failed"
		return 1
	}
	deb=$(ls "$VM"/dl/*.deb)
	ver=${pkg#linux-image-}
	x="$VM/dl/x"
	mkdir -p "$x"
	# only the kernel and the six modules: a full dpkg-deb -x is 400 MB
	set -- "./boot/vmlinuz-$ver"
	for m in $VM_MODULES; do
		set -- "$@" "./lib/modules/$ver/$m" "./lib/modules/$ver/$m.xz"
	done
	dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$x" "$@" 2>/dev/null
	[ -s "$x/boot/vmlinuz-$ver" ] || { vm_log "no vmlinuz in $deb"; return 1; }
	cp "$x/boot/vmlinuz-$ver" "$VM/kernel/vmlinuz"
	for m in $VM_MODULES; do
		f="$x/lib/modules/$ver/$m"
		[ -e "$f.xz" ] && xz -dc "$f.xz" >"$f"
		[ -s "$f" ] || { vm_log "no $m in $deb"; return 1; }
		cp "$f" "$VM/kernel/modules/"
	done
	rm -rf "$VM/dl"
	echo "$pkg" >"$VM/kernel/$pkg.ok"
}

# vm_base: $VM/base.cpio.gz with busybox, the modules and /dev/console.
vm_base() {
	if [ -s "$VM/base.cpio.gz" ] && [ "$VM/base.cpio.gz" -nt "$VM/kernel/vmlinuz" ] &&
		[ "$VM/base.cpio.gz" -nt tests/vm/lib.sh ]; then
		return 0
	fi
	r="$VM/base"
	rm -rf "$r"
	mkdir -p "$r/bin" "$r/sbin" "$r/dev" "$r/proc" "$r/sys" "$r/tmp" "$r/lib/modules" "$r/etc"
	cp /bin/busybox "$r/bin/busybox"
	# every applet but `busybox` itself, which would replace the binary with a loop
	for a in $(/bin/busybox --list); do
		[ "$a" = busybox ] || ln -sf busybox "$r/bin/$a"
	done
	mknod "$r/dev/console" c 5 1
	mknod "$r/dev/null" c 1 3
	cp "$VM"/kernel/modules/*.ko "$r/lib/modules/"
	(cd "$r" && find . | cpio -o -H newc --quiet | gzip -1) >"$VM/base.cpio.gz.tmp" &&
		mv "$VM/base.cpio.gz.tmp" "$VM/base.cpio.gz"
}

# vm_payload FILE...: $VM/payload.cpio.gz with the binaries, their shared
# libraries, the files named (paths kept, under /flexrig) and /init.
vm_payload() {
	p="$VM/payload"
	rm -rf "$p"
	mkdir -p "$p/flexrig"
	for f in "$@"; do
		mkdir -p "$p/flexrig/$(dirname "$f")"
		cp -L "$f" "$p/flexrig/$f"
	done
	# dynamic binaries: copy every library ldd names, and the loader
	for f in "$@"; do
		[ -x "$f" ] && head -c 4 "$f" | grep -q ELF || continue
		ldd "$f" 2>/dev/null | awk '{ for (i = 1; i <= NF; i++) if ($i ~ /^\//) print $i }'
	done | sort -u | while read -r lib; do
		mkdir -p "$p$(dirname "$lib")"
		cp -L "$lib" "$p$lib"
	done
	cp tests/vm/init "$p/init"
	chmod 755 "$p/init"
	(cd "$p" && find . | cpio -o -H newc --quiet | gzip -1) >"$VM/payload.cpio.gz"
	cat "$VM/base.cpio.gz" "$VM/payload.cpio.gz" >"$VM/initrd.gz"
}

# vm_boot LOG TIMEOUT_S APPEND: boot; the console goes to LOG.  Return: QEMU's status.
vm_boot() {
	accel=tcg
	[ -w /dev/kvm ] && accel=kvm
	timeout "$2" qemu-system-x86_64 -M pc -accel $accel \
		-m 512 -smp 2 -nographic -nic none -no-reboot \
		-kernel "$VM/kernel/vmlinuz" -initrd "$VM/initrd.gz" \
		-append "console=ttyS0 quiet panic=-1 $3" </dev/null >"$1" 2>&1
}

# vm_prepare FILE...: kernel, base and payload, ready to boot.
vm_prepare() {
	mkdir -p "$VM"
	vm_kernel && vm_base && vm_payload "$@"
}
