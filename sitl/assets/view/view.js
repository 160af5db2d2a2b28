// The uauv-sitl view: a three.js scene of the vehicle and 2D strips, fed by the server's
// WebSocket (schema in docs/view.md). Read-only: the page never sends anything.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/OrbitControls.js';

const SCHEMA = 1;
const MODES = ['AIR', 'ENTRY_DECEL', 'ENTRY_FLIP', 'ENTRY_DIVE', 'WATER', 'EXIT_FLIP', 'EXIT_ACCEL', 'SURFACE'];
const MODE_COLORS = ['#f4a261', '#e9c46a', '#c77dff', '#9d4edd', '#2a9df4', '#48cae4', '#90e0ef', '#adb5bd'];
const STRIP_WINDOW_S = 60;
const MAX_TRAIL = 40000;

// What tests and other tools can read.
const view = window.view = {
  schema: SCHEMA, source: null, state: null, updates: 0, mediaSeen: [], scene: null,
  frames: null, index: 0, playing: true, speed: 1,
};

// ---- three.js scene ------------------------------------------------------------------------
// ENU (east, north, up) -> three.js (x right, y up, z toward the viewer): (e, u, -n).
const enu = (p) => new THREE.Vector3(p[0], p[2], -p[1]);

const canvas = document.getElementById('c3d');
// No MSAA and one pixel per CSS pixel: the page must stay light on a software renderer too.
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
renderer.setPixelRatio(1);
const scene = new THREE.Scene();
scene.background = new THREE.Color('#1b2836');
scene.fog = new THREE.Fog('#1b2836', 40, 160);
const camera = new THREE.PerspectiveCamera(55, 1, 0.05, 500);
camera.position.set(-1.1, 0.7, 1.3);
const controls = new OrbitControls(camera, canvas);
controls.enableDamping = true;
scene.add(new THREE.HemisphereLight('#dfefff', '#203040', 1.6));
const sun = new THREE.DirectionalLight('#ffffff', 1.5);
sun.position.set(5, 10, 3);
scene.add(sun);

// Water surface (flat: the plane the plant uses), seen from above and below.
const water = new THREE.Mesh(
  new THREE.PlaneGeometry(400, 400),
  new THREE.MeshPhongMaterial({ color: '#1f6fa8', transparent: true, opacity: 0.45, side: THREE.DoubleSide, depthWrite: false }));
water.rotation.x = -Math.PI / 2;
water.renderOrder = 2;
scene.add(water);
const grid = new THREE.GridHelper(100, 100, '#4a6b8a', '#2c4257');
grid.position.y = 0.001;
scene.add(grid);
// A moving sea (scene.surface.kind 'waves'): the plant's Airy components evaluated on a grid
// around the vehicle at the shown time, eta = sum A cos(kx x + ky y - w t + phi).
const FLAT_GEOMETRY = water.geometry;
const SEA_SIZE_M = 40, SEA_SEGMENTS = 80;
let sea = null;
function setSea(surface) {
  const comps = (surface && surface.kind === 'waves' && surface.components) || [];
  if (!comps.length) {
    sea = null;
    if (water.geometry !== FLAT_GEOMETRY) { water.geometry.dispose(); water.geometry = FLAT_GEOMETRY; }
    return;
  }
  const g = surface.gravity_m_s2 || 9.80665;
  sea = {
    terms: comps.map(([a, w, beta, phi]) => { const k = w * w / g; return [a, w, k * Math.cos(beta), k * Math.sin(beta), phi]; }),
    t: NaN,
  };
  if (water.geometry === FLAT_GEOMETRY) water.geometry = new THREE.PlaneGeometry(SEA_SIZE_M, SEA_SIZE_M, SEA_SEGMENTS, SEA_SEGMENTS);
  if (view.debug) view.debug.sea = sea;
}
// The plane's local (u, v, h) is ENU (east, north, up) once rotated into place.
function updateSea(s) {
  if (!sea || !s || s.t_s === sea.t) return;
  sea.t = s.t_s;
  const [e0, n0] = s.pos_m;
  water.position.x = e0; water.position.z = -n0;
  const pos = water.geometry.attributes.position;
  for (let i = 0; i < pos.count; i++) {
    const x = e0 + pos.getX(i), y = n0 + pos.getY(i);
    let eta = 0;
    for (const [a, w, kx, ky, phi] of sea.terms) eta += a * Math.cos(kx * x + ky * y - w * s.t_s + phi);
    pos.setZ(i, eta);
  }
  pos.needsUpdate = true;
  water.geometry.computeVertexNormals();
}
// The transition layer -eps..eps.
const layerMat = new THREE.MeshBasicMaterial({ color: '#7fd3ff', transparent: true, opacity: 0.10, side: THREE.DoubleSide, depthWrite: false });
const layerTop = new THREE.Mesh(new THREE.PlaneGeometry(60, 60), layerMat);
const layerBottom = layerTop.clone();
layerTop.rotation.x = layerBottom.rotation.x = -Math.PI / 2;
scene.add(layerTop, layerBottom);
// The sea floor grid, for depth.
const floor = new THREE.GridHelper(100, 50, '#23384b', '#1a2a38');
floor.position.y = -20;
scene.add(floor);

