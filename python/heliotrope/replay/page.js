// heliotrope replay: the 3D scene, timeline and strip charts of replay.html.
//
// Frames: the scene is built in GCRF (km); the Earth group turns it into ITRF by
// C_ITRF,GCRF = R3(a) P (a: earth_rotation_angle_rad, P: the run's constant
// precession-nutation remainder); the spacecraft group maps bus-frame metres to
// GCRF with q_bi (scalar last, inertial to body: three.js's Quaternion(e1, e2,
// e3, eta) is the body-to-GCRF rotation C_IB). Each camera preset is a view
// frame (origin and rotation from GCRF) applied to the scene's root, so the
// camera's own coordinates stay small and OrbitControls keeps +Z up.
'use strict';

(function () {
const DATA = JSON.parse(document.getElementById('replay-data').textContent);
const R_EQ_KM = 6378.137, R_POL_KM = 6356.752314245, E2 = 6.69437999014e-3;
const MU_KM3_S2 = 398600.4418;
const DEG = Math.PI / 180;
const MODES = ['detumble', 'Sun-safe', 'target', 'slew'];
const COLORS = { orbit: 0xffd34d, track: 0xff8c42, payload: 0xff4fd8, los: 0x3ec46d, losIdle: 0xff9f1c, sun: 0xffe27a,
                 boresight: 0x5ad1ff, keepSun: 0xffe27a, keepEarth: 0x5ad1ff, keepMoon: 0xb8c0cc, violated: 0xff3b30 };
const CASE_LINE = ['#4aa3ff', '#b07cff', '#3ec46d', '#ff9f1c'];

// ------------------------------------------------------------------ data

function floats(b64) {
  const s = atob(b64);
  const bytes = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) bytes[i] = s.charCodeAt(i);
  return new Float32Array(bytes.buffer);
}

const wrapPi = (x) => x - 2 * Math.PI * Math.floor((x + Math.PI) / (2 * Math.PI));
const wrap180 = (x) => x - 360 * Math.floor((x + 180) / 360);

/** One case's decimated state samples, interpolated at any time. */
class Track {
  constructor(name, packed) {
    this.name = name;
    this.ch = {};
    for (const [k, v] of Object.entries(packed.state)) this.ch[k] = floats(v);
    this.t = this.ch.t_s;
    this.n = this.t.length;
    this.arrays = Object.keys(this.ch).filter((k) => /^theta_deg_\d+$/.test(k)).length;
    this.stValid = Object.keys(this.ch).filter((k) => /^star_tracker_valid/.test(k)).sort();
    this.events = packed.events;
    this.chartT = floats(packed.charts.t);
    this.charts = {};
    for (const [k, v] of Object.entries(packed.charts.channels)) this.charts[k] = { min: floats(v.min), max: floats(v.max) };
  }
  /** Sample index i and fraction f with t[i] <= t < t[i + 1]. */
  locate(t) {
    const ts = this.t;
    if (t <= ts[0]) return [0, 0];
    if (t >= ts[this.n - 1]) return [Math.max(0, this.n - 2), this.n > 1 ? 1 : 0];
    let lo = 0, hi = this.n - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (ts[mid] <= t) lo = mid; else hi = mid; }
    return [lo, (t - ts[lo]) / (ts[lo + 1] - ts[lo])];
  }
  lin(k, i, f) { const c = this.ch[k]; return f === 0 || i + 1 >= this.n ? c[i] : c[i] + f * (c[i + 1] - c[i]); }
  step(k, i, f) { return this.ch[k][f >= 1 && i + 1 < this.n ? i + 1 : i]; }
  angleDeg(k, i, f) { const c = this.ch[k]; return i + 1 >= this.n ? c[i] : c[i] + f * wrap180(c[i + 1] - c[i]); }
  vec(prefix, i, f) {
    return new THREE.Vector3(this.lin(prefix + 'x', i, f), this.lin(prefix + 'y', i, f), this.lin(prefix + 'z', i, f));
  }
  /** GCRF position [km]: cubic Hermite from the bracketing positions and velocities. */
  position(i, f) {
    const c = this.ch, j = Math.min(i + 1, this.n - 1), dt = this.t[j] - this.t[i];
    const h00 = 2 * f ** 3 - 3 * f ** 2 + 1, h10 = f ** 3 - 2 * f ** 2 + f, h01 = -2 * f ** 3 + 3 * f ** 2, h11 = f ** 3 - f ** 2;
    const p = (a) => h00 * c[`r_gcrf_${a}_km`][i] + h10 * dt * c[`v_gcrf_${a}_km_s`][i] + h01 * c[`r_gcrf_${a}_km`][j] + h11 * dt * c[`v_gcrf_${a}_km_s`][j];
    return new THREE.Vector3(p('x'), p('y'), p('z'));
  }
  positionAt(i) { return new THREE.Vector3(this.ch.r_gcrf_x_km[i], this.ch.r_gcrf_y_km[i], this.ch.r_gcrf_z_km[i]); }
  velocity(i, f) {
    return new THREE.Vector3(this.lin('v_gcrf_x_km_s', i, f), this.lin('v_gcrf_y_km_s', i, f), this.lin('v_gcrf_z_km_s', i, f));
  }
  /** Body-to-GCRF rotation (three.js quaternion of q_bi), slerped. */
  attitude(i, f) {
    const q = (k) => new THREE.Quaternion(this.ch.q_bi_e1[k], this.ch.q_bi_e2[k], this.ch.q_bi_e3[k], this.ch.q_bi_eta[k]).normalize();
    return f === 0 || i + 1 >= this.n ? q(i) : new THREE.Quaternion().slerpQuaternions(q(i), q(i + 1), f);
  }
  era(i, f) { const a = this.ch.earth_rotation_angle_rad; return i + 1 >= this.n ? a[i] : a[i] + f * wrapPi(a[i + 1] - a[i]); }
}

