"""An offline 3-D view of one proposed trajectory: a single self-contained HTML file.

No network at view time: the data is embedded as JSON and a small canvas renderer (plain
JavaScript, no libraries) draws it. Drag to orbit, shift-drag (or right-drag) to pan, wheel to
zoom; play or scrub the robot (its collision spheres) along the trajectory. Shown: the TRUE
scene as wireframes (orange: the sensor can see it, purple: it cannot), the sensed voxels
(grey), the end-effector path (green good / red bad once labelled, blue before), numbered by
the units the person labels (:class:`~blind_cli.contracts.LabelUnits`: one per guidance edge, as
in the terminal's table; the slider says which one is under it), and the guidance poses
(black diamonds).
"""

from __future__ import annotations

import html as _html
import json
from pathlib import Path

import numpy as np

from blind_cli.contracts import Critique, Guidance, LabelUnits, Problem
from blind_cli.viz.scene import obstacle_lines


def _round(a, digits: int = 4):
    return np.round(np.asarray(a, dtype=float), digits).tolist()


def view_data(problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None,
              critique: Critique | None = None, frames_per_segment: int = 6, title: str = "") -> dict:
    """The JSON the viewer draws: everything in the robot base frame (metres, z up)."""
    robot = problem.robot
    Q = np.asarray(trajectory, dtype=float)
    T = len(Q) - 1
    alpha = np.arange(T * frames_per_segment + 1) / frames_per_segment
    seg = np.minimum(alpha.astype(int), T - 1)
    frames = Q[seg] + (alpha - seg)[:, None] * (Q[seg + 1] - Q[seg])
    centers = robot.sphere_centers(frames)
    ee = robot.fk_many(frames)[:, :3, 3]
    sensed = problem.planning.sensed
    units = LabelUnits.of(T, guidance)
    labels = None if critique is None else units.labels(critique.segment_labels).tolist()
    return {
        "title": title,
        "segments": T,
        "units": units.of_segment.tolist(),  # 0-based unit of each trajectory segment; shown as k + 1
        "unitKind": units.kind,
        "framesPerSegment": frames_per_segment,
        "radii": _round(robot.sphere_radii),
        "spheres": _round(centers),
        "ee": _round(ee),
        "labels": labels,
        "accepted": None if critique is None else bool(critique.accepted),
        "obstacles": [
            {"name": ob.name, "sensed": bool(ob.sensed), "lines": [_round(p) for p in obstacle_lines(ob)]}
            for ob in problem.scene.obstacles
        ],
        "voxels": _round(np.asarray(sensed.occupied, dtype=float).reshape(-1, 3)),
        "resolution": float(sensed.resolution),
        "guidance": [] if guidance is None else _round(guidance.positions),
    }


