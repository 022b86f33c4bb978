// SPDX-License-Identifier: GPL-3.0-or-later
// page.js - flexrig web's page in a real browser: Debian's Chromium,
// headless, driven by playwright-core (never a downloaded browser).
//   node tests/web/page.js    (everything from the environment, below)
// WEB_URL       a read-only `flexrig web`, serving flexrigd at SOCK
// CONTROL_URL   a second one, started with --allow-control --experiment config/paper.yaml
// SOCK          flexrigd's control socket
// RESTART       a shell command that starts flexrigd again on SOCK
// ART           where the screenshots, the exports and figures.json go
// TMP           scratch (the browser profile)
// Checks: the traces grow, rig and model traces are both drawn, the model
// and the observer error are gaps (null) for idle records, the status
// bar shows the running experiment, pause, the CSV and PNG exports, the
// disconnected state when flexrigd stops and the reconnection when it is
// back, and the page's own Start / Stop.  Nothing may be fetched from
// anywhere but flexrig web, and the page may log no error.
'use strict';
const { chromium } = require('playwright-core');
const { execFileSync, execSync } = require('child_process');
const fs = require('fs');
const path = require('path');

const env = (k) => {
  if (!process.env[k]) throw new Error(`page.js: ${k} is not set`);
  return process.env[k];
};
const WEB = env('WEB_URL'), CONTROL = env('CONTROL_URL'), SOCK = env('SOCK');
const ART = env('ART'), TMP = env('TMP'), RESTART = env('RESTART');
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const figures = {};
let step = 'start';
const say = (s) => { step = s; console.log(`page: ${s}`); };
const flexrig = (...a) => execFileSync('./flexrig', [...a, '--socket', SOCK], { encoding: 'utf8' });

async function waitFor(page, what, fn, arg, ms = 15000) {
  try {
    await page.waitForFunction(fn, arg, { timeout: ms, polling: 100 });
  } catch (e) {
    throw new Error(`${what}: not within ${ms} ms (status bar: ${await page.textContent('#status')}; banner: ${await page.textContent('#banner')})`);
  }
}

const text = (page, sel) => page.textContent(sel).then((s) => s.trim());

// The colours the plots use (web/src/app.js), and how many pixels of each
// a canvas holds, give or take antialiasing.
const COLOURS = { rig1: [0x1f, 0x5f, 0xbf], model1: [0x6f, 0xa8, 0xff], rig2: [0xc0, 0x39, 0x2b], model2: [0xff, 0x8c, 0x7a] };
async function colourCounts(page, plot) {
  return page.evaluate(([k, colours]) => {
    const c = window.flexrig.plots[k].u.ctx.canvas;
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    const out = {};
    for (const [name, [r, g, b]] of Object.entries(colours)) {
      let n = 0;
      for (let i = 0; i < d.length; i += 4)
        if (Math.abs(d[i] - r) + Math.abs(d[i + 1] - g) + Math.abs(d[i + 2] - b) < 50 && d[i + 3] > 200) n++;
      out[name] = n;
    }
    return out;
  }, [plot, COLOURS]);
}

async function onScreen(page) {
  return page.evaluate(() => {
    const d = window.flexrig.plots[0].u.data;
    const n = d[0].length;
    return { n, xmax: n ? d[0][n - 1] : null, records: window.flexrig.state.records };
  });
}

