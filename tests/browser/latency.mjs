#!/usr/bin/env node
// Operator-station latency bench: the page in headless Chromium drives `tandem run --device web`
// over loopback and measures each pose → guidance round trip (performance.now() in the page's
// device loop, window.tandem.stats.rtt). Target: p99 <= 5 ms.
//
//   node tests/browser/latency.mjs [--seconds 20] [--rate 90] [--fps 30] [--check]
//
// --fps is the page's desktop frame-rate cap (0: draw nothing, the loop alone); --check exits 1
// when p99 misses the target. The binary: $TANDEM_BIN, else $CARGO_TARGET_DIR/debug/tandem.
import os from 'node:os';
import path from 'node:path';
import { startTandem, waitExit, launch, until, tandemBin, scratch, ENV1 } from './lib.mjs';

const argv = process.argv.slice(2);
const opt = (name, dflt) => {
  const i = argv.indexOf(`--${name}`);
  return i >= 0 ? Number(argv[i + 1]) : dflt;
};
const SECONDS = opt('seconds', 20);
const RATE = opt('rate', 90);
const FPS = opt('fps', 30);
const CHECK = argv.includes('--check');
const TARGET_P99_MS = 5;

const dir = scratch('latency');
const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
  '--rate', String(RATE), '--coupling', 'none', '--duration', String(SECONDS + 30), '--record', path.join(dir, 'latency.mcap'), '--quiet']);
const b = await launch();
let s, version, rate;
try {
  const { page } = b;
  version = b.context.browser() ? b.context.browser().version() : 'chromium';
  await page.goto(`${t.url}?fps=${FPS}`);
  await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
  rate = await page.evaluate(() => window.tandem.trial.input_rate_hz);
  await page.click('#ready-button');
  await until(page, () => window.tandem.phase === 'running');
  const t0 = Date.now();
  await page.waitForTimeout(SECONDS * 1000);
  const elapsed = (Date.now() - t0) / 1000;
  await page.evaluate(() => window.tandem.reportRtt());
  await page.waitForTimeout(300);
  s = await page.evaluate(() => ({ stats: window.tandem.stats, phase: window.tandem.phase, last: window.tandem.lastSent }));
  s.elapsed = elapsed;
} finally {
  await b.close();
  t.kill();
  await waitExit(t, 30000).catch(() => t.proc.kill('SIGKILL'));
}

const r = s.stats.rtt;
const f = (x) => x.toFixed(2);
const load = os.loadavg().map((x) => x.toFixed(2)).join(' ');
console.log(`operator station latency: ${tandemBin()}`);
console.log(`  headless Chromium ${version}, loopback, poses at ${rate} Hz for ${SECONDS} s, page drawing at ${FPS > 0 ? `${FPS} fps` : 'no frames'}`);
console.log(`  cores: ${os.cpus().length}, load average: ${load}`);
console.log(`  poses sent ${s.stats.sent} (${(s.last.seq / (s.last.tNs / 1e9)).toFixed(1)} per second of session time), guidance received ${s.stats.received}, bad ${s.stats.badPackets}, page phase ${s.phase}`);
console.log(`  round trip pose → guidance, ms: n ${r.count}  p50 ${f(r.p50)}  p99 ${f(r.p99)}  max ${f(r.max)}`);
const iv = s.stats.interval;
if (iv) console.log(`  interval between poses sent, ms (nominal ${f(1000 / rate)}): p50 ${f(iv.p50)}  p99 ${f(iv.p99)}  max ${f(iv.max)}`);
const ok = r.count > 0 && r.p99 <= TARGET_P99_MS;
console.log(`  target p99 <= ${TARGET_P99_MS} ms: ${ok ? 'met' : 'MISSED'}`);
process.exit(CHECK && !ok ? 1 : 0);