/** C_ITRF,GCRF = R3(a) P as a THREE.Matrix3 (maps GCRF components to ITRF). */
const P = new THREE.Matrix3().set(...DATA.meta.pole_correction);
function itrfFromGcrf(a) {
  const c = Math.cos(a), s = Math.sin(a);
  return new THREE.Matrix3().set(c, s, 0, -s, c, 0, 0, 0, 1).multiply(P);
}
function geodeticToItrf(latDeg, lonDeg, altKm) {
  const la = latDeg * DEG, lo = lonDeg * DEG, n = R_EQ_KM / Math.sqrt(1 - E2 * Math.sin(la) ** 2);
  return new THREE.Vector3((n + altKm) * Math.cos(la) * Math.cos(lo), (n + altKm) * Math.cos(la) * Math.sin(lo),
                           (n * (1 - E2) + altKm) * Math.sin(la));
}
/** Geodetic [lat_deg, lon_deg, h_km] of an ITRF point (Bowring's formula, sub-millimetre in LEO). */
function itrfToGeodetic(p) {
  const ep2 = E2 / (1 - E2), rho = Math.hypot(p.x, p.y), th = Math.atan2(p.z * R_EQ_KM, rho * R_POL_KM);
  const lat = Math.atan2(p.z + ep2 * R_POL_KM * Math.sin(th) ** 3, rho - E2 * R_EQ_KM * Math.cos(th) ** 3);
  const n = R_EQ_KM / Math.sqrt(1 - E2 * Math.sin(lat) ** 2);
  return [lat / DEG, Math.atan2(p.y, p.x) / DEG, rho / Math.cos(lat) - n];
}
/** The point of the ellipsoid (lifted by liftKm) under the direction of p. */
function surfaceUnder(p, liftKm) {
  const u = p.clone().normalize();
  const r = 1 / Math.sqrt((u.x ** 2 + u.y ** 2) / R_EQ_KM ** 2 + u.z ** 2 / R_POL_KM ** 2);
  return u.multiplyScalar(r + liftKm);
}
/** First hit of the ray origin + s dir (s > 0) on the ellipsoid, or null. */
function rayEllipsoid(origin, dir) {
  const k = R_EQ_KM / R_POL_KM;
  const o = new THREE.Vector3(origin.x, origin.y, origin.z * k), d = new THREE.Vector3(dir.x, dir.y, dir.z * k);
  const a = d.dot(d), b = 2 * o.dot(d), c = o.dot(o) - R_EQ_KM ** 2, disc = b * b - 4 * a * c;
  if (disc < 0) return null;
  const s = (-b - Math.sqrt(disc)) / (2 * a);
  return s > 0 ? origin.clone().addScaledVector(dir, s) : null;
}
function matrix4From3(m, t) {
  const e = m.elements;  // column-major
  return new THREE.Matrix4().set(e[0], e[3], e[6], t ? t.x : 0, e[1], e[4], e[7], t ? t.y : 0, e[2], e[5], e[8], t ? t.z : 0, 0, 0, 0, 1);
}

// ------------------------------------------------------------------ Earth texture (Natural Earth land, drawn here)

async function landRings() {
  const gz = Uint8Array.from(atob(document.getElementById('replay-land').textContent.trim()), (c) => c.charCodeAt(0));
  const buf = await new Response(new Blob([gz]).stream().pipeThrough(new DecompressionStream('gzip'))).arrayBuffer();
  const view = new DataView(buf), count = view.getUint32(0, true), rings = [];
  let o = 4 + 4 * count;
  for (let r = 0; r < count; r++) {
    const len = view.getUint32(4 + 4 * r, true), ring = new Float32Array(2 * len);
    let lon = 0, lat = 0;
    for (let k = 0; k < len; k++, o += 4) {
      lon = (lon + view.getInt16(o, true)) << 16 >> 16;
      lat = (lat + view.getInt16(o + 2, true)) << 16 >> 16;
      ring[2 * k] = lon / 100; ring[2 * k + 1] = lat / 100;
    }
    rings.push(ring);
  }
  return rings;
}

function earthTexture(rings) {
  const W = 4096, H = 2048, cv = document.createElement('canvas');
  cv.width = W; cv.height = H;
  const g = cv.getContext('2d');
  const x = (lon) => (lon + 180) / 360 * W, y = (lat) => (90 - lat) / 180 * H;
  const land = document.createElement('canvas');
  land.width = W; land.height = H;
  const lc = land.getContext('2d');
  // Rings are unwrapped across the antimeridian and drawn at -360, 0 and +360 deg; a ring
  // that goes once around a pole (Antarctica) is closed along that pole's edge of the map.
  const path = new Path2D();
  for (const r of rings) {
    const lon = [r[0]], lat = [r[1]];
    for (let k = 2; k < r.length; k += 2) {
      const prev = lon[lon.length - 1];
      lon.push(prev + wrap180(r[k] - prev)); lat.push(r[k + 1]);
    }
    const turn = lon[lon.length - 1] - lon[0];
    if (Math.abs(turn) > 180) {
      const pole = lat.reduce((a, b) => a + b, 0) > 0 ? 90 : -90;
      lon.push(lon[lon.length - 1], lon[0]); lat.push(pole, pole);
    }
    for (const shift of [-360, 0, 360]) {
      for (let k = 0; k < lon.length; k++) (k ? path.lineTo : path.moveTo).call(path, x(lon[k] + shift), y(lat[k]));
      path.closePath();
    }
  }
  lc.fillStyle = '#5f8a45'; lc.fill(path, 'evenodd');
  lc.globalCompositeOperation = 'source-atop';         // ice caps, over land only
  lc.fillStyle = '#e8eef2'; lc.fillRect(0, 0, W, y(72)); lc.fillRect(0, y(-62), W, H - y(-62));
  g.fillStyle = '#123e6b'; g.fillRect(0, 0, W, H);
  g.drawImage(land, 0, 0);
  g.strokeStyle = 'rgba(220,235,255,0.55)'; g.lineWidth = 1.2; g.stroke(path);
  g.strokeStyle = 'rgba(255,255,255,0.18)'; g.lineWidth = 1;
  for (let l = -180; l <= 180; l += 30) { g.beginPath(); g.moveTo(x(l), 0); g.lineTo(x(l), H); g.stroke(); }
  for (let l = -60; l <= 60; l += 30) { g.beginPath(); g.moveTo(0, y(l)); g.lineTo(W, y(l)); g.stroke(); }
  const tex = new THREE.CanvasTexture(cv);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.anisotropy = 4;
  return tex;
}