async function main() {
  const profile = fs.mkdtempSync(path.join(TMP, 'chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    viewport: { width: 1280, height: 860 },
    acceptDownloads: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  const problems = [];
  const watch = (page, base) => {
    page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
    page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
    page.on('request', (r) => {
      if (!r.url().startsWith(base) && !r.url().startsWith('blob:') && !r.url().startsWith('data:'))
        problems.push(`fetched from elsewhere: ${r.url()}`);
    });
  };
  try {
    const page = await context.newPage();
    watch(page, WEB);

    say('open the read-only page');
    await page.goto(WEB);
    await waitFor(page, 'connected to flexrigd', () => document.body.dataset.daemon === 'connected');
    await waitFor(page, 'status bar shows idle', () => document.getElementById('st-state').textContent === 'idle');
    if (!(await page.isHidden('#control'))) throw new Error('a read-only page shows Start / Stop');
    await page.selectOption('#win', '60'); // so the traces keep growing for the whole test

    say('idle at 0 V: the DAC plot has volts about 0 on its axis, no Kalman panel');
    await waitFor(page, 'records drawn', () => window.flexrig.plots[2].u.data[0].length > 20);
    const idle = await page.evaluate(() => {
	    const y = window.flexrig.plots[2].u.scales.y;
	    return {min : y.min, max : y.max, est : document.getElementById('plot-est').hidden};
    });
    if (!(idle.min < 0 && idle.min >= -2 && idle.max > 0 && idle.max <= 2))
	    throw new Error(`the DAC axis at 0 V spans ${idle.min} to ${idle.max} V, not about 0`);
    if (!idle.est)
	    throw new Error('a Kalman panel is shown with no estimator running');

    say('start an experiment with flexrig start');
    flexrig('start', 'config/paper.yaml', '--set', 'loop.duration_s=30');
    await waitFor(page, 'status bar shows the running experiment',
      () => document.getElementById('st-state').textContent === 'running' &&
        /^paper \(tick \d+ of 3000/.test(document.getElementById('st-exp').textContent));

    say('the traces grow');
    const a = await onScreen(page);
    await sleep(1500);
    const b = await onScreen(page);
    if (!(b.n >= a.n + 100 && b.xmax >= a.xmax + 1.2 && b.records >= a.records + 120))
      throw new Error(`traces did not grow in 1.5 s: ${JSON.stringify([a, b])}`);
    figures.points_growth_per_s = (b.n - a.n) / 1.5;

    say('the time axis is time into the experiment, not the daemon\'s uptime');
    const into = await page.evaluate(() => {
	    const s = window.flexrig.state.status, d = window.flexrig.plots[0].u.data[0];
	    return {x : d[d.length - 1], t : s.experiment.tick * s.period_s, first : d[0]};
    });
    if (!(Math.abs(into.x - into.t) < 1.0 && into.first < 0))
	    throw new Error(`the latest record is at ${into.x} s on the axis, the experiment at ${
		into.t} s (first at ${into.first})`);

    say('rig and model traces are both there');
    await sleep(1500); // the bang-bang has moved both hubs by now
    const spread = await page.evaluate(() => {
      const d = window.flexrig.plots[0].u.data, out = [];
      for (let s = 1; s <= 4; s++) {
        const v = Array.from(d[s]).filter(Number.isFinite);
        out.push({ n: v.length, range: Math.max(...v) - Math.min(...v) });
      }
      return out;
    });
    for (const [i, s] of spread.entries())
      if (s.n < 100 || !(s.range > 0.01))
        throw new Error(`hub-angle series ${i + 1} (${['θ1 rig', 'θ1 model', 'θ2 rig', 'θ2 model'][i]}) is flat or empty: ${JSON.stringify(s)}`);
    say('no model while no experiment ran: a gap, not 0');
    // the page opened on an idle daemon: the records before the start have
    // the rig's angles and no model, neither in the angles nor in the error
    const gap = await page.evaluate(() => {
      const a = window.flexrig.plots[0].u.data, e = window.flexrig.plots[3].u.data;
      let idle = 0, running = 0;
      for (let i = 0; i < a[0].length; i++) {
        if (a[2][i] === null && a[4][i] === null && e[1][i] === null && e[3][i] === null) {
          if (Number.isFinite(a[1][i]) && Number.isFinite(a[3][i])) idle++;
        } else if (Number.isFinite(a[2][i]) && Number.isFinite(e[1][i])) {
          running++;
        }
      }
      return { idle, running, n: a[0].length, first: [a[1][0], a[2][0], e[1][0]] };
    });
    if (gap.idle < 10 || gap.running < 100 || gap.idle + gap.running !== gap.n)
      throw new Error(`the model and the observer error should be null (a gap) for idle records and numbers while running: ${JSON.stringify(gap)}`);
    figures.model_gap = gap;
    const px = await colourCounts(page, 0);
    for (const [k, n] of Object.entries(px))
      if (n < 10) throw new Error(`the hub-angle plot has only ${n} pixels of the ${k} colour: ${JSON.stringify(px)}`);
    figures.hub_angle_pixels = px;

    say('the status bar');
    const bar = {
      state: await text(page, '#st-state'), exp: await text(page, '#st-exp'), tick: await text(page, '#st-tick'),
      p99: await text(page, '#st-p99'), overruns: await text(page, '#st-overruns'),
    };
    if (!/^\d+$/.test(bar.tick) || !/^\d+(\.\d)? µs$/.test(bar.p99) || !/^\d+$/.test(bar.overruns))
      throw new Error(`status bar: ${JSON.stringify(bar)}`);
    figures.status_bar = bar;

    say('frame rate at 100 Hz, 60 s window, 5 plots');
    const cdp = await context.newCDPSession(page);
    await cdp.send('Performance.enable');
    const task = async () => (await cdp.send('Performance.getMetrics')).metrics.find((m) => m.name === 'TaskDuration').value;
    await page.evaluate(() => window.flexrig.resetPerf());
    const t0 = await task();
    await sleep(3000);
    const perf = await page.evaluate(() => window.flexrig.perf());
    figures.browser = {
      fps: +perf.fps.toFixed(1), draws_per_s: +perf.renders_per_s.toFixed(1),
      draw_ms_per_frame: +perf.draw_ms_per_frame.toFixed(2), points_per_trace: (await onScreen(page)).n,
      main_thread_busy: +(((await task()) - t0) / perf.seconds).toFixed(3), records: perf.records, lost: perf.lost,
    };
    if (perf.renders_per_s < 10) throw new Error(`only ${perf.renders_per_s} redraws per second`);

    say('pause holds the traces, resume lets them go');
    await page.click('#pause');
    const p1 = await onScreen(page);
    await sleep(800);
    const p2 = await onScreen(page);
    if (p2.xmax !== p1.xmax || p2.records <= p1.records + 50 || (await text(page, '#conn')) !== 'paused')
      throw new Error(`pause: ${JSON.stringify([p1, p2])}`);

    say('CSV and PNG of what is on screen');
    let [dl] = await Promise.all([page.waitForEvent('download'), page.click('#csv')]);
    await dl.saveAs(path.join(ART, 'web-export.csv'));
    const csv = fs.readFileSync(path.join(ART, 'web-export.csv'), 'utf8').trim().split('\n');
    if (!csv[0].startsWith('time_s,theta1_rad,model_theta1_rad,') || csv.length - 1 !== p2.n ||
	csv[1].split(',').length !== 19 || !/^[-0-9.e]+,[-0-9.e]+,,/.test(csv[1]))
	    throw new Error(
		`CSV export: ${csv.length - 1} rows for ${p2.n} on screen, header ${csv[0]}`);
    [dl] = await Promise.all([page.waitForEvent('download'), page.click('#png')]);
    await dl.saveAs(path.join(ART, 'web-export.png'));
    const png = fs.readFileSync(path.join(ART, 'web-export.png'));
    if (png.length < 10000 || png.readUInt32BE(0) !== 0x89504e47)
      throw new Error(`PNG export: ${png.length} bytes`);
    await page.click('#pause');
    await sleep(500);
    const p3 = await onScreen(page);
    if (!(p3.xmax > p2.xmax)) throw new Error('resume did not move the traces on');

    await page.selectOption('#win', '10');
    await sleep(300);
    await page.screenshot({ path: path.join(ART, 'web.png') });

    say('stopping flexrigd shows the disconnected state');
    flexrig('shutdown');
    await waitFor(page, 'the page says flexrigd is gone',
      () => document.body.dataset.daemon === 'gone' &&
        !document.getElementById('banner').hidden &&
        document.getElementById('banner').textContent.includes('flexrigd is not running') &&
        document.getElementById('st-state').textContent === 'disconnected');
    await page.screenshot({ path: path.join(ART, 'web-disconnected.png') });

    say('flexrigd back: the page reconnects by itself');
    execSync(RESTART, { stdio: 'inherit' });
    await waitFor(page, 'reconnected', () => document.body.dataset.daemon === 'connected' &&
      document.getElementById('banner').hidden &&
      document.getElementById('st-state').textContent === 'idle');
    const r1 = await onScreen(page);
    await sleep(1000);
    const r2 = await onScreen(page);
    if (!(r2.records > r1.records + 50 && r2.xmax > r1.xmax && r2.xmax < 60))
      throw new Error(`after the restart: ${JSON.stringify([r1, r2])}`);

    say('with --allow-control the page starts and stops');
    const cpage = await context.newPage();
    watch(cpage, CONTROL);
    await cpage.goto(CONTROL);
    await waitFor(cpage, 'control page connected', () => document.body.dataset.daemon === 'connected' &&
      !document.getElementById('control').hidden && !document.getElementById('start').disabled);
    if ((await cpage.inputValue('#exp-select')) !== 'paper') throw new Error('no experiment to start');
    await cpage.click('#start');
    await waitFor(cpage, 'started from the page', () => document.getElementById('st-state').textContent === 'running');
    await cpage.click('#stop');
    await waitFor(cpage, 'stopped from the page', () => document.getElementById('st-state').textContent === 'idle' &&
      /last: paper: stopped/.test(document.getElementById('st-last').textContent));

    if (problems.length) throw new Error(problems.join('\n'));
    fs.writeFileSync(path.join(ART, 'web-figures.json'), JSON.stringify(figures, null, 2) + '\n');
    console.log(`page: ok ${JSON.stringify(figures)}`);
  } finally {
    await context.close();
  }
}

main().catch((e) => {
  console.error(`page: FAIL at "${step}": ${e.message}`);
  process.exit(1);
});
