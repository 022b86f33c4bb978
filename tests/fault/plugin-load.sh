#!/bin/sh
# SPDX-License-Identifier: GPL-3.0-or-later
# A control plugin that cannot be used is a config error, found before
# anything moves: exit 78 from flexrig check and flexrig run alike, and a
# message that names the plugin and the cause, for a descriptor of
# another ABI version, a missing descriptor symbol, a descriptor without
# a step, an init that fails, a parameter it does not take or cannot
# read, a file that is not a shared object, a directory, a missing file.
# No run directory is left with a run in it.
. tests/lib.sh

plugin_cc "$T/ok.so" tests/plugins/misbehave.c
plugin_cc "$T/abi.so" tests/plugins/misbehave.c -DABI=99
plugin_cc "$T/nosym.so" tests/plugins/misbehave.c -DNO_DESCRIPTOR
plugin_cc "$T/nostep.so" tests/plugins/misbehave.c -DNO_STEP
printf 'not an ELF file\n' >"$T/text.so"
mkdir "$T/dir.so"

# refused FILE PARAMS REGEX: both commands, exit 78, the message
refused() {
	for cmd in check run; do
		out=
		[ $cmd = run ] && out="--out $T/run"
		expect_exit 78 ./flexrig $cmd config/paper-pid.yaml --set control.type=plugin \
			--set control.plugin.path="$1" --set control.plugin.params="$2" $out
		expect_out "$3"
		[ ! -e "$T/run/run.csv" ] || fail "$cmd $1: a run.csv was written"
	done
}
refused "$T/abi.so" '{}' \
	"control.plugin.path: plugin $T/abi.so: built for controller ABI 99; this flexrig speaks ABI 1"
refused "$T/nosym.so" '{}' \
	"control.plugin.path: plugin $T/nosym.so: no symbol flexrig_controller"
refused "$T/nostep.so" '{}' \
	"control.plugin.path: plugin $T/nostep.so: its descriptor has no step function"
refused "$T/ok.so" '{mode: fail}' \
	"control.plugin: plugin misbehave \\($T/ok.so\\): its init failed: mode fail: refused on purpose"
refused "$T/ok.so" '{mode: ok, after: 1}' \
	"control.plugin.params.after: plugin misbehave takes no parameter of that name"
refused "$T/ok.so" '{after_s: soon}' \
	"its init failed: params.after_s: expected a finite number, got 'soon'"
refused "$T/text.so" '{}' "control.plugin.path: plugin $T/text.so: cannot load it: "
refused "$T/dir.so" '{}' "control.plugin.path: plugin $T/dir.so: $T/dir.so: not a regular file"
refused "$T/none.so" '{}' "control.plugin.path: plugin $T/none.so: $T/none.so: No such file"
# the key's own checks: a path is needed, params is a mapping of scalars
expect_exit 78 ./flexrig check config/paper-pid.yaml --set control.type=plugin
expect_out 'control.plugin.path: control.type plugin needs the plugin'
expect_exit 78 ./flexrig check config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$T/ok.so" --set 'control.plugin.params=[1, 2]'
expect_out 'control.plugin.params.*: expected a mapping of names to values, got a sequence'
expect_exit 78 ./flexrig check config/paper-pid.yaml --set control.type=plugin \
	--set control.plugin.path="$T/ok.so" --set 'control.plugin.params={mode: {a: 1}}'
expect_out 'control.plugin.params.*mode: expected a scalar, got a mapping'
# and in the file, with its position
sed -e 's/^  type: pid/  type: plugin/' -e "s|^control:|control:\\n  plugin: {path: $T/ok.so, params: {mode: ok, mode: nan}}|" \
	config/paper-pid.yaml >"$T/dup.yaml"
expect_exit 78 ./flexrig check "$T/dup.yaml"
expect_out "dup.yaml:[0-9]+:[0-9]+: control.plugin.params.mode: duplicate parameter"
echo "plugin-load: 9 unusable plugins refused by check and run, 4 bad params keys"
exit 0
