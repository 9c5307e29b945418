// Shared helpers of the operator-station browser tests: start the real `tandem` binary,
// launch Debian's Chromium through playwright-core, drive the page.
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const HERE = path.dirname(fileURLToPath(import.meta.url));
export const REPO = path.resolve(HERE, '..', '..');
export const ENV1 = path.join(REPO, 'experiments', 'scenes', 'env1.toml');
export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';

/** The binary under test: $TANDEM_BIN, else $CARGO_TARGET_DIR/debug/tandem. */
export function tandemBin() {
  if (process.env.TANDEM_BIN) return process.env.TANDEM_BIN;
  const target = process.env.CARGO_TARGET_DIR || '/var/tmp/tandem-target';
  return path.join(target, 'debug', 'tandem');
}

/** A fresh scratch folder for one test (kept when TANDEM_KEEP_OUT is set). */
export function scratch(name) {
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), `tandem-browser-${name}-`));
  if (!process.env.TANDEM_KEEP_OUT) process.on('exit', () => fs.rmSync(dir, { recursive: true, force: true }));
  return dir;
}

/**
 * Starts `tandem ARGS…` and waits for its `operator station: http://…/` line on stderr.
 * Returns { url, proc, out(), err(), exit: Promise<{code, signal}>, kill() }.
 */
export async function startTandem(args, { timeoutMs = 120000, cwd = REPO } = {}) {
  const proc = spawn(tandemBin(), args, { cwd, stdio: ['pipe', 'pipe', 'pipe'] });
  let out = '', err = '';
  proc.stdout.on('data', (d) => { out += d; });
  const exit = new Promise((resolve) => proc.on('exit', (code, signal) => resolve({ code, signal })));
  const url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no "operator station:" line within ${timeoutMs} ms; stderr:\n${err}`)), timeoutMs);
    proc.stderr.on('data', (d) => {
      err += d;
      const m = /operator station: (http:\/\/[^\s]+)/.exec(err);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    proc.on('error', (e) => { clearTimeout(timer); reject(e); });
    exit.then(({ code }) => { clearTimeout(timer); reject(new Error(`tandem exited (${code}) before listening; stderr:\n${err}`)); });
  });
  const kill = () => { if (proc.exitCode === null && proc.signalCode === null) proc.kill('SIGINT'); };
  const pageUrl = process.env.TANDEM_PAGE_FROM ? await pageFromDisk(url, path.resolve(REPO, process.env.TANDEM_PAGE_FROM)) : url;
  process.on('exit', () => { if (proc.exitCode === null) proc.kill('SIGKILL'); });
  return { url: pageUrl, stationUrl: url, proc, exit, kill, out: () => out, err: () => err };
}

/**
 * Development aid: TANDEM_PAGE_FROM=crates/tandem-device/web serves the page's files from disk
 * instead of the copy embedded in the binary (which changes only when it is rebuilt), and
 * passes /ws through to the binary. Returns the proxy's URL.
 */
async function pageFromDisk(stationUrl, root) {
  const http = await import('node:http');
  const net = await import('node:net');
  const target = new URL(stationUrl);
  const types = { '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css', '.svg': 'image/svg+xml', '.png': 'image/png' };
  const server = http.createServer((req, res) => {
    const u = new URL(req.url, 'http://x');
    const rel = u.pathname === '/' ? 'index.html' : decodeURIComponent(u.pathname.slice(1));
    const file = path.join(root, rel);
    if (!file.startsWith(root) || !fs.existsSync(file) || fs.statSync(file).isDirectory()) { res.writeHead(404); res.end(); return; }
    res.writeHead(200, { 'content-type': types[path.extname(file)] || 'application/octet-stream', 'cache-control': 'no-store' });
    res.end(fs.readFileSync(file));
  });
  server.on('upgrade', (req, socket, head) => {
    const up = net.connect(Number(target.port), target.hostname, () => {
      const lines = [`${req.method} ${req.url} HTTP/1.1`];
      for (let i = 0; i < req.rawHeaders.length; i += 2) lines.push(`${req.rawHeaders[i]}: ${req.rawHeaders[i + 1]}`);
      up.write(lines.join('\r\n') + '\r\n\r\n');
      if (head && head.length) up.write(head);
      up.pipe(socket);
      socket.pipe(up);
    });
    up.setNoDelay(true);
    socket.setNoDelay(true);
    const end = () => { up.destroy(); socket.destroy(); };
    up.on('error', end); socket.on('error', end); up.on('close', end); socket.on('close', end);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  server.unref();
  return `http://127.0.0.1:${server.address().port}/`;
}

