# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig safe / probe / can-rig on a machine without the hardware: what
# they say and how they exit.  The real devices are tested in the VM
# (tests/vm/); this is the part that needs none.
. tests/lib.sh

expect_exit 0 ./flexrig safe config/paper.yaml
expect_out 'backend sim drives no hardware; nothing to do'
expect_exit 78 ./flexrig safe "$T/no-such.yaml"
expect_exit 64 ./flexrig safe a.yaml b.yaml
expect_exit 1 ./flexrig safe config/paper.yaml --set backend.type=comedi \
	--set backend.comedi.device="$T/no-comedi"
expect_out "cannot open $T/no-comedi"
expect_exit 1 ./flexrig probe "$T/no-comedi"
expect_exit 64 ./flexrig probe --frobnicate
expect_exit 64 ./flexrig can-rig
expect_exit 64 ./flexrig can-rig config/paper.yaml --fault sometimes
# a CAN layout whose value runs past the 8 data bytes is a config error
expect_exit 78 ./flexrig run config/paper.yaml --set backend.type=can \
	--set backend.can.encoders.1.byte=6 --out "$T/r"
expect_out 'backend.can.encoders\[1\]: byte 6 \+ 4 bytes'
expect_exit 78 ./flexrig can-rig config/paper.yaml --set backend.can.dac.0.id=385
expect_out 'sensor and command frames need their own IDs'
