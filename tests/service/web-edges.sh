# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig web under odd HTTP and slow clients (tests/web/oddhttp.js, raw
# sockets): two Host headers, a local one first, are a 400 and no command;
# Content-Length beside Transfer-Encoding is a 400 and the connection is
# closed; 64 connections from one peer that send a header line every 20 s
# hold at most 16 slots (another peer is served at once) and are closed
# once their request has taken 10 s without arriving whole.
. tests/lib.sh

./flexrig web --help >/dev/null 2>&1 ||
	fail "flexrig web is not in this build (libmicrohttpd-dev and npm: tools/apt-packages.txt)"
S=$T/flexrigd.sock
wpid=
trap 'kill $wpid $dpid 2>/dev/null; rm -rf "$T"' EXIT
start_daemon config/paper.yaml --set loop.priority=80
./flexrig web --socket "$S" --listen 127.0.0.1:0 --allow-control >"$T/web.log" 2>&1 &
wpid=$!
wait_until 5 grep -q '^flexrig web: http://' "$T/web.log"
U=$(sed -n 's|^flexrig web: \(http://[^/]*/\).*|\1|p' "$T/web.log")
[ -n "$U" ] || fail "flexrig web did not start: $(cat "$T/web.log")"
port=${U##*:}
port=${port%/}
odd() { node tests/web/oddhttp.js "$@" >"$T/out" 2>&1 || fail "oddhttp: $(cat "$T/out")"; }
json='Content-Type: application/json\r\n'

# a command with the local Host first and another after it: refused, not run
expect_exit 0 ./flexrig start config/paper.yaml --socket "$S" --set loop.duration_s=30
odd raw "$U" "POST /api/stop HTTP/1.1\r\nHost: 127.0.0.1:$port\r\nHost: evil.example\r\n${json}Content-Length: 2\r\n\r\n{}"
jq -e '.status == 400 and .closed' "$T/out" >/dev/null || fail "two Host headers: $(cat "$T/out")"
grep -q 'more than one Host header' "$T/out" || fail "two Host headers, why: $(cat "$T/out")"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: running paper'

# Content-Length and Transfer-Encoding: 400, and the connection closed
odd raw "$U" "POST /api/stop HTTP/1.1\r\nHost: 127.0.0.1:$port\r\n${json}Content-Length: 2\r\nTransfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\n\r\n"
jq -e '.status == 400 and .closed' "$T/out" >/dev/null || fail "CL and TE: $(cat "$T/out")"
expect_exit 0 ./flexrig status --socket "$S"
expect_out '^flexrigd: running paper'
odd raw "$U" "GET / HTTP/1.1\r\nHost: 127.0.0.1:$port\r\nHost: 127.0.0.1:$port\r\n\r\n"
jq -e '.status == 400' "$T/out" >/dev/null || fail "GET with two Host headers: $(cat "$T/out")"
# one Host still works, and a whole command too
odd raw "$U" "GET / HTTP/1.1\r\nHost: 127.0.0.1:$port\r\n\r\n"
jq -e '.status == 200' "$T/out" >/dev/null || fail "GET /: $(cat "$T/out")"
odd raw "$U" "POST /api/stop HTTP/1.1\r\nHost: 127.0.0.1:$port\r\n${json}Content-Length: 2\r\n\r\n{}"
jq -e '.status == 200' "$T/out" >/dev/null || fail "a plain stop: $(cat "$T/out")"

# slow headers from one peer: it gets 16 slots, another peer is served, all 16 are cut by 10 s
odd slow "$U" 64
jq -e '.accepted <= 16 and .other == 200 and .other_ms < 3000 and .closed_by != null and
	.closed_by <= 14' "$T/out" >/dev/null || fail "slow clients: $(cat "$T/out")"
echo "web-edges: slow clients: $(cat "$T/out")"
exit 0