function earthGeometry() {
  const geo = new THREE.SphereGeometry(R_EQ_KM, 128, 64);
  geo.rotateX(Math.PI / 2);                       // three's +Y pole -> ITRF +Z; texture centre (lon 0) on +X
  geo.scale(1, 1, R_POL_KM / R_EQ_KM);
  return geo;
}

// ------------------------------------------------------------------ spacecraft model (metres, bus frame)

const MODEL_SIZE_M = (() => {
  let r = 0.5;
  for (const b of DATA.craft.bodies) {
    const base = new THREE.Vector3(...b.position_m).length();
    for (const p of b.panels) r = Math.max(r, base + new THREE.Vector3(...p.center_m).length() + p.length_m / 2);
    for (const x of b.boxes) r = Math.max(r, base + new THREE.Vector3(...x.center_m).length() + new THREE.Vector3(...x.size_m).length() / 2);
  }
  return r;
})();

function arrow(dir, length, color) {
  return new THREE.ArrowHelper(new THREE.Vector3(...dir).normalize(), new THREE.Vector3(), length, color, 0.18 * length, 0.07 * length);
}

/** A keep-out cone of half-angle deg about +dir with its apex at the origin. */
function cone(dir, halfDeg, length, color) {
  const h = Math.min(halfDeg, 85) * DEG;
  const geo = new THREE.ConeGeometry(length * Math.tan(h), length, 40, 1, true);
  geo.translate(0, -length / 2, 0);
  const mat = new THREE.MeshBasicMaterial({ color, transparent: true, opacity: 0.16, side: THREE.DoubleSide, depthWrite: false });
  const m = new THREE.Mesh(geo, mat);
  m.quaternion.setFromUnitVectors(new THREE.Vector3(0, -1, 0), new THREE.Vector3(...dir).normalize());
  m.userData = { color };
  return m;
}

function buildCraft(dimmable) {
  const mat = (color, extra) => { const m = new THREE.MeshLambertMaterial({ color, ...extra }); dimmable.push([m, new THREE.Color(color)]); return m; };
  const busMat = mat(0xc9a04a), cellMat = mat(0x1f3a8a), backMat = mat(0xd9dde3);
  const bodies = [], joints = [];
  for (const b of DATA.craft.bodies) {
    const g = new THREE.Group();
    g.position.set(...b.position_m);
    for (const x of b.boxes) {
      const m = new THREE.Mesh(new THREE.BoxGeometry(...x.size_m), busMat);
      m.position.set(...x.center_m);
      g.add(m);
    }
    for (const p of b.panels) {
      const n = new THREE.Vector3(...p.normal), u = new THREE.Vector3(...p.u), v = new THREE.Vector3().crossVectors(n, u);
      const m = new THREE.Mesh(new THREE.PlaneGeometry(p.length_m, p.width_m), p.cells ? cellMat : backMat);
      m.quaternion.setFromRotationMatrix(new THREE.Matrix4().makeBasis(u, v, n));
      m.position.set(...p.center_m).addScaledVector(n, 0.004);
      g.add(m);
    }
    if (!b.boxes.length && !b.panels.length) {          // no surfaces given: joint-to-CoM rod and a ball
      const com = new THREE.Vector3(...b.com_m), len = com.length();
      const ball = new THREE.Mesh(new THREE.SphereGeometry(0.03, 12, 8), backMat);
      ball.position.copy(com);
      g.add(ball);
      if (len > 1e-3) {
        const rod = new THREE.Mesh(new THREE.CylinderGeometry(0.015, 0.015, len, 8), backMat);
        rod.position.copy(com).multiplyScalar(0.5);
        rod.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), com.clone().normalize());
        g.add(rod);
      }
    }
    if (b.parent < 0) bodies.push(g); else { bodies[b.parent].add(g); bodies.push(g); joints.push({ group: g, axis: new THREE.Vector3(...b.axis).normalize(), body: b }); }
  }
  const body = bodies[0];
  body.add(arrow(DATA.craft.payload_axis_b, 1.3 * MODEL_SIZE_M, COLORS.payload));
  const heads = DATA.craft.star_trackers.map((h) => {
    const L = 0.55 * MODEL_SIZE_M;
    const cones = { sun: cone(h.boresight_b, h.sun_keepout_deg, L, COLORS.keepSun),
                    earth: cone(h.boresight_b, h.earth_limb_keepout_deg, 0.8 * L, COLORS.keepEarth),
                    moon: cone(h.boresight_b, h.moon_keepout_deg, 1.1 * L, COLORS.keepMoon) };
    body.add(arrow(h.boresight_b, 1.6 * L, COLORS.boresight), cones.sun, cones.earth, cones.moon);
    return { spec: h, bore: new THREE.Vector3(...h.boresight_b).normalize(), cones };
  });
  return { body, joints, heads };
}

// ------------------------------------------------------------------ one case's scene

const texturePromise = landRings().then(earthTexture);
const sharedEarthGeo = earthGeometry();

class CaseScene {
  constructor(track, texture) {
    this.track = track;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x02050a);
    this.root = new THREE.Group();
    this.root.matrixAutoUpdate = false;
    this.scene.add(this.root);
    this.sun = new THREE.DirectionalLight(0xffffff, 3.2);
    this.root.add(this.sun, this.sun.target);
    this.scene.add(new THREE.AmbientLight(0x9fb4cc, 0.6));

    this.earth = new THREE.Group();
    this.earth.matrixAutoUpdate = false;
    this.earth.add(new THREE.Mesh(sharedEarthGeo, new THREE.MeshLambertMaterial({ map: texture })));
    this.root.add(this.earth);

    const tg = DATA.targets, pos = new Float32Array(3 * tg.lat_deg.length);
    this.sites = tg.lat_deg.map((lat, k) => geodeticToItrf(lat, tg.lon_deg[k], tg.alt_km[k] + 1));
    this.sites.forEach((p, k) => p.toArray(pos, 3 * k));
    const sg = new THREE.BufferGeometry();
    sg.setAttribute('position', new THREE.BufferAttribute(pos, 3));
    this.earth.add(new THREE.Points(sg, new THREE.PointsMaterial({ color: 0xdde6f0, size: 4, sizeAttenuation: false })));
    this.active = this.marker(0x3ec46d, 11);
    this.earth.add(this.active);