// The vehicle: body, four arms that turn about their own axis with the arm angle (0 air, pi
// water: the rotors end up below the arms), rotors spinning with their speed.
const vehicle = new THREE.Group();
scene.add(vehicle);
const body = new THREE.Mesh(new THREE.BoxGeometry(0.16, 0.07, 0.12), new THREE.MeshStandardMaterial({ color: '#e0e4ea', roughness: 0.5 }));
vehicle.add(body);
const nose = new THREE.Mesh(new THREE.ConeGeometry(0.025, 0.07, 12), new THREE.MeshStandardMaterial({ color: '#ff4d4d' }));
nose.rotation.z = -Math.PI / 2;
nose.position.x = 0.115;
vehicle.add(nose);
const arms = [];
const rotors = [];
function buildArms(lengthM) {
  for (const a of arms) vehicle.remove(a.yaw);
  arms.length = 0; rotors.length = 0;
  const L = lengthM || 0.2;
  // X layout; motor 1 front right, 2 rear left, 3 front left, 4 rear right (PX4 quad X).
  const angles = [-45, 135, 45, -135].map((d) => d * Math.PI / 180);
  angles.forEach((ang, i) => {
    const yaw = new THREE.Group();
    // Body FLU: angle from forward toward left; three's y rotation turns x toward -z (= left).
    yaw.rotation.y = ang;
    const flip = new THREE.Group();
    yaw.add(flip);
    const arm = new THREE.Mesh(new THREE.BoxGeometry(L, 0.018, 0.018), new THREE.MeshStandardMaterial({ color: '#5c6773' }));
    arm.position.x = L / 2;
    flip.add(arm);
    const motor = new THREE.Mesh(new THREE.CylinderGeometry(0.015, 0.015, 0.035, 12), new THREE.MeshStandardMaterial({ color: '#222' }));
    motor.position.set(L, 0.02, 0);
    flip.add(motor);
    const rotor = new THREE.Group();
    rotor.position.set(L, 0.042, 0);
    const disc = new THREE.Mesh(new THREE.CircleGeometry(L * 0.55, 32), new THREE.MeshBasicMaterial({ color: i < 2 ? '#55ff99' : '#ffaa55', transparent: true, opacity: 0.15, side: THREE.DoubleSide, depthWrite: false }));
    disc.rotation.x = -Math.PI / 2;
    rotor.add(disc);
    const blade = new THREE.Mesh(new THREE.BoxGeometry(L * 1.1, 0.004, 0.02), new THREE.MeshStandardMaterial({ color: '#111' }));
    rotor.add(blade);
    flip.add(rotor);
    vehicle.add(yaw);
    arms.push({ yaw, flip });
    rotors.push({ rotor, disc, blade, angle: 0 });
  });
}
buildArms(0.2);

// Trail, coloured by medium mode.
const trailPos = new Float32Array(MAX_TRAIL * 3);
const trailCol = new Float32Array(MAX_TRAIL * 3);
const trailGeom = new THREE.BufferGeometry();
trailGeom.setAttribute('position', new THREE.BufferAttribute(trailPos, 3));
trailGeom.setAttribute('color', new THREE.BufferAttribute(trailCol, 3));
trailGeom.setDrawRange(0, 0);
const trail = new THREE.Line(trailGeom, new THREE.LineBasicMaterial({ vertexColors: true }));
trail.frustumCulled = false;
scene.add(trail);
let trailN = 0;
const modeColor3 = MODE_COLORS.map((c) => new THREE.Color(c));
function trailPush(x, y, z, mode) {
  if (trailN >= MAX_TRAIL) {
    trailPos.copyWithin(0, 3 * (MAX_TRAIL / 2));
    trailCol.copyWithin(0, 3 * (MAX_TRAIL / 2));
    trailN = MAX_TRAIL / 2;
  }
  const v = enu([x, y, z]);
  trailPos.set([v.x, v.y, v.z], trailN * 3);
  const c = modeColor3[mode] || modeColor3[0];
  trailCol.set([c.r, c.g, c.b], trailN * 3);
  trailN++;
  trailGeom.setDrawRange(0, trailN);
  trailGeom.attributes.position.needsUpdate = true;
  trailGeom.attributes.color.needsUpdate = true;
}

