// Test 2: an emulated headset (Meta's IWER runtime, injected by the test: the page does not
// depend on it) enters immersive-vr; gripping the right controller and moving it moves the
// object (in the poses the page sends and in the recording), and the controller pulses while
// guidance is felt.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, tandem, launch, until, state, scratch, ENV1, HERE } from './lib.mjs';

const IWER = path.join(HERE, 'node_modules', 'iwer', 'build', 'iwer.min.js');

function installHeadset() {
  /* global IWER */
  const device = new IWER.XRDevice(IWER.metaQuest3);
  device.installRuntime({ forceInstall: true }); // over Chromium's own navigator.xr
  window.__xrDevice = device;
}

test('WebXR (emulated Quest 3): grip and move the controller, the object follows; pulses felt', { timeout: 180000 }, async () => {
  checkPrerequisites();
  const dir = scratch('xr');
  const rec = path.join(dir, 'xr.mcap');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', rec, '--coupling', 'none', '--duration', '120']);
  const b = await launch({ initScripts: [{ path: IWER }, installHeadset] });
  let before, after, s;
  try {
    const { page } = b;
    await page.goto(t.url);
    await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial && window.tandem.xr.supported);
    assert.ok(await page.isVisible('#xr-card-button'), 'an Enter VR button on the Ready card');
    await page.click('#xr-card-button');
    await until(page, () => window.tandem.xr.active, undefined, 15000);
    const ctl = (fn, arg) => page.evaluate(fn, arg);
    await ctl(() => window.__xrDevice.controllers.right.position.set(0.2, 1.0, -0.4));
    // In the headset the A button is Ready.
    await ctl(() => window.__xrDevice.controllers.right.updateButtonValue('a-button', 1));
    await until(page, () => window.tandem.phase === 'running', undefined, 10000);
    await ctl(() => window.__xrDevice.controllers.right.updateButtonValue('a-button', 0));
    await until(page, () => window.tandem.stats.received > 10, undefined, 10000);
    before = (await state(page)).lastSent.position;

    // Squeeze, then move the hand 12 cm to the right and 6 cm up in 1.2 s, then let go. The
    // page samples the grip pose once per XR frame: wait until a frame has seen the grab and
    // the final position (frames are slow with software rendering on a busy machine).
    await ctl(() => window.__xrDevice.controllers.right.updateButtonValue('squeeze', 1));
    await until(page, () => window.tandem.xr.grabbing, undefined, 10000);
    for (let i = 1; i <= 12; i++) {
      await ctl((i) => window.__xrDevice.controllers.right.position.set(0.2 + 0.01 * i, 1.0 + 0.005 * i, -0.4), i);
      await page.waitForTimeout(100);
    }
    const f0 = await page.evaluate(() => window.tandem.xr.frames);
    await until(page, (f0) => window.tandem.xr.frames > f0 + 1, f0, 10000);
    await ctl(() => window.__xrDevice.controllers.right.updateButtonValue('squeeze', 0));
    await until(page, () => !window.tandem.xr.grabbing, undefined, 10000);
    await page.waitForTimeout(300);
    s = await state(page);
    after = s.lastSent.position;
    // The table-top model is scaled by xrScale: 12 cm of hand = 0.12 / scale m of scene.
    const scale = await page.evaluate(() => window.tandem.view.xrScale);
    assert.ok(scale > 0 && scale <= 1, `scale ${scale}`);
    const dx = after[0] - before[0], dz = after[2] - before[2];
    assert.ok(Math.abs(dx - 0.12 / scale) < 0.35 * (0.12 / scale), `scene dx ${dx} for 0.12 m of hand at scale ${scale}`);
    assert.ok(Math.abs(dz - 0.06 / scale) < 0.35 * (0.06 / scale), `scene dz ${dz} for 0.06 m of hand`);
    assert.ok(Math.abs(after[1] - before[1]) < 0.1, `scene y moved ${after[1] - before[1]}`);
    assert.equal(s.input, 'xr');
    assert.ok(s.hapticPulses > 0, `hapticPulses ${s.hapticPulses}`);
    assert.equal(b.errors.length, 0, `page errors: ${b.errors.join('; ')}`);
    assert.equal(s.phase, 'running');
    await page.close(); // ends the trial (device-silent); the recording is closed
    const { code } = await waitExit(t, 60000);
    assert.equal(code, 6, `exit ${code}\n${t.err()}`);
  } finally {
    await b.close();
    t.kill();
  }
  // The recording saw the object move the same way.
  const ex = tandem(['export', rec, '--format', 'csv', '--out', dir]);
  assert.equal(ex.code, 0, `export: ${ex.stdout}\n${ex.stderr}`);
  const csv = fs.readdirSync(dir).find((f) => f.endsWith('.csv'));
  assert.ok(csv, `a CSV in ${fs.readdirSync(dir)}`);
  const lines = fs.readFileSync(path.join(dir, csv), 'utf8').trim().split('\n');
  const head = lines[0].split(',');
  const ix = head.indexOf('x'), iz = head.indexOf('z');
  assert.ok(ix >= 0 && iz >= 0, lines[0]);
  const xs = lines.slice(1).map((l) => Number(l.split(',')[ix]));
  const zs = lines.slice(1).map((l) => Number(l.split(',')[iz]));
  const xmax = Math.max(...xs), zmax = Math.max(...zs);
  assert.ok(Math.abs(xmax - after[0]) < 0.05, `recorded x max ${xmax}, page sent ${after[0]}`);
  assert.ok(xmax - xs[0] > 0.2, `recorded x from ${xs[0]} to ${xmax}`);
  assert.ok(zmax - zs[0] > 0.1, `recorded z from ${zs[0]} to ${zmax}`);
});