    const period = 2 * Math.PI * Math.sqrt(track.positionAt(0).length() ** 3 / MU_KM3_S2);
    const dt = track.n > 1 ? (track.t[track.n - 1] - track.t[0]) / (track.n - 1) : 1;
    this.window = period;
    this.maxPts = Math.min(track.n, Math.ceil(2 * period / dt) + 4) + 1;
    this.orbit = this.polyline(this.maxPts);
    this.track3d = this.polyline(this.maxPts);
    this.root.add(this.orbit);
    this.earth.add(this.track3d);

    this.los = this.segment(COLORS.los);
    this.ray = this.segment(COLORS.payload);
    this.hit = this.marker(COLORS.payload, 7);
    this.root.add(this.los, this.ray, this.hit);

    const shadow = new THREE.CylinderGeometry(R_EQ_KM, R_EQ_KM, 8 * R_EQ_KM, 64, 1, true);
    shadow.translate(0, -4 * R_EQ_KM, 0);
    this.shadow = new THREE.Mesh(shadow, new THREE.MeshBasicMaterial({ color: 0x000000, transparent: true, opacity: 0.35, depthWrite: false, side: THREE.DoubleSide }));
    this.root.add(this.shadow);

    this.dimmable = [];
    this.craft = buildCraft(this.dimmable);
    this.sc = new THREE.Group();              // at the spacecraft, GCRF axes, km
    this.model = new THREE.Group();           // metres -> km, times the display scale
    this.sc.add(this.model);
    this.model.add(this.craft.body);
    this.sunArrow = arrow([1, 0, 0], 1.6 * MODEL_SIZE_M, COLORS.sun);
    this.model.add(this.sunArrow);
    this.root.add(this.sc);
  }
  marker(color, size) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3), 3));
    const p = new THREE.Points(g, new THREE.PointsMaterial({ color, size, sizeAttenuation: false }));
    p.frustumCulled = false;
    return p;
  }
  segment(color) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(6), 3));
    const l = new THREE.Line(g, new THREE.LineBasicMaterial({ color }));
    l.frustumCulled = false;
    return l;
  }
  polyline(n) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * n), 3));
    g.setAttribute('color', new THREE.BufferAttribute(new Float32Array(3 * n), 3));
    const l = new THREE.Line(g, new THREE.LineBasicMaterial({ vertexColors: true }));
    l.frustumCulled = false;
    return l;
  }
  /** The state at time t (all quantities GCRF unless named). */
  state(t, flexScale) {
    const tr = this.track, [i, f] = tr.locate(t);
    const r = tr.position(i, f), v = tr.velocity(i, f), q = tr.attitude(i, f);
    const sun = tr.vec('sun_gcrf_', i, f).normalize(), moon = tr.vec('moon_gcrf_', i, f).normalize();
    const cFI = itrfFromGcrf(tr.era(i, f));
    const theta = [], flex = [];
    for (let j = 0; j < tr.arrays; j++) {
      theta.push(tr.angleDeg(`theta_deg_${j}`, i, f));
      flex.push(tr.ch[`flex_deflection_deg_${j}`] ? tr.lin(`flex_deflection_deg_${j}`, i, f) : NaN);
    }
    // Every truth joint: an array's drive angle, a share of its hinges' deflection (times the
    // exaggeration) on top of the rest angle, or the rest angle.
    const jointDeg = this.craft.joints.map(({ body: b }) => (b.drive_of >= 0 ? theta[b.drive_of]
      : b.rest_deg + (b.hinge_of && Number.isFinite(flex[b.hinge_of[0]]) ? flexScale * flex[b.hinge_of[0]] * b.hinge_of[1] : 0)));
    const s = (k) => tr.step(k, i, f), l = (k) => tr.lin(k, i, f);
    return { t, i, f, r, v, q, sun, moon, cFI, theta, flex, jointDeg, illumination: l('illumination'), target: Math.round(s('target_id')),
             payloadOp: s('payload_op') > 0.5, slewing: s('slewing') > 0.5, mode: Math.round(s('mode')),
             pointing: l('pointing_error_deg'), rate: l('body_rate_deg_s'), gamma: l('power_coeff'), dod: l('dod'),
             knowledge: tr.ch.knowledge_error_deg ? l('knowledge_error_deg') : NaN,
             stValid: tr.stValid.map((k) => s(k) > 0.5) };
  }
  update(st, view, cameraWorld) {
    const tr = this.track;
    this.root.matrix.copy(matrix4From3(view.rotation, view.origin.clone().applyMatrix3(view.rotation).negate()));
    this.root.matrixWorldNeedsUpdate = true;
    this.earth.matrix.copy(matrix4From3(st.cFI.clone().transpose()));
    this.earth.matrixWorldNeedsUpdate = true;
    this.sun.position.copy(st.sun).multiplyScalar(1e5);
    this.shadow.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), st.sun);

    this.sc.position.copy(st.r);
    const bodyQ = st.q;
    this.craft.body.quaternion.copy(bodyQ);
    this.craft.joints.forEach((j, k) => j.group.quaternion.setFromAxisAngle(j.axis, st.jointDeg[k] * DEG));
    this.sunArrow.setDirection(st.sun);
    // Spacecraft drawn at true size when the camera is close, enlarged when it is far.
    const scWorld = this.sc.getWorldPosition(new THREE.Vector3());
    const dist = cameraWorld.distanceTo(scWorld);
    this.scale = Math.max(1, 0.03 * dist / (MODEL_SIZE_M / 1000));
    this.model.scale.setScalar(this.scale / 1000);
    const dim = 0.3 + 0.7 * st.illumination;
    for (const [m, base] of this.dimmable) m.color.copy(base).multiplyScalar(dim);

    // Star-tracker keep-outs from the geometry (the hw model's rule), or the telemetry's flags.
    const cBI = new THREE.Matrix3().setFromMatrix4(new THREE.Matrix4().makeRotationFromQuaternion(bodyQ)).transpose();
    const sunB = st.sun.clone().applyMatrix3(cBI), moonB = st.moon.clone().applyMatrix3(cBI);
    const nadirB = st.r.clone().negate().normalize().applyMatrix3(cBI);
    const rho = Math.asin(Math.min(1, R_EQ_KM / st.r.length()));
    st.heads = this.craft.heads.map((h, k) => {
      const sunIn = h.bore.angleTo(sunB) < h.spec.sun_keepout_deg * DEG;
      const earthIn = h.bore.angleTo(nadirB) < rho + h.spec.earth_limb_keepout_deg * DEG;
      const moonIn = h.bore.angleTo(moonB) < h.spec.moon_keepout_deg * DEG;
      for (const [key, bad] of [['sun', sunIn], ['earth', earthIn], ['moon', moonIn]]) {
        const c = h.cones[key];
        c.material.color.setHex(bad ? COLORS.violated : c.userData.color);
        c.material.opacity = bad ? 0.24 : 0.08;
      }
      const blinded = sunIn ? 'Sun' : earthIn ? 'Earth' : moonIn ? 'Moon' : '';
      return { name: h.spec.name, blinded, valid: k < st.stValid.length ? st.stValid[k] : !blinded };
    });

    // Orbit (GCRF) and ground track (ITRF) over one period either side, past bright.
    const [i0] = tr.locate(st.t - this.window), [i1] = tr.locate(st.t + this.window);
    const op = this.orbit.geometry.attributes.position, oc = this.orbit.geometry.attributes.color;
    const gp = this.track3d.geometry.attributes.position, gc = this.track3d.geometry.attributes.color;
    const past = new THREE.Color(COLORS.orbit), future = past.clone().multiplyScalar(0.35);
    const pastG = new THREE.Color(COLORS.track), futureG = pastG.clone().multiplyScalar(0.35);
    let n = 0;
    const put = (p, cFI, isPast) => {    // the spacecraft's own position is a vertex, so the line runs through it
      op.setXYZ(n, p.x, p.y, p.z);
      (isPast ? past : future).toArray(oc.array, 3 * n);
      const g = surfaceUnder(p.clone().applyMatrix3(cFI), 4);
      gp.setXYZ(n, g.x, g.y, g.z);
      (isPast ? pastG : futureG).toArray(gc.array, 3 * n);
      n++;
    };
    for (let idx = i0; idx <= Math.min(i1 + 1, tr.n - 1) && n < this.maxPts - 1; idx++) {
      put(tr.positionAt(idx), itrfFromGcrf(tr.ch.earth_rotation_angle_rad[idx]), tr.t[idx] <= st.t);
      if (idx === st.i && st.f > 0) put(st.r, st.cFI, true);
    }
    for (const a of [op, oc, gp, gc]) a.needsUpdate = true;
    this.orbit.geometry.setDrawRange(0, n);
    this.track3d.geometry.setDrawRange(0, n);

    // Active target, line of sight and the payload axis down to the ground.
    const siteG = this.siteGcrf(st);
    this.active.visible = this.los.visible = !!siteG;
    if (siteG) {
      const site = this.sites[st.target];
      this.active.geometry.attributes.position.array.set([site.x, site.y, site.z]);
      this.active.geometry.attributes.position.needsUpdate = true;
      this.active.material.color.setHex(st.payloadOp ? COLORS.los : COLORS.losIdle);
      this.setSegment(this.los, st.r, siteG);
      this.los.material.color.setHex(st.payloadOp ? COLORS.los : COLORS.losIdle);
    }
    const axisG = new THREE.Vector3(...DATA.craft.payload_axis_b).normalize().applyQuaternion(bodyQ);
    const hit = rayEllipsoid(st.r, axisG);
    this.setSegment(this.ray, st.r, hit || st.r.clone().addScaledVector(axisG, 1500));
    this.hit.visible = !!hit;
    if (hit) { this.hit.geometry.attributes.position.array.set([hit.x, hit.y, hit.z]); this.hit.geometry.attributes.position.needsUpdate = true; }
  }
  /** The active target's site in GCRF [km], or null when there is none. */
  siteGcrf(st) {
    return st.target >= 0 && st.target < this.sites.length ? this.sites[st.target].clone().applyMatrix3(st.cFI.clone().transpose()) : null;
  }
  setSegment(line, a, b) {
    const p = line.geometry.attributes.position;
    p.setXYZ(0, a.x, a.y, a.z); p.setXYZ(1, b.x, b.y, b.z); p.needsUpdate = true;
  }
}

