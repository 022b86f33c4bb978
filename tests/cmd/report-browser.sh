# SPDX-License-Identifier: GPL-3.0-or-later
# report.html in headless Chromium: the page renders without errors, every
# figure loads (naturalWidth > 0) and the screenshot is not blank.  The
# screenshot is kept as build/test-artifacts/report.png.
. tests/lib.sh

command -v chromium >/dev/null || fail "chromium is not installed (tools/apt-packages.txt)"
command -v identify >/dev/null || fail "ImageMagick's identify is not installed"
art=build/test-artifacts
mkdir -p "$art"

expect_exit 0 ./flexrig run config/paper.yaml --out "$T/run" --quiet
expect_exit 0 ./flexrig report "$T/run" --quiet

browse() {
	# root needs --no-sandbox; nothing may reach the network; a fresh profile each time
	tag=$1
	shift
	timeout 60 chromium --headless --no-sandbox --disable-gpu --disable-background-networking \
		--disable-component-update --disable-sync --no-first-run \
		--disable-default-apps --disable-extensions --user-data-dir="$T/profile-$tag" "$@"
}

# A copy of the page with a probe appended: once everything has loaded it
# writes what it found into the DOM, which --dump-dom then prints.
sed 's|</body>|<script>window.addEventListener("load", function () {\
var im = document.images, ok = 0;\
for (var i = 0; i < im.length; i++) if (im[i].complete \&\& im[i].naturalWidth > 0) ok++;\
document.body.setAttribute("data-probe", "images " + im.length + " loaded " + ok);\
});</script></body>|' "$T/run/report.html" >"$T/probe.html"
grep -q 'data-probe' "$T/probe.html" || fail "could not add the probe"
browse 1 --virtual-time-budget=10000 --dump-dom "file://$T/probe.html" >"$T/dom.html" 2>"$T/chromium.err" ||
	fail "chromium --dump-dom failed: $(tail -5 "$T/chromium.err")"
grep -q 'data-probe="images 5 loaded 5"' "$T/dom.html" ||
	fail "figures did not load: $(grep -o 'data-probe="[^"]*"' "$T/dom.html" || echo 'no probe result')"
grep -q 'Table 2: settling time' "$T/dom.html" || fail "the rendered page lost its tables"

browse 2 --window-size=1200,4000 --hide-scrollbars --screenshot="$art/report.png" \
	"file://$T/run/report.html" >/dev/null 2>"$T/chromium.err" ||
	fail "chromium --screenshot failed: $(tail -5 "$T/chromium.err")"
[ -s "$art/report.png" ] || fail "no screenshot"
size=$(identify -format '%w %h' "$art/report.png")
[ "$size" = "1200 4000" ] || fail "screenshot is $size"
# a blank page has one or two colours; text, tables and five plots have hundreds
colours=$(identify -format '%k' "$art/report.png")
[ "$colours" -gt 200 ] || fail "screenshot has only $colours colours: blank?"
# the figures are where the page puts them: the lower half is not empty either
convert "$art/report.png" -crop 1200x2000+0+2000 +repage "$T/lower.png"
lower=$(identify -format '%k' "$T/lower.png")
[ "$lower" -gt 100 ] || fail "lower half of the screenshot has only $lower colours"
echo "screenshot: $art/report.png ($size, $colours colours)"
