// The GrainGrasp viewer: picks or uploads an object, asks the service's own endpoints for contact
// maps and a grasp, and draws the cloud (coloured by finger) and the hand with plotly.js.
// Every cloud the page works with is JSON points (uploads are turned into points by
// POST /viewer/cloud), so /contact_maps and /grasp see exactly the points that are drawn.
(function () {
  'use strict';

  const FINGERS = ['none', 'thumb', 'index', 'middle', 'ring', 'pinky'];
  // The paper's colours, by label 0..5.
  const COLOURS = ['#d3d3d3', '#e41a1c', '#1fa82a', '#1f4fe0', '#f2c500', '#e01fd0'];
  const HAND_COLOUR = '#e8b08f';
  const TERMINAL = new Set(['succeeded', 'failed', 'cancelled']);
  const POLL_MS = 300;
  const DEFAULT_CAMERA = { eye: { x: 1.4, y: 1.4, z: 0.9 }, up: { x: 0, y: 0, z: 1 } };

  const $ = (id) => document.getElementById(id);
  const state = {
    points: null, // [[x, y, z], ...] in state.units
    labels: null, // N ints 0..5, or null before any map
    hand: null, // {vertices, faces}
    job: null, // the last job view
    cloudRev: 0, // a new object abandons the last job's view
    viewRev: 0, // a new camera (new object, new hand) replaces the user's; other redraws keep it
    camera: null,
    busy: 0, // actions in flight (picking a new object while a grasp polls makes two)
    notes: [],
    sensor: null, // {camera: [x, y, z], support_plane: {normal, point} | null} for a one-sided view
    grasps: [], // the result's distinct grasps: [{vertices, ...}], best first
    graspIndex: 0,
    faces: null,
    box: null, // the object's bounds {lo, hi}, which the region sliders span
  };
  // Regions are edited as a centre and a size, in the cloud's units, and sent as a box or a sphere.
  const REGIONS = { contact: { colour: '#2ca25f', label: 'contact' }, avoid: { colour: '#d7301f', label: 'avoid' } };

  class ApiError extends Error {}

  function headers() {
    const key = $('api-key').value.trim();
    return key ? { 'X-API-Key': key } : {};
  }

  // A problem+json body's detail is written for people: that is what the page shows.
  function problemMessage(res, data, text) {
    if (data && typeof data === 'object' && (data.detail || data.title)) return String(data.detail || data.title);
    return `${res.status} ${res.statusText}${text ? ': ' + text.slice(0, 300) : ''}`;
  }

  async function api(method, path, body) {
    const h = headers();
    let payload = body;
    if (body !== undefined && !(body instanceof FormData)) {
      h['Content-Type'] = 'application/json';
      payload = JSON.stringify(body);
    }
    const res = await fetch(path, { method, headers: h, body: payload });
    const text = await res.text();
    let data = null;
    try {
      data = text ? JSON.parse(text) : null;
    } catch (e) {
      data = null;
    }
    if (!res.ok) throw new ApiError(problemMessage(res, data, text));
    return data;
  }

  function showError(msg) {
    $('error').textContent = msg || '';
  }

  // Runs one user action: clears the last error, shows a new one, keeps the buttons in step.
  async function act(fn) {
    showError('');
    state.busy += 1;
    refreshButtons();
    try {
      await fn();
    } catch (e) {
      showError(e instanceof ApiError ? e.message : `${e.name}: ${e.message}`);
    } finally {
      state.busy -= 1;
      refreshButtons();
    }
  }

  function jobRunning() {
    return state.job !== null && !TERMINAL.has(state.job.state);
  }

  function refreshButtons() {
    const ready = state.points !== null && state.busy === 0;
    $('maps-btn').disabled = !ready;
    $('grasp-btn').disabled = !ready || jobRunning();
    $('cancel-btn').disabled = !jobRunning() || state.job.cancel_requested;
    const done = state.job !== null && state.job.state === 'succeeded';
    $('download-json').disabled = !done;
    $('download-obj').disabled = !done;
    $('use-map').disabled = state.labels === null;
  }

  function int(id, fallback) {
    const v = parseInt($(id).value, 10);
    return Number.isFinite(v) ? v : fallback;
  }

  // --- the object ---
  function setCloud(points, name, sensor = null) {
    // The last object's job would only hold a worker for a hand nobody will see.
    if (jobRunning()) api('DELETE', `/jobs/${state.job.id}`).catch(() => {});
    state.points = points;
    state.sensor = sensor;
    state.labels = null;
    state.hand = null;
    state.job = null;
    state.notes = [];
    state.cloudRev += 1;
    state.viewRev += 1;
    state.camera = DEFAULT_CAMERA;
    $('use-map').checked = false;
    setJobView(null);
    const lo = [Infinity, Infinity, Infinity];
    const hi = [-Infinity, -Infinity, -Infinity];
    for (const p of points) {
      for (let a = 0; a < 3; a++) {
        lo[a] = Math.min(lo[a], p[a]);
        hi[a] = Math.max(hi[a], p[a]);
      }
    }
    state.box = { lo, hi };
    state.grasps = [];
    state.graspIndex = 0;
    resetRegions();
    const ext = hi.map((h, a) => (h - lo[a]).toPrecision(3)).join(' x ');
    // The extent in the chosen units is how a user sees a wrong units choice (a 60 m box).
    const seen = sensor ? ', seen by one camera (the unseen back is guessed by symmetry)' : '';
    $('object-info').textContent = `${name}: ${points.length} points, extent ${ext} (in the units above)${seen}`;
    if (sensor && sensor.notes) state.notes = sensor.notes;
    draw();
  }

  async function loadExamples() {
    const list = await api('GET', '/viewer/examples');
    for (const ex of list) {
      const opt = document.createElement('option');
      opt.value = ex.name;
      opt.textContent = ex.name;
      opt.title = ex.description;
      $('example').appendChild(opt);
    }
  }

  function onExample() {
    const name = $('example').value;
    if (!name) return;
    $('file').value = '';
    const view = $('partial').checked ? 'partial' : 'whole';
    act(async () => {
      const ex = await api('GET', `/viewer/examples/${encodeURIComponent(name)}?view=${view}`);
      $('units').value = ex.units;
      const sensor = ex.camera ? { camera: ex.camera, support_plane: null } : null;
      setCloud(ex.points, `${ex.name} (${ex.description})`, sensor);
    });
  }

  function onDepth() {
    const f = $('depth').files[0];
    if (!f) return;
    $('example').value = '';
    $('file').value = '';
    act(async () => {
      const k = $('intrinsics').value.split(',').map((x) => parseFloat(x));
      if (k.length !== 4 || !k.every(Number.isFinite)) {
        throw new ApiError('intrinsics: give fx,fy,cx,cy in pixels, e.g. 615,615,320,240');
      }
      const form = new FormData();
      form.append('depth', f, f.name);
      form.append('intrinsics', JSON.stringify({ fx: k[0], fy: k[1], cx: k[2], cy: k[3] }));
      const m = $('mask').files[0];
      if (m) form.append('mask', m, m.name);
      const c = await api('POST', '/viewer/cloud', form);
      $('units').value = 'm';
      setCloud(c.points, `${f.name} (camera frame)`, { camera: c.camera, support_plane: c.support_plane, notes: c.notes });
    });
  }

  // What the service needs to know of a one-sided view: where it was seen from, and the table.
  function sensorFields() {
    const s = state.sensor;
    if (!s) return {};
    const out = { camera: s.camera };
    if (s.support_plane) out.support_plane = s.support_plane;
    return out;
  }

  function onFile() {
    const f = $('file').files[0];
    if (!f) return;
    $('example').value = '';
    act(async () => {
      const form = new FormData();
      form.append('file', f, f.name);
      form.append('units', $('units').value);
      form.append('seed', String(int('seed', 0)));
      const c = await api('POST', '/viewer/cloud', form);
      setCloud(c.points, f.name);
    });
  }

  // --- contact maps ---
  function onMaps() {
    act(async () => {
      const r = await api('POST', '/contact_maps', {
        points: state.points, units: $('units').value, n_samples: 1, seed: int('seed', 0), camera: sensorFields().camera,
        hand: $('hand').value, ...regionFields(),
      });
      state.labels = r.labels[0];
      state.hand = null;
      state.notes = [`contact map from ${r.source} (seed ${r.seed})`, ...r.notes];
      draw();
    });
  }

  // --- the grasp job ---
  function fingerWeights() {
    const w = {};
    for (const f of FINGERS.slice(1)) w[f] = parseFloat($(`w-${f}`).value);
    return w;
  }

  function onGrasp() {
    const body = {
      points: state.points,
      units: $('units').value,
      finger_weights: fingerWeights(),
      iterations: int('iterations', 300),
      directions: int('directions', 6),
      seed: int('seed', 0),
      hand: $('hand').value,
      n_grasps: Math.max(1, Math.min(8, int('n-grasps', 1))),
      return: { vertices: true, faces: true },
      ...sensorFields(),
      ...regionFields(),
    };
    if (body.n_grasps === 1) body.n_samples = 1;
    if ($('use-map').checked && state.labels !== null) body.contact_map = state.labels;
    const rev = state.cloudRev;
    act(async () => {
      let job = await api('POST', '/grasp', body);
      setJobView(job);
      // Polled, not ?wait=, so the progress bar moves; a new object abandons the job's view.
      while (!TERMINAL.has(job.state) && state.cloudRev === rev) {
        await new Promise((r) => setTimeout(r, POLL_MS));
        job = await api('GET', `/jobs/${job.id}`);
        if (state.cloudRev === rev) setJobView(job);
        refreshButtons();
      }
      if (state.cloudRev !== rev) return;
      if (job.state === 'succeeded') {
        const r = job.result;
        state.labels = r.contact_map.labels;
        state.hand = { vertices: r.vertices, faces: r.faces };
        state.faces = r.faces;
        state.grasps = r.grasps || [];
        state.graspIndex = 0;
        showCarousel();
        state.camera = cameraBeside(state.points, r.vertices);
        state.viewRev += 1;
        state.notes = [summary(r), ...r.notes];
        draw();
      } else if (job.state === 'failed') {
        throw new ApiError(job.error ? job.error.detail : 'the job failed');
      }
    });
  }

  function summary(r) {
    const c = r.candidates[0];
    const tips = Object.entries(c.tip_distance_mm).map(([f, d]) => `${f} ${d.toFixed(1)}`).join(', ');
    const p = c.classifier_probability === null ? '' : `, classifier p ${c.classifier_probability.toFixed(2)}`;
    return `chosen: map ${r.contact_map.source} sample ${r.chosen.sample}, direction ${r.chosen.direction}` +
      ` of ${r.candidates.length} candidates; ${c.penetrating_points} penetrating points${p}; ` +
      `tip distances (mm): ${tips}`;
  }

  function setJobView(job) {
    state.job = job;
    $('state').textContent = job ? job.state + (job.cancel_requested && !TERMINAL.has(job.state) ? ' (cancelling)' : '')
      : 'idle';
    $('job-id').textContent = job ? job.id : '';
    const p = job && job.progress;
    const frac = job && job.state === 'succeeded' ? 1 : p ? p.fraction : 0;
    $('progress').value = frac;
    $('progress-text').textContent = p ? `${p.done} / ${p.total} iterations (${Math.round(100 * frac)} %)` : '';
    refreshButtons();
  }

  function onCancel() {
    if (!state.job) return;
    const id = state.job.id;
    // Not through act(): the grasp's own action is still polling and owns the busy state.
    api('DELETE', `/jobs/${id}`).then(setJobView, (e) => showError(e.message));
  }

  // --- downloads ---
  function save(blob, filename) {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = filename;
    document.body.appendChild(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }

  function onDownloadJson() {
    const job = state.job;
    save(new Blob([JSON.stringify(job, null, 1)], { type: 'application/json' }), `grasp-${job.id}.json`);
  }

  function onDownloadObj() {
    const id = state.job.id;
    // fetch, not a plain link, so an API key header goes with it.
    act(async () => {
      const k = state.grasps.length > 1 ? `?grasp=${state.graspIndex}` : '';
      const res = await fetch(`/jobs/${id}/hand.obj${k}`, { headers: headers() });
      if (!res.ok) {
        const text = await res.text();
        let data = null;
        try { data = JSON.parse(text); } catch (e) { data = null; }
        throw new ApiError(problemMessage(res, data, text));
      }
      save(await res.blob(), state.grasps.length > 1 ? `hand-${id}-${state.graspIndex}.obj` : `hand-${id}.obj`);
    });
  }

  // --- drawing ---
  function pointTraces() {
    const pts = state.points;
    if (state.labels === null) {
      return [{
        type: 'scatter3d', mode: 'markers', name: `object (${pts.length})`,
        x: pts.map((p) => p[0]), y: pts.map((p) => p[1]), z: pts.map((p) => p[2]),
        marker: { size: 2, color: COLOURS[0] }, hoverinfo: 'skip',
      }];
    }
    const groups = FINGERS.map(() => [[], [], []]);
    state.labels.forEach((l, i) => {
      for (let a = 0; a < 3; a++) groups[l][a].push(pts[i][a]);
    });
    const traces = [];
    groups.forEach((g, l) => {
      if (g[0].length === 0) return;
      traces.push({
        type: 'scatter3d', mode: 'markers', name: `${FINGERS[l]} (${g[0].length})`,
        x: g[0], y: g[1], z: g[2],
        // Contact points drawn larger: they are few and they are the point of the picture.
        marker: { size: l === 0 ? 2 : 3.5, color: COLOURS[l] }, hoverinfo: 'name',
      });
    });
    return traces;
  }

  // The camera as a marker, and the table as a translucent square under the object.
  function sensorTraces() {
    const s = state.sensor;
    if (!s) return [];
    const out = [];
    const c = s.camera;
    out.push({
      type: 'scatter3d', mode: 'markers', name: 'camera', x: [c[0]], y: [c[1]], z: [c[2]],
      marker: { size: 6, symbol: 'diamond', color: '#333' }, hoverinfo: 'name',
    });
    const p = s.support_plane;
    if (p) {
      const n = p.normal;
      const o = centroid(state.points);
      const h = (o[0] - p.point[0]) * n[0] + (o[1] - p.point[1]) * n[1] + (o[2] - p.point[2]) * n[2];
      const foot = [0, 1, 2].map((a) => o[a] - h * n[a]);
      const helper = Math.abs(n[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
      const cross = (u, v) => [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
      const unit = (v) => { const l = Math.hypot(...v); return v.map((x) => x / l); };
      const u = unit(cross(n, helper));
      const w = cross(n, u);
      let r = 0;
      for (const q of state.points) r = Math.max(r, Math.hypot(q[0] - o[0], q[1] - o[1], q[2] - o[2]));
      const corner = (a, b) => [0, 1, 2].map((k) => foot[k] + 1.5 * r * (a * u[k] + b * w[k]));
      const sq = [corner(-1, -1), corner(1, -1), corner(1, 1), corner(-1, 1)];
      out.push({
        type: 'mesh3d', name: 'table', showlegend: true, x: sq.map((q) => q[0]), y: sq.map((q) => q[1]),
        z: sq.map((q) => q[2]), i: [0, 0], j: [1, 2], k: [2, 3], color: '#8a9bb0', opacity: 0.25, hoverinfo: 'name',
      });
    }
    return out;
  }

  function handTrace() {
    const v = state.hand.vertices;
    const f = state.hand.faces;
    return {
      type: 'mesh3d', name: 'hand', showlegend: true,
      x: v.map((p) => p[0]), y: v.map((p) => p[1]), z: v.map((p) => p[2]),
      i: f.map((t) => t[0]), j: f.map((t) => t[1]), k: f.map((t) => t[2]),
      color: HAND_COLOUR, opacity: 0.55, flatshading: false, hoverinfo: 'name',
      lighting: { ambient: 0.55, diffuse: 0.8, specular: 0.15, roughness: 0.7, fresnel: 0.1 },
      lightposition: { x: 1000, y: 2000, z: 3000 },
    };
  }

  function centroid(pts) {
    const c = [0, 0, 0];
    for (const p of pts) for (let a = 0; a < 3; a++) c[a] += p[a] / pts.length;
    return c;
  }

  // Along the approach the hand hides the object and its contacts: the camera goes round to the
  // side and somewhat behind the object (z up, a little above), where the fingers wrap round into
  // view over the coloured contact points and the hand still shows beside the object.
  function cameraBeside(points, vertices) {
    const o = centroid(points);
    const h = centroid(vertices);
    let d = [h[0] - o[0], h[1] - o[1]];
    const len = Math.hypot(d[0], d[1]);
    d = len > 1e-9 ? [d[0] / len, d[1] / len] : [1, 0];
    const side = [-d[1], d[0]];
    const eye = [side[0] - 0.9 * d[0], side[1] - 0.9 * d[1], 0.45];
    const s = 1.9 / Math.hypot(...eye);
    return { eye: { x: eye[0] * s, y: eye[1] * s, z: eye[2] * s }, up: { x: 0, y: 0, z: 1 } };
  }

  function draw() {
    const units = $('units').value;
    const axis = (t) => ({ title: { text: `${t} (${units})` }, showspikes: false });
    const data = state.points === null ? [] : [...pointTraces(), ...sensorTraces(), ...regionTraces()];
    if (state.hand) data.push(handTrace());
    const layout = {
      margin: { l: 0, r: 0, t: 0, b: 0 },
      showlegend: true,
      legend: { x: 0.01, y: 0.99, bgcolor: 'rgba(255,255,255,0.7)', itemsizing: 'constant' },
      uirevision: state.viewRev,
      scene: {
        aspectmode: 'data', xaxis: axis('x'), yaxis: axis('y'), zaxis: axis('z'),
        camera: state.camera || DEFAULT_CAMERA,
      },
    };
    const notes = $('notes');
    notes.textContent = '';
    if (state.notes.length) {
      const ul = document.createElement('ul');
      for (const n of state.notes) {
        const li = document.createElement('li');
        li.textContent = n;
        ul.appendChild(li);
      }
      notes.appendChild(ul);
    }
    // After the notes: they take height from the plot, which plotly measures when it draws.
    Plotly.react($('plot'), data, layout, { responsive: true, displaylogo: false });
    Plotly.Plots.resize($('plot'));
  }

  // --- regions ---
  function buildRegions() {
    const box = $('regions');
    for (const [kind, r] of Object.entries(REGIONS)) {
      const div = document.createElement('div');
      div.className = 'region';
      div.innerHTML =
        `<label><input type="checkbox" id="${kind}-on"> <span class="swatch" style="background:${r.colour}"></span> ` +
        `${r.label} region <select id="${kind}-shape"><option value="box">box</option>` +
        `<option value="sphere">sphere</option></select></label>` +
        ['x', 'y', 'z', 'size'].map((a) => `<div class="axis"><span>${a === 'size' ? 'size' : 'centre ' + a}</span>` +
          `<input type="range" id="${kind}-${a}" min="0" max="1" step="0.01" value="0.5">` +
          `<span id="${kind}-${a}-value"></span></div>`).join('');
      box.appendChild(div);
      for (const id of ['on', 'shape', 'x', 'y', 'z', 'size']) {
        $(`${kind}-${id}`).addEventListener('input', () => { showRegionValues(); if (state.points) draw(); });
      }
    }
  }

  function resetRegions() {
    for (const kind of Object.keys(REGIONS)) {
      for (const a of ['x', 'y', 'z']) $(`${kind}-${a}`).value = 0.5;
      $(`${kind}-z`).value = kind === 'contact' ? 0.75 : 0.15;
      $(`${kind}-size`).value = 0.3;
    }
    showRegionValues();
  }

  // A region as the cloud's units: its centre within the object's bounds, its size (box: its
  // side along each axis; sphere: its radius) a fraction of the object's largest extent.
  function regionOf(kind) {
    if (!$(`${kind}-on`).checked || !state.box) return null;
    const { lo, hi } = state.box;
    const c = ['x', 'y', 'z'].map((a, i) => lo[i] + parseFloat($(`${kind}-${a}`).value) * (hi[i] - lo[i]));
    const ext = Math.max(...hi.map((h, i) => h - lo[i]));
    const size = parseFloat($(`${kind}-size`).value) * ext;
    if ($(`${kind}-shape`).value === 'sphere') return { sphere: { center: c, radius: size } };
    return { box: { min: c.map((x) => x - size / 2), max: c.map((x) => x + size / 2) } };
  }

  function showRegionValues() {
    for (const kind of Object.keys(REGIONS)) {
      const r = regionOf(kind);
      for (const a of ['x', 'y', 'z', 'size']) {
        const el = $(`${kind}-${a}-value`);
        if (!r) { el.textContent = ''; continue; }
        const c = r.sphere ? r.sphere.center : r.box.min.map((m, i) => (m + r.box.max[i]) / 2);
        const size = r.sphere ? r.sphere.radius : r.box.max[0] - r.box.min[0];
        el.textContent = (a === 'size' ? size : c['xyz'.indexOf(a)]).toPrecision(3);
      }
    }
  }

  function regionFields() {
    const out = {};
    const contact = regionOf('contact');
    const avoid = regionOf('avoid');
    if (contact) out.contact_region = contact;
    if (avoid) out.avoid_region = avoid;
    return out;
  }

  function regionTraces() {
    const out = [];
    for (const [kind, r] of Object.entries(REGIONS)) {
      const g = regionOf(kind);
      if (!g) continue;
      let x, y, z, i, j, k;
      if (g.box) {
        const [a, b] = [g.box.min, g.box.max];
        x = [a[0], b[0], b[0], a[0], a[0], b[0], b[0], a[0]];
        y = [a[1], a[1], b[1], b[1], a[1], a[1], b[1], b[1]];
        z = [a[2], a[2], a[2], a[2], b[2], b[2], b[2], b[2]];
        i = [0, 0, 4, 4, 0, 0, 1, 1, 2, 2, 3, 3];
        j = [1, 2, 5, 6, 1, 5, 2, 6, 3, 7, 0, 4];
        k = [2, 3, 6, 7, 5, 4, 6, 5, 7, 6, 4, 7];
      } else {
        ({ x, y, z } = sphereMesh(g.sphere.center, g.sphere.radius));
      }
      out.push({
        type: 'mesh3d', name: `${r.label} region`, showlegend: true, x, y, z, i, j, k,
        alphahull: g.box ? undefined : 0, color: r.colour, opacity: 0.18, hoverinfo: 'name',
      });
    }
    return out;
  }

  function sphereMesh(c, r) {
    const x = [], y = [], z = [];
    for (let a = 0; a <= 12; a++) {
      for (let b = 0; b < 16; b++) {
        const t = (Math.PI * a) / 12, p = (2 * Math.PI * b) / 16;
        x.push(c[0] + r * Math.sin(t) * Math.cos(p));
        y.push(c[1] + r * Math.sin(t) * Math.sin(p));
        z.push(c[2] + r * Math.cos(t));
      }
    }
    return { x, y, z };
  }

  // --- the k grasps ---
  function showCarousel() {
    const n = state.grasps.length;
    $('carousel').hidden = n < 2;
    if (n < 2) return;
    const g = state.grasps[state.graspIndex];
    const p = g.hold_probability === null || g.hold_probability === undefined ? '' :
      `, p(holds) ${g.hold_probability.toFixed(2)}`;
    $('grasp-index').textContent = `grasp ${state.graspIndex + 1} of ${n}${p}`;
  }

  function stepGrasp(d) {
    const n = state.grasps.length;
    if (n < 2) return;
    state.graspIndex = (state.graspIndex + d + n) % n;
    const g = state.grasps[state.graspIndex];
    if (g.vertices) state.hand = { vertices: g.vertices, faces: state.faces };
    showCarousel();
    draw();
  }

  // --- the controls ---
  function buildWeights() {
    const box = $('weights');
    FINGERS.slice(1).forEach((f, n) => {
      const row = document.createElement('div');
      row.className = 'finger';
      row.innerHTML = `<span class="swatch" style="background:${COLOURS[n + 1]}"></span>` +
        `<label for="w-${f}">${f}</label>` +
        `<input type="range" id="w-${f}" min="0" max="3" step="0.1" value="1">` +
        `<span id="w-${f}-value">1.0</span>`;
      box.appendChild(row);
      const input = row.querySelector('input');
      input.addEventListener('input', () => {
        $(`w-${f}-value`).textContent = parseFloat(input.value).toFixed(1);
      });
    });
    $('legend').innerHTML = FINGERS.map((f, l) =>
      `<span class="swatch" style="background:${COLOURS[l]}"></span> ${f}`).join(' &nbsp; ');
  }

  function init() {
    buildWeights();
    buildRegions();
    $('prev-grasp').addEventListener('click', () => stepGrasp(-1));
    $('next-grasp').addEventListener('click', () => stepGrasp(1));
    $('example').addEventListener('change', onExample);
    $('file').addEventListener('change', onFile);
    $('partial').addEventListener('change', onExample);
    $('depth').addEventListener('change', onDepth);
    $('units').addEventListener('change', () => { if (state.points) draw(); });
    $('maps-btn').addEventListener('click', onMaps);
    $('grasp-btn').addEventListener('click', onGrasp);
    $('cancel-btn').addEventListener('click', onCancel);
    $('download-json').addEventListener('click', onDownloadJson);
    $('download-obj').addEventListener('click', onDownloadObj);
    draw();
    act(loadExamples);
  }

  init();
})();
