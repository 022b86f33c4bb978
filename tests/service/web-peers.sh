# SPDX-License-Identifier: GPL-3.0-or-later
# flexrig web on loopback, where every client is the same peer (N7): 16
# half-sent requests kept open (reopened every 8 s, under the 10 s cut)
# do not starve the scrapes from that address: the oldest unfinished
# request is cut to make room, so all 40 scrapes of /metrics get a 200.
# And requests a reader could take for another: no Host, an empty Host
# and `Host :` are a 400; so is a folded header line (obs-fold, RFC 9112
# 5.2: a line that starts with a space or tab), of any header or of Host,
# with CRLF or bare LF, on HTTP/1.1 or 1.0, and the connection is closed
# (as is a first header line that starts with one).
. tests/lib.sh

./flexrig web --help >/dev/null 2>&1 ||
	fail "flexrig web is not in this build (libmicrohttpd-dev and npm: tools/apt-packages.txt)"
S=$T/flexrigd.sock
wpid=
trap 'kill $wpid $dpid 2>/dev/null; rm -rf "$T"' EXIT
start_daemon config/paper.yaml
./flexrig web --socket "$S" --listen 127.0.0.1:0 >"$T/web.log" 2>&1 &
wpid=$!
wait_until 5 grep -q '^flexrig web: http://' "$T/web.log"
U=$(sed -n 's|^flexrig web: \(http://[^/]*/\).*|\1|p' "$T/web.log")
[ -n "$U" ] || fail "flexrig web did not start: $(cat "$T/web.log")"
port=${U##*:}
port=${port%/}
odd() { node tests/web/oddhttp.js "$@" >"$T/out" 2>&1 || fail "oddhttp: $(cat "$T/out")"; }

nfail=0
for req in "GET / HTTP/1.1\r\n\r\n" "GET / HTTP/1.1\r\nHost:\r\n\r\n" \
	"GET / HTTP/1.1\r\nHost: \r\n\r\n" "GET / HTTP/1.1\r\nHost : 127.0.0.1:$port\r\n\r\n" \
	"GET / HTTP/1.0\r\n\r\n"; do
	odd raw "$U" "$req"
	jq -e '.status == 400' "$T/out" >/dev/null || {
		echo "FAIL: $req: $(cat "$T/out" | head -c 300)"
		nfail=$((nfail + 1))
	}
done
odd raw "$U" "GET / HTTP/1.1\r\nHost: 127.0.0.1:$port\r\n\r\n"
jq -e '.status == 200' "$T/out" >/dev/null || fail "a plain GET /: $(cat "$T/out")"

H="Host: 127.0.0.1:$port"
tab=$(printf '\t')
# answered REQ_JQ LABEL REQUEST...: each raw request's answer matches REQ_JQ
answered() {
	aw=$1 al=$2
	shift 2
	for req in "$@"; do
		odd raw "$U" "$req"
		jq -e "$aw" "$T/out" >/dev/null || {
			echo "FAIL: $al: $req: $(head -c 300 "$T/out")"
			nfail=$((nfail + 1))
		}
	done
}
answered '.status == 400 and .closed' folded \
	"GET /metrics HTTP/1.1\r\n$H\r\nX-A: a\r\n b\r\n\r\n" \
	"GET / HTTP/1.1\r\nX-A: a\r\n${tab}b c\r\n$H\r\n\r\n" \
	"GET / HTTP/1.1\r\nHost: 127.0.0.1:\r\n $port\r\n\r\n" \
	"GET / HTTP/1.1\r\nHost: evil.example\r\n x\r\n$H\r\n\r\n" \
	"GET / HTTP/1.1\r\n$H\r\n \r\n\r\n" \
	"GET / HTTP/1.1\n$H\nX-A: a\n b\n\n" \
	"GET / HTTP/1.1\r\n X-A: a\r\n$H\r\n\r\n" \
	"GET / HTTP/1.0\r\n$H\r\nX-A: a\r\n b\r\n\r\n"
# no fold: spaces and tabs inside and after values, an empty value, a
# cookie, bare LF
answered '.status == 200' "not folded" \
	"GET /metrics HTTP/1.1\r\n$H\r\nX-A: a b${tab} \r\nX-B:\r\nX-C:${tab}c\r\n\r\n" \
	"GET / HTTP/1.1\r\nCookie: a=1; b=2\r\nX-D: d\r\n$H\r\n\r\n" \
	"GET / HTTP/1.1\n$H\nX-A: a\n\n"

odd loris "$U" 16
jq -e '.ok == 40' "$T/out" >/dev/null || {
	echo "FAIL: scrapes beside 16 half-sent requests: $(cat "$T/out")"
	nfail=$((nfail + 1))
}
[ $nfail -eq 0 ] || fail "$nfail of the checks above"
echo "web-peers: $(cat "$T/out")"
