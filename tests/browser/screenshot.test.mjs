// Test 5: the participant's view during a trial, 1280×720, saved to docs/operator-station.png.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { checkPrerequisites, startTandem, launch, until, scratch, ENV1, REPO } from './lib.mjs';

test('screenshot of the participant view during a trial → docs/operator-station.png', { timeout: 120000 }, async () => {
  checkPrerequisites();
  const dir = scratch('shot');
  const out = process.env.TANDEM_SCREENSHOT || path.join(REPO, 'docs', 'operator-station.png');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', path.join(dir, 'shot.mcap'), '--coupling', 'pseudo-haptic', '--duration', '60']);
  const b = await launch({ viewport: { width: 1280, height: 720 } });
  try {
    const { page } = b;
    await page.goto(t.url);
    await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    await page.screenshot({ path: path.join(dir, 'ready.png') });
    await page.click('#ready-button');
    await until(page, () => window.tandem.phase === 'running' && window.tandem.stats.received > 10);
    // A participant on the way: a little to the right and up, the guidance pulling.
    await page.keyboard.down('ArrowRight');
    await page.waitForTimeout(900);
    await page.keyboard.up('ArrowRight');
    await page.keyboard.down('PageUp');
    await page.waitForTimeout(500);
    await page.keyboard.up('PageUp');
    await page.waitForTimeout(1200);
    await until(page, () => Math.hypot(...window.tandem.guidance.force) > 0.5, undefined, 10000);
    await page.screenshot({ path: out });
    assert.ok(fs.statSync(out).size > 20000, 'a non-trivial image');
    const png = fs.readFileSync(out);
    assert.equal(png.readUInt32BE(16), 1280);
    assert.equal(png.readUInt32BE(20), 720);
  } finally {
    await b.close();
    t.kill();
  }
  await t.exit;
});
