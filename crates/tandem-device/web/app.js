// The operator station: the participant's page for `tandem run --device web`
// (protocol: docs/operator-station.md). It draws the trial, turns keyboard, mouse, gamepad
// or a WebXR controller into one pose packet per tick, and shows (and, in VR or with a
// gamepad, plays) the guidance each pose is answered with.
import { View, THREE } from './view.js';

const $ = (id) => document.getElementById(id);

// ---- State exposed for tests and for the curious (window.tandem) ------------------------
const T = {
  phase: 'connecting', // connecting | waiting | running | between | done | refused | lost
  trial: null,
  pose: null, // { position: [x,y,z], orientation: [x,y,z,w] }
  guidance: { force: [0, 0, 0], torque: [0, 0, 0], alpha: 0, goalReached: false, seq: -1, rejected: false },
  stats: { sent: 0, received: 0, rejected: 0, badPackets: 0, rtt: { count: 0, p50: 0, p99: 0, max: 0 } },
  hapticPulses: 0,
  rumbles: 0,
  lastState: null,
  ended: null,
  message: '',
  input: null,
  overlay: true,
  xr: { supported: false, active: false, grabbing: false },
  lastSent: null, // { seq, tNs, position, orientation }
  webgl: true,
  everConnected: false,
  history: [], // the `ended` messages of this page, with the trial's index
};
window.tandem = T;
/** The done / give-up bit the participant pressed this trial (0: none). */
let endPress = 0;
let giveUpArmedUntil = 0;

const params = new URLSearchParams(location.search);
const view = new View($('view'));
// ?fps=N caps the desktop frame rate (default 30; 0 draws nothing, for loop measurements).
if (params.has('fps')) view.maxFps = Number(params.get('fps'));
T.webgl = !!view.renderer;
T.view = view;

// ---- Connection: the device loop runs in a worker (loop.js) that owns the WebSocket ----
let loop = null;
let retryTimer = null;
let connected = false;

function connect() {
  retryTimer = null;
  const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
  if (loop) loop.terminate();
  loop = new Worker('loop.js', { type: 'module' });
  loop.onmessage = (e) => onLoop(e.data);
  loop.postMessage({ cmd: 'connect', url });
}

function onLoop(m) {
  switch (m.ev) {
    case 'open': connected = true; break;
    case 'control': onControl(m.msg); break;
    case 'update': onUpdate(m); break;
    case 'bad': break;
    case 'close':
      connected = false;
      if (T.phase === 'done' || T.phase === 'refused') return;
      setPhase(T.everConnected ? 'lost' : 'connecting');
      retryTimer = setTimeout(connect, 2000);
      break;
    default: break;
  }
}

function send(obj) {
  if (loop && connected) loop.postMessage({ cmd: 'send', obj });
}

async function xrSupported() {
  try {
    if (!navigator.xr || !navigator.xr.isSessionSupported) return false;
    return await Promise.race([
      navigator.xr.isSessionSupported('immersive-vr'),
      new Promise((r) => setTimeout(() => r(false), 1500)),
    ]);
  } catch {
    return false;
  }
}

function onControl(m) {
  switch (m.type) {
    case 'welcome':
      // A (re)connection: the station sends the trial that waits, if any.
      T.everConnected = true;
      T.trial = null;
      setPhase('waiting');
      xrSupported().then((xr) => {
        T.xr.supported = !!xr && T.webgl;
        $('xr-button').classList.toggle('hidden', !T.xr.supported);
        if (T.phase === 'waiting') setPhase('waiting');
        send({ type: 'hello', user_agent: navigator.userAgent, xr: !!xr });
      });
      break;
    case 'refused':
      T.message = m.reason || 'Another page already drives this station.';
      setPhase('refused');
      break;
    case 'trial': {
      // The next trial may be announced right after `ended`: the between-trials screen stays
      // at least BETWEEN_MIN_MS so the participant can read what happened.
      const shown = performance.now() - betweenSince;
      clearTimeout(pendingTrial);
      if (T.phase === 'between' && shown < BETWEEN_MIN_MS) {
        pendingTrial = setTimeout(() => { pendingTrial = null; onTrial(m.trial); }, BETWEEN_MIN_MS - shown);
      } else {
        onTrial(m.trial);
      }
      break;
    }
    case 'state':
      onState(m);
      break;
    case 'ended':
      onEnded(m);
      break;
    case 'done':
      clearTimeout(pendingTrial);
      T.message = m.message || 'The session is over.';
      setPhase('done');
      break;
    default:
      break;
  }
}

