// The device loop, in a dedicated (module) worker: it owns the WebSocket, sends one pose
// packet per tick at the trial's input rate, reads the guidance that answers it and applies
// the pseudo-haptic coupling. Living off the main thread keeps the loop's rate and its round
// trip clear of rendering (a frame, or a software-GL read-back, can hold the main thread for
// tens of milliseconds) and of the timer throttling of a background tab.
//
// main → loop: {cmd:'connect', url} {cmd:'send', obj} {cmd:'start'} {cmd:'stop'}
//              {cmd:'velocity', v:[3], w:[3]} (user's command, scene frame, m/s and rad/s)
//              {cmd:'delta', dp:[3], dq:[x,y,z,w]} (a displacement of the object, applied once)
// loop → main: {ev:'open'} {ev:'close'} {ev:'control', msg} {ev:'update', ...} {ev:'bad', error}
import { encodePose, decodeGuidance } from './protocol.js';

let ws = null;
let trial = null;
let running = false;
let timer = null;
let t0 = 0, k = 0, seq = 0, lastTns = 0n, lastTick = 0, lastReport = 0, lastUpdate = 0;
const pos = [0, 0, 0];
let quat = [0, 0, 0, 1];
let vel = [0, 0, 0], angVel = [0, 0, 0];
const dpAcc = [0, 0, 0];
let dqAcc = [0, 0, 0, 1];
let guidance = { force: [0, 0, 0], torque: [0, 0, 0], alpha: 0, goalReached: false, seq: -1, rejected: false };
const sentAt = new Map();
const MAX_STEP_NS = 200000000n;
let rttAll = [], rttPending = [];
let stats = freshStats();
let lastSent = null;

function freshStats() {
  return { sent: 0, received: 0, rejected: 0, badPackets: 0, rtt: { count: 0, p50: 0, p99: 0, max: 0 },
    interval: { count: 0, p50: 0, p99: 0, max: 0 } };
}
let intervals = [];
let lastSendAt = 0;

// Quaternions [x, y, z, w]; a ⊗ b applies b first.
function qmul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}
function qnorm(q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]) || 1;
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}
function qexp(w, dt) { // rotation by angular velocity w (rad/s) during dt
  const n = Math.hypot(w[0], w[1], w[2]);
  if (n * dt < 1e-12) return [0, 0, 0, 1];
  const h = (n * dt) / 2, s = Math.sin(h) / n;
  return [w[0] * s, w[1] * s, w[2] * s, Math.cos(h)];
}

function post(m) { self.postMessage(m); }

function update(force) {
  const now = performance.now();
  if (!force && now - lastUpdate < 8) return; // ≤ 125 updates/s to the main thread
  lastUpdate = now;
  post({ ev: 'update', pose: { position: pos.slice(), orientation: quat.slice() }, guidance, stats, lastSent });
}

function connect(url) {
  const sock = new WebSocket(url);
  sock.binaryType = 'arraybuffer';
  ws = sock;
  sock.onopen = () => post({ ev: 'open' });
  sock.onclose = () => {
    if (ws !== sock) return;
    ws = null;
    stop();
    post({ ev: 'close' });
  };
  sock.onmessage = (e) => {
    if (typeof e.data !== 'string') return onGuidance(e.data);
    let msg;
    try { msg = JSON.parse(e.data); } catch { return; }
    if (msg.type === 'trial') setTrial(msg.trial);
    else if (msg.type === 'ended' || msg.type === 'done') { stop(); update(true); }
    post({ ev: 'control', msg });
  };
}

function send(obj) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj));
}

function setTrial(t) {
  stop();
  trial = t;
  const s = t.scene.object.start;
  pos[0] = s.position[0]; pos[1] = s.position[1]; pos[2] = s.position[2];
  quat = qnorm(s.orientation);
  guidance = { force: [0, 0, 0], torque: [0, 0, 0], alpha: 0, goalReached: false, seq: -1, rejected: false };
  stats = freshStats();
  rttAll = []; rttPending = []; intervals = [];
  sentAt.clear();
  lastSent = null;
}

function start() {
  if (!trial) return;
  stop();
  dpAcc.fill(0); dqAcc = [0, 0, 0, 1];
  send({ type: 'ready', trial: trial.index });
  running = true;
  t0 = performance.now();
  lastTick = t0; lastReport = t0;
  k = 0; seq = 0; lastTns = 0n;
  const period = 1000 / (trial.input_rate_hz || 90);
  // Absolute deadlines (start + k·period): the mean rate is exact although each timeout has
  // millisecond granularity. A stalled machine skips ticks rather than bursting them.
  const step = () => {
    if (!running) return;
    tick();
    k += 1;
    let next = t0 + k * period;
    const now = performance.now();
    if (now - next > 4 * period) { k = Math.ceil((now - t0) / period); next = t0 + k * period; }
    timer = setTimeout(step, Math.max(0, next - now));
  };
  timer = setTimeout(step, 0);
}