/** Waits for a process's exit at most `ms`; rejects with its output otherwise. */
export async function waitExit(t, ms) {
  let timer;
  const timeout = new Promise((_, reject) => {
    timer = setTimeout(() => reject(new Error(`tandem still running after ${ms} ms\nstdout:\n${t.out()}\nstderr:\n${t.err()}`)), ms);
  });
  try { return await Promise.race([t.exit, timeout]); } finally { clearTimeout(timer); }
}

/** Runs `tandem ARGS…` to completion: { code, stdout, stderr }. */
export function tandem(args) {
  const r = spawnSync(tandemBin(), args, { cwd: REPO, encoding: 'utf8', maxBuffer: 64 << 20 });
  return { code: r.status, stdout: r.stdout || '', stderr: r.stderr || '', error: r.error };
}

export const CHROMIUM_ARGS = [
  '--headless=new', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

/** Chromium with a fresh profile. Returns { context, page, close() }. */
export async function launch({ viewport = { width: 1280, height: 720 }, initScripts = [] } = {}) {
  const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'tandem-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS, viewport,
  });
  for (const s of initScripts) await context.addInitScript(s);
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  const close = async () => {
    await context.close().catch(() => {});
    fs.rmSync(profile, { recursive: true, force: true });
  };
  return { context, page, errors, close };
}

/** Waits until window.tandem satisfies `pred` (a function evaluated in the page). */
export async function until(page, pred, arg, timeout = 30000) {
  await page.waitForFunction(pred, arg, { timeout, polling: 50 });
}

/** The page's state (window.tandem without the view). */
export async function state(page) {
  return page.evaluate(() => {
    const { view, ...rest } = window.tandem;
    return JSON.parse(JSON.stringify({ ...rest, trial: rest.trial ? { ...rest.trial, scene: undefined } : null }));
  });
}

/**
 * Drives the object like a participant who follows the felt guidance: holds the arrow key
 * (or PageUp/PageDown) of the dominant axis of the guidance force, re-deciding every 100 ms,
 * until `done()` or the time runs out. Returns the number of key changes.
 */
export async function followGuidance(page, { timeoutMs = 90000, done }) {
  const KEYS = [['ArrowLeft', 'ArrowRight'], ['ArrowDown', 'ArrowUp'], ['PageDown', 'PageUp']];
  let heldKey = null, changes = 0;
  const t0 = Date.now();
  try {
    while (Date.now() - t0 < timeoutMs) {
      if (await done()) break;
      const g = await page.evaluate(() => window.tandem.guidance.force).catch(() => null);
      if (!g) break;
      const n = Math.hypot(...g);
      let key = null;
      if (n > 0.05) {
        const ax = [0, 1, 2].reduce((b, i) => (Math.abs(g[i]) > Math.abs(g[b]) ? i : b), 0);
        key = KEYS[ax][g[ax] > 0 ? 1 : 0];
      }
      if (key !== heldKey) {
        if (heldKey) await page.keyboard.up(heldKey);
        if (key) await page.keyboard.down(key);
        heldKey = key;
        changes += 1;
      }
      await new Promise((r) => setTimeout(r, 100));
    }
  } finally {
    if (heldKey) await page.keyboard.up(heldKey).catch(() => {});
  }
  return changes;
}

/** Fails early, with a clear reason, when the binary or Chromium is missing. */
export function checkPrerequisites() {
  if (!fs.existsSync(CHROMIUM)) throw new Error(`no Chromium at ${CHROMIUM} (apt-get install chromium, or set CHROMIUM)`);
  if (!fs.existsSync(tandemBin())) throw new Error(`no tandem binary at ${tandemBin()} (cargo build, or set TANDEM_BIN)`);
}
