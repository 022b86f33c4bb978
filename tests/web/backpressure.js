// SPDX-License-Identifier: GPL-3.0-or-later
// backpressure.js - browser streams that stop reading cannot hurt anyone.
//   node tests/web/backpressure.js URL [--stalled N] [--seconds S]
// Opens N streams that send their request and never read another byte,
// and one stream that reads everything.  Passes if, while the stalled
// streams fill their buffers and are overtaken (flexrig web counts what
// each lost, /api/stats), the reader gets every loop tick with no gap and
// the page itself is still served at once.  Prints one JSON summary line.
'use strict';
const net = require('net');
const http = require('http');
const { readEvents, getJson } = require('./sse');

const args = process.argv.slice(2);
const base = new URL(args[0]);
const opt = (name, def) => {
  const i = args.indexOf(name);
  return i >= 0 ? Number(args[i + 1]) : def;
};
const nStalled = opt('--stalled', 8);
// A sanitizer build of flexrig web is several times slower: there the
// reading stream may itself fall behind, which says nothing about
// backpressure; the daemon-side checks still hold it to account.
const tolerateReaderLoss = args.includes('--tolerate-reader-loss');
const seconds = opt('--seconds', 20);
const fail = (msg) => {
  console.error(`backpressure: FAIL: ${msg}`);
  process.exit(1);
};
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

function stall() {
  return new Promise((resolve, reject) => {
    const s = net.connect(Number(base.port), base.hostname, () => {
      s.write(`GET /api/stream HTTP/1.1\r\nHost: ${base.host}\r\nAccept: text/event-stream\r\n\r\n`);
      s.pause(); // and never resume: the kernel's buffers fill, then flexrig web's
      resolve(s);
    });
    s.on('error', reject);
  });
}

function timeGet(path) {
  const t0 = Date.now();
  return new Promise((resolve, reject) => {
    http.get(new URL(path, base), (res) => {
      res.resume();
      res.on('end', () => resolve({ status: res.statusCode, ms: Date.now() - t0 }));
    }).on('error', reject);
  });
}

(async () => {
  // the reader: every record, in order
  const got = { recs: 0, gaps: 0, lostEvents: 0, last: -1, first: -1 };
  let ended = null;
  readEvents(new URL('api/stream', base), (name, data) => {
    if (name === 'lost') got.lostEvents++;
    if (name !== 'rec') return;
    const t = JSON.parse(data).loop_tick;
    if (got.last >= 0 && t !== got.last + 1) got.gaps++;
    if (got.first < 0) got.first = t;
    got.last = t;
    got.recs++;
  }, (e) => { ended = e || new Error('the stream ended'); });

  const stalled = [];
  for (let i = 0; i < nStalled; i++) stalled.push(await stall());
  await sleep(500);

  // until flexrig web has dropped records for every stalled stream
  const t0 = Date.now();
  let stats, slowest = [];
  for (;;) {
    stats = (await getJson(new URL('api/stats', base))).body;
    const streams = stats.streams.filter((s) => s.peer);
    slowest = streams.filter((s) => s.lost > 0);
    if (slowest.length >= nStalled) break;
    if (Date.now() - t0 > seconds * 1000)
      fail(`after ${seconds} s only ${slowest.length} of ${nStalled} stalled streams lost records: ${JSON.stringify(streams)}`);
    if (ended) fail(`the reading stream ended: ${ended.message}`);
    await sleep(500);
  }
  const page = await timeGet('/');
  const recs0 = got.recs;
  await sleep(1000); // the reader still gets a full second's worth
  const perSecond = got.recs - recs0;

  if (ended) fail(`the reading stream ended: ${ended.message}`);
  if (got.gaps && !tolerateReaderLoss) fail(`the reader saw ${got.gaps} gaps in loop_tick`);
  if (got.lostEvents && !tolerateReaderLoss) fail('the reader itself was told it lost records');
  if (page.status !== 200 || page.ms > 1000) fail(`GET / took ${page.ms} ms (HTTP ${page.status})`);
  if (stats.daemon.upstream_lost) fail(`flexrigd dropped ${stats.daemon.upstream_lost} records for flexrig web`);
  if (perSecond < (tolerateReaderLoss ? 20 : 80)) fail(`the reader got ${perSecond} records in the last second`);
  for (const s of stalled) s.destroy();
  console.log(JSON.stringify({
    stalled: nStalled,
    stalled_lost: slowest.map((s) => s.lost),
    seconds_until_all_lost: (Date.now() - t0 - 1000) / 1000,
    reader_records: got.recs, reader_gaps: got.gaps, reader_per_s: perSecond,
    page_ms: page.ms, streams_lost_total: stats.streams_lost,
  }));
  process.exit(0);
})().catch((e) => fail(e.stack || String(e)));
