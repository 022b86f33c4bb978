// SPDX-License-Identifier: GPL-3.0-or-later
// http.js - one HTTP request for the shell tests; prints "STATUS BODY".
//   node tests/web/http.js METHOD URL [-H 'Name: value']... [-d BODY]
// Node's own client, so that the test needs no curl; -H Host: ... sets
// the Host header as a browser on another name would.
'use strict';
const http = require('http');

const [method, url, ...rest] = process.argv.slice(2);
const headers = {};
let body = null;
for (let i = 0; i < rest.length; i += 2) {
  if (rest[i] === '-H') {
    const c = rest[i + 1].indexOf(':');
    headers[rest[i + 1].slice(0, c).trim()] = rest[i + 1].slice(c + 1).trim();
  } else if (rest[i] === '-d') {
    body = rest[i + 1];
  }
}
if (body !== null) headers['Content-Length'] = Buffer.byteLength(body);
const req = http.request(url, { method, headers }, (res) => {
  let s = '';
  res.setEncoding('utf8');
  res.on('data', (c) => { s += c; });
  res.on('end', () => { console.log(`${res.statusCode} ${s}`); });
});
req.on('error', (e) => { console.log(`000 ${e.message}`); process.exit(2); });
req.setTimeout(10000, () => req.destroy(new Error('timed out')));
if (body !== null) req.write(body);
req.end();
