// The 3D view: the trial's scene (z-up scene frame) drawn with three.js (y-up). Everything
// of the scene lives in `world`, rotated −90° about x, so scene (x, y, z) is three (x, z, −y):
// scene +z is up, scene +y points away from the default camera. In VR the same group is
// scaled down to a table-top model in front of the participant.
import * as THREE from './vendor/three.module.min.js';

const COLORS = {
  background: 0x10141c,
  obstacle: 0x9aaac4,
  moving: 0xe0a040,
  edge: 0xd8e2f0,
  object: 0x3d8bff,
  goal: 0x2ee07a,
  start: 0xbfc7d5,
  force: 0xff7a1a,
  torque: 0xd46bff,
  plan: 0xffe14d,
  // places by complexity (the scene's `kind`)
  place: { low: 0x6f93bf, average: 0xa77bff, high: 0xffa040, very_high: 0xff5a5a },
};

const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
const quat = (q) => new THREE.Quaternion(q[0], q[1], q[2], q[3]);

function meshGeometry(mesh) {
  const g = new THREE.BufferGeometry();
  const pos = new Float32Array(mesh.vertices.length * 3);
  mesh.vertices.forEach((v, i) => pos.set(v, 3 * i));
  g.setAttribute('position', new THREE.BufferAttribute(pos, 3));
  g.setIndex(mesh.triangles.flat());
  const flat = g.toNonIndexed();
  flat.computeVertexNormals();
  g.dispose();
  return flat;
}

function textSprite(text, color = '#ffffff', height = 0.22) {
  const c = document.createElement('canvas');
  const ctx = c.getContext('2d');
  const font = 'bold 48px system-ui, sans-serif';
  ctx.font = font;
  const w = Math.ceil(ctx.measureText(text).width) + 24;
  c.width = w; c.height = 64;
  ctx.font = font;
  ctx.fillStyle = 'rgba(10,14,20,0.75)';
  ctx.fillRect(0, 0, w, 64);
  ctx.fillStyle = color;
  ctx.textBaseline = 'middle';
  ctx.fillText(text, 12, 34);
  const tex = new THREE.CanvasTexture(c);
  tex.colorSpace = THREE.SRGBColorSpace;
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true }));
  s.scale.set((height * w) / 64, height, 1);
  s.renderOrder = 10;
  return s;
}

function disposeTree(o) {
  o.traverse((n) => {
    if (n.geometry) n.geometry.dispose();
    if (n.material) {
      if (n.material.map) n.material.map.dispose();
      n.material.dispose();
    }
  });
}

export class View {
  constructor(canvas) {
    this.canvas = canvas;
    try {
      this.renderer = new THREE.WebGLRenderer({ canvas, antialias: !/[?&]aa=0/.test(location.search), powerPreference: 'low-power' });
    } catch (e) {
      this.renderer = null;
      this.error = String(e && e.message ? e.message : e);
    }
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(COLORS.background);
    this.world = new THREE.Group();
    this.world.rotation.x = -Math.PI / 2;
    this.scene.add(this.world);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(3, 8, 5);
    this.scene.add(sun);

    this.camera = new THREE.PerspectiveCamera(34, 16 / 9, 0.05, 500);
    this.orbit = { target: new THREE.Vector3(), dist: 8, az: 0, el: 1.05 };
    this.content = null; // the trial's scene group (inside world)
    this.obstacles = new Map();
    this.overlay = new THREE.Group();
    this.world.add(this.overlay);
    this.planLine = null;
    this.maxFps = 30;
    this.lastRender = 0;
    this.xrGrips = [];
    this.onXRFrame = null;

    if (this.renderer) {
      // ?scale=F renders at F × the window's pixels (software GL: fewer pixels, less CPU).
      const m = /[?&]scale=([0-9.]+)/.exec(location.search);
      this.renderer.setPixelRatio(m ? Number(m[1]) : 1);
      this.renderer.xr.enabled = true;
      this.renderer.localClippingEnabled = true;
      for (let i = 0; i < 2; i++) {
        const grip = this.renderer.xr.getControllerGrip(i);
        const hand = new THREE.Mesh(
          new THREE.BoxGeometry(0.04, 0.03, 0.12),
          new THREE.MeshLambertMaterial({ color: 0xcfd8e6 }),
        );
        grip.add(hand);
        this.scene.add(grip);
        this.xrGrips.push(grip);
      }
      this.renderer.setAnimationLoop((time, frame) => this.frame(time, frame));
    }
    this.resize();
    window.addEventListener('resize', () => this.resize());
  }