// ------------------------------------------------------------------ view frames (camera presets)

/** Origin (GCRF km) and rotation GCRF -> view axes of each camera preset at state st. */
function viewFrame(kind, st) {
  const rows = (x, y, z) => new THREE.Matrix3().set(x.x, x.y, x.z, y.x, y.y, y.z, z.x, z.y, z.z);
  if (kind === 'earth') return { origin: new THREE.Vector3(), rotation: st.cFI.clone() };
  if (kind === 'sun') {
    const x = st.sun.clone(), z = new THREE.Vector3(0, 0, 1).addScaledVector(x, -x.z).normalize();
    return { origin: new THREE.Vector3(), rotation: rows(x, new THREE.Vector3().crossVectors(z, x), z) };
  }
  const z = st.r.clone().normalize(), x = st.v.clone().addScaledVector(z, -st.v.dot(z)).normalize();
  return { origin: st.r.clone(), rotation: rows(x, new THREE.Vector3().crossVectors(z, x), z) };
}
const VIEWS = ['follow', 'earth', 'sun'];

// ------------------------------------------------------------------ application

const el = (id) => document.getElementById(id);
const caseNames = Object.keys(DATA.cases);
const tracks = caseNames.map((n) => new Track(n, DATA.cases[n]));
const duration = Math.max(...tracks.map((tr) => tr.t[tr.n - 1]));
const app = { t: 0, playing: false, speed: 60, view: 'follow', caseIndex: caseNames.length - 1, sideBySide: false,
              flex: 1, chartWindow: 'all', frames: 0, ready: false };

function fmtClock(t) {
  const utc = new Date(Date.parse(DATA.meta.epoch_utc + 'Z') + 1000 * t).toISOString().replace('T', ' ').slice(0, 19);
  const h = Math.floor(t / 3600), m = Math.floor((t % 3600) / 60), s = Math.floor(t % 60);
  return `${utc} UTC · T+${h}:${String(m).padStart(2, '0')}:${String(s).padStart(2, '0')}`;
}

