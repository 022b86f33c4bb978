// SPDX-License-Identifier: GPL-3.0-or-later
// oddhttp.js - HTTP as no browser sends it, for tests/service/web-edges.sh,
// over raw TCP sockets (Node's own client would not send these).
//   node tests/web/oddhttp.js raw URL TEXT
//     sends TEXT (\r\n written as such) and prints one JSON line:
//     {"status": N or null, "closed": true if the server closed the
//      connection within 3 s of its reply (or of the request), "reply": "..."}
//   node tests/web/oddhttp.js loris URL N
//     N half-sent requests from 127.0.0.1 kept open (reopened every 8 s)
//     while 40 scrapes of /metrics come from the same address: how many
//     got a 200 ({"scrapes": 40, "ok": K}).
//   node tests/web/oddhttp.js slow URL N
//     N connections from 127.0.0.1 that send a request line and then one
//     header line every 20 s, never finishing; after 2 s a GET / from
//     127.0.0.2 (another peer) must be answered.  Prints one JSON line:
//     {"accepted": connections still open after 2 s, "other": the other
//      peer's status, "other_ms": how long it took, "closed_by": seconds
//      until the server had closed every slow connection (or null)}
'use strict';
const net = require('net');

const [mode, url, arg] = process.argv.slice(2);
const u = new URL(url);
const port = Number(u.port);

function raw(text) {
  const s = net.connect({ host: u.hostname, port });
  let got = '';
  let replied = false;
  let done = false;
  const finish = (closed) => {
    if (done) return;
    done = true;
    const m = /^HTTP\/1\.[01] (\d{3})/.exec(got);
    console.log(JSON.stringify({ status: m ? Number(m[1]) : null, closed, reply: got.slice(0, 400) }));
    s.destroy();
    process.exit(0);
  };
  s.on('connect', () => s.write(text.replace(/\\r/g, '\r').replace(/\\n/g, '\n')));
  s.on('data', (d) => {
    got += d.toString('latin1');
    if (!replied) {
      replied = true;
      setTimeout(() => finish(false), 3000);
    }
  });
  s.on('end', () => finish(true));
  s.on('close', () => finish(true));
  s.on('error', () => finish(true));
  setTimeout(() => finish(false), 6000);
}

function slow(n) {
  const t0 = Date.now();
  const socks = [];
  let open = 0;
  let closedAt = null;
  for (let i = 0; i < n; i++) {
    const s = net.connect({ host: u.hostname, port, localAddress: '127.0.0.1' });
    s.alive = false;
    s.on('connect', () => {
      s.alive = true;
      open++;
      s.write('GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n');
      s.timer = setInterval(() => s.write(`X-Slow-${Date.now()}: 1\r\n`), 20000);
    });
    const gone = () => {
      if (s.timer) clearInterval(s.timer);
      if (s.alive) {
        s.alive = false;
        open--;
        if (open === 0 && closedAt === null) closedAt = (Date.now() - t0) / 1000;
      }
    };
    s.on('close', gone);
    s.on('error', gone);
    socks.push(s);
  }
  setTimeout(() => {
    const accepted = open;
    const t1 = Date.now();
    const o = net.connect({ host: u.hostname, port, localAddress: '127.0.0.2' });
    let got = '';
    let reported = false;
    const report = (status) => {
      if (reported) return;
      reported = true;
      const otherMs = Date.now() - t1;
      o.destroy();
      // wait up to 30 s more for the server to close every slow connection
      const wait = setInterval(() => {
        if (closedAt !== null || Date.now() - t0 > 32000) {
          clearInterval(wait);
          console.log(JSON.stringify({ accepted, other: status, other_ms: otherMs, closed_by: closedAt }));
          socks.forEach((s) => s.destroy());
          process.exit(0);
        }
      }, 200);
    };
    o.on('connect', () => o.write(`GET / HTTP/1.1\r\nHost: 127.0.0.1:${port}\r\nConnection: close\r\n\r\n`));
    o.on('data', (d) => {
      got += d.toString('latin1');
      const m = /^HTTP\/1\.[01] (\d{3})/.exec(got);
      if (m) report(Number(m[1]));
    });
    o.on('error', () => report(null));
    o.on('close', () => report(null));
    setTimeout(() => report(null), 10000);
  }, 2000);
}

// One GET of @path from 127.0.0.1, its status (null: refused or cut) to @done.
function get1(path, done)
{
	const s = net.connect({host : u.hostname, port, localAddress : '127.0.0.1'});
	let got = '';
	let fin = false;
	const end = (st) => {
		if (!fin) {
			fin = true;
			s.destroy();
			done(st);
		}
	};
	s.on('connect',
	     () => s.write(
		 `GET ${path} HTTP/1.1\r\nHost: 127.0.0.1:${port}\r\nConnection: close\r\n\r\n`));
	s.on('data', (d) => {
		got += d.toString('latin1');
		const m = /^HTTP\/1\.[01] (\d{3})/.exec(got);
		if (m)
			end(Number(m[1]));
	});
	s.on('error', () => end(null));
	s.on('close', () => end(null));
	setTimeout(() => end(null), 3000);
}

// loris URL N: N half-sent requests from 127.0.0.1, each reopened every 8 s
// (under the 10 s cut), while 40 scrapes of /metrics from the same address
// run one after another; prints {"scrapes": 40, "ok": how many got a 200}.
function loris(n)
{
	const open = () => {
		const s = net.connect({host : u.hostname, port, localAddress : '127.0.0.1'});
		s.on('connect', () => s.write('GET / HTTP/1.1\r\nHost: 127.0.0.1\r\n'));
		s.on('error', () => {});
		setTimeout(() => {
			s.destroy();
			open();
		}, 8000);
	};
	for (let i = 0; i < n; i++)
		open();
	let ok = 0;
	let i = 0;
	const next = () => {
		if (i === 40) {
			console.log(JSON.stringify({scrapes : 40, ok}));
			process.exit(0);
		}
		i++;
		get1('/metrics', (st) => {
			if (st === 200)
				ok++;
			setTimeout(next, 100);
		});
	};
	setTimeout(next, 500);
}

if (mode === 'raw') raw(arg);
else if (mode === 'slow') slow(Number(arg));
else if (mode === 'loris')
	loris(Number(arg));
else {
	console.error('usage: oddhttp.js raw URL TEXT | slow URL N | loris URL N');
	process.exit(2);
}