  resize() {
    const w = window.innerWidth, h = window.innerHeight;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    if (this.renderer && !this.renderer.xr.isPresenting) this.renderer.setSize(w, h, false);
  }

  /** Scene point (array or Vector3, scene frame) → three world coordinates (desktop). */
  toThree(p) {
    const v = p.isVector3 ? p.clone() : v3(p);
    return v.applyMatrix4(this.world.matrixWorld);
  }

  setTrial(trial) {
    if (this.content) {
      this.world.remove(this.content);
      disposeTree(this.content);
    }
    this.overlay.clear();
    this.obstacles.clear();
    this.planLine = null;
    const sc = trial.scene;
    const g = new THREE.Group();
    this.content = g;
    this.world.add(g);
    const wsMin = v3(sc.workspace.min), wsMax = v3(sc.workspace.max);
    this.wsMin = wsMin; this.wsMax = wsMax;
    // Obstacles are clipped to the workspace (env1's walls are larger than it, on purpose).
    this.clipScene = [
      new THREE.Plane(new THREE.Vector3(1, 0, 0), -wsMin.x), new THREE.Plane(new THREE.Vector3(-1, 0, 0), wsMax.x),
      new THREE.Plane(new THREE.Vector3(0, 1, 0), -wsMin.y), new THREE.Plane(new THREE.Vector3(0, -1, 0), wsMax.y),
      new THREE.Plane(new THREE.Vector3(0, 0, 1), -wsMin.z), new THREE.Plane(new THREE.Vector3(0, 0, -1), wsMax.z),
    ];
    this.clipWorld = this.clipScene.map((p) => p.clone());
    this.updateClipping();
    const size = wsMax.clone().sub(wsMin);
    this.extent = Math.max(size.x, size.y, size.z);

    // Floor grid and workspace outline.
    const grid = new THREE.GridHelper(1, Math.max(2, Math.round(Math.max(size.x, size.y) * 2)), 0x3a4760, 0x283142);
    grid.rotation.x = Math.PI / 2; // three's grid lies in xz; ours in scene xy
    grid.scale.set(size.x, 1, size.y);
    grid.position.set((wsMin.x + wsMax.x) / 2, (wsMin.y + wsMax.y) / 2, wsMin.z + 0.001);
    g.add(grid);
    // Workspace: its floor outline and corner posts (a full box would clutter the view).
    const wsLines = [];
    const corners = [[wsMin.x, wsMin.y], [wsMax.x, wsMin.y], [wsMax.x, wsMax.y], [wsMin.x, wsMax.y]];
    corners.forEach(([x, y], i) => {
      const [x2, y2] = corners[(i + 1) % 4];
      wsLines.push(new THREE.Vector3(x, y, wsMin.z), new THREE.Vector3(x2, y2, wsMin.z));
      wsLines.push(new THREE.Vector3(x, y, wsMin.z), new THREE.Vector3(x, y, wsMax.z));
    });
    g.add(new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(wsLines),
      new THREE.LineBasicMaterial({ color: 0x5a6a88 })));
    const floor = new THREE.Mesh(
      new THREE.PlaneGeometry(size.x, size.y),
      new THREE.MeshBasicMaterial({ color: 0x1a2130 }),
    );
    floor.position.set((wsMin.x + wsMax.x) / 2, (wsMin.y + wsMax.y) / 2, wsMin.z - 0.002);
    g.add(floor);

