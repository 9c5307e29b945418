// Gamepad (a fake one through the Gamepad API: the page polls navigator.getGamepads()) and
// mouse input move the object; the gamepad rumbles in proportion to the guidance force.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, launch, until, state, scratch, ENV1 } from './lib.mjs';

function fakeGamepad() {
  const effects = [];
  const pad = {
    id: 'Test pad (STANDARD GAMEPAD)', index: 0, connected: true, mapping: 'standard', timestamp: 0,
    axes: [0, 0, 0, 0],
    buttons: Array.from({ length: 17 }, () => ({ pressed: false, touched: false, value: 0 })),
    vibrationActuator: {
      type: 'dual-rumble',
      playEffect(type, params) { effects.push({ type, ...params }); return Promise.resolve('complete'); },
    },
  };
  window.__pad = pad;
  window.__effects = effects;
  navigator.getGamepads = () => [pad, null, null, null];
}

test('gamepad stick and mouse drags move the object; the pad rumbles with the guidance', { timeout: 150000 }, async () => {
  checkPrerequisites();
  const dir = scratch('input');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', path.join(dir, 'input.mcap'), '--coupling', 'none', '--duration', '120']);
  const b = await launch({ initScripts: [fakeGamepad] });
  try {
    const { page } = b;
    await page.goto(t.url);
    await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    await page.click('#ready-button');
    await until(page, () => window.tandem.phase === 'running' && window.tandem.stats.received > 10);
    const p0 = (await state(page)).lastSent.position;

    // Left stick fully right for ~1 s: +x.
    await page.evaluate(() => { window.__pad.axes[0] = 1; });
    await page.waitForTimeout(1000);
    await page.evaluate(() => { window.__pad.axes[0] = 0; });
    await page.waitForTimeout(300);
    const s1 = await state(page);
    const p1 = s1.lastSent.position;
    assert.ok(p1[0] - p0[0] > 0.2, `stick right: x ${p0[0]} → ${p1[0]}`);
    assert.ok(Math.abs(p1[1] - p0[1]) < 0.02 && Math.abs(p1[2] - p0[2]) < 0.02, `only x: ${p0} → ${p1}`);
    assert.equal(s1.input, 'gamepad');
    const effects = await page.evaluate(() => window.__effects);
    assert.ok(s1.rumbles > 0 && effects.length >= s1.rumbles, `rumbles ${s1.rumbles}, effects ${effects.length}`);
    const limit = s1.trial.force_limit_n;
    for (const e of effects) {
      assert.equal(e.type, 'dual-rumble');
      assert.ok(e.weakMagnitude > 0 && e.weakMagnitude <= 1 && e.duration > 0, JSON.stringify(e));
    }
    const fNow = Math.hypot(...s1.guidance.force) / limit;
    assert.ok(fNow <= 1);

    // Mouse: a left drag of 200 px to the right moves the object to the right on the screen
    // (the default camera looks along +y, so: +x); a right drag rotates it.
    const q0 = (await state(page)).lastSent.orientation;
    await page.mouse.move(640, 400);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) { await page.mouse.move(640 + 20 * i, 400); await page.waitForTimeout(30); }
    await page.mouse.up();
    await page.waitForTimeout(300);
    const s2 = await state(page);
    assert.ok(s2.lastSent.position[0] - p1[0] > 0.1, `drag right: x ${p1[0]} → ${s2.lastSent.position[0]}`);
    assert.equal(s2.input, 'mouse');
    await page.mouse.move(640, 400);
    await page.mouse.down({ button: 'right' });
    for (let i = 1; i <= 10; i++) { await page.mouse.move(640 + 10 * i, 400); await page.waitForTimeout(30); }
    await page.mouse.up({ button: 'right' });
    await page.waitForTimeout(300);
    const q1 = (await state(page)).lastSent.orientation;
    const dot = Math.abs(q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3]);
    assert.ok(dot < 0.99, `right drag rotates: |q0·q1| = ${dot}`);
    assert.equal(b.errors.length, 0, `page errors: ${b.errors.join('; ')}`);
    assert.equal(await page.evaluate(() => window.tandem.phase), 'running');
    await page.close(); // ends the trial (device-silent)
    const { code } = await waitExit(t, 60000);
    assert.equal(code, 6, `exit ${code}\n${t.err()}`);
  } finally {
    await b.close();
    t.kill();
  }
});