function stop() {
  running = false;
  if (timer !== null) { clearTimeout(timer); timer = null; }
}

function tick() {
  if (!ws || ws.readyState !== WebSocket.OPEN) return;
  const now = performance.now();
  const dt = seq === 0 ? 1 / (trial.input_rate_hz || 90) : Math.min(0.1, Math.max(0, (now - lastTick) / 1000));
  lastTick = now;
  const v = vel.slice(), w = angVel.slice();
  if (trial.coupling === 'pseudo-haptic') {
    // A hand following the guidance: velocity += gain·F (F already scaled by α),
    // angular velocity += gain_rot·τ.
    const g = trial.coupling_gain || 0, gr = trial.coupling_gain_rot || 0;
    for (let i = 0; i < 3; i++) { v[i] += g * guidance.force[i]; w[i] += gr * guidance.torque[i]; }
  }
  const wsMin = trial.scene.workspace.min, wsMax = trial.scene.workspace.max;
  for (let i = 0; i < 3; i++) {
    pos[i] = Math.min(wsMax[i], Math.max(wsMin[i], pos[i] + v[i] * dt + dpAcc[i]));
    dpAcc[i] = 0;
  }
  quat = qnorm(qmul(qexp(w, dt), qmul(dqAcc, quat)));
  dqAcc = [0, 0, 0, 1];
  // Timestamps: ns since Ready, strictly increasing. After a stall (a busy machine holding the
  // worker) they advance at most MAX_STEP_NS per tick, so the session does not refuse the
  // pose as a time jump (max_time_jump_s, 0.25 s); they catch up with the clock in a few ticks.
  let tNs = BigInt(Math.max(1, Math.round((now - t0) * 1e6)));
  if (tNs - lastTns > MAX_STEP_NS && seq > 0) tNs = lastTns + MAX_STEP_NS;
  if (tNs <= lastTns) tNs = lastTns + 1n;
  lastTns = tNs;
  ws.send(encodePose(seq, tNs, pos, quat, buttons));
  const sendAt = performance.now();
  if (seq > 0 && intervals.length < 500000) intervals.push(sendAt - lastSendAt);
  lastSendAt = sendAt;
  sentAt.set(seq, now);
  if (sentAt.size > 4096) sentAt.delete(sentAt.keys().next().value);
  lastSent = { seq, tNs: Number(tNs), position: pos.slice(), orientation: quat.slice() };
  seq += 1;
  stats.sent += 1;
  if (now - lastReport >= 1000) {
    lastReport = now;
    reportRtt();
    update(true);
  }
}

function onGuidance(buf) {
  const recvAt = performance.now();
  const g = decodeGuidance(buf);
  if (g.error) { stats.badPackets += 1; post({ ev: 'bad', error: g.error }); return; }
  stats.received += 1;
  const sent = sentAt.get(g.seq);
  if (sent !== undefined) {
    sentAt.delete(g.seq);
    const ms = recvAt - sent;
    rttPending.push(ms);
    if (rttPending.length > 500) rttPending.shift();
    if (rttAll.length < 500000) rttAll.push(ms);
  }
  if (g.rejected) stats.rejected += 1;
  guidance = { force: g.force, torque: g.torque, alpha: g.alpha, goalReached: g.goalReached, seq: g.seq, rejected: g.rejected };
  update(g.goalReached);
}

function reportRtt() {
  if (rttPending.length) {
    send({ type: 'rtt', samples_ms: rttPending.map((x) => Math.round(x * 1000) / 1000) });
    rttPending = [];
  }
  stats.rtt = summary(rttAll);
  stats.interval = summary(intervals); // between the poses sent, ms (the loop's own timing)
}

function summary(xs) {
  const s = xs.slice().sort((a, b) => a - b);
  const q = (f) => (s.length ? s[Math.min(s.length - 1, Math.floor(f * s.length))] : 0);
  return { count: s.length, p50: q(0.5), p99: q(0.99), max: s.length ? s[s.length - 1] : 0 };
}

let buttons = 0;
self.onmessage = (e) => {
  const m = e.data;
  switch (m.cmd) {
    case 'connect': connect(m.url); break;
    case 'send': send(m.obj); break;
    case 'start': start(); break;
    case 'stop': stop(); break;
    case 'velocity':
      if (![...m.v, ...m.w].every(Number.isFinite)) break;
      vel = m.v; angVel = m.w; buttons = m.buttons >>> 0;
      break;
    case 'delta':
      if (!running || ![...m.dp, ...m.dq].every(Number.isFinite)) break;
      for (let i = 0; i < 3; i++) dpAcc[i] += m.dp[i];
      dqAcc = qnorm(qmul(m.dq, dqAcc));
      break;
    case 'report': reportRtt(); update(true); break;
    default: break;
  }
};