// Setpoint (green) and the controller's target (yellow wire).
const setpoint = new THREE.Mesh(new THREE.SphereGeometry(0.035, 16, 12), new THREE.MeshBasicMaterial({ color: '#3cff6e', transparent: true, opacity: 0.8 }));
const target = new THREE.Mesh(new THREE.SphereGeometry(0.05, 10, 6), new THREE.MeshBasicMaterial({ color: '#ffe14d', wireframe: true }));
setpoint.visible = target.visible = false;
scene.add(setpoint, target);

// Mission, fence, limits: rebuilt when the scene changes.
const sceneGroup = new THREE.Group();
scene.add(sceneGroup);
function applyScene(sc) {
  if (!sc) return;
  view.scene = sc;
  while (sceneGroup.children.length) sceneGroup.remove(sceneGroup.children[0]);
  const eps = sc.layer_eps_m || 0.25;
  const zs = (sc.surface && sc.surface.z_m) || 0;
  water.position.y = zs; grid.position.y = zs + 0.001;
  setSea(sc.surface);
  layerTop.position.y = zs + eps; layerBottom.position.y = zs - eps;
  buildArms(sc.arm_length_m);
  const wps = sc.waypoints_m || [];
  if (wps.length) {
    const pts = wps.map(enu);
    sceneGroup.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineDashedMaterial({ color: '#ff5ccd', dashSize: 0.3, gapSize: 0.2 })).computeLineDistances());
    for (const p of pts) {
      const m = new THREE.Mesh(new THREE.OctahedronGeometry(0.12), new THREE.MeshBasicMaterial({ color: '#ff5ccd' }));
      m.position.copy(p);
      sceneGroup.add(m);
    }
  }
  const fenceMat = (inc) => new THREE.LineBasicMaterial({ color: inc ? '#ff4040' : '#ffa040' });
  for (const c of sc.fence_circles || []) {
    const pts = [];
    for (let i = 0; i <= 64; i++) {
      const a = i / 64 * Math.PI * 2;
      pts.push(enu([c.center_m[0] + c.radius_m * Math.cos(a), c.center_m[1] + c.radius_m * Math.sin(a), zs]));
    }
    sceneGroup.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), fenceMat(c.inclusion)));
  }
  for (const p of sc.fence_polygons || []) {
    const pts = p.vertices_m.map((v) => enu([v[0], v[1], zs]));
    if (pts.length) pts.push(pts[0]);
    sceneGroup.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), fenceMat(p.inclusion)));
  }
  const limitPlane = (z, color) => {
    const m = new THREE.Mesh(new THREE.PlaneGeometry(40, 40), new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.12, side: THREE.DoubleSide, depthWrite: false }));
    m.rotation.x = -Math.PI / 2; m.position.y = z;
    sceneGroup.add(m);
    const e = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.PlaneGeometry(40, 40)), new THREE.LineBasicMaterial({ color }));
    e.rotation.x = -Math.PI / 2; e.position.y = z;
    sceneGroup.add(e);
  };
  if (sc.alt_max_m) limitPlane(zs + sc.alt_max_m, '#ff6060');
  if (sc.depth_max_m) limitPlane(zs - sc.depth_max_m, '#ff9040');
}