function parseHash() {
  const q = new URLSearchParams(location.hash.replace(/^#/, ''));
  if (q.has('t') && Number.isFinite(Number(q.get('t')))) app.t = Math.min(Math.max(Number(q.get('t')), 0), duration);
  if (q.has('case') && caseNames.includes(q.get('case'))) app.caseIndex = caseNames.indexOf(q.get('case'));
  if (VIEWS.includes(q.get('view'))) setView(q.get('view'));
  if (q.has('split')) app.sideBySide = q.get('split') === '1' && caseNames.length > 1;
}

let renderer, camera, controls, scenes;

/** The camera's starting point of each preset, in its view frame [km]. */
function homePosition(kind, st) {
  if (kind === 'sun') return new THREE.Vector3(4.2 * R_EQ_KM, 0, 0.6 * R_EQ_KM);
  if (kind === 'earth') return surfaceUnder(st.r.clone().applyMatrix3(st.cFI), 0).multiplyScalar(3.2);
  // Follow: over the shoulder toward the active target, else behind and above on the sunlit
  // side; always above the spacecraft so that the Earth is in view below.
  const rot = viewFrame('follow', st).rotation, site = scenes[app.caseIndex].siteGcrf(st);
  const sun = st.sun.clone().applyMatrix3(rot);
  let d;
  if (site) {
    const los = site.sub(st.r).normalize().applyMatrix3(rot), side = new THREE.Vector3(-los.y, los.x, 0).normalize();
    if (side.dot(sun) < 0) side.negate();
    d = los.negate().add(new THREE.Vector3(0, 0, 0.6)).addScaledVector(side, 0.45);
  } else {
    d = sun.multiplyScalar(0.8).add(new THREE.Vector3(-0.45, -0.35, 0.35));
  }
  d.z = Math.max(d.z, 0.45 * Math.hypot(d.x, d.y));
  return d.normalize().multiplyScalar(7 * MODEL_SIZE_M / 1000);
}

function setView(kind) {
  app.view = kind;
  document.querySelectorAll('#view-group button').forEach((b) => b.classList.toggle('on', b.dataset.view === kind));
  if (!camera || !scenes) return;
  const st = scenes[app.caseIndex].state(app.t, app.flex);
  camera.position.copy(homePosition(kind, st));
  controls.target.set(0, 0, 0);
  camera.near = kind === 'follow' ? 1e-4 : 1;
  camera.updateProjectionMatrix();
  controls.update();
}

function buildControls() {
  const caseGroup = el('case-group');
  caseNames.forEach((n, k) => {
    const b = document.createElement('button');
    b.textContent = DATA.meta.case_labels[n] || n;
    b.dataset.case = String(k);
    b.addEventListener('click', () => { app.caseIndex = k; app.sideBySide = false; refreshButtons(); });
    caseGroup.appendChild(b);
  });
  if (caseNames.length > 1) {
    const b = document.createElement('button');
    b.textContent = 'side by side'; b.id = 'split';
    b.addEventListener('click', () => { app.sideBySide = !app.sideBySide; refreshButtons(); });
    caseGroup.appendChild(b);
  }
  document.querySelectorAll('#view-group button').forEach((b) => b.addEventListener('click', () => setView(b.dataset.view)));
  const anyFlex = tracks.some((tr) => Object.keys(tr.ch).some((k) => k.startsWith('flex_deflection_deg_')));
  el('flex').disabled = !anyFlex;
  el('flex').title = anyFlex ? 'Exaggeration of the flexible-mode deflection' : 'No flexible-mode channel in this telemetry';
  el('flex').addEventListener('change', (e) => { app.flex = Number(e.target.value); });
  el('window').addEventListener('change', (e) => { app.chartWindow = e.target.value; });
  el('speed').addEventListener('change', (e) => { app.speed = Number(e.target.value); });
  el('play').addEventListener('click', () => setPlaying(!app.playing));
  const scrub = el('scrub');
  scrub.max = String(duration);
  scrub.addEventListener('input', () => { app.t = Number(scrub.value); });
  el('events').addEventListener('click', (e) => seekFromX(e, el('events'), 0, duration));
  document.querySelectorAll('#charts canvas').forEach((cv) => {
    const seek = (e) => { if (e.buttons & 1 || e.type === 'click') { const [a, b] = chartRange(); seekFromX(e, cv, a, b); } };
    cv.addEventListener('click', seek); cv.addEventListener('mousemove', seek);
  });
  window.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'SELECT') return;
    if (e.code === 'Space') { e.preventDefault(); setPlaying(!app.playing); }
    if (e.code === 'ArrowRight') app.t = Math.min(duration, app.t + app.speed);
    if (e.code === 'ArrowLeft') app.t = Math.max(0, app.t - app.speed);
  });
  window.addEventListener('hashchange', () => { parseHash(); refreshButtons(); });
  refreshButtons();
}

function seekFromX(e, cv, a, b) {
  const box = cv.getBoundingClientRect();
  app.t = Math.min(duration, Math.max(0, a + (b - a) * (e.clientX - box.left) / box.width));
}

function setPlaying(on) {
  app.playing = on && app.t < duration;
  el('play').innerHTML = app.playing ? '&#10074;&#10074; Pause' : '&#9654; Play';
}

function refreshButtons() {
  document.querySelectorAll('#case-group button[data-case]').forEach((b) => b.classList.toggle('on', !app.sideBySide && Number(b.dataset.case) === app.caseIndex));
  if (el('split')) el('split').classList.toggle('on', app.sideBySide);
}

// ------------------------------------------------------------------ readout, timeline, charts

const fmt = (v, d, unit) => (Number.isFinite(v) ? v.toFixed(d) + unit : '—');

