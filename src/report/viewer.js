// rp-planner report viewer: a small canvas-2D renderer of the robot-positioner cell.
//
// Reads the JSON in #rp-data (frame poses per step in the world frame, computed by the
// planner's own forward kinematics, so no kinematics is repeated here), draws the links from
// the DH frames, the table disc, the seam and the torch's trace, and
// animates them along the selected controller's run. Also moves a time cursor over every
// line chart. Exposes window.rpViewer for tests.
(function () {
  'use strict';

  const data = JSON.parse(document.getElementById('rp-data').textContent);
  const canvas = document.getElementById('viewer-canvas');
  const ctx = canvas.getContext('2d');
  const slider = document.getElementById('time-slider');
  const playButton = document.getElementById('play-button');
  const runSelect = document.getElementById('controller-select');
  const speedSelect = document.getElementById('speed-select');
  const framesToggle = document.getElementById('frames-toggle');
  const timeReadout = document.getElementById('time-readout');
  const readout = document.getElementById('viewer-readout');
  const armSwatch = document.getElementById('arm-swatch');
  const traceSwatch = document.getElementById('trace-swatch');

  const dof = data.robot.joints.length;
  const scale = data.length_scale;
  const unit = data.length_unit;
  const worldFrame = data.world_frame;

  // ---- small vector helpers -------------------------------------------------------------
  const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const mul = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a) => Math.sqrt(dot(a, a));
  const unitVec = (a) => { const n = norm(a); return n > 0 ? mul(a, 1 / n) : [0, 0, 1]; };

  /** Frame i of a step as {o, x, y, z} (world frame). */
  function frameOf(run, step, i) {
    const f = run.frames[step][i];
    const x = [f[3], f[4], f[5]];
    const z = [f[6], f[7], f[8]];
    return { o: [f[0], f[1], f[2]], x: x, y: cross(z, x), z: z };
  }
  /** A point given in the table frame, in the world frame at this step. */
  function fromTable(table, p) {
    return add(table.o, add(add(mul(table.x, p[0]), mul(table.y, p[1])), mul(table.z, p[2])));
  }

  // ---- the static parts of the scene -------------------------------------------------------
  const seam = data.seam;
  const DISC_SEGMENTS = 64;
  const discPoints = [];
  for (let k = 0; k < DISC_SEGMENTS; k++) {
    const a = (2 * Math.PI * k) / DISC_SEGMENTS;
    discPoints.push([data.table_radius * Math.cos(a), data.table_radius * Math.sin(a), 0]);
  }

  // Bounds of everything ever drawn, for the camera target and the ground level.
  const bounds = (function () {
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    const grow = (p) => { for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k]); hi[k] = Math.max(hi[k], p[k]); } };
    for (const run of data.runs) {
      const stride = Math.max(1, Math.floor(run.frames.length / 100));
      for (let s = 0; s < run.frames.length; s += stride) {
        for (let i = 0; i <= dof; i++) grow(frameOf(run, s, i).o);
        const table = frameOf(run, s, 0);
        for (let k = 0; k < DISC_SEGMENTS; k += 4) grow(fromTable(table, discPoints[k]));
      }
    }
    return { lo: lo, hi: hi };
  })();
  const groundZ = bounds.lo[2] - 0.03 * scale;
  const sceneRadius = Math.max(0.5 * norm(sub(bounds.hi, bounds.lo)), 1e-9);
  // Aim a little below the middle: the ground grid below the cell needs less room than the
  // arm above it.
  const sceneCenter = sub(mul(add(bounds.lo, bounds.hi), 0.5), [0, 0, 0.12 * sceneRadius]);

  // ---- camera ------------------------------------------------------------------------------
  const VIEW_DISTANCE = 2.1; // camera distance in scene radii at zoom 1
  const DEFAULT_VIEW = { azimuth: -2.2, elevation: 0.35, zoom: 1.12 };
  const camera = { azimuth: DEFAULT_VIEW.azimuth, elevation: DEFAULT_VIEW.elevation, zoom: DEFAULT_VIEW.zoom, target: sceneCenter.slice() };
  let view = null;

  function setupView(width, height) {
    const distance = (VIEW_DISTANCE * sceneRadius) / camera.zoom;
    const ce = Math.cos(camera.elevation);
    const dir = [ce * Math.cos(camera.azimuth), ce * Math.sin(camera.azimuth), Math.sin(camera.elevation)];
    const eye = add(camera.target, mul(dir, distance));
    const forward = mul(dir, -1);
    const right = unitVec(cross(forward, [0, 0, 1]));
    const up = cross(right, forward);
    view = { eye: eye, forward: forward, right: right, up: up, focal: 1.05 * Math.min(width, height), cx: width / 2, cy: height / 2 };
  }
  /** [screen x, screen y, depth] of a world point. */
  function project(p) {
    const d = sub(p, view.eye);
    const depth = Math.max(dot(d, view.forward), 1e-6 * scale);
    return [view.cx + (view.focal * dot(d, view.right)) / depth, view.cy - (view.focal * dot(d, view.up)) / depth, depth];
  }

  // ---- drawing -----------------------------------------------------------------------------
  // Items are segments and polygons with a depth; the table plane splits them into the two
  // sides, each painted back to front, so that the disc hides what is behind it.
  function segment(list, a, b, color, width, alpha) {
    list.push({ kind: 'segment', a: a, b: b, color: color, width: width, alpha: alpha === undefined ? 1 : alpha });
  }
  function polygon(list, points, fill, stroke, alpha) {
    list.push({ kind: 'polygon', points: points, fill: fill, stroke: stroke, alpha: alpha });
  }

  function shade(hex, factor) {
    const n = parseInt(hex.slice(1), 16);
    const c = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => Math.round(Math.min(255, v * factor)));
    return 'rgb(' + c.join(',') + ')';
  }

  function paint(item) {
    ctx.globalAlpha = item.alpha;
    if (item.kind === 'segment') {
      const a = project(item.a);
      const b = project(item.b);
      ctx.strokeStyle = item.color;
      ctx.lineWidth = Math.max(1, (item.width * view.focal * 2) / (a[2] + b[2]));
      ctx.lineCap = 'round';
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
      ctx.stroke();
    } else {
      ctx.beginPath();
      item.points.forEach((p, k) => { const s = project(p); if (k === 0) ctx.moveTo(s[0], s[1]); else ctx.lineTo(s[0], s[1]); });
      ctx.closePath();
      if (item.fill) { ctx.fillStyle = item.fill; ctx.fill(); }
      if (item.stroke) { ctx.strokeStyle = item.stroke; ctx.lineWidth = 1; ctx.globalAlpha = Math.min(1, item.alpha + 0.3); ctx.stroke(); }
    }
    ctx.globalAlpha = 1;
  }
  function depthOf(item) {
    const pts = item.kind === 'segment' ? [item.a, item.b] : item.points;
    let d = 0;
    for (const p of pts) d += dot(sub(p, view.eye), view.forward);
    return d / pts.length;
  }
  function paintSorted(items) {
    items.map((item) => [depthOf(item), item]).sort((p, q) => q[0] - p[0]).forEach((p) => paint(p[1]));
  }

  function drawGround() {
    const extent = 0.75 * sceneRadius;
    const raw = extent / 5;
    const power = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((m) => m * power).find((s) => s >= raw);
    const cx = Math.round(sceneCenter[0] / step) * step;
    const cy = Math.round(sceneCenter[1] / step) * step;
    const n = Math.ceil(extent / step);
    ctx.strokeStyle = '#c9d1d9';
    ctx.lineWidth = 1;
    for (let k = -n; k <= n; k++) {
      for (const [a, b] of [
        [[cx + k * step, cy - n * step, groundZ], [cx + k * step, cy + n * step, groundZ]],
        [[cx - n * step, cy + k * step, groundZ], [cx + n * step, cy + k * step, groundZ]],
      ]) {
        const p = project(a);
        const q = project(b);
        ctx.beginPath();
        ctx.moveTo(p[0], p[1]);
        ctx.lineTo(q[0], q[1]);
        ctx.stroke();
      }
    }
  }

  const LINK_WIDTH = 0.017 * scale;
  const JOINT_WIDTH = 0.027 * scale;
  const JOINT_LENGTH = 0.05 * scale;
  const POSITIONER_COLOR = '#7a8591';
  const JOINT_COLOR = '#4a545e';

  /** The robot's links, joints and supports at `step` of `run`. */
  function mechanism(run, step, color) {
    const items = [];
    const frames = [];
    for (let i = 0; i <= dof; i++) frames.push(frameOf(run, step, i));
    const arm = shade(color, 0.92);
    // Supports: posts from the robot base and from the tilt-axis point down to the ground,
    // both fixed in the world frame.
    const supports = [frames[worldFrame].o];
    if (worldFrame >= 2) supports.push(frames[worldFrame - 1].o);
    for (const p of supports) {
      if (p[2] - groundZ > 1e-6 * scale) segment(items, [p[0], p[1], groundZ], p, '#9aa4ae', 1.6 * LINK_WIDTH);
    }
    for (let i = 1; i <= dof; i++) {
      const prev = frames[i - 1];
      const here = frames[i];
      const along = dot(sub(here.o, prev.o), prev.z);
      const corner = add(prev.o, mul(prev.z, along));
      const positioner = data.robot.joints[i - 1].positioner;
      const linkColor = positioner ? POSITIONER_COLOR : (i === dof ? '#8c2d19' : arm);
      const width = i === dof ? 0.6 * LINK_WIDTH : LINK_WIDTH;
      if (norm(sub(corner, prev.o)) > 1e-9 * scale) segment(items, prev.o, corner, linkColor, width);
      if (norm(sub(here.o, corner)) > 1e-9 * scale) segment(items, corner, here.o, linkColor, width);
      // The joint: a short cylinder on its axis, reaching toward the link's offset.
      const reach = Math.abs(along) > JOINT_LENGTH / 2 ? Math.sign(along) : 0;
      const start = reach === 0 ? add(prev.o, mul(prev.z, -JOINT_LENGTH / 2)) : prev.o;
      const end = add(start, mul(prev.z, (reach === 0 ? 1 : reach) * JOINT_LENGTH));
      segment(items, start, end, JOINT_COLOR, JOINT_WIDTH);
    }
    // The torch tip.
    segment(items, frames[dof].o, add(frames[dof].o, mul(frames[dof].z, 1e-3 * scale)), '#ff5a1f', 0.45 * JOINT_WIDTH);
    if (framesToggle.checked) {
      for (const f of frames) {
        segment(items, f.o, add(f.o, mul(f.x, 0.07 * scale)), '#d62728', 0.15 * LINK_WIDTH);
        segment(items, f.o, add(f.o, mul(f.z, 0.07 * scale)), '#1f77b4', 0.15 * LINK_WIDTH);
      }
    }
    // Gravity ([downhand]): at the torch tip, where a downhand torch would point, and at the
    // world axes.
    if (data.gravity) {
      const g = data.gravity;
      const tip = frames[dof].o;
      segment(items, sub(tip, mul(g, 0.25 * scale)), tip, '#7b3fbf', 0.12 * LINK_WIDTH, 0.8);
      const base = frames[worldFrame].o;
      segment(items, base, add(base, mul(g, 0.12 * scale)), '#7b3fbf', 0.2 * LINK_WIDTH);
    }
    // World axes at the world frame's origin.
    const w = frames[worldFrame].o;
    segment(items, w, add(w, [0.08 * scale, 0, 0]), '#d62728', 0.12 * LINK_WIDTH);
    segment(items, w, add(w, [0, 0.08 * scale, 0]), '#2ca02c', 0.12 * LINK_WIDTH);
    segment(items, w, add(w, [0, 0, 0.08 * scale]), '#1f77b4', 0.12 * LINK_WIDTH);
    return { items: items, table: frames[0] };
  }

  /** Splits `items` by the table plane into [above, below]; segments crossing it are cut. */
  function splitByPlane(items, table) {
    const above = [];
    const below = [];
    const side = (p) => dot(sub(p, table.o), table.z);
    for (const item of items) {
      if (item.kind !== 'segment') { (side(item.points[0]) >= 0 ? above : below).push(item); continue; }
      const sa = side(item.a);
      const sb = side(item.b);
      if (sa >= 0 && sb >= 0) above.push(item);
      else if (sa <= 0 && sb <= 0) below.push(item);
      else {
        const cut = add(item.a, mul(sub(item.b, item.a), sa / (sa - sb)));
        const first = Object.assign({}, item, { b: cut });
        const second = Object.assign({}, item, { a: cut });
        (sa > 0 ? above : below).push(first);
        (sb > 0 ? above : below).push(second);
      }
    }
    return [above, below];
  }

  /** Table disc, seam and trace: everything on the table, in painting order. */
  function tableTop(run, step, table, color) {
    const layers = [];
    polygon(layers, discPoints.map((p) => fromTable(table, p)), '#aab6c2', '#6b7681', 0.5);
    // A mark on the rim shows the table's rotation.
    segment(layers, fromTable(table, [0.55 * data.table_radius, 0, 0]), fromTable(table, [0.95 * data.table_radius, 0, 0]), '#7d8790', 0.18 * LINK_WIDTH);
    // Drop lines from the seam's corners to the table surface show how high it runs.
    for (const p of seam) {
      if (Math.abs(p[2]) > 1e-6 * scale) segment(layers, fromTable(table, [p[0], p[1], 0]), fromTable(table, p), '#8a939c', 0.08 * LINK_WIDTH);
    }
    for (let k = 1; k < seam.length; k++) segment(layers, fromTable(table, seam[k - 1]), fromTable(table, seam[k]), '#2b2b2b', 0.22 * LINK_WIDTH);
    const trace = run.tool_table;
    for (let k = 1; k < trace.length; k++) {
      const done = k <= step;
      segment(layers, fromTable(table, trace[k - 1]), fromTable(table, trace[k]), color, (done ? 0.3 : 0.12) * LINK_WIDTH, done ? 1 : 0.35);
    }
    return layers;
  }

  let frameCount = 0;
  function render() {
    const dpr = window.devicePixelRatio || 1;
    const width = canvas.clientWidth;
    const height = canvas.clientHeight;
    if (canvas.width !== Math.round(width * dpr) || canvas.height !== Math.round(height * dpr)) {
      canvas.width = Math.round(width * dpr);
      canvas.height = Math.round(height * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, width, height);
    setupView(width, height);
    const run = data.runs[state.run];
    const color = run.color;
    drawGround();
    const built = mechanism(run, state.step, color);
    const table = built.table;
    const [above, below] = splitByPlane(built.items, table);
    const top = tableTop(run, state.step, table, color);
    const cameraAbove = dot(sub(view.eye, table.o), table.z) >= 0;
    if (cameraAbove) {
      paintSorted(below);
      top.forEach(paint);
      paintSorted(above);
    } else {
      paintSorted(above);
      top.slice().reverse().forEach(paint);
      paintSorted(below);
    }
    frameCount += 1;
  }

  // ---- state, controls, charts --------------------------------------------------------------
  const state = { run: 0, step: 0, playing: false, clock: 0, lastTimestamp: null };

  function fmt(v, digits) {
    if (v === 0) return '0';
    const m = Math.floor(Math.log10(Math.abs(v)));
    if (m < -3 || m >= 6) return v.toExponential(digits - 1);
    return v.toFixed(Math.max(0, digits - 1 - m));
  }

  function updateReadout() {
    const run = data.runs[state.run];
    const s = state.step;
    const t = run.t_s[s];
    timeReadout.textContent = 't = ' + t.toFixed(2) + ' s';
    armSwatch.style.background = run.color;
    traceSwatch.style.background = run.color;
    const rows = data.robot.joints.map((joint, j) => {
      const value = run.q[s][j];
      const shown = joint.prismatic ? fmt(value, 4) + ' ' + unit : (value * 180 / Math.PI).toFixed(1) + '°';
      return '<span>q' + (j + 1) + ' ' + escapeHtml(joint.name) + '</span><span>' + shown + '</span>';
    }).join('');
    readout.innerHTML =
      '<div><b style="color:' + run.color + '">' + escapeHtml(run.controller) + '</b> · step ' + s + ' / ' + (run.t_s.length - 1) + '</div>' +
      '<div>w = ' + fmt(run.manipulability[s], 3) + ' ' + unit + '³</div>' +
      '<div>error = ' + fmt(run.position_error[s], 2) + ' ' + unit + '</div>' +
      '<div class="joints">' + rows + '</div>';
    document.querySelectorAll('svg.line-chart').forEach((svg) => {
      const cursor = svg.querySelector('line.cursor');
      const left = +svg.dataset.plotLeft;
      const right = +svg.dataset.plotRight;
      const x0 = +svg.dataset.xMin;
      const x1 = +svg.dataset.xMax;
      const x = left + ((t - x0) / (x1 - x0)) * (right - left);
      cursor.setAttribute('x1', x.toFixed(1));
      cursor.setAttribute('x2', x.toFixed(1));
      cursor.setAttribute('visibility', 'visible');
    });
  }

  function escapeHtml(text) {
    return String(text).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
  }

  /** The last step of the current run at or before time `t` (s). */
  function stepAt(t) {
    const times = data.runs[state.run].t_s;
    let lo = 0;
    let hi = times.length - 1;
    if (t <= times[0]) return 0;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (times[mid] <= t) lo = mid; else hi = mid - 1;
    }
    return lo;
  }

  function setStep(step) {
    const last = data.runs[state.run].t_s.length - 1;
    state.step = Math.max(0, Math.min(last, Math.round(step)));
    state.clock = data.runs[state.run].t_s[state.step];
    slider.value = String(state.step);
    updateReadout();
    render();
  }

  function setRun(index) {
    const t = data.runs[state.run].t_s[state.step];
    state.run = index;
    runSelect.value = String(index);
    slider.max = String(data.runs[index].t_s.length - 1);
    setStep(stepAt(t));
  }

  function setPlaying(playing) {
    state.playing = playing;
    playButton.textContent = playing ? '❚❚ Pause' : '▶ Play';
    if (playing) {
      const times = data.runs[state.run].t_s;
      if (state.step >= times.length - 1) setStep(0);
      state.lastTimestamp = null;
      requestAnimationFrame(tick);
    }
  }

  function tick(timestamp) {
    if (!state.playing) return;
    if (state.lastTimestamp !== null) {
      state.clock += ((timestamp - state.lastTimestamp) / 1000) * Number(speedSelect.value);
    }
    state.lastTimestamp = timestamp;
    const times = data.runs[state.run].t_s;
    const step = stepAt(state.clock);
    const clock = state.clock;
    if (step !== state.step) setStep(step);
    state.clock = clock;
    if (clock >= times[times.length - 1]) { setPlaying(false); return; }
    requestAnimationFrame(tick);
  }

  slider.addEventListener('input', () => setStep(Number(slider.value)));
  runSelect.addEventListener('change', () => setRun(Number(runSelect.value)));
  playButton.addEventListener('click', () => setPlaying(!state.playing));
  framesToggle.addEventListener('change', render);
  document.addEventListener('keydown', (event) => {
    if (['INPUT', 'SELECT', 'BUTTON'].includes(event.target.tagName)) return;
    if (event.key === ' ') { event.preventDefault(); setPlaying(!state.playing); }
  });

  // Clicking a line chart jumps to the time under the pointer.
  document.querySelectorAll('svg.line-chart').forEach((svg) => {
    svg.addEventListener('click', (event) => {
      const rect = svg.getBoundingClientRect();
      const viewBoxWidth = svg.viewBox.baseVal.width;
      const x = ((event.clientX - rect.left) * viewBoxWidth) / rect.width;
      const left = +svg.dataset.plotLeft;
      const right = +svg.dataset.plotRight;
      if (x < left || x > right) return;
      const t = +svg.dataset.xMin + ((x - left) / (right - left)) * (+svg.dataset.xMax - +svg.dataset.xMin);
      setStep(stepAt(t));
    });
  });

  // Orbit, pan and zoom.
  let drag = null;
  canvas.addEventListener('pointerdown', (event) => {
    drag = { x: event.clientX, y: event.clientY, pan: event.shiftKey || event.button === 2 };
    canvas.setPointerCapture(event.pointerId);
  });
  canvas.addEventListener('pointermove', (event) => {
    if (!drag) return;
    const dx = event.clientX - drag.x;
    const dy = event.clientY - drag.y;
    drag.x = event.clientX;
    drag.y = event.clientY;
    if (drag.pan) {
      const perPixel = (VIEW_DISTANCE * sceneRadius) / camera.zoom / view.focal;
      camera.target = add(camera.target, add(mul(view.right, -dx * perPixel), mul(view.up, dy * perPixel)));
    } else {
      camera.azimuth -= dx * 0.008;
      camera.elevation = Math.max(-1.5, Math.min(1.5, camera.elevation + dy * 0.008));
    }
    render();
  });
  const endDrag = () => { drag = null; };
  canvas.addEventListener('pointerup', endDrag);
  canvas.addEventListener('pointercancel', endDrag);
  canvas.addEventListener('contextmenu', (event) => event.preventDefault());
  canvas.addEventListener('wheel', (event) => {
    event.preventDefault();
    camera.zoom = Math.max(0.25, Math.min(10, camera.zoom * Math.exp(-event.deltaY * 0.0015)));
    render();
  }, { passive: false });
  canvas.addEventListener('dblclick', () => {
    Object.assign(camera, DEFAULT_VIEW, { target: sceneCenter.slice() });
    render();
  });
  window.addEventListener('resize', render);

  window.rpViewer = {
    /** The current run, step, time (s) and tool point in the world frame (length unit). */
    state: function () {
      const run = data.runs[state.run];
      return { run: state.run, controller: run.controller, step: state.step, t: run.t_s[state.step], tool: frameOf(run, state.step, dof).o, frames: frameCount };
    },
    setStep: setStep,
    setRun: setRun,
    /** Sets the orbit angles (rad) and zoom factor, and redraws. */
    setCamera: function (azimuth, elevation, zoom) {
      Object.assign(camera, { azimuth: azimuth, elevation: elevation, zoom: zoom });
      render();
    },
    render: render,
  };
  setStep(0);
})();