def write_trajectory_html(path, problem: Problem, trajectory: np.ndarray, guidance: Guidance | None = None,
                          critique: Critique | None = None, title: str = "", frames_per_segment: int = 6) -> Path:
    """Write the self-contained viewer of ``trajectory`` to ``path`` (HTML) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = view_data(problem, trajectory, guidance, critique, frames_per_segment, title)
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")  # safe inside <script>
    page = _PAGE.replace("__TITLE__", _html.escape(title or "blind trajectory")).replace("__DATA__", payload)
    path.write_text(page, encoding="utf-8")
    return path


_PAGE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>__TITLE__</title>
<style>
body{margin:0;font:13px sans-serif;background:#fafafa;color:#222;overflow:hidden}
#bar{position:absolute;left:0;right:0;bottom:0;padding:6px 10px;background:rgba(255,255,255,.92);border-top:1px solid #ccc;display:flex;gap:10px;align-items:center;flex-wrap:wrap}
#bar input[type=range]{flex:1;min-width:200px}
#info{position:absolute;left:10px;top:8px;background:rgba(255,255,255,.85);padding:6px 8px;border-radius:4px;line-height:1.5}
canvas{display:block}
.k{display:inline-block;width:12px;height:3px;vertical-align:middle;margin:0 3px 0 8px}
</style></head>
<body><canvas id="c"></canvas>
<div id="info"><b id="title"></b><br>
<span class="k" style="background:#e08a00"></span>true scene, sensed
<span class="k" style="background:#8e44ad"></span>true scene, unseen
<span class="k" style="background:#999"></span>sensed voxels<br>
<span class="k" style="background:#2e9e3e"></span>good
<span class="k" style="background:#d62728"></span>bad
<span class="k" style="background:#1f77b4"></span>not labelled
<span class="k" style="background:#000"></span>guidance<br>
drag: orbit &middot; shift/right-drag: pan &middot; wheel: zoom &middot; space: play</div>
<div id="bar"><button id="play">&#9654; play</button>
<input id="t" type="range" min="0" value="0" step="1"><span id="tl"></span>
<label><input type="checkbox" id="sc" checked>scene</label>
<label><input type="checkbox" id="vx" checked>voxels</label>
<label><input type="checkbox" id="rb" checked>robot</label>
<label><input type="checkbox" id="nm" checked>numbers</label></div>
<script>
const D = __DATA__;
const cv = document.getElementById('c'), g = cv.getContext('2d');
const slider = document.getElementById('t'), tl = document.getElementById('tl');
document.getElementById('title').textContent = D.title || 'trajectory' +
  (D.accepted === null ? '' : (D.accepted ? ' (accepted)' : ' (rejected)'));
const F = D.ee.length; slider.max = F - 1;
// camera: orbit about a target, z up
let pts = D.ee.concat(D.spheres[0], D.spheres[F - 1]); D.obstacles.forEach(o => o.lines.forEach(l => pts = pts.concat(l)));
const lo = [0,1,2].map(i => Math.min(...pts.map(p => p[i]))), hi = [0,1,2].map(i => Math.max(...pts.map(p => p[i])));
let tgt = [0,1,2].map(i => (lo[i] + hi[i]) / 2);
let dist = 1.5 * Math.max(0.5, Math.hypot(hi[0]-lo[0], hi[1]-lo[1], hi[2]-lo[2])), az = -2.3, el = 0.45, frame = 0;
const sub = (a,b) => [a[0]-b[0],a[1]-b[1],a[2]-b[2]], dot = (a,b) => a[0]*b[0]+a[1]*b[1]+a[2]*b[2];
const cross = (a,b) => [a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0]];
const unit = a => { const n = Math.hypot(a[0],a[1],a[2]) || 1; return [a[0]/n,a[1]/n,a[2]/n]; };
let eye, fw, rt, up, foc;
function setCam() {
  eye = [tgt[0]+dist*Math.cos(el)*Math.cos(az), tgt[1]+dist*Math.cos(el)*Math.sin(az), tgt[2]+dist*Math.sin(el)];
  fw = unit(sub(tgt, eye)); rt = unit(cross(fw, [0,0,1])); up = cross(rt, fw);
  foc = cv.height / (2 * Math.tan(0.5 * 0.8));
}
function proj(p) {  // [sx, sy, depth]
  const v = sub(p, eye), z = dot(v, fw);
  return [cv.width/2 + foc*dot(v, rt)/z, cv.height/2 - foc*dot(v, up)/z, z];
}
function line(ps, color, w) {
  g.strokeStyle = color; g.lineWidth = w; g.beginPath();
  let on = false;
  for (const p of ps) { const q = proj(p); if (q[2] <= 0.01) { on = false; continue; }
    if (on) g.lineTo(q[0], q[1]); else g.moveTo(q[0], q[1]); on = true; }
  g.stroke();
}
const U = Math.max(...D.units) + 1, n = D.framesPerSegment;
const unitSpan = k => { const s = D.units.indexOf(k), e = D.units.lastIndexOf(k); return [s, e + 1]; };  // waypoints
function unitColor(k) { return D.labels === null ? '#1f77b4' : (D.labels[k] ? '#2e9e3e' : '#d62728'); }
function unitAt(f) { return D.units[Math.min(D.segments - 1, Math.floor(f / n))]; }
function draw() {
  setCam(); g.clearRect(0, 0, cv.width, cv.height);
  const on = id => document.getElementById(id).checked;
  if (on('sc')) D.obstacles.forEach(o => o.lines.forEach(l => line(l, o.sensed ? '#e08a00' : '#8e44ad', 1.5)));
  const items = [];  // depth-sorted discs: voxels and robot spheres
  if (on('vx')) D.voxels.forEach(p => { const q = proj(p); if (q[2] > 0.01) items.push([q[2], q, 0.5*D.resolution, 'rgba(120,120,120,0.45)', null]); });
  if (on('rb')) D.spheres[frame].forEach((p, i) => { const q = proj(p); if (q[2] > 0.01) items.push([q[2], q, D.radii[i], 'rgba(150,180,215,0.55)', 'rgba(40,70,110,0.7)']); });
  items.sort((a, b) => b[0] - a[0]);
  for (const [z, q, r, fill, edge] of items) {
    const R = Math.max(1, foc * r / z);
    g.beginPath(); g.arc(q[0], q[1], R, 0, 2*Math.PI); g.fillStyle = fill; g.fill();
    if (edge) { g.strokeStyle = edge; g.lineWidth = 0.7; g.stroke(); }
  }
  const cur = unitAt(frame);
  for (let k = 0; k < U; k++) { const [a, b] = unitSpan(k); line(D.ee.slice(a*n, b*n + 1), unitColor(k), k === cur ? 6 : 3); }
  for (let t = 0; t <= D.segments; t++) { const q = proj(D.ee[t*n]); if (q[2] > 0.01) {
    g.beginPath(); g.arc(q[0], q[1], 2.5, 0, 2*Math.PI); g.fillStyle = '#333'; g.fill(); } }
  if (on('nm')) { g.font = 'bold 12px sans-serif'; g.textAlign = 'center';
    for (let k = 0; k < U; k++) { const [a, b] = unitSpan(k); const q = proj(D.ee[Math.round((a + b) * n / 2)]); if (q[2] <= 0.01) continue;
      g.fillStyle = 'rgba(255,255,255,0.8)'; g.fillRect(q[0]-9, q[1]-18, 18, 14);
      g.fillStyle = unitColor(k); g.fillText(String(k+1), q[0], q[1]-7); } }
  D.guidance.forEach(p => { const q = proj(p); if (q[2] <= 0.01) return;
    g.beginPath(); g.moveTo(q[0], q[1]-6); g.lineTo(q[0]+6, q[1]); g.lineTo(q[0], q[1]+6); g.lineTo(q[0]-6, q[1]); g.closePath();
    g.strokeStyle = '#000'; g.lineWidth = 1.5; g.stroke(); });
  const e = proj(D.ee[frame]); if (e[2] > 0.01) { g.beginPath(); g.arc(e[0], e[1], 5, 0, 2*Math.PI); g.fillStyle = '#000'; g.fill(); }
  const [a, b] = unitSpan(cur);
  tl.textContent = 'segment ' + (cur + 1) + ' / ' + U + ' (waypoints ' + a + '-' + b + ')' +
    (D.labels === null ? '' : (D.labels[cur] ? ' good' : ' bad'));
}
function resize() { cv.width = window.innerWidth; cv.height = window.innerHeight; draw(); }
let drag = null;
cv.addEventListener('mousedown', e => { drag = {x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2}; });
cv.addEventListener('contextmenu', e => e.preventDefault());
window.addEventListener('mouseup', () => drag = null);
window.addEventListener('mousemove', e => { if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) { const s = dist / foc; tgt = [0,1,2].map(i => tgt[i] - s*(dx*rt[i] - dy*up[i])); }
  else { az -= dx * 0.008; el = Math.max(-1.5, Math.min(1.5, el + dy * 0.008)); }
  draw(); });
cv.addEventListener('wheel', e => { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); draw(); }, {passive: false});
slider.addEventListener('input', () => { frame = +slider.value; draw(); });
let timer = null; const btn = document.getElementById('play');
function toggle() {
  if (timer) { clearInterval(timer); timer = null; btn.innerHTML = '&#9654; play'; return; }
  if (frame >= F - 1) frame = 0;
  btn.innerHTML = '&#10074;&#10074; pause';
  timer = setInterval(() => { frame = Math.min(F - 1, frame + 1); slider.value = frame; draw();
    if (frame >= F - 1) toggle(); }, 60);
}
btn.addEventListener('click', toggle);
window.addEventListener('keydown', e => { if (e.code === 'Space') { e.preventDefault(); toggle(); } });
['sc','vx','rb','nm'].forEach(id => document.getElementById(id).addEventListener('change', draw));
window.addEventListener('resize', resize); resize();
</script></body></html>
"""
