// SPDX-License-Identifier: GPL-3.0-or-later
// sse.js - a minimal Server-Sent Events reader for the tests: calls
// onEvent(name, data) for every complete event on a GET of url.
'use strict';
const http = require('http');

function readEvents(url, onEvent, onEnd) {
  const req = http.get(url, { headers: { Accept: 'text/event-stream' } }, (res) => {
    if (res.statusCode !== 200) {
      onEnd(new Error(`${url}: HTTP ${res.statusCode}`));
      res.resume();
      return;
    }
    res.setEncoding('utf8');
    let buf = '';
    res.on('data', (chunk) => {
      buf += chunk;
      let i;
      while ((i = buf.indexOf('\n\n')) >= 0) {
        const block = buf.slice(0, i);
        buf = buf.slice(i + 2);
        let name = 'message';
        const data = [];
        for (const line of block.split('\n')) {
          if (line.startsWith('event: ')) name = line.slice(7);
          else if (line.startsWith('data: ')) data.push(line.slice(6));
        }
        if (data.length) onEvent(name, data.join('\n'));
      }
    });
    res.on('end', () => onEnd(null));
    res.on('error', (e) => onEnd(e));
  });
  req.on('error', (e) => onEnd(e));
  return req;
}

function getJson(url) {
  return new Promise((resolve, reject) => {
    http.get(url, (res) => {
      let s = '';
      res.setEncoding('utf8');
      res.on('data', (c) => { s += c; });
      res.on('end', () => {
        try { resolve({ status: res.statusCode, body: JSON.parse(s) }); } catch (e) { reject(e); }
      });
    }).on('error', reject);
  });
}

module.exports = { readEvents, getJson };