    // Obstacles: translucent so that the object is never hidden, with their edges drawn.
    for (const o of sc.obstacles) {
      const geom = meshGeometry(o.mesh);
      const color = o.moving ? COLORS.moving : COLORS.obstacle;
      const m = new THREE.Mesh(geom, new THREE.MeshLambertMaterial({
        color, transparent: true, opacity: o.moving ? 0.6 : 0.42, depthWrite: false, side: THREE.DoubleSide,
        clippingPlanes: this.clipWorld,
      }));
      const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geom, 25),
        new THREE.LineBasicMaterial({ color: o.moving ? COLORS.moving : COLORS.edge, transparent: true, opacity: 0.7,
          clippingPlanes: this.clipWorld }));
      const node = new THREE.Group();
      node.add(m, edges);
      node.position.copy(v3(o.position));
      node.quaternion.copy(quat(o.orientation));
      node.name = o.name;
      g.add(node);
      this.obstacles.set(o.name, node);
    }

    // The object, its goal ghost, the start marker.
    const ob = sc.object;
    const og = meshGeometry(ob.mesh);
    this.object = new THREE.Group();
    this.object.add(new THREE.Mesh(og, new THREE.MeshLambertMaterial({ color: COLORS.object })));
    this.object.add(new THREE.LineSegments(new THREE.EdgesGeometry(og, 25), new THREE.LineBasicMaterial({ color: 0xe8f0ff })));
    g.add(this.object);
    og.computeBoundingSphere();
    this.objectRadius = og.boundingSphere.radius;

    const goal = new THREE.Group();
    goal.add(new THREE.Mesh(og, new THREE.MeshLambertMaterial({ color: COLORS.goal, transparent: true, opacity: 0.35, depthWrite: false })));
    goal.add(new THREE.LineSegments(new THREE.EdgesGeometry(og, 25), new THREE.LineBasicMaterial({ color: COLORS.goal })));
    goal.position.copy(v3(ob.goal.position));
    goal.quaternion.copy(quat(ob.goal.orientation));
    g.add(goal);
    this.goal = goal;
    const goalLabel = textSprite('GOAL', '#2ee07a', 0.06 * this.extent);
    goalLabel.position.copy(v3(ob.goal.position)).add(new THREE.Vector3(0, 0, this.objectRadius + 0.09 * this.extent));
    goalLabel.renderOrder = 12; // over the experimenter's labels
    g.add(goalLabel);

    const start = new THREE.Mesh(
      new THREE.RingGeometry(this.objectRadius * 1.1, this.objectRadius * 1.35, 32),
      new THREE.MeshBasicMaterial({ color: COLORS.start, side: THREE.DoubleSide, transparent: true, opacity: 0.8 }),
    );
    start.position.copy(v3(ob.start.position));
    g.add(start);
    const startLabel = textSprite('START', '#bfc7d5', 0.045 * this.extent);
    startLabel.position.copy(v3(ob.start.position)).add(new THREE.Vector3(0, 0, this.objectRadius + 0.09 * this.extent));
    startLabel.renderOrder = 12;
    g.add(startLabel);

    // Height cues: a line from the object down to the floor and a shadow disc on the floor.
    this.dropLine = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]),
      new THREE.LineDashedMaterial({ color: 0x9fb3d1, dashSize: 0.05, gapSize: 0.04 }));
    g.add(this.dropLine);
    this.shadow = new THREE.Mesh(new THREE.CircleGeometry(this.objectRadius, 32),
      new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.45, depthWrite: false }));
    g.add(this.shadow);

    // Guidance: force arrow and torque indicator (axis arrow + ring), at the object.
    const L = 0.2 * this.extent;
    this.arrowMax = L;
    this.forceArrow = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), L, COLORS.force, 0.3 * L, 0.15 * L);
    this.forceArrow.line.material.linewidth = 3;
    this.forceArrow.cone.material.depthTest = false;
    this.forceArrow.line.material.depthTest = false;
    this.forceArrow.renderOrder = 5;
    g.add(this.forceArrow);
    // A fat shaft, since line width is always 1 px in WebGL.
    this.forceShaft = new THREE.Mesh(new THREE.CylinderGeometry(1, 1, 1, 12),
      new THREE.MeshBasicMaterial({ color: COLORS.force, depthTest: false }));
    this.forceShaft.renderOrder = 5;
    g.add(this.forceShaft);

    this.torque = new THREE.Group();
    this.torqueArrow = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(), L * 0.6, COLORS.torque, 0.12 * L, 0.08 * L);
    this.torqueRing = new THREE.Mesh(new THREE.TorusGeometry(1, 0.06, 8, 40, Math.PI * 1.5),
      new THREE.MeshBasicMaterial({ color: COLORS.torque, depthTest: false }));
    this.torqueRing.renderOrder = 5;
    this.torqueArrow.cone.material.depthTest = false;
    this.torqueArrow.line.material.depthTest = false;
    this.torque.add(this.torqueArrow, this.torqueRing);
    g.add(this.torque);

    // Overlay (experimenter's aids): places and the plan.
    for (const p of sc.places || []) {
      const col = COLORS.place[p.kind] ?? COLORS.place.average;
      const label = textSprite(p.cluttered ? `${p.name} · cluttered` : p.name, '#' + col.toString(16).padStart(6, '0'), 0.035 * this.extent);
      const c = v3(p.min).add(v3(p.max)).multiplyScalar(0.5);
      const fullHeight = p.max[2] - p.min[2] >= 0.9 * size.z;
      if (fullHeight) {
        // A room spanning the whole height: its outline on the floor, its name in a corner.
        const z = wsMin.z + 0.004;
        const [a, b] = [p.min, p.max];
        const pts = [[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]].map(([x, y]) => new THREE.Vector3(x, y, z));
        this.overlay.add(new THREE.LineLoop(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({ color: col })));
        label.position.set(c.x, c.y, z);
      } else {
        this.overlay.add(new THREE.Box3Helper(new THREE.Box3(v3(p.min), v3(p.max)), col));
        label.position.set(c.x, c.y, p.max[2] + 0.03 * this.extent);
      }
      this.overlay.add(label);
    }
    this.setPlan(null);

    this.resetCamera();
  }

  /** The workspace clipping planes follow the world group (desktop or VR layout). */
  updateClipping() {
    if (!this.clipScene) return;
    this.world.updateMatrixWorld(true);
    this.clipScene.forEach((p, i) => this.clipWorld[i].copy(p).applyMatrix4(this.world.matrixWorld));
  }

  resetCamera() {
    const c = this.wsMin.clone().add(this.wsMax).multiplyScalar(0.5);
    c.z = this.wsMin.z + 0.25 * (this.wsMax.z - this.wsMin.z);
    this.orbit.target.copy(c);
    this.orbit.dist = 2.6 * this.extent;
    this.orbit.az = 0;
    this.orbit.el = 1.12; // rad above the horizon
    this.updateCamera();
  }

  updateCamera() {
    const o = this.orbit;
    o.el = Math.min(1.55, Math.max(0.05, o.el));
    o.dist = Math.min(10 * this.extent, Math.max(0.2 * this.extent, o.dist));
    // Scene-frame offset: from the target towards −y (rotated by az about z), raised by el.
    const off = new THREE.Vector3(Math.sin(o.az) * Math.cos(o.el), -Math.cos(o.az) * Math.cos(o.el), Math.sin(o.el)).multiplyScalar(o.dist);
    this.world.updateMatrixWorld();
    const target = this.toThree(o.target);
    const eye = this.toThree(o.target.clone().add(off));
    this.camera.position.copy(eye);
    this.camera.up.set(0, 1, 0);
    this.camera.lookAt(target);
  }

  /** The camera's right and up directions in the scene frame, and metres per pixel at the object. */
  viewBasis(objPos) {
    this.camera.updateMatrixWorld();
    const inv = new THREE.Quaternion().copy(this.world.quaternion).invert();
    const right = new THREE.Vector3().setFromMatrixColumn(this.camera.matrixWorld, 0).applyQuaternion(inv);
    const up = new THREE.Vector3().setFromMatrixColumn(this.camera.matrixWorld, 1).applyQuaternion(inv);
    const dist = this.camera.position.distanceTo(this.toThree(objPos));
    const mpp = (2 * dist * Math.tan((this.camera.fov * Math.PI) / 360)) / Math.max(1, window.innerHeight);
    return { right, up, mpp };
  }

  setOverlay(on) { this.overlay.visible = on; }

  setPlan(points) {
    if (this.planLine) {
      this.overlay.remove(this.planLine);
      disposeTree(this.planLine);
      this.planLine = null;
    }
    if (!points || points.length < 2) return;
    const grp = new THREE.Group();
    const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints(points.map(v3)),
      new THREE.LineBasicMaterial({ color: COLORS.plan, depthTest: false, transparent: true }));
    line.renderOrder = 4;
    grp.add(line);
    const dotGeom = new THREE.SphereGeometry(0.012 * this.extent, 10, 8);
    const dotMat = new THREE.MeshBasicMaterial({ color: COLORS.plan, depthTest: false });
    for (const p of points) {
      const d = new THREE.Mesh(dotGeom, dotMat);
      d.position.copy(v3(p));
      d.renderOrder = 4;
      grp.add(d);
    }
    this.planLine = grp;
    this.overlay.add(grp);
  }

  setMoving(list) {
    for (const m of list || []) {
      const node = this.obstacles.get(m.name);
      if (!node) continue;
      node.position.copy(v3(m.position));
      node.quaternion.copy(quat(m.orientation));
    }
  }

  setPose(p, q) {
    if (!this.object) return;
    this.object.position.set(p[0], p[1], p[2]);
    this.object.quaternion.set(q[0], q[1], q[2], q[3]);
    const floorZ = this.wsMin.z;
    const pts = this.dropLine.geometry.attributes.position;
    pts.setXYZ(0, p[0], p[1], p[2]);
    pts.setXYZ(1, p[0], p[1], floorZ);
    pts.needsUpdate = true;
    this.dropLine.computeLineDistances();
    this.shadow.position.set(p[0], p[1], floorZ + 0.003);
    this.forceArrow.position.copy(this.object.position);
    this.forceShaft.position.copy(this.object.position);
    this.torque.position.copy(this.object.position);
  }

  setGuidance(force, torque, forceLimit, torqueLimit) {
    if (!this.object) return;
    const f = v3(force), t = v3(torque);
    const fn = f.length(), tn = t.length();
    const fr = Math.min(1, fn / (forceLimit || 1));
    const show = fr > 0.01;
    this.forceArrow.visible = show;
    this.forceShaft.visible = show;
    if (show) {
      const dir = f.clone().divideScalar(fn);
      const len = this.objectRadius + this.arrowMax * (0.15 + 0.85 * fr);
      const head = Math.min(0.4 * len, 0.3 * this.arrowMax);
      this.forceArrow.setDirection(dir);
      this.forceArrow.setLength(len, head, 0.6 * head);
      const shaftLen = len - head;
      this.forceShaft.scale.set(0.016 * this.extent, shaftLen, 0.016 * this.extent);
      this.forceShaft.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir);
      this.forceShaft.position.copy(this.object.position).addScaledVector(dir, shaftLen / 2);
    }
    const tr = Math.min(1, tn / (torqueLimit || 1));
    this.torque.visible = tr > 0.02;
    if (this.torque.visible) {
      const axis = t.clone().divideScalar(tn);
      const q = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 0, 1), axis);
      this.torqueRing.quaternion.copy(q);
      const r = this.objectRadius * (1.3 + 1.2 * tr);
      this.torqueRing.scale.setScalar(r);
      this.torqueArrow.setDirection(axis);
      this.torqueArrow.setLength(r + this.arrowMax * 0.4 * tr, 0.1 * this.arrowMax, 0.06 * this.arrowMax);
    }
  }

  setGoalReached(on) {
    if (!this.goal) return;
    this.goal.children[0].material.opacity = on ? 0.75 : 0.35;
  }

  // ---- WebXR ------------------------------------------------------------------------
  /** A text panel floating above the model, seen only in the headset (the page's HTML is not). */
  setStatus(text) {
    if (this.statusText === text) return;
    this.statusText = text;
    if (this.status) {
      this.scene.remove(this.status);
      disposeTree(this.status);
      this.status = null;
    }
    if (!text) return;
    const lines = text.split('\n');
    const c = document.createElement('canvas');
    c.width = 1024; c.height = 80 + 70 * lines.length;
    const ctx = c.getContext('2d');
    ctx.fillStyle = 'rgba(16,21,31,0.9)';
    ctx.fillRect(0, 0, c.width, c.height);
    ctx.fillStyle = '#f2f5fa';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    lines.forEach((l, i) => {
      ctx.font = i === 0 ? 'bold 60px system-ui, sans-serif' : '46px system-ui, sans-serif';
      ctx.fillText(l, c.width / 2, 75 + 70 * i);
    });
    const tex = new THREE.CanvasTexture(c);
    tex.colorSpace = THREE.SRGBColorSpace;
    const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true }));
    sprite.scale.set(0.9, (0.9 * c.height) / c.width, 1);
    sprite.position.set(0, 1.75, -1.1);
    sprite.renderOrder = 20;
    sprite.visible = !!(this.renderer && this.renderer.xr.isPresenting);
    this.status = sprite;
    this.scene.add(sprite);
  }

  /** Puts the world in front of a standing or seated participant as a table-top model. */
  enterXRLayout() {
    const s = Math.min(0.35, 1.2 / this.extent);
    this.xrScale = s;
    this.world.scale.setScalar(s);
    const c = this.wsMin.clone().add(this.wsMax).multiplyScalar(0.5);
    // scene c → three (c.x, c.z, −c.y)·s; move it to (0, 1.0, −0.8).
    this.world.position.set(-c.x * s, 1.0 - c.z * s, -0.8 + c.y * s);
    this.updateClipping();
    if (this.status) this.status.visible = true;
  }

  leaveXRLayout() {
    this.world.scale.setScalar(1);
    this.world.position.set(0, 0, 0);
    this.updateClipping();
    if (this.status) this.status.visible = false;
    this.updateCamera();
    this.resize();
  }

  /** A three-space displacement (Vector3) → scene frame, undoing the world's pose and scale. */
  threeToSceneDelta(d) {
    const inv = new THREE.Quaternion().copy(this.world.quaternion).invert();
    return d.clone().applyQuaternion(inv).divideScalar(this.world.scale.x);
  }

  /** A three-space rotation (Quaternion) → the same rotation expressed in the scene frame. */
  threeToSceneRotation(q) {
    const w = this.world.quaternion;
    return new THREE.Quaternion().copy(w).invert().multiply(q).multiply(w);
  }

  frame(time, xrFrame) {
    const xr = this.renderer.xr.isPresenting;
    if (xr && xrFrame && this.onXRFrame) this.onXRFrame(xrFrame, this.renderer.xr.getReferenceSpace());
    if (!xr) {
      if (!(this.maxFps > 0)) return;
      if (time - this.lastRender < 1000 / this.maxFps - 1) return;
      this.lastRender = time;
    }
    const t = performance.now();
    this.renderer.render(this.scene, this.camera);
    const ms = performance.now() - t;
    this.renderMs = this.renderMs === undefined ? ms : 0.9 * this.renderMs + 0.1 * ms;
  }
}

export { THREE };
