// Test 3: a study of three trials run through the page's Ready flow: three recordings and a
// complete manifest.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, launch, until, state, scratch, HERE } from './lib.mjs';

test('a three-trial study through the Ready flow gives three recordings and a manifest', { timeout: 240000 }, async () => {
  checkPrerequisites();
  const dir = scratch('study');
  const study = path.join(HERE, 'fixtures', 'browser-study.toml');
  const t = await startTandem(['study', 'run', study, '--participant', 'P01', '--device', 'web', '--bind', '127.0.0.1:0',
    '--recordings', dir]);
  const b = await launch();
  const seen = [];
  try {
    const { page } = b;
    await page.goto(t.url);
    for (let i = 1; i <= 3; i++) {
      await until(page, (i) => window.tandem.phase === 'waiting' && window.tandem.trial && window.tandem.trial.index === i, i, 60000);
      const s = await state(page);
      seen.push({ index: s.trial.index, total: s.trial.total, condition: s.trial.condition, practice: s.trial.practice, coupling: s.trial.coupling });
      const kicker = await page.textContent('#screen-kicker');
      assert.match(kicker, new RegExp(`Trial ${i} of 3`), kicker);
      assert.match(await page.textContent('#screen-instructions'), /green ghost/);
      await page.click('#ready-button');
      await until(page, () => window.tandem.phase === 'running');
      // Nobody drives: the trial ends by time-out (3 s of session time), and the page shows
      // the between-trials screen (at least 3 s, even when the next trial is announced at once).
      await until(page, (i) => window.tandem.history.length >= i, i, 60000);
      const e = (await state(page)).history[i - 1];
      assert.equal(e.index, i);
      assert.equal(e.reason, 'duration', JSON.stringify(e));
      assert.equal(e.more, i < 3, JSON.stringify(e));
      if (i < 3) {
        assert.equal(await page.evaluate(() => window.tandem.phase), 'between');
        assert.match(await page.textContent('#screen-title'), /time is up/i);
        assert.match(await page.textContent('#screen-hint'), /next trial/i);
      }
    }
    await until(page, () => window.tandem.phase === 'done', undefined, 30000);
    assert.match(await page.textContent('#screen-title'), /done/i);
    const { code } = await waitExit(t, 30000);
    assert.equal(code, 0, `tandem study run exit ${code}\nstdout:\n${t.out()}\nstderr:\n${t.err()}`);
  } finally {
    await b.close();
    t.kill();
  }
  assert.deepEqual(seen.map((s) => [s.index, s.total, s.condition, s.practice]),
    [[1, 3, 'guided', true], [2, 3, 'guided', false], [3, 3, 'display-only', false]]);
  assert.deepEqual(seen.map((s) => s.coupling), ['pseudo-haptic', 'pseudo-haptic', 'none']);
  const pdir = path.join(dir, 'browser-study', 'P01');
  const mcaps = fs.readdirSync(pdir).filter((f) => f.endsWith('.mcap')).sort();
  assert.deepEqual(mcaps, ['01-guided.mcap', '02-guided.mcap', '03-display-only.mcap']);
  const manifest = JSON.parse(fs.readFileSync(path.join(pdir, 'study.json'), 'utf8'));
  assert.equal(manifest.trials.length, 3, JSON.stringify(manifest));
  assert.ok(manifest.trials.every((r) => r.status === 'finished'), JSON.stringify(manifest.trials));
  assert.equal(manifest.complete, true);
});
