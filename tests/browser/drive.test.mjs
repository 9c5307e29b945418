// Test 1: a participant drives env1 from start to goal with the keyboard through the real page
// (pseudo-haptic coupling on); the session ends with the goal, and its recording replays
// bit-identically and is healthy.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { checkPrerequisites, startTandem, waitExit, tandem, launch, until, state, followGuidance, scratch, ENV1 } from './lib.mjs';

test('keyboard drive in env1 reaches the goal; replay is identical and doctor healthy', { timeout: 240000 }, async (ctx) => {
  checkPrerequisites();
  const dir = scratch('drive');
  const rec = path.join(dir, 'drive.mcap');
  const t = await startTandem(['run', '--device', 'web', '--bind', '127.0.0.1:0', '--scene', ENV1, '--object', 'cube',
    '--record', rec, '--coupling', 'pseudo-haptic', '--duration', '120']);
  const b = await launch();
  try {
    const { page } = b;
    await page.goto(t.url);
    await until(page, () => window.tandem.phase === 'waiting' && !!window.tandem.trial);
    const s0 = await state(page);
    assert.equal(s0.trial.coupling, 'pseudo-haptic');
    assert.equal(s0.trial.index, 1);
    assert.ok(await page.isVisible('#ready-button'), 'the Ready button is shown');
    await page.click('#ready-button');
    await until(page, () => window.tandem.phase === 'running');
    await until(page, () => window.tandem.stats.received > 5, undefined, 10000);
    await followGuidance(page, {
      timeoutMs: 100000,
      done: () => page.evaluate(() => window.tandem.guidance.goalReached || window.tandem.phase !== 'running'),
    });
    const { code } = await waitExit(t, 30000);
    const s1 = await state(page);
    assert.equal(code, 0, `tandem exit ${code}\nstdout:\n${t.out()}\nstderr:\n${t.err()}`);
    assert.match(t.out(), /goal reached/i, `stdout:\n${t.out()}`);
    assert.ok(s1.guidance.goalReached, 'the page saw the goal-reached flag');
    assert.ok(s1.stats.sent > 50 && s1.stats.received > 50, JSON.stringify(s1.stats));
    assert.equal(s1.stats.badPackets, 0);
    assert.equal(b.errors.length, 0, `page errors: ${b.errors.join('; ')}`);
  } finally {
    await b.close();
    t.kill();
  }
  const replay = tandem(['replay', rec, '--require-identical']);
  assert.equal(replay.code, 0, `replay --require-identical: ${replay.code}\n${replay.stdout}\n${replay.stderr}`);
  // The recording is healthy: closed, ended by the goal, nothing refused or dropped — with
  // doctor's default thresholds. Its loop-timing checks (a browser timer's jitter, on a
  // machine shared with other work) are held to browser-sized limits unless
  // TANDEM_DOCTOR_STRICT=1 asks for the defaults (half a period of p99 jitter at 90 Hz).
  const strict = tandem(['doctor', rec, '--json']);
  const report = JSON.parse(strict.stdout);
  const timing = new Set(['rate', 'jitter', 'gap', 'round_trip']);
  for (const c of report.checks) {
    if (!timing.has(c.name)) assert.equal(c.status, 'pass', `doctor check ${c.name}: ${c.detail}`);
    else if (c.status !== 'pass') ctx.diagnostic(`doctor (default thresholds): ${c.name} ${c.status}: ${c.detail}`);
  }
  assert.equal(report.ended_by, 'goal');
  const doctorArgs = process.env.TANDEM_DOCTOR_STRICT === '1' ? ['doctor', rec]
    : ['doctor', rec, '--max-p99-jitter-ms', '30', '--max-gap-ms', '100', '--max-round-trip-p99-ms', '60'];
  const doctor = tandem(doctorArgs);
  assert.equal(doctor.code, 0, `${doctorArgs.join(' ')}: ${doctor.code}\n${doctor.stdout}\n${doctor.stderr}`);
});