function renderReadout(st, tr) {
  const target = st.target >= 0 ? `#${st.target} ${st.payloadOp ? '<span class="ok">tracking</span>' : '<span class="warn">acquiring</span>'}` : '—';
  const light = st.illumination > 0.999 ? 'sunlit' : st.illumination < 0.001 ? '<span class="warn">umbra</span>' : `penumbra ${(100 * st.illumination).toFixed(0)} %`;
  const [lat, lon, alt] = itrfToGeodetic(st.r.clone().applyMatrix3(st.cFI));
  const rows = [
    ['sub-satellite point', `${Math.abs(lat).toFixed(2)}°${lat >= 0 ? 'N' : 'S'} ${Math.abs(lon).toFixed(2)}°${lon >= 0 ? 'E' : 'W'}`],
    ['altitude', fmt(alt, 1, ' km')],
    ['mode', MODES[st.mode] || String(st.mode)], ['target', target],
    ['pointing error', fmt(st.pointing, 3, '°')], ['knowledge error', fmt(st.knowledge, 4, '°')],
    ['body rate', fmt(st.rate, 3, ' °/s')], ['power coefficient γ', fmt(st.gamma, 3, '')],
    ['depth of discharge', fmt(100 * st.dod, 2, ' %')], ['illumination', light],
  ];
  const joints = st.theta.flatMap((th, j) => [[`array ${j} drive angle`, fmt(wrap180(th), 1, '°')]]
    .concat(Number.isFinite(st.flex[j]) ? [[`array ${j} flex deflection`, fmt(st.flex[j], 4, '°')]] : []));
  const heads = (st.heads || []).map((h) => [h.name, h.valid ? '<span class="ok">valid</span>' : `<span class="bad">${h.blinded || 'invalid'}</span>`]);
  const table = (rs) => `<table>${rs.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join('')}</table>`;
  el('readout').innerHTML = `<h2>${DATA.meta.case_labels[tr.name] || tr.name}</h2>${table(rows)}<h2>Arrays</h2>${table(joints)}`
    + `<h2>Star trackers</h2>${table(heads)}`;
}

function renderBadges(st, scale) {
  const b = [];
  if (st.payloadOp) b.push('<span class="b-pass">PAYLOAD PASS</span>');
  if (st.slewing) b.push('<span class="b-slew">SLEW</span>');
  if (st.illumination < 0.999) b.push(`<span class="b-ecl">${st.illumination < 0.001 ? 'ECLIPSE (umbra)' : 'ECLIPSE (penumbra)'}</span>`);
  if (scale > 1.5) b.push(`<span class="b-note">spacecraft drawn ×${scale < 1e4 ? scale.toFixed(0) : scale.toExponential(1)}</span>`);
  if (app.flex > 1) b.push(`<span class="b-note">flex deflection ×${app.flex}</span>`);
  el('badges').innerHTML = b.join('');
}

function fitCanvas(cv) {
  const dpr = Math.min(window.devicePixelRatio || 1, 2), w = Math.round(cv.clientWidth * dpr), h = Math.round(cv.clientHeight * dpr);
  if (cv.width !== w || cv.height !== h) { cv.width = w; cv.height = h; }
  return dpr;
}

function renderEvents() {
  const cv = el('events'), dpr = fitCanvas(cv), g = cv.getContext('2d'), W = cv.width, H = cv.height;
  g.clearRect(0, 0, W, H);
  g.fillStyle = '#1d2e44'; g.fillRect(0, 0, W, H);
  const tr = tracks[app.caseIndex], x = (t) => t / duration * W;
  const band = (spans, color, y0, y1) => { g.fillStyle = color; for (const [a, b] of spans) g.fillRect(x(a), y0 * H, Math.max(dpr, x(b) - x(a)), (y1 - y0) * H); };
  band(tr.events.eclipse, '#6c7a8c', 0, 0.45); band(tr.events.umbra, '#000', 0, 0.45);
  band(tr.events.passes, '#3ec46d', 0.5, 1); band(tr.events.slews, '#ff9f1c', 0.5, 1);
  g.fillStyle = '#fff'; g.fillRect(x(app.t) - dpr, 0, 2 * dpr, H);
}

const CHARTS = {
  pointing_error_deg: { label: 'pointing error [°] (log)', log: true, lo: 1e-3, hi: 180 },
  body_rate_deg_s: { label: 'body rate [°/s]', lo: 0 },
  power_coeff: { label: 'power coefficient γ', lo: 0, hi: 1.02 },
  dod: { label: 'depth of discharge [%]', scale: 100, lo: 0 },
};
for (const [k, c] of Object.entries(CHARTS)) {         // the top of the y-range: all cases' maximum
  if (c.hi !== undefined) continue;
  let hi = -Infinity;
  for (const tr of tracks) for (const v of tr.charts[k].max) if (Number.isFinite(v)) hi = Math.max(hi, v);
  c.hi = 1.08 * (c.scale || 1) * (Number.isFinite(hi) && hi > 0 ? hi : 1);
}

function chartRange() {
  if (app.chartWindow === 'all') return [0, duration];
  const half = Number(app.chartWindow) / 2, a = Math.max(0, Math.min(app.t - half, duration - 2 * half));
  return [a, Math.min(duration, a + 2 * half)];
}

/** The traces of one chart (all cases, the selected one on top) over [a, b], into canvas g. */
function drawTraces(g, key, a, b, W, H, dpr) {
  const c = CHARTS[key], padL = 4 * dpr, top = 16 * dpr, bottom = H - 4 * dpr;
  const lo = c.log ? Math.log10(c.lo) : c.lo, hi = c.log ? Math.log10(c.hi) : c.hi;
  const yv = (v) => { const s = c.log ? Math.log10(Math.max(v, c.lo)) : v * (c.scale || 1);
    return bottom - (Math.min(Math.max(s, lo), hi) - lo) / (hi - lo) * (bottom - top); };
  g.fillStyle = '#101b29'; g.fillRect(0, 0, W, H);
  const colLo = new Float32Array(W), colHi = new Float32Array(W);
  const order = tracks.map((_, k) => k).filter((k) => k !== app.caseIndex).concat([app.caseIndex]);
  for (const k of order) {
    const tr = tracks[k], ct = tr.chartT, env = tr.charts[key];
    colLo.fill(NaN); colHi.fill(NaN);
    for (let m = 0; m < env.min.length; m++) {          // min/max per pixel column
      if (ct[m + 1] < a || ct[m] > b || !Number.isFinite(env.min[m])) continue;
      const px = Math.min(W - 1, Math.floor(padL + (ct[m] - a) / (b - a) * (W - padL)));
      colLo[px] = Number.isNaN(colLo[px]) ? env.min[m] : Math.min(colLo[px], env.min[m]);
      colHi[px] = Number.isNaN(colHi[px]) ? env.max[m] : Math.max(colHi[px], env.max[m]);
    }
    g.fillStyle = k === app.caseIndex ? CASE_LINE[k % CASE_LINE.length] : 'rgba(190,200,215,0.35)';
    for (let px = 0; px < W; px++) {
      if (Number.isNaN(colLo[px])) continue;
      const y0 = yv(colHi[px]), y1 = yv(colLo[px]);
      g.fillRect(px, y0, dpr, Math.max(dpr, y1 - y0));
    }
  }
  g.fillStyle = '#8ea0b5'; g.font = `${11 * dpr}px sans-serif`;
  g.fillText(`${c.label}   ${c.log ? '' : `${c.lo.toFixed(2)} – ${c.hi.toFixed(2)}`}`, padL, 12 * dpr);
}