// ---- Trials -------------------------------------------------------------------------
function onTrial(trial) {
  T.trial = trial;
  T.ended = null;
  T.lastState = null;
  T.guidance = { force: [0, 0, 0], torque: [0, 0, 0], alpha: 0, goalReached: false, seq: -1, rejected: false };
  T.stats = { sent: 0, received: 0, rejected: 0, badPackets: 0, rtt: { count: 0, p50: 0, p99: 0, max: 0 } };
  T.lastSent = null;
  const s = trial.scene.object.start;
  T.pose = { position: s.position.slice(), orientation: s.orientation.slice() };
  if (T.webgl) {
    try {
      view.setTrial(trial);
      view.setPose(T.pose.position, T.pose.orientation);
      view.setGuidance([0, 0, 0], [0, 0, 0], 1, 1);
    } catch (err) {
      // A scene the view cannot draw must not stop the trial: the loop does not need it.
      T.viewError = String(err && err.stack ? err.stack : err);
      console.error('cannot draw the scene:', err);
    }
  }
  T.overlay = trial.overlay !== false;
  $('overlay-toggle').checked = T.overlay;
  if (T.webgl) view.setOverlay(T.overlay);
  setPhase('waiting');
}

function onState(m) {
  T.lastState = m;
  if (!T.webgl) return;
  if (m.moving) view.setMoving(m.moving);
  if (m.plan) view.setPlan(m.plan);
  $('mode').textContent = m.mode === 'following' ? 'following the plan' : (m.mode || '–');
  $('place').textContent = m.place ?? '–';
  if (T.trial && typeof m.t === 'number') {
    const left = Math.max(0, T.trial.duration_s - m.t);
    $('trial-time').textContent = `time ${m.t.toFixed(1)} s · ${left.toFixed(0)} s left`;
  }
  if (m.goal_reached) showGoal(true);
}

const REASONS = {
  goal: ['Goal reached!', 'good', 'The cube reached the goal.'],
  duration: ['Time is up', 'warn', 'The time limit for this trial ran out before the goal was reached.'],
  'device-silent': ['Trial stopped', 'bad', 'Tandem stopped hearing from this page (device failure).'],
  'device-invalid': ['Trial stopped', 'bad', 'Tandem refused the poses from this page (device failure).'],
  interrupted: ['Trial interrupted', 'warn', 'The experimenter interrupted the trial.'],
  'participant-done': ['Trial over', 'good', 'You said you were done.'],
  'participant-gave-up': ['Trial stopped', 'warn', 'You gave up this trial. That is fine: it is recorded as such.'],
};

const BETWEEN_MIN_MS = 3000;
let betweenSince = -Infinity;
let pendingTrial = null;

function onEnded(m) {
  T.ended = m;
  T.history.push({ index: T.trial ? T.trial.index : null, ...m });
  betweenSince = performance.now();
  setPhase('between');
}