// ---- applying a state ----------------------------------------------------------------------
let lastPos = null;
function applyState(s) {
  if (!s) return;
  view.state = s;
  const last = view.mediaSeen[view.mediaSeen.length - 1];
  if (s.medium && s.medium !== last) view.mediaSeen.push(s.medium);
  const p = enu(s.pos_m);
  vehicle.position.copy(p);
  // Body FLU -> ENU quaternion, in three's axes: (x, z, -y), w.
  vehicle.quaternion.set(s.q[1], s.q[3], -s.q[2], s.q[0]);
  for (const a of arms) a.flip.rotation.x = s.arm_rad;
  // Camera follows: move it with the vehicle, keeping the orbit the user chose.
  if (lastPos) camera.position.add(p.clone().sub(lastPos));
  else camera.position.copy(p).add(new THREE.Vector3(-1.1, 0.7, 1.3));
  controls.target.copy(p);
  lastPos = p;
  setpoint.visible = !!s.setpoint_m;
  if (s.setpoint_m) setpoint.position.copy(enu(s.setpoint_m));
  target.visible = !!s.target_m;
  if (s.target_m) target.position.copy(enu(s.target_m));
  panelsDue = true;
}
// The 2D panels follow the latest state once a frame, however many states arrived since.
let panelsDue = false;

// ---- 2D panels -----------------------------------------------------------------------------
const $ = (id) => document.getElementById(id);
const deg = (r) => (r * 180 / Math.PI).toFixed(0);
let maxRpm = 10000;
function panels(s) {
  $('t').textContent = s.t_s.toFixed(2);
  $('z').textContent = s.pos_m[2].toFixed(2);
  $('arm').textContent = deg(s.arm_rad);
  $('ks').textContent = s.ks.toFixed(2);
  $('spd').textContent = Math.hypot(...s.vel_m_s).toFixed(2);
  $('eul').textContent = s.euler_rad.map(deg).join(' / ');
  const m = $('medium');
  m.textContent = s.medium;
  m.style.background = MODE_COLORS[s.medium_num] || '#888';
  $('fmode').textContent = s.flight_mode || '';
  $('armed').textContent = s.armed === true ? 'ARMED' : s.armed === false ? 'disarmed' : '';
  const l = s.link;
  $('link').textContent = l ? `${l.peers_heard} peer(s) heard, signing ${l.signing ? 'on' : 'off'}${l.lost ? ', LOST' : ''}` : 'recording';
  // Rotors.
  const cv = $('rotors'), g = cv.getContext('2d');
  g.clearRect(0, 0, cv.width, cv.height);
  const rpm = (w) => w * 60 / (2 * Math.PI);
  for (const w of s.omega_rad_s.concat(s.omega_cmd_rad_s)) maxRpm = Math.max(maxRpm, rpm(w));
  for (let i = 0; i < 4; i++) {
    const y = 4 + i * 16, wd = cv.width - 90;
    g.fillStyle = '#8a9aab'; g.font = '11px monospace';
    g.fillText(`M${i + 1} ${rpm(s.omega_rad_s[i]).toFixed(0).padStart(5)}`, 2, y + 10);
    g.fillStyle = '#2a9df4';
    g.fillRect(88, y, wd * rpm(s.omega_rad_s[i]) / maxRpm, 11);
    g.strokeStyle = '#ffe14d';
    g.strokeRect(88, y, wd * rpm(s.omega_cmd_rad_s[i]) / maxRpm, 11);
  }
}

