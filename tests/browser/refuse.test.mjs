// Test 4: a second page is refused with a visible message; closing the driving page
// mid-trial ends the session as device-silent (exit 6) with a readable recording.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, tandem, launch, until, scratch, ENV1 } from './lib.mjs';

test('a second page is refused; closing the page mid-trial exits 6 with a readable recording', { timeout: 180000 }, async () => {
  checkPrerequisites();
  const dir = scratch('refuse');
  const rec = path.join(dir, 'silent.mcap');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', rec, '--duration', '120']);
  const first = await launch();
  const second = await launch();
  try {
    await first.page.goto(t.url);
    await until(first.page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);

    await second.page.goto(t.url);
    await until(second.page, () => window.tandem.phase === 'refused');
    assert.ok(await second.page.isVisible('#screen'), 'the refusal is shown');
    assert.match(await second.page.textContent('#screen-title'), /busy/i);
    const reason = await second.page.textContent('#screen-text');
    assert.ok(reason.trim().length > 0, 'the server gives a reason');
    assert.equal(await second.page.isVisible('#ready-button'), false);
    await second.page.screenshot({ path: path.join(dir, 'refused.png') });

    // The first page still drives: Ready, a second of poses, then the page goes away.
    await first.page.click('#ready-button');
    await until(first.page, () => window.tandem.stats.received > 20, undefined, 20000);
    await first.page.close();
  } finally {
    await first.close();
    await second.close();
  }
  let code;
  try {
    ({ code } = await waitExit(t, 60000));
  } finally {
    t.kill();
  }
  assert.equal(code, 6, `exit ${code} (6 = device-silent)\nstdout:\n${t.out()}\nstderr:\n${t.err()}`);
  const info = tandem(['info', rec]);
  assert.equal(info.code, 0, `tandem info: ${info.code}\n${info.stdout}\n${info.stderr}`);
});

test('the page says so when the connection to Tandem drops', { timeout: 120000 }, async () => {
  checkPrerequisites();
  const dir = scratch('lost');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', path.join(dir, 'lost.mcap'), '--duration', '120']);
  const b = await launch();
  try {
    await b.page.goto(t.url);
    await until(b.page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    await b.page.click('#ready-button');
    await until(b.page, () => window.tandem.stats.received > 10, undefined, 20000);
    t.proc.kill('SIGKILL');
    await until(b.page, () => window.tandem.phase === 'lost', undefined, 20000);
    assert.match(await b.page.textContent('#screen-title'), /connection to Tandem lost/i);
  } finally {
    await b.close();
    t.kill();
  }
});

test('a page reloaded before Ready gets the waiting trial again and can start it', { timeout: 120000 }, async () => {
  checkPrerequisites();
  const dir = scratch('reload');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', path.join(dir, 'reload.mcap'), '--coupling', 'none', '--duration', '3']);
  const b = await launch();
  try {
    await b.page.goto(t.url);
    await until(b.page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    await b.page.reload();
    await until(b.page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial && window.tandem.trial.index === 1);
    await b.page.click('#ready-button');
    await until(b.page, () => window.tandem.history.length === 1, undefined, 30000);
    const h = await b.page.evaluate(() => window.tandem.history[0]);
    assert.equal(h.reason, 'duration', JSON.stringify(h));
    const { code } = await waitExit(t, 30000);
    assert.equal(code, 0, `exit ${code}\n${t.err()}`);
  } finally {
    await b.close();
    t.kill();
  }
});