// ---- Screens ------------------------------------------------------------------------
function setPhase(p) {
  T.phase = p;
  const running = p === 'running';
  const haveTrial = !!T.trial && T.webgl;
  $('screen').classList.toggle('hidden', running);
  for (const id of ['trial-info', 'guidance-panel', 'legend', 'options']) {
    $(id).classList.toggle('hidden', !(haveTrial && (running || p === 'waiting' || p === 'between')));
  }
  if (!running) showGoal(false);
  $('trial-actions').classList.toggle('hidden', !running);
  if (!running && endPress) { endPress = 0; pushVelocity(); }
  const scr = $('screen');
  scr.classList.remove('good', 'bad', 'warn');
  const ready = $('ready-button');
  ready.classList.add('hidden');
  $('xr-card-button').classList.add('hidden');
  $('screen-instructions').classList.add('hidden');
  let kicker = '', title = '', text = '', hint = '';
  const tr = T.trial;
  const trialLine = tr ? `Trial ${tr.index} of ${tr.total}${tr.practice ? ' · practice' : ''}` : '';
  if (tr) {
    $('trial-title').textContent = trialLine;
    const cond = [tr.study ? `study ${tr.study}` : null, tr.participant ? `participant ${tr.participant}` : null,
      tr.condition ? `condition “${tr.condition}”` : null].filter(Boolean).join(' · ');
    $('trial-condition').textContent = cond;
    $('coupling').textContent = tr.coupling === 'pseudo-haptic' ? 'pseudo-haptic' : 'display only';
    $('trial-object').textContent = `blue ${objName(tr)}`;
  }
  switch (p) {
    case 'connecting':
      title = 'Connecting to Tandem…';
      text = 'Waiting for the Tandem station to answer.';
      break;
    case 'waiting':
      if (!tr) {
        title = 'Connected';
        text = 'Waiting for the experimenter to prepare the next trial…';
        break;
      }
      kicker = [trialLine, tr.condition ? `condition “${tr.condition}”` : null].filter(Boolean).join(' · ');
      title = 'Get ready';
      text = `Move the blue ${objName(tr)} into the green ghost (GOAL). The orange arrow shows where the system suggests you go. You have ${Math.round(tr.duration_s)} s.`;
      if (tr.instructions) {
        $('screen-instructions').textContent = tr.instructions;
        $('screen-instructions').classList.remove('hidden');
      }
      ready.classList.remove('hidden');
      $('xr-card-button').classList.toggle('hidden', !T.xr.supported || T.xr.active);
      hint = T.xr.active ? 'In VR: press A or X on a controller to start.' : 'Press the button (or Enter) when you are ready. The clock starts then.';
      if (T.history.length) {
        const last = T.history[T.history.length - 1];
        const [lt] = REASONS[last.reason] || [`ended (${last.reason})`];
        const secs = typeof last.duration_s === 'number' ? ` after ${last.duration_s.toFixed(1)} s` : '';
        hint = `Last trial: ${lt.replace(/!$/, '').toLowerCase()}${secs}. ${hint}`;
      }
      if (!T.webgl) hint += ' (No WebGL here: the 3D view is unavailable.)';
      break;
    case 'running':
      break;
    case 'between': {
      const e = T.ended || {};
      const [t, cls, why] = REASONS[e.reason] || ['Trial over', '', `The trial ended (${e.reason}).`];
      kicker = trialLine ? `${trialLine} · finished` : 'finished';
      title = t;
      if (cls) scr.classList.add(cls);
      text = why + (typeof e.duration_s === 'number' ? ` (${e.duration_s.toFixed(1)} s)` : '');
      hint = e.more ? 'Please wait: the next trial is being prepared…' : 'That was the last trial.';
      break;
    }
    case 'done':
      title = 'All done — thank you!';
      scr.classList.add('good');
      text = T.message;
      hint = 'You can close this page.';
      break;
    case 'refused':
      title = 'This station is busy';
      scr.classList.add('bad');
      text = T.message;
      hint = 'Only one page can drive a trial. Close this page, or close the other one and reload this one.';
      break;
    case 'lost':
      title = 'Connection to Tandem lost';
      scr.classList.add('bad');
      text = 'The page cannot reach the Tandem station any more. The trial (if one was running) has stopped.';
      hint = 'Trying to reconnect every 2 s… Ask the experimenter.';
      break;
    default:
      break;
  }
  $('screen-kicker').textContent = kicker;
  $('screen-title').textContent = title;
  $('screen-text').textContent = text;
  $('screen-hint').textContent = hint;
  if (p === 'waiting' && tr) ready.focus();
  if (T.webgl) {
    const vr = {
      waiting: tr ? `${trialLine}\nMove the ${objName(tr)} into the green ghost\nPress A or X when ready` : title,
      running: '',
      between: `${title}\n${hint}`,
    };
    view.setStatus(p in vr ? vr[p] : `${title}\n${hint}`);
  }
}

function objName(tr) {
  const n = tr.scene && tr.scene.object && tr.scene.object.name;
  return n ? String(n).replace(/[_-]+/g, ' ') : 'object';
}

function showGoal(on) {
  $('banner').classList.toggle('hidden', !on);
  if (T.webgl && on && T.xr.active) view.setStatus('Goal reached!');
  if (T.webgl) view.setGoalReached(on);
}