// Time series for the strips: [t, z, mode] and [t, armed].
let series = [];
let armedSeries = [];
function drawStrips(tNow, t0, t1) {
  const cv = $('strip'), g = cv.getContext('2d');
  const W = cv.width, H = cv.height;
  g.clearRect(0, 0, W, H);
  const inWin = series.filter((p) => p[0] >= t0 && p[0] <= t1);
  let zmin = -1, zmax = 1;
  for (const p of inWin) { zmin = Math.min(zmin, p[1]); zmax = Math.max(zmax, p[1]); }
  const pad = 0.1 * (zmax - zmin);
  zmin -= pad; zmax += pad;
  const X = (t) => 30 + (W - 34) * (t - t0) / Math.max(1e-9, t1 - t0);
  const Y = (z) => H - 4 - (H - 8) * (z - zmin) / (zmax - zmin);
  const eps = (view.scene && view.scene.layer_eps_m) || 0.25;
  g.fillStyle = 'rgba(127,211,255,0.18)';
  g.fillRect(30, Y(eps), W - 34, Y(-eps) - Y(eps));
  g.strokeStyle = '#2a6f9f'; g.beginPath(); g.moveTo(30, Y(0)); g.lineTo(W - 4, Y(0)); g.stroke();
  g.fillStyle = '#8a9aab'; g.font = '10px monospace';
  g.fillText(zmax.toFixed(1), 0, 10); g.fillText(zmin.toFixed(1), 0, H - 4); g.fillText('0', 18, Y(0) + 3);
  g.lineWidth = 2;
  // One path per run of the same mode, at most one point per pixel column.
  let i = 0;
  while (i < inWin.length - 1) {
    const mode = inWin[i + 1][2];
    g.strokeStyle = MODE_COLORS[mode] || '#fff';
    g.beginPath(); g.moveTo(X(inWin[i][0]), Y(inWin[i][1]));
    let lastX = -1;
    while (i < inWin.length - 1 && inWin[i + 1][2] === mode) {
      i++;
      const x = Math.round(X(inWin[i][0]));
      if (x !== lastX || i === inWin.length - 1) { g.lineTo(X(inWin[i][0]), Y(inWin[i][1])); lastX = x; }
    }
    g.stroke();
  }
  g.lineWidth = 1;
  g.strokeStyle = '#ffffff'; g.beginPath(); g.moveTo(X(tNow), 0); g.lineTo(X(tNow), H); g.stroke();
  // Mode timeline and armed bar.
  const mc = $('modes'), m = mc.getContext('2d');
  m.clearRect(0, 0, mc.width, mc.height);
  // One rectangle per run of the same value.
  const runs = (pts, value, y, h, color) => {
    let j = 0;
    while (j < pts.length - 1) {
      const v = value(pts[j]);
      let k = j + 1;
      while (k < pts.length - 1 && value(pts[k]) === v) k++;
      m.fillStyle = color(v);
      m.fillRect(X(pts[j][0]), y, Math.max(1, X(pts[k][0]) - X(pts[j][0]) + 0.5), h);
      j = k;
    }
  };
  runs(inWin, (p) => p[2], 2, 26, (v) => MODE_COLORS[v] || '#888');
  const aw = armedSeries.filter((p) => p[0] >= t0 && p[0] <= t1);
  runs(aw, (p) => p[1], 32, 10, (v) => (v ? '#e63946' : '#3a4654'));
  m.strokeStyle = '#fff'; m.beginPath(); m.moveTo(X(tNow), 0); m.lineTo(X(tNow), mc.height); m.stroke();
}

function addTexts(texts) {
  const box = $('texts');
  for (const t of texts || []) {
    const d = document.createElement('div');
    d.className = 'sev' + t.severity;
    d.textContent = `${t.t_s.toFixed(2)} ${t.text}`;
    box.prepend(d);
  }
  while (box.children.length > 100) box.removeChild(box.lastChild);
}

// ---- the stream ----------------------------------------------------------------------------
function onTrack(track) {
  for (const [t, x, y, z, mode] of track || []) {
    const name = MODES[mode];
    if (name && name !== view.mediaSeen[view.mediaSeen.length - 1]) view.mediaSeen.push(name);
    trailPush(x, y, z, mode);
    series.push([t, z, mode]);
  }
  if (series.length > 100000) series = series.slice(-50000);
}

function onMessage(msg) {
  if (msg.v !== SCHEMA) {
    $('title').textContent = `schema ${msg.v} (this page reads ${SCHEMA})`;
    return;
  }
  if (msg.type === 'hello') {
    view.source = msg.source;
    $('title').textContent = `${msg.source}: ${msg.name}`;
    document.title = `uauv-sitl view: ${msg.name}`;
    applyScene(msg.scene);
    onTrack(msg.track);
    addTexts(msg.texts);
    if (msg.state) applyState(msg.state);
  } else if (msg.type === 'state') {
    view.updates++;
    if (msg.scene) applyScene(msg.scene);
    onTrack(msg.track);
    addTexts(msg.texts);
    const s = msg.state;
    if (s.armed !== null && s.armed !== undefined) armedSeries.push([s.t_s, s.armed]);
    if (armedSeries.length > 100000) armedSeries = armedSeries.slice(-50000);
    applyState(s);
  } else if (msg.type === 'recording') {
    startPlayer(msg.frames, msg.texts);
  }
}

function connect() {
  const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
  ws.onopen = () => { $('conn').textContent = ''; };
  ws.onmessage = (e) => { try { onMessage(JSON.parse(e.data)); } catch (err) { console.error('view: cannot show a message:', err && err.stack ? err.stack : err); } };
  ws.onclose = () => {
    $('conn').textContent = '(disconnected)';
    if (view.source !== 'recording') setTimeout(connect, 2000);
  };
}
connect();

