// The 3-D view of one proposal (blind_cli/viz/html.py writes the data): a canvas-2D renderer with
// no libraries, so the page works offline and in any browser, GPU or not. With BLIND_API set it is
// also the browser critic's page (blind_cli/critics/web.py): label segments, accept or reject.
(function () {
  'use strict';
  const $ = id => document.getElementById(id);
  const COLORS = {good: '#2e9e3e', bad: '#d62728', unlabelled: '#1f77b4', sensed: '#e08a00', unseen: '#8e44ad'};
  const API = window.BLIND_API || null;           // the critic's base URL, or null for the offline file
  let D = null, U = 0, n = 1, F = 1, frame = 0, current = 0;
  let labels = [];                                // per unit: true good, false bad, null not labelled
  let proposal = null;                            // the critic's proposal id
  let anchors2d = [];                             // where each unit's number was drawn (for clicks)
  let timer = null;

  // ---- camera: orbit about a target, z up ------------------------------------------------------
  const cv = $('c'), g = cv.getContext('2d');
  let tgt = [0, 0, 0], dist = 2, az = -2.27, el = 0.49,  // az, el: the PNG's 3-D view (azim -130°, elev 28°)
    eye, fw, rt, up, foc;
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]], dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = a => { const m = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / m, a[1] / m, a[2] / m]; };
  function setCam() {
    eye = [tgt[0] + dist * Math.cos(el) * Math.cos(az), tgt[1] + dist * Math.cos(el) * Math.sin(az), tgt[2] + dist * Math.sin(el)];
    fw = unit(sub(tgt, eye)); rt = unit(cross(fw, [0, 0, 1])); up = cross(rt, fw);
    foc = cv.height / (2 * Math.tan(0.4));
  }
  function proj(p) { const v = sub(p, eye), z = dot(v, fw); return [cv.width / 2 + foc * dot(v, rt) / z, cv.height / 2 - foc * dot(v, up) / z, z]; }
  function frameAll() {
    const lo = D.bounds[0], hi = D.bounds[1];
    tgt = [0, 1, 2].map(i => (lo[i] + hi[i]) / 2);
    dist = 0.95 * Math.max(0.5, Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  }

  // ---- what is drawn -----------------------------------------------------------------------------
  const labelOf = k => labels[k] === true ? 'good' : labels[k] === false ? 'bad' : 'unlabelled';
  const colorOf = k => COLORS[labelOf(k)];
  const unitAt = f => D.units[Math.min(D.segments - 1, Math.floor(f / n))];
  const span = k => [D.units.indexOf(k), D.units.lastIndexOf(k) + 1];  // waypoints
  function polyline(ps, color, w, alpha) {
    g.globalAlpha = alpha === undefined ? 1 : alpha; g.strokeStyle = color; g.lineWidth = w; g.lineJoin = 'round'; g.lineCap = 'round';
    g.beginPath(); let on = false;
    for (const p of ps) { const q = proj(p); if (q[2] <= 0.01) { on = false; continue; } if (on) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); on = true; }
    g.stroke(); g.globalAlpha = 1;
  }
  function shade(hex, f) {  // lighten (f > 0) or darken (f < 0) a #rrggbb colour
    const c = [1, 3, 5].map(i => parseInt(hex.slice(i, i + 2), 16));
    return 'rgb(' + c.map(v => Math.round(f > 0 ? v + (255 - v) * f : v * (1 + f))).join(',') + ')';
  }
  function draw() {
    if (!D) return;
    setCam(); g.clearRect(0, 0, cv.width, cv.height);
    const on = id => $(id).checked;
    current = unitAt(frame);
    if (on('sc')) {  // the true scene: translucent panels, then their outlines
      const faces = [];
      D.obstacles.forEach(o => o.faces.forEach(f => { const q = f.map(proj); if (q.every(p => p[2] > 0.01)) faces.push([q.reduce((s, p) => s + p[2], 0) / q.length, q, o.sensed]); }));
      faces.sort((a, b) => b[0] - a[0]);
      for (const [, q, sensed] of faces) {
        g.beginPath(); q.forEach((p, i) => i ? g.lineTo(p[0], p[1]) : g.moveTo(p[0], p[1])); g.closePath();
        g.fillStyle = sensed ? 'rgba(224,138,0,0.10)' : 'rgba(142,68,173,0.10)'; g.fill();
      }
      D.obstacles.forEach(o => o.lines.forEach(l => polyline(l, o.sensed ? COLORS.sensed : COLORS.unseen, 1.5, 0.9)));
    }
    const items = [];  // depth-sorted: sensed voxels (squares) and the robot's spheres (shaded discs)
    if (on('vx')) D.voxels.forEach(p => { const q = proj(p); if (q[2] > 0.01) items.push([q[2], q, 'voxel', 0]); });
    const meshed = D.meshes && on('ms');
    if (on('rb')) {
      D.spheres[frame].forEach((p, i) => { if (meshed && D.meshOfSphere[i] >= 0) return;
        const q = proj(p); if (q[2] > 0.01) items.push([q[2], q, D.arm[i] ? 'arm' : 'body', i]); });
      if (meshed) D.meshes.forEach((m, l) => {  // the link's mesh where the slider is: flat-shaded triangles
        const T = D.linkPoses[frame][l];
        const w = m.v.map(v => [T[0] * v[0] + T[1] * v[1] + T[2] * v[2] + T[3], T[4] * v[0] + T[5] * v[1] + T[6] * v[2] + T[7],
                                T[8] * v[0] + T[9] * v[1] + T[10] * v[2] + T[11]]);
        const q = w.map(proj);
        m.f.forEach(f => { const a = q[f[0]], b = q[f[1]], c = q[f[2]]; if (a[2] <= 0.01 || b[2] <= 0.01 || c[2] <= 0.01) return;
          const nrm = unit(cross(sub(w[f[1]], w[f[0]]), sub(w[f[2]], w[f[0]])));
          items.push([(a[2] + b[2] + c[2]) / 3, [a, b, c], 'tri', [m.arm, 0.35 + 0.65 * Math.abs(dot(nrm, fw))]]); });
      });
    }
    items.sort((a, b) => b[0] - a[0]);
    const armColor = colorOf(current);
    for (const [z, q, kind, i] of items) {
      if (kind === 'tri') {
        g.beginPath(); g.moveTo(q[0][0], q[0][1]); g.lineTo(q[1][0], q[1][1]); g.lineTo(q[2][0], q[2][1]); g.closePath();
        g.fillStyle = shade(i[0] ? armColor : '#9aa5b1', i[1] - 1 + 0.3); g.fill(); g.strokeStyle = g.fillStyle; g.lineWidth = 0.5; g.stroke();
        continue;
      }
      if (kind === 'voxel') {
        const h = Math.max(1, 0.5 * foc * D.resolution / z);
        g.fillStyle = 'rgba(110,110,110,0.55)'; g.fillRect(q[0] - h, q[1] - h, 2 * h, 2 * h);
        g.strokeStyle = 'rgba(60,60,60,0.6)'; g.lineWidth = 0.5; g.strokeRect(q[0] - h, q[1] - h, 2 * h, 2 * h);
        continue;
      }
      const R = Math.max(1, foc * D.radii[i] / z), base = kind === 'arm' ? armColor : '#9aa5b1';
      const grad = g.createRadialGradient(q[0] - 0.35 * R, q[1] - 0.35 * R, 0.1 * R, q[0], q[1], R);
      grad.addColorStop(0, shade(base, 0.75)); grad.addColorStop(1, shade(base, kind === 'arm' ? -0.15 : 0.1));
      g.globalAlpha = kind === 'arm' ? 0.85 : 0.45; g.beginPath(); g.arc(q[0], q[1], R, 0, 2 * Math.PI); g.fillStyle = grad; g.fill(); g.globalAlpha = 1;
    }
    if (on('gh')) {  // the arm where the current segment starts and ends: outlines
      const [a, b] = span(current);
      for (const f of [a * n, b * n]) D.spheres[f].forEach((p, i) => { if (!D.arm[i]) return; const q = proj(p); if (q[2] <= 0.01) return;
        g.globalAlpha = 0.6; g.strokeStyle = armColor; g.lineWidth = 1; g.setLineDash([4, 3]);
        g.beginPath(); g.arc(q[0], q[1], Math.max(1, foc * D.radii[i] / q[2]), 0, 2 * Math.PI); g.stroke(); g.setLineDash([]); g.globalAlpha = 1; });
    }
    for (let k = 0; k < U; k++) {  // the end-effector path, one colour per segment, the current one thick
      const [a, b] = span(k), path = D.ee.slice(a * n, b * n + 1);
      if (k === current) polyline(path, '#fff', 9);
      polyline(path, colorOf(k), k === current ? 6 : 3);
    }
    for (let t = 0; t <= D.segments; t++) { const q = proj(D.ee[t * n]); if (q[2] > 0.01) { g.beginPath(); g.arc(q[0], q[1], 2.5, 0, 2 * Math.PI); g.fillStyle = '#333'; g.fill(); } }
    D.guidance.forEach((p, i) => { const q = proj(p); if (q[2] <= 0.01) return;
      polyline([p, D.axes[i]], '#000', 1);
      g.beginPath(); g.moveTo(q[0], q[1] - 6); g.lineTo(q[0] + 6, q[1]); g.lineTo(q[0], q[1] + 6); g.lineTo(q[0] - 6, q[1]); g.closePath();
      g.strokeStyle = '#000'; g.lineWidth = 1.5; g.stroke(); });
    const s = proj(D.ee[0]); if (s[2] > 0.01) { g.beginPath(); g.arc(s[0], s[1], 6, 0, 2 * Math.PI); g.fillStyle = '#000'; g.fill(); }
    const e = proj(D.ee[F - 1]); if (e[2] > 0.01) star(e[0], e[1], 9);
    const h = proj(D.ee[frame]); if (h[2] > 0.01) { g.beginPath(); g.arc(h[0], h[1], 5, 0, 2 * Math.PI); g.strokeStyle = '#000'; g.lineWidth = 2; g.stroke(); }
    anchors2d = [];
    if (on('nm')) {
      g.font = 'bold 12px sans-serif'; g.textAlign = 'center'; g.textBaseline = 'middle';
      for (let k = 0; k < U; k++) { const q = proj(D.anchors[k]); if (q[2] <= 0.01) continue;
        const w = k + 1 >= 10 ? 22 : 16;
        g.fillStyle = 'rgba(255,255,255,0.9)'; g.fillRect(q[0] - w / 2, q[1] - 19, w, 15);
        g.strokeStyle = colorOf(k); g.lineWidth = k === current ? 2.5 : 1; g.strokeRect(q[0] - w / 2, q[1] - 19, w, 15);
        g.fillStyle = colorOf(k); g.fillText(String(k + 1), q[0], q[1] - 11.5);
        anchors2d.push([k, q[0], q[1] - 11.5]); }
    }
    const [a, b] = span(current);
    $('where').textContent = 'segment ' + (current + 1) + ' / ' + U + ' · waypoints ' + a + '–' + b + ' · ' + labelOf(current) +
      ' · waypoint ' + (frame / n).toFixed(2) + ' / ' + D.segments;
    $('t').value = frame;
    document.querySelectorAll('#strip div').forEach((el, k) => { el.className = labelOf(k) + (k === current ? ' current' : ''); });
    document.querySelectorAll('#table tbody tr').forEach((tr, k) => { tr.className = k === current ? 'current' : '';
      tr.querySelectorAll('.lab').forEach(bt => bt.classList.toggle('on', bt.dataset.good === String(labels[k]))); });
  }
  function star(x, y, r) {
    g.beginPath();
    for (let i = 0; i < 10; i++) { const a = -Math.PI / 2 + i * Math.PI / 5, rr = i % 2 ? r * 0.45 : r; g.lineTo(x + rr * Math.cos(a), y + rr * Math.sin(a)); }
    g.closePath(); g.fillStyle = 'gold'; g.fill(); g.strokeStyle = '#000'; g.lineWidth = 1; g.stroke();
  }

  // ---- the page around the view ------------------------------------------------------------------
  function make(tag, attrs, text) { const e = document.createElement(tag); Object.assign(e, attrs || {}); if (text !== undefined) e.textContent = text; return e; }
  function build() {
    U = Math.max(...D.units) + 1; n = D.framesPerSegment; F = D.ee.length; frame = 0;
    if (!labels || labels.length !== U) labels = new Array(U).fill(null);
    $('title').textContent = D.title || 'trajectory';
    $('t').max = F - 1;
    $('ms-box').hidden = !D.meshes;
    const strip = $('strip'); strip.innerHTML = '';
    for (let k = 0; k < U; k++) { const [a, b] = span(k); const d = make('div', {title: 'segment ' + (k + 1) + ': waypoints ' + a + '–' + b}, String(k + 1));
      d.dataset.unit = k; d.style.flexGrow = b - a; d.addEventListener('click', () => pick(k)); strip.appendChild(d); }
    const notes = $('notes'); notes.innerHTML = '';
    (D.notes || []).forEach(t => notes.appendChild(make('p', {className: /through what the camera saw/.test(t) ? 'danger' : ''}, t)));
    $('columns').textContent = D.columns || '';
    const table = $('table'); table.innerHTML = '';
    if (D.facts) {
      const head = make('tr'); ['#', 'wp', 'seen', 'clearance (m)', 'remarks'].concat(API ? ['label'] : []).forEach(h => head.appendChild(make('th', {className: h === 'remarks' ? 'remarks' : ''}, h)));
      table.appendChild(make('thead')).appendChild(head);
      const body = table.appendChild(make('tbody'));
      D.facts.forEach((f, k) => {
        const tr = make('tr'); tr.addEventListener('click', () => select(k));
        tr.appendChild(make('td', {}, String(k + 1))); tr.appendChild(make('td', {}, f.wp[0] + '–' + f.wp[1]));
        tr.appendChild(make('td', {}, Math.round(100 * f.seen) + ' %'));
        tr.appendChild(make('td', {className: f.clearance < 0 ? 'neg' : f.clearance < D.safeDistance ? 'near' : 'pos'}, (f.clearance >= 0 ? '+' : '') + f.clearance.toFixed(3)));
        tr.appendChild(make('td', {className: 'remarks'}, f.remarks.join('; ')));
        if (API) { const td = tr.appendChild(make('td'));
          [[true, 'good'], [false, 'bad']].forEach(([v, name]) => { const bt = make('button', {className: 'lab lab-' + name, title: 'mark segment ' + (k + 1) + ' ' + name}, name); bt.dataset.good = String(v);
            bt.addEventListener('click', ev => { ev.stopPropagation(); setLabel(k, v); }); td.appendChild(bt); }); }
        body.appendChild(tr);
      });
    }
    frameAll(); resize();
  }
  function select(k) { frame = span(k)[0] * n; draw(); }
  function pick(k) { if (API && proposal !== null) setLabel(k, labels[k] === false ? true : false); else select(k); }

  // ---- the critic: labels, accept, reject ----------------------------------------------------------
  async function post(path, body) {
    const r = await fetch(API + path, {method: 'POST', headers: {'Content-Type': 'application/json'}, body: JSON.stringify(body)});
    if (!r.ok) throw new Error(await r.text());
    return r.json();
  }
  function setLabel(k, good) {
    labels[k] = good; frame = span(k)[0] * n; draw(); counts();
    post('/api/label', {id: proposal, unit: k, good: good}).catch(err => status('could not save the label: ' + err.message));
  }
  function counts() {
    if (!API) return;
    const bad = labels.filter(v => v === false).length, open = labels.filter(v => v === null).length;
    $('reject').textContent = 'Reject (r): ' + bad + ' bad' + (open ? ', ' + open + ' unlabelled count as good' : '');
  }
  function status(t) { $('status').textContent = t; }
  function ask(text, yes) {
    return new Promise(resolve => { $('modal-text').textContent = text; $('modal-yes').textContent = yes; $('modal').hidden = false;
      const done = v => { $('modal').hidden = true; $('modal-yes').onclick = $('modal-no').onclick = null; resolve(v); };
      $('modal-yes').onclick = () => done(true); $('modal-no').onclick = () => done(false); $('modal-yes').focus(); });
  }
  async function accept() {
    if (proposal === null || !$('modal').hidden) return;
    let confirmed = false;
    if (D.confirm) { if (!await ask(D.confirm, 'Accept anyway')) return; confirmed = true; }
    await answer({id: proposal, accepted: true, confirmed: confirmed});
  }
  async function reject() {
    if (proposal === null || !$('modal').hidden) return;
    if (!labels.some(v => v === false) && !await ask('No segment is marked bad: the trajectory stays rejected, but there is nothing to avoid. Reject anyway?', 'Reject')) return;
    await answer({id: proposal, accepted: false, labels: labels.map(v => v !== false)});
  }
  async function answer(body) {
    $('accept').disabled = $('reject').disabled = true;
    try { await post('/api/answer', body); proposal = null; waiting('Answer sent. The robot is learning and planning the next proposal…'); }
    catch (err) { status('not sent: ' + err.message); $('accept').disabled = $('reject').disabled = false; }
  }
  function waiting(text) { $('wait').textContent = text; $('wait').hidden = false; $('actions').hidden = true; }
  let polling = false;
  async function poll() {
    if (polling) return; polling = true;
    try {
      const s = await (await fetch(API + '/api/state' + (proposal !== null ? '?have=' + proposal : ''))).json();
      $('told').hidden = !s.told; $('told').textContent = s.told || '';
      if (s.status === 'proposal' && s.id !== proposal) {
        D = s.view; proposal = s.id; labels = s.draft.slice(); build(); counts();
        $('wait').hidden = true; $('actions').hidden = false; $('accept').disabled = $('reject').disabled = false;
        status(s.session ? s.session + ' · click a segment to mark it bad (again: good)' : '');
      } else if (s.status === 'waiting' && proposal !== null) { proposal = null; waiting('Waiting for the next proposal…'); }
      else if (s.status === 'waiting' && $('wait').hidden) waiting('Waiting for the next proposal…');
      else if (s.status === 'done') { proposal = null; waiting(s.message || 'The session is over: you may close this page.'); }
    } catch (err) { waiting('The blind session has ended (no answer from ' + API + ').'); }
    polling = false;
  }

  // ---- input ---------------------------------------------------------------------------------------
  function resize() { const r = cv.getBoundingClientRect(); cv.width = Math.max(100, r.width); cv.height = Math.max(100, r.height); draw(); }
  let drag = null;
  cv.addEventListener('mousedown', e => { drag = {x: e.clientX, y: e.clientY, x0: e.clientX, y0: e.clientY, pan: e.shiftKey || e.button === 2}; });
  cv.addEventListener('contextmenu', e => e.preventDefault());
  window.addEventListener('mouseup', e => {
    if (drag && Math.hypot(e.clientX - drag.x0, e.clientY - drag.y0) < 4) {  // a click: a segment's number?
      const r = cv.getBoundingClientRect(), x = (e.clientX - r.left) * cv.width / r.width, y = (e.clientY - r.top) * cv.height / r.height;
      let best = null, d = 14;
      for (const [k, ax, ay] of anchors2d) { const dd = Math.hypot(ax - x, ay - y); if (dd < d) { d = dd; best = k; } }
      if (best !== null) pick(best);
    }
    drag = null; });
  window.addEventListener('mousemove', e => { if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
    if (drag.pan) { const s = dist / foc; tgt = [0, 1, 2].map(i => tgt[i] - s * (dx * rt[i] - dy * up[i])); }
    else { az -= dx * 0.008; el = Math.max(-1.5, Math.min(1.5, el + dy * 0.008)); }
    draw(); });
  cv.addEventListener('wheel', e => { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); draw(); }, {passive: false});
  $('t').addEventListener('input', () => { frame = +$('t').value; draw(); });
  function toggle() {
    if (timer) { clearInterval(timer); timer = null; $('play').innerHTML = '&#9654; play'; return; }
    if (frame >= F - 1) frame = 0;
    $('play').innerHTML = '&#10074;&#10074; pause';
    timer = setInterval(() => { frame = Math.min(F - 1, frame + 1); draw(); if (frame >= F - 1) toggle(); }, 60);
  }
  $('play').addEventListener('click', toggle);
  ['sc', 'vx', 'rb', 'ms', 'gh', 'nm'].forEach(id => $(id).addEventListener('change', draw));
  window.addEventListener('keydown', e => {
    if (!D || e.target.tagName === 'INPUT' && e.target.type !== 'range' || e.ctrlKey || e.metaKey || e.altKey) return;
    if (!$('modal').hidden) { if (e.key === 'Escape') $('modal-no').click(); else if (e.key === 'Enter') $('modal-yes').click(); return; }
    const k = e.key;
    if (k === ' ') { e.preventDefault(); toggle(); }
    else if (k === 'ArrowRight' || k === 'n') { e.preventDefault(); select(Math.min(U - 1, current + 1)); }
    else if (k === 'ArrowLeft' || k === 'p') { e.preventDefault(); select(Math.max(0, current - 1)); }
    else if (k === '.') { frame = Math.min(F - 1, frame + 1); draw(); }
    else if (k === ',') { frame = Math.max(0, frame - 1); draw(); }
    else if (k >= '1' && k <= '9' && +k <= U) select(+k - 1);
    else if (k === '?' || k === 'h') $('keys').hidden = !$('keys').hidden;
    else if (API && proposal !== null && k === 'b') setLabel(current, false);
    else if (API && proposal !== null && k === 'g') setLabel(current, true);
    else if (API && k === 'a') accept();
    else if (API && k === 'r') reject();
  });
  window.addEventListener('resize', resize);
  if (API) {
    $('accept').addEventListener('click', accept); $('reject').addEventListener('click', reject);
    document.querySelectorAll('.critic-only').forEach(e => { e.hidden = false; });
    waiting('Connecting…'); poll(); setInterval(poll, 1000);
  } else {
    D = window.BLIND_DATA; labels = D.labels ? D.labels.slice() : null; build();
  }
  window.blindViewer = {state: () => ({proposal: proposal, labels: labels.slice(), current: current, frame: frame, units: U}), select: select};
})();