$('ready-button').addEventListener('click', () => pressReady());

function pressReady() {
  if (T.phase !== 'waiting' || !T.trial || !connected) return;
  loop.postMessage({ cmd: 'start' }); // sends `ready`, then the poses
  lastHaptic = 0;
  setPhase('running');
  $('view').focus();
}

// ---- Updates from the loop: pose, guidance, statistics ----------------------------------
let lastHaptic = 0;

function onUpdate(m) {
  T.pose = m.pose;
  T.guidance = m.guidance;
  T.stats = m.stats;
  T.lastSent = m.lastSent;
  if (T.webgl) view.setPose(m.pose.position, m.pose.orientation);
  if (m.guidance.goalReached && T.phase === 'running') showGoal(true);
  updateGuidanceHud();
  const now = performance.now();
  if (T.phase === 'running' && now - lastHaptic >= 100) {
    lastHaptic = now;
    playHaptics();
  }
}

/** Asks the loop for fresh round-trip statistics (they are otherwise refreshed every second). */
T.reportRtt = () => loop && loop.postMessage({ cmd: 'report' });

let hudAt = 0;
function updateGuidanceHud() {
  const tr = T.trial;
  if (!tr) return;
  const g = T.guidance;
  const fl = tr.force_limit_n || 1, tl = tr.torque_limit_nm || 1;
  if (T.webgl) view.setGuidance(g.force, g.torque, fl, tl);
  const now = performance.now();
  if (now - hudAt < 60) return; // the DOM at ~15 Hz is plenty
  hudAt = now;
  const fn = Math.hypot(...g.force), tn = Math.hypot(...g.torque);
  $('bar-force').style.width = `${Math.min(100, (100 * fn) / fl)}%`;
  $('num-force').textContent = `${fn.toFixed(1)} N`;
  $('bar-torque').style.width = `${Math.min(100, (100 * tn) / tl)}%`;
  $('num-torque').textContent = `${tn.toFixed(2)} N·m`;
  $('bar-alpha').style.width = `${Math.min(100, 100 * g.alpha)}%`;
  $('num-alpha').textContent = g.alpha.toFixed(2);
}

// ---- Haptics: gamepad rumble and XR controller pulses ------------------------------------
function playHaptics() {
  const tr = T.trial;
  const fn = Math.hypot(...T.guidance.force);
  const r = Math.min(1, fn / (tr.force_limit_n || 1));
  if (r < 0.01) return;
  if (T.xr.active) {
    for (const c of Object.values(xrHands)) {
      if (!c.grabbing) continue;
      const act = c.gamepad && c.gamepad.hapticActuators && c.gamepad.hapticActuators[0];
      if (act && act.pulse) {
        try { act.pulse(r, 100); T.hapticPulses += 1; } catch { /* not supported */ }
      }
    }
  }
  for (const gp of connectedGamepads()) {
    const act = gp.vibrationActuator;
    if (act && act.playEffect) {
      act.playEffect('dual-rumble', { startDelay: 0, duration: 110, weakMagnitude: r, strongMagnitude: 0.6 * r }).catch(() => {});
      T.rumbles += 1;
    }
  }
}

// ---- Input: keyboard ----------------------------------------------------------------
const held = new Set();
const KEYMAP = {
  // translation (scene frame, z up; +y is away from the default camera)
  ArrowLeft: ['v', 0, -1], KeyA: ['v', 0, -1], ArrowRight: ['v', 0, 1], KeyD: ['v', 0, 1],
  ArrowUp: ['v', 1, 1], KeyW: ['v', 1, 1], ArrowDown: ['v', 1, -1], KeyS: ['v', 1, -1],
  PageUp: ['v', 2, 1], KeyR: ['v', 2, 1], PageDown: ['v', 2, -1], KeyF: ['v', 2, -1],
  // rotation
  KeyQ: ['w', 2, 1], KeyE: ['w', 2, -1], KeyI: ['w', 0, -1], KeyK: ['w', 0, 1], KeyJ: ['w', 1, -1], KeyL: ['w', 1, 1],
};