const chartCache = new Map();
function renderCharts() {
  const [a, b] = chartRange();
  document.querySelectorAll('#charts canvas').forEach((cv) => {
    const key = cv.dataset.channel, dpr = fitCanvas(cv), W = cv.width, H = cv.height, g = cv.getContext('2d');
    const id = `${app.caseIndex}|${a}|${b}|${W}|${H}`;
    let cached = chartCache.get(key);
    if (!cached || cached.id !== id) {
      const off = cached ? cached.canvas : document.createElement('canvas');
      off.width = W; off.height = H;
      drawTraces(off.getContext('2d'), key, a, b, W, H, dpr);
      cached = { id, canvas: off };
      chartCache.set(key, cached);
    }
    g.drawImage(cached.canvas, 0, 0);
    if (app.t >= a && app.t <= b) {
      g.fillStyle = '#fff';
      g.fillRect(4 * dpr + (app.t - a) / (b - a) * (W - 4 * dpr) - dpr / 2, 16 * dpr, dpr, H - 20 * dpr);
    }
  });
}

// ------------------------------------------------------------------ main loop

function resize() {
  const cv = el('scene'), w = cv.clientWidth, h = cv.clientHeight;
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  renderer.setSize(w, h, false);
  return [w, h];
}

function frame(now) {
  const dt = app.last === undefined ? 0 : Math.min(0.25, (now - app.last) / 1000);
  app.last = now;
  if (app.playing) { app.t = Math.min(duration, app.t + dt * app.speed); if (app.t >= duration) setPlaying(false); }
  const [w, h] = resize();
  const drawn = `${app.t}|${w}|${h}|${app.caseIndex}|${app.sideBySide}|${app.view}|${app.flex}|${app.chartWindow}|`
    + `${camera.position.toArray()}|${controls.target.toArray()}`;
  if (!app.dirty && drawn === app.drawn) { requestAnimationFrame(frame); return; }   // nothing moved: skip the frame
  app.dirty = false;
  app.drawn = drawn;
  const shown = app.sideBySide ? scenes.map((_, k) => k) : [app.caseIndex];
  const sel = scenes[app.caseIndex].state(app.t, app.flex);
  const view = viewFrame(app.view, sel);
  renderer.setScissorTest(true);
  const tags = [];
  let selScale = 1;
  shown.forEach((k, slot) => {
    const cs = scenes[k], st = k === app.caseIndex ? sel : cs.state(app.t, app.flex);
    const vw = w / shown.length;
    camera.aspect = vw / h; camera.updateProjectionMatrix();
    cs.update(st, app.sideBySide ? viewFrame(app.view, st) : view, camera.position);
    if (k === app.caseIndex) { selScale = cs.scale; renderReadout(st, cs.track); renderBadges(st, cs.scale); }
    renderer.setViewport(slot * vw, 0, vw, h); renderer.setScissor(slot * vw, 0, vw, h);
    renderer.render(cs.scene, camera);
    if (shown.length > 1) tags.push(`<span class="tag" style="left:${slot * vw + 8}px">${DATA.meta.case_labels[cs.track.name] || cs.track.name}</span>`);
  });
  el('tags').innerHTML = tags.join('');
  controls.update();
  el('scrub').value = String(app.t);
  el('clock').textContent = fmtClock(app.t);
  renderEvents();
  renderCharts();
  app.frames++;
  if (!app.ready) { app.ready = true; document.documentElement.dataset.ready = 'true'; }
  requestAnimationFrame(frame);
}

function fail(err) {
  const box = el('error');
  box.style.display = 'block';
  box.textContent = `The replay could not start: ${err && err.message ? err.message : err}`;
  console.error(err);
}

async function start() {
  const texture = await texturePromise;
  renderer = new THREE.WebGLRenderer({ canvas: el('scene'), antialias: true, logarithmicDepthBuffer: true });
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  camera = new THREE.PerspectiveCamera(45, 1, 1e-4, 2e6);
  camera.up.set(0, 0, 1);
  controls = new THREE.OrbitControls(camera, renderer.domElement);
  controls.enableDamping = false;
  controls.addEventListener('change', () => { app.dirty = true; });
  scenes = tracks.map((tr) => new CaseScene(tr, texture));
  buildControls();
  parseHash();
  refreshButtons();
  setView(app.view);
  requestAnimationFrame(frame);
}

window.heliotropeReplay = {
  get time() { return app.t; }, get playing() { return app.playing; }, get ready() { return app.ready; },
  get frames() { return app.frames; }, get camera() { return camera; }, cases: caseNames, duration,
  seek(t) { app.t = Math.min(duration, Math.max(0, t)); }, play() { setPlaying(true); }, pause() { setPlaying(false); },
  /** What the scene shows of the selected case at time t: geodetic point under the spacecraft
   *  (the Earth's ITRF rotation applied to the interpolated orbit), the payload axis in GCRF,
   *  the arrays' drive angles and every truth joint's angle by body name (flex x1). */
  probe(t) {
    const st = scenes[app.caseIndex].state(t, 1), [lat, lon, alt] = itrfToGeodetic(st.r.clone().applyMatrix3(st.cFI));
    const axis = new THREE.Vector3(...DATA.craft.payload_axis_b).normalize().applyQuaternion(st.q);
    return { lat_deg: lat, lon_deg: lon, alt_km: alt, payload_gcrf: axis.toArray(), theta_deg: st.theta,
             joint_deg: Object.fromEntries(st.jointDeg.map((a, k) => [DATA.craft.bodies[k + 1].name, a])) };
  },
};
start().catch(fail);
})();
