// Test: the participant ends a trial from the page. "Give up" asks once more (a single
// click does nothing), "I'm done" ends the trial at once; the trial ends participant-done
// (exit 0), the page says so and the recording replays bit-identically.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, tandem, launch, until, state, scratch, ENV1 } from './lib.mjs';

test('I\'m done ends the trial participant-done; a single Give up click does not', { timeout: 120000 }, async () => {
  checkPrerequisites();
  const dir = scratch('end-buttons');
  const rec = path.join(dir, 'done.mcap');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', rec, '--duration', '60']);
  const b = await launch();
  try {
    const { page } = b;
    await page.goto(t.url);
    await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    assert.equal(await page.isVisible('#done-button'), false, 'no Done button before the trial runs');
    await page.click('#ready-button');
    await until(page, () => window.tandem.phase === 'running');
    await until(page, () => window.tandem.stats.received > 20, undefined, 10000);
    assert.ok(await page.isVisible('#done-button'));
    await page.click('#give-up-button');
    assert.match(await page.textContent('#give-up-button'), /again/i);
    await page.waitForTimeout(300);
    assert.equal(await page.evaluate(() => window.tandem.phase), 'running', 'one Give up click does not end it');
    await page.click('#done-button');
    await until(page, () => window.tandem.history.length >= 1, undefined, 10000);
    const s = await state(page);
    assert.equal(s.history[0].reason, 'participant-done', JSON.stringify(s.history));
    await until(page, () => window.tandem.phase === 'done' || window.tandem.phase === 'between', undefined, 10000);
    const { code } = await waitExit(t, 30000);
    assert.equal(code, 0, `tandem exit ${code}\nstdout:\n${t.out()}\nstderr:\n${t.err()}`);
    assert.match(t.out(), /ended by participant-done/, t.out());
    assert.equal(b.errors.length, 0, `page errors: ${b.errors.join('; ')}`);
  } finally {
    await b.close();
    t.kill();
  }
  const replay = tandem(['replay', rec, '--require-identical']);
  assert.equal(replay.code, 0, `replay --require-identical: ${replay.code}\n${replay.stdout}\n${replay.stderr}`);
});