// ---- recordings: play, pause, speed, scrub -------------------------------------------------
let playT = 0;
let recTexts = [], recTextsShown = -1;
function startPlayer(frames, texts) {
  view.frames = frames;
  recTexts = texts || [];
  document.body.classList.add('recording');
  $('player').hidden = false;
  trailN = 0;
  series = frames.map((f) => [f.t_s, f.pos_m[2], f.medium_num]);
  armedSeries = frames.filter((f) => f.armed !== null).map((f) => [f.t_s, f.armed]);
  for (const f of frames) trailPush(f.pos_m[0], f.pos_m[1], f.pos_m[2], f.medium_num);
  $('scrub').max = String(frames.length - 1);
  playT = frames[0].t_s;
  seek(0);
  resize();
}
function indexAt(t) {
  const f = view.frames;
  let lo = 0, hi = f.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (f[mid].t_s <= t) lo = mid; else hi = mid - 1; }
  return lo;
}
function seek(i) {
  const f = view.frames;
  view.index = Math.max(0, Math.min(f.length - 1, i));
  trailGeom.setDrawRange(0, view.index + 1);
  applyState(f[view.index]);
  $('scrub').value = String(view.index);
  $('ptime').textContent = `${f[view.index].t_s.toFixed(2)} / ${f[f.length - 1].t_s.toFixed(2)} s`;
  // A tlog's STATUSTEXTs, those sent up to the shown time.
  let n = 0;
  while (n < recTexts.length && recTexts[n].t_s <= f[view.index].t_s) n++;
  if (n !== recTextsShown) {
    recTextsShown = n;
    $('texts').replaceChildren();
    addTexts(recTexts.slice(Math.max(0, n - 100), n));
  }
}
$('play').onclick = () => { view.playing = !view.playing; $('play').textContent = view.playing ? 'pause' : 'play'; };
$('speed').onchange = (e) => { view.speed = Number(e.target.value); };
$('scrub').oninput = (e) => {
  const i = Number(e.target.value);
  playT = view.frames[i].t_s;
  seek(i);
};

// ---- render loop ---------------------------------------------------------------------------
function resize() {
  const r = canvas.parentElement.getBoundingClientRect();
  renderer.setSize(r.width, r.height, false);
  camera.aspect = r.width / Math.max(1, r.height);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();
let lastWall = performance.now();
let frames = 0, fpsSince = performance.now();
let lastStrips = 0;
const MIN_FRAME_MS = 1000 / 30;
function frame(now) {
  requestAnimationFrame(frame);
  // At most 30 pictures a second, so that a slow (software) renderer leaves time for the stream.
  if (now - lastWall < MIN_FRAME_MS) return;
  const dt = Math.min(0.1, (now - lastWall) / 1000);
  lastWall = now;
  if (view.frames && view.playing) {
    const f = view.frames;
    playT += dt * view.speed;
    if (playT > f[f.length - 1].t_s) { playT = f[f.length - 1].t_s; view.playing = false; $('play').textContent = 'play'; }
    const i = indexAt(playT);
    if (i !== view.index) seek(i);
  }
  const s = view.state;
  frames++;
  if (now - fpsSince > 1000) { view.fps = frames * 1000 / (now - fpsSince); frames = 0; fpsSince = now; }
  if (s && panelsDue) { panelsDue = false; panels(s); }
  if (s) {
    // Rotors: the blades turn at a visible fraction of their speed; the disc brightens with it.
    for (let i = 0; i < 4; i++) {
      const w = s.omega_rad_s[i];
      const r = rotors[i];
      if (!r) continue;
      r.angle += dt * w / 25 * (i % 2 ? -1 : 1);
      r.blade.rotation.y = r.angle;
      r.disc.material.opacity = 0.08 + 0.5 * Math.min(1, w / 900);
    }
    if (now - lastStrips > 200) {
      lastStrips = now;
      if (view.frames) {
        const f = view.frames;
        drawStrips(s.t_s, f[0].t_s, f[f.length - 1].t_s);
      } else {
        drawStrips(s.t_s, Math.max(0, s.t_s - STRIP_WINDOW_S), Math.max(STRIP_WINDOW_S, s.t_s));
      }
    }
  }
  controls.update();
  updateSea(view.state);
  renderer.render(scene, camera);
}
requestAnimationFrame(frame);
// For tests and the curious (the console): the scene's parts.
view.debug = { THREE, renderer, scene, camera, vehicle, controls };