function keyboardCommand() {
  const v = new THREE.Vector3(), w = new THREE.Vector3();
  if (!held.size) return { v, w };
  const ext = T.trial ? extentOf(T.trial) : 4;
  const slow = held.has('ShiftLeft') || held.has('ShiftRight') ? 0.3 : 1;
  const speed = 0.12 * ext * slow; // m/s
  const turn = (Math.PI / 3) * slow; // rad/s
  let any = false;
  for (const k of held) {
    const m = KEYMAP[k];
    if (!m) continue;
    any = true;
    const vec = m[0] === 'v' ? v : w;
    vec.setComponent(m[1], vec.getComponent(m[1]) + m[2]);
  }
  if (any) setInput('keyboard');
  v.multiplyScalar(speed);
  w.multiplyScalar(turn);
  return { v, w };
}

function extentOf(tr) {
  const a = tr.scene.workspace.min, b = tr.scene.workspace.max;
  return Math.max(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
}

window.addEventListener('keydown', (e) => {
  if (e.target && e.target.tagName === 'INPUT' && e.target.type === 'text') return;
  if (KEYMAP[e.code] || e.code.startsWith('Shift')) {
    held.add(e.code);
    if (e.code.startsWith('Arrow') || e.code.startsWith('Page')) e.preventDefault();
    pushVelocity();
    return;
  }
  if (e.code === 'KeyP' && !e.repeat) {
    T.overlay = !T.overlay;
    $('overlay-toggle').checked = T.overlay;
    if (T.webgl) view.setOverlay(T.overlay);
  } else if (e.code === 'KeyC' && !e.repeat && T.webgl && T.trial) {
    view.resetCamera();
  } else if ((e.code === 'Enter' || e.code === 'NumpadEnter') && T.phase === 'waiting') {
    e.preventDefault();
    pressReady();
  }
});
window.addEventListener('keyup', (e) => { held.delete(e.code); pushVelocity(); });
window.addEventListener('blur', () => { held.clear(); pushVelocity(); });

/** The user's velocity command (keyboard + gamepad) to the loop, when it changes. */
let lastVelocity = '';
function pushVelocity() {
  const k = keyboardCommand();
  const g = padCmd;
  const v = [k.v.x + g.v.x, k.v.y + g.v.y, k.v.z + g.v.z];
  const w = [k.w.x + g.w.x, k.w.y + g.w.y, k.w.z + g.w.z];
  // Bits 0 and 1 are the protocol's done and give up (docs/device-protocol.md); the
  // page's own states go above, recorded only.
  const buttons = endPress | (T.xr.grabbing ? 1 << 8 : 0) | (dragging ? 1 << 9 : 0);
  const key = JSON.stringify([v, w, buttons]);
  if (key === lastVelocity || !loop) return;
  lastVelocity = key;
  loop.postMessage({ cmd: 'velocity', v, w, buttons });
}

// ---- Done and Give up: the protocol's buttons (bit 0 done, bit 1 give up) ----------
// The press goes out with the next pose; Tandem ends the trial right after it. Give up asks
// once more (a second click within 3 s), so that a stray click does not end a trial.
const BUTTON_DONE = 1;
const BUTTON_GIVE_UP = 2;
function pressEnd(bit) {
  if (T.phase !== 'running') return;
  endPress = bit;
  pushVelocity();
}
$('done-button').addEventListener('click', (e) => { e.currentTarget.blur(); pressEnd(BUTTON_DONE); });
$('give-up-button').addEventListener('click', (e) => {
  const b = e.currentTarget;
  b.blur();
  if (performance.now() < giveUpArmedUntil) { pressEnd(BUTTON_GIVE_UP); return; }
  giveUpArmedUntil = performance.now() + 3000;
  b.textContent = 'Click again to give up';
  setTimeout(() => { b.textContent = 'Give up'; giveUpArmedUntil = 0; }, 3000);
});

$('overlay-toggle').addEventListener('change', (e) => {
  T.overlay = e.target.checked;
  e.target.blur(); // the keys go back to driving the object
  if (T.webgl) view.setOverlay(T.overlay);
});

// ---- Input: mouse -------------------------------------------------------------------
// Left drag moves the object in the screen plane; right drag (or Shift + left) rotates it;
// middle drag (or Alt/Ctrl + left) orbits the camera; the wheel zooms.
let dragging = null;
let lastMouse = null;
const canvas = $('view');
canvas.tabIndex = 0;
canvas.addEventListener('contextmenu', (e) => e.preventDefault());
canvas.addEventListener('pointerdown', (e) => {
  if (!T.trial || !T.webgl) return;
  canvas.focus();
  if (e.button === 1 || (e.button === 0 && (e.altKey || e.ctrlKey))) dragging = 'orbit';
  else if (e.button === 2 || (e.button === 0 && e.shiftKey)) dragging = 'rotate';
  else if (e.button === 0) dragging = 'move';
  else return;
  lastMouse = [e.clientX, e.clientY];
  pushVelocity();
  canvas.setPointerCapture(e.pointerId);
  e.preventDefault();
});
canvas.addEventListener('pointermove', (e) => {
  if (!dragging) return;
  const dx = e.clientX - lastMouse[0], dy = e.clientY - lastMouse[1];
  lastMouse = [e.clientX, e.clientY];
  if (dragging === 'orbit') {
    view.orbit.az -= dx * 0.006;
    view.orbit.el += dy * 0.006;
    view.updateCamera();
    return;
  }
  if (T.phase !== 'running') return;
  const { right, up, mpp } = view.viewBasis(T.pose.position);
  if (dragging === 'move') {
    const d = new THREE.Vector3().addScaledVector(right, dx * mpp).addScaledVector(up, -dy * mpp);
    loop.postMessage({ cmd: 'delta', dp: [d.x, d.y, d.z], dq: [0, 0, 0, 1] });
  } else {
    const q = new THREE.Quaternion().setFromAxisAngle(right, dy * 0.01)
      .multiply(new THREE.Quaternion().setFromAxisAngle(up, dx * 0.01));
    loop.postMessage({ cmd: 'delta', dp: [0, 0, 0], dq: [q.x, q.y, q.z, q.w] });
  }
  setInput('mouse');
});
const endDrag = () => { dragging = null; pushVelocity(); };
canvas.addEventListener('pointerup', endDrag);
canvas.addEventListener('pointercancel', endDrag);
canvas.addEventListener('wheel', (e) => {
  if (!T.trial || !T.webgl) return;
  view.orbit.dist *= Math.exp(e.deltaY * 0.001);
  view.updateCamera();
  e.preventDefault();
}, { passive: false });

// ---- Input: gamepad (Gamepad API) --------------------------------------------------------
// Left stick: left/right and away/towards; right stick: up/down (vertical) and turn
// (horizontal); shoulder buttons: tilt sideways; triggers: tilt forward/back.
function connectedGamepads() {
  if (!navigator.getGamepads) return [];
  return Array.from(navigator.getGamepads()).filter((g) => g && g.connected);
}

let padCmd = { v: new THREE.Vector3(), w: new THREE.Vector3() };
setInterval(() => {
  if (!navigator.getGamepads) return;
  const before = padCmd;
  padCmd = gamepadCommand();
  if (!before.v.equals(padCmd.v) || !before.w.equals(padCmd.w)) pushVelocity();
}, 16);

function gamepadCommand() {
  const v = new THREE.Vector3(), w = new THREE.Vector3();
  const pads = connectedGamepads();
  if (!pads.length || !T.trial) return { v, w };
  const dz = (a) => (Math.abs(a) < 0.15 ? 0 : (a - Math.sign(a) * 0.15) / 0.85);
  const ext = extentOf(T.trial);
  let any = false;
  for (const gp of pads) {
    const ax = gp.axes || [];
    const b = (i) => (gp.buttons && gp.buttons[i] ? gp.buttons[i].value : 0);
    const lx = dz(ax[0] || 0), ly = dz(ax[1] || 0), rx = dz(ax[2] || 0), ry = dz(ax[3] || 0);
    v.x += lx; v.y -= ly; v.z -= ry;
    w.z -= rx;
    w.y += b(5) - b(4);
    w.x += b(7) - b(6);
    if (lx || ly || rx || ry || b(4) || b(5) || b(6) > 0.1 || b(7) > 0.1) any = true;
  }
  if (any) setInput('gamepad');
  v.multiplyScalar(0.15 * ext);
  w.multiplyScalar(Math.PI / 3);
  return { v, w };
}

// ---- Input: WebXR immersive-vr -------------------------------------------------------------
// Hold the trigger or the grip (squeeze) button to hold the object: while held, it follows the
// controller's grip pose relative to where it was grabbed (the model is a scaled table-top
// copy of the scene, so the hand's motion is scaled up). A / X starts a waiting trial.
const xrHands = {}; // handedness → { pos, quat, gamepad, grabbing, prevPos, prevQuat }

view.onXRFrame = (frame, refSpace) => {
  const dp = new THREE.Vector3(), dq = new THREE.Quaternion();
  let anyGrab = false;
  for (const src of frame.session.inputSources) {
    if (!src.gripSpace) continue;
    const p = frame.getPose(src.gripSpace, refSpace);
    if (!p) continue;
    const key = src.handedness || 'none';
    const h = xrHands[key] || (xrHands[key] = { pos: new THREE.Vector3(), quat: new THREE.Quaternion(), grabbing: false, prevPos: null, prevQuat: null });
    const o = p.transform.position, q = p.transform.orientation;
    h.pos.set(o.x, o.y, o.z);
    h.quat.set(q.x, q.y, q.z, q.w);
    h.gamepad = src.gamepad;
    const bt = src.gamepad ? src.gamepad.buttons : [];
    const startPressed = !!((bt[4] && bt[4].pressed) || (bt[5] && bt[5].pressed));
    if (startPressed && !h.startWas && T.phase === 'waiting') pressReady();
    h.startWas = startPressed;
    // Trigger or squeeze holds the object; while held it follows the grip's motion.
    const grab = !!((bt[0] && bt[0].value > 0.5) || (bt[1] && bt[1].value > 0.5));
    if (grab && h.grabbing && h.prevPos) {
      dp.add(view.threeToSceneDelta(h.pos.clone().sub(h.prevPos)));
      dq.premultiply(view.threeToSceneRotation(h.quat.clone().multiply(h.prevQuat.clone().invert())));
    }
    h.grabbing = grab;
    h.prevPos = h.pos.clone();
    h.prevQuat = h.quat.clone();
    anyGrab = anyGrab || grab;
  }
  T.xr.frames = (T.xr.frames || 0) + 1;
  T.xr.grips = Object.fromEntries(Object.entries(xrHands).map(([k, h]) => [k, [h.pos.x, h.pos.y, h.pos.z]]));
  if (anyGrab !== T.xr.grabbing) { T.xr.grabbing = anyGrab; pushVelocity(); }
  if (anyGrab) {
    setInput('xr');
    if (T.phase === 'running' && (dp.lengthSq() > 0 || dq.w < 1)) {
      loop.postMessage({ cmd: 'delta', dp: [dp.x, dp.y, dp.z], dq: [dq.x, dq.y, dq.z, dq.w] });
    }
  }
};

$('xr-card-button').addEventListener('click', () => $('xr-button').click());
$('xr-button').addEventListener('click', async () => {
  if (T.xr.active) {
    const s = view.renderer.xr.getSession();
    if (s) s.end();
    return;
  }
  try {
    const session = await navigator.xr.requestSession('immersive-vr', { optionalFeatures: ['local-floor'] });
    view.renderer.xr.setReferenceSpaceType('local-floor');
    await view.renderer.xr.setSession(session);
    view.enterXRLayout();
    T.xr.active = true;
    $('xr-button').textContent = 'Leave VR';
    if (T.phase === 'waiting') setPhase('waiting');
    session.addEventListener('end', () => {
      T.xr.active = false;
      T.xr.grabbing = false;
      for (const k of Object.keys(xrHands)) delete xrHands[k];
      view.leaveXRLayout();
      $('xr-button').textContent = 'Enter VR';
    });
  } catch (err) {
    T.xr.error = String(err && err.message ? err.message : err);
    $('input-source').textContent = `VR failed: ${T.xr.error}`;
  }
});

function setInput(src) {
  if (T.input === src) return;
  T.input = src;
  $('input-source').textContent = `input: ${src}`;
  send({ type: 'input', source: src });
}

// ---- Go -----------------------------------------------------------------------------
setPhase('connecting');
connect();
