"""A run as one self-contained HTML file: rotate, zoom and step through time in any
browser with WebGL2, offline.

Why our own small page rather than k3d, a vtk.js export or plotly (see
docs/visualisation.md): the page is about 300 lines of HTML and JavaScript written
here, with no library to inline, and draws each sphere as one instanced impostor quad
whose fragment shader writes the true sphere depth and normal, the same method as the
offscreen renders.  So spheres are at their true radii at every zoom (plotly's markers
are sized in pixels), the file holds 9 bytes per sphere per frame (a vtk.js export
holds tessellated spheres: 48 MB at 100k), and it needs no network and no Python
package beyond numpy (k3d would add ipywidgets and a 1 MB inlined bundle).

Data: per frame, centres as uint16 on the box (expanded by a quarter of its size on
every side, values outside clamped: about 20 um steps on a 1 m column), radii as
float16 relative to the largest first-frame radius, species as uint8; each frame is a
base64 string decoded only when shown.  At most ``max_frames`` frames (evenly spaced,
first and last kept) and ``max_bytes`` of sphere data are written.
"""
from __future__ import annotations

import base64
import html
import json
import logging
from pathlib import Path

import numpy as np

from ..errors import UserError
from . import palette
from .snapshots import open_run, frame_bounds, load_snapshot

log = logging.getLogger(__name__)

BYTES_PER_SPHERE = 9  # 3 x uint16 centre + float16 radius + uint8 species
QUANTUM = 65535


def pick_frames(count: int, max_frames: int) -> list[int]:
    """At most ``max_frames`` indices of ``count`` frames, evenly spaced, with the first
    and the last."""
    if count <= 0:
        return []
    if max_frames < 1:
        raise UserError(f"--max-frames must be 1 or more, not {max_frames}")
    if count <= max_frames:
        return list(range(count))
    if max_frames == 1:
        return [count - 1]
    return sorted({int(round(v)) for v in np.linspace(0, count - 1, max_frames)})


def quantisation_range(box: dict | None, first: dict) -> tuple[np.ndarray, np.ndarray]:
    """(lower, extent) of the uint16 position grid: the box, or the first frame's
    spheres, grown by a quarter of its size on every side."""
    if box is not None:
        lo, hi = np.asarray(box["lower"], float), np.asarray(box["upper"], float)
    else:
        x = np.asarray(first["x"], float).reshape(-1, 3)
        lo, hi = (x.min(axis=0), x.max(axis=0)) if len(x) else (np.zeros(3), np.ones(3))
    size = np.maximum(hi - lo, 1e-9)
    return lo - 0.25 * size, 1.5 * size


def encode_frame(snap: dict, lower: np.ndarray, extent: np.ndarray, radius_unit: float) -> bytes:
    """Centres (uint16, interleaved), radii (float16 / radius_unit), species (uint8)."""
    x = np.asarray(snap["x"], float).reshape(-1, 3)
    q = np.clip(np.rint((x - lower) / extent * QUANTUM), 0, QUANTUM).astype("<u2")
    r = (np.asarray(snap["radius"], float) / radius_unit).astype("<f2")
    s = np.asarray(snap.get("species", np.zeros(len(x))), dtype=np.int64).clip(0, 255).astype(np.uint8)
    return q.tobytes() + r.tobytes() + s.tobytes()


def _script_json(value) -> str:
    """JSON safe to put inside a <script> element."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def export_html(run_folder, out: str | Path | None = None, max_frames: int = 60,
                max_bytes: float = 100e6) -> Path:
    """Write the viewer of ``run_folder`` to ``out`` (default ``RUN/view.html``)."""
    run = open_run(run_folder)
    frames = run.frames()
    if not frames:
        raise UserError(f"{run.path} lists no frames: nothing to show")
    picks = pick_frames(len(frames), max_frames)
    first = load_snapshot(run, picks[0])
    n_first = max(len(first["x"]), 1)
    affordable = max(1, int(max_bytes // (n_first * BYTES_PER_SPHERE)))
    if affordable < len(picks):
        log.warning("export-html: %d spheres a frame; keeping %d of %d frames to stay under %.0f MB",
                    n_first, affordable, len(picks), max_bytes / 1e6)
        picks = [picks[k] for k in pick_frames(len(picks), affordable)]
        first = load_snapshot(run, picks[0])
    box = run.meta.get("box")
    lower, extent = quantisation_range(box, first)
    radius_unit = float(np.max(first["radius"])) if len(first["radius"]) else 1.0
    radius_unit = radius_unit if radius_unit > 0 else 1.0

    encoded, times, counts = [], [], []
    last = None
    for k in picks:
        snap = first if k == picks[0] else load_snapshot(run, k)
        encoded.append(base64.b64encode(encode_frame(snap, lower, extent, radius_unit)).decode("ascii"))
        times.append(float(frames[k][0]))
        counts.append(int(len(snap["x"])))
        last = snap
    framing = frame_bounds([first, last], box)
    species = [{"name": s.get("name", f"species {k}"), "colour": palette.species_hex(k)}
               for k, s in enumerate(run.meta.get("species", []))]
    header = {
        "case_name": run.meta.get("case_name", run.path.name),
        "times": times, "counts": counts, "frame_indices": picks,
        "lower": lower.tolist(), "extent": extent.tolist(), "radius_unit": radius_unit,
        "bounds": list(framing.bounds),
        "box": {"lower": list(framing.box_lower), "upper": list(framing.box_upper),
                "top": framing.outline_top, "closed": framing.is_box_closed},
        "species": species,
        "palette": [list(palette.hex_to_rgb(h)) for h in palette.OKABE_ITO_HEX],
    }
    page = (VIEWER_TEMPLATE
            .replace("__TITLE__", html.escape(f"{header['case_name']}: taichi_dem bed"))
            .replace("__HEADER__", _script_json(header))
            .replace("__FRAMES__", _script_json(encoded)))
    out = Path(out) if out is not None else run.path / "view.html"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out


VIEWER_TEMPLATE = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>__TITLE__</title>
<style>
html,body{margin:0;height:100%;overflow:hidden;background:#fff;font:14px sans-serif;color:#1a1a1a}
#view{position:absolute;left:0;top:0;width:100%;height:100%;display:block;touch-action:none}
.panel{position:absolute;background:rgba(255,255,255,.88);padding:6px 10px;border-radius:4px}
#title{left:10px;top:8px}
#legend{right:10px;top:8px}
#legend div{margin:2px 0}
.swatch{display:inline-block;width:12px;height:12px;border-radius:6px;margin-right:6px;vertical-align:-1px}
#controls{left:0;right:0;bottom:0;display:flex;gap:10px;align-items:center;border-radius:0}
#slider{flex:1}
#help{color:#555;font-size:12px}
#error{left:20%;right:20%;top:40%;display:none;border:1px solid #c00}
</style></head>
<body>
<canvas id="view"></canvas>
<div id="title" class="panel"></div>
<div id="legend" class="panel"></div>
<div id="controls" class="panel">
 <button id="play" type="button">play</button>
 <input id="slider" type="range" min="0" max="0" step="1" value="0" aria-label="frame">
 <span id="time"></span>
 <label><input id="cutaway" type="checkbox"> cutaway</label>
 <button id="reset" type="button">reset view</button>
 <span id="help">drag: rotate, shift-drag: pan, wheel: zoom, arrows: step</span>
</div>
<div id="error" class="panel"></div>
<script id="header" type="application/json">__HEADER__</script>
<script id="frames" type="application/json">__FRAMES__</script>
<script>
(function () {
"use strict";
const H = JSON.parse(document.getElementById("header").textContent);
const FRAMES = JSON.parse(document.getElementById("frames").textContent);
const canvas = document.getElementById("view");
const $ = (id) => document.getElementById(id);

function fail(message) { const e = $("error"); e.textContent = message; e.style.display = "block"; document.title = "error"; }

const gl = canvas.getContext("webgl2", {antialias: true, preserveDrawingBuffer: true});
if (!gl) { fail("This viewer needs a browser with WebGL2."); return; }

// ---- shaders: one impostor quad per sphere, exact depth and normal per fragment
const SPHERE_VS = `#version 300 es
layout(location=0) in vec2 corner;
layout(location=1) in vec3 qpos;
layout(location=2) in float qrad;
layout(location=3) in float species;
uniform mat4 view; uniform mat4 proj;
uniform vec3 lower; uniform vec3 extent; uniform float radiusUnit;
uniform vec3 palette[8]; uniform bool cut; uniform vec2 mid;
out vec2 vCorner; out vec3 vColour; out float vRadius; out vec3 vCentre;
void main() {
  vec3 p = lower + qpos * extent;
  float r = qrad * radiusUnit;
  vCorner = corner; vRadius = r; vColour = palette[int(species) % 8];
  if (cut && p.x > mid.x && p.y < mid.y) { vCentre = vec3(0.0); gl_Position = vec4(2.0, 2.0, 2.0, 1.0); return; }
  vec4 c = view * vec4(p, 1.0);
  vCentre = c.xyz;
  gl_Position = proj * vec4(c.xy + corner * r, c.z, 1.0);
}`;
const SPHERE_FS = `#version 300 es
precision highp float;
in vec2 vCorner; in vec3 vColour; in float vRadius; in vec3 vCentre;
uniform mat4 proj;
out vec4 colour;
void main() {
  float d2 = dot(vCorner, vCorner);
  if (d2 > 1.0) discard;
  float z = sqrt(1.0 - d2);
  vec3 n = vec3(vCorner, z);
  vec4 clip = proj * vec4(vCentre.xy + vCorner * vRadius, vCentre.z + z * vRadius, 1.0);
  gl_FragDepth = 0.5 * clip.z / clip.w + 0.5;
  vec3 l = normalize(vec3(0.25, 0.35, 1.0));
  float diffuse = max(dot(n, l), 0.0);
  float specular = 0.15 * pow(max(dot(n, normalize(l + vec3(0.0, 0.0, 1.0))), 0.0), 30.0);
  colour = vec4(vColour * (0.18 + 0.82 * diffuse) + specular, 1.0);
}`;
const LINE_VS = `#version 300 es
layout(location=0) in vec3 p;
uniform mat4 view; uniform mat4 proj;
void main() { gl_Position = proj * view * vec4(p, 1.0); }`;
const LINE_FS = `#version 300 es
precision mediump float; out vec4 colour;
void main() { colour = vec4(0.25, 0.25, 0.25, 1.0); }`;

function program(vs, fs) {
  const p = gl.createProgram();
  for (const [type, src] of [[gl.VERTEX_SHADER, vs], [gl.FRAGMENT_SHADER, fs]]) {
    const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
    gl.attachShader(p, s);
  }
  gl.linkProgram(p);
  if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
  return p;
}
let sphereProgram, lineProgram;
try { sphereProgram = program(SPHERE_VS, SPHERE_FS); lineProgram = program(LINE_VS, LINE_FS); }
catch (e) { fail("WebGL shader error: " + e.message); return; }

// ---- buffers
const sphereVao = gl.createVertexArray();
gl.bindVertexArray(sphereVao);
const cornerBuf = gl.createBuffer();
gl.bindBuffer(gl.ARRAY_BUFFER, cornerBuf);
gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
const dataBuf = gl.createBuffer();
gl.bindVertexArray(null);

const lineVao = gl.createVertexArray();
gl.bindVertexArray(lineVao);
const lineBuf = gl.createBuffer();
gl.bindBuffer(gl.ARRAY_BUFFER, lineBuf);
const B = H.box, lo = B.lower, hi = B.upper, top = B.top;
const corners = [[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]];
const lines = [];
for (let k = 0; k < 4; k++) {
  const a = corners[k], b = corners[(k + 1) % 4];
  lines.push(a[0], a[1], lo[2], b[0], b[1], lo[2]);
  lines.push(a[0], a[1], lo[2], a[0], a[1], top);
  if (B.closed) lines.push(a[0], a[1], top, b[0], b[1], top);
}
gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(lines), gl.STATIC_DRAW);
gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
gl.bindVertexArray(null);
const lineCount = lines.length / 3;

let count = 0, current = -1;
function decode(text) {
  const bin = atob(text), out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}
function loadFrame(k) {
  const bytes = decode(FRAMES[k]);
  count = H.counts[k];
  gl.bindVertexArray(sphereVao);
  gl.bindBuffer(gl.ARRAY_BUFFER, dataBuf);
  gl.bufferData(gl.ARRAY_BUFFER, bytes, gl.STATIC_DRAW);
  gl.enableVertexAttribArray(1); gl.vertexAttribPointer(1, 3, gl.UNSIGNED_SHORT, true, 6, 0);
  gl.vertexAttribDivisor(1, 1);
  gl.enableVertexAttribArray(2); gl.vertexAttribPointer(2, 1, gl.HALF_FLOAT, false, 2, 6 * count);
  gl.vertexAttribDivisor(2, 1);
  gl.enableVertexAttribArray(3); gl.vertexAttribPointer(3, 1, gl.UNSIGNED_BYTE, false, 1, 8 * count);
  gl.vertexAttribDivisor(3, 1);
  gl.bindVertexArray(null);
  current = k;
  const t = H.times[k];
  $("time").textContent = "t = " + t.toFixed(2) + " s" + (t < 0 ? " (preparation)" : "") +
                          "  (" + (k + 1) + "/" + FRAMES.length + ")";
}

// ---- camera: orbit about the bed's centre, parallel projection like the renders
const b = H.bounds;
const centre0 = [(b[0] + b[1]) / 2, (b[2] + b[3]) / 2, (b[4] + b[5]) / 2];
const reach = 0.5 * Math.hypot(b[1] - b[0], b[3] - b[2], b[5] - b[4]) || 1;
const cam = {};
function resetCamera() {
  cam.azimuth = -Math.atan2(1.3, 1.0); cam.elevation = 0.45; cam.centre = centre0.slice();
  cam.scale = 1.05 * reach;
}
function sub(a, c) { return [a[0] - c[0], a[1] - c[1], a[2] - c[2]]; }
function cross(a, c) { return [a[1] * c[2] - a[2] * c[1], a[2] * c[0] - a[0] * c[2], a[0] * c[1] - a[1] * c[0]]; }
function norm(a) { const l = Math.hypot(a[0], a[1], a[2]); return [a[0] / l, a[1] / l, a[2] / l]; }
function dot(a, c) { return a[0] * c[0] + a[1] * c[1] + a[2] * c[2]; }
function axes() {
  const ce = Math.cos(cam.elevation), back = [ce * Math.cos(cam.azimuth), ce * Math.sin(cam.azimuth), Math.sin(cam.elevation)];
  const right = norm(cross([0, 0, 1], back)), up = cross(back, right);
  return {back, right, up};
}
function viewMatrix() {
  const {back, right, up} = axes();
  const eye = [cam.centre[0] + 3 * reach * back[0], cam.centre[1] + 3 * reach * back[1], cam.centre[2] + 3 * reach * back[2]];
  return new Float32Array([right[0], up[0], back[0], 0, right[1], up[1], back[1], 0, right[2], up[2], back[2], 0,
                           -dot(right, eye), -dot(up, eye), -dot(back, eye), 1]);
}
function projMatrix() {
  const aspect = canvas.width / canvas.height, s = cam.scale, near = reach, far = 5 * reach;
  const w = s * Math.max(aspect, 1), h = s * Math.max(1 / aspect, 1);
  return new Float32Array([1 / w, 0, 0, 0, 0, 1 / h, 0, 0, 0, 0, -2 / (far - near), 0, 0, 0, -(far + near) / (far - near), 1]);
}

function draw() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  gl.viewport(0, 0, canvas.width, canvas.height);
  gl.clearColor(1, 1, 1, 1); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.enable(gl.DEPTH_TEST);
  const V = viewMatrix(), P = projMatrix();
  gl.useProgram(sphereProgram);
  const u = (n) => gl.getUniformLocation(sphereProgram, n);
  gl.uniformMatrix4fv(u("view"), false, V); gl.uniformMatrix4fv(u("proj"), false, P);
  gl.uniform3fv(u("lower"), H.lower); gl.uniform3fv(u("extent"), H.extent);
  gl.uniform1f(u("radiusUnit"), H.radius_unit);
  gl.uniform3fv(u("palette"), new Float32Array(H.palette.flat()));
  gl.uniform1i(u("cut"), $("cutaway").checked ? 1 : 0);
  gl.uniform2f(u("mid"), (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2);
  gl.bindVertexArray(sphereVao);
  gl.drawArraysInstanced(gl.TRIANGLE_STRIP, 0, 4, count);
  gl.useProgram(lineProgram);
  gl.uniformMatrix4fv(gl.getUniformLocation(lineProgram, "view"), false, V);
  gl.uniformMatrix4fv(gl.getUniformLocation(lineProgram, "proj"), false, P);
  gl.bindVertexArray(lineVao);
  gl.drawArrays(gl.LINES, 0, lineCount);
  gl.bindVertexArray(null);
}
let pending = false;
function redraw() { if (!pending) { pending = true; requestAnimationFrame(() => { pending = false; draw(); }); } }

// ---- interaction
let drag = null;
canvas.addEventListener("pointerdown", (e) => { drag = {x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button !== 0}; canvas.setPointerCapture(e.pointerId); });
canvas.addEventListener("pointerup", () => { drag = null; });
canvas.addEventListener("contextmenu", (e) => e.preventDefault());
canvas.addEventListener("pointermove", (e) => {
  if (!drag) return;
  const dx = e.clientX - drag.x, dy = e.clientY - drag.y; drag.x = e.clientX; drag.y = e.clientY;
  if (drag.pan) {
    const {right, up} = axes(), k = 2 * cam.scale / canvas.clientHeight;
    for (let i = 0; i < 3; i++) cam.centre[i] -= k * (dx * right[i] - dy * up[i]);
  } else {
    cam.azimuth -= 0.008 * dx;
    cam.elevation = Math.max(-1.55, Math.min(1.55, cam.elevation + 0.008 * dy));
  }
  redraw();
});
canvas.addEventListener("wheel", (e) => { e.preventDefault(); cam.scale *= Math.exp(0.001 * e.deltaY); redraw(); }, {passive: false});
const slider = $("slider");
slider.max = String(FRAMES.length - 1);
function show(k) { k = Math.max(0, Math.min(FRAMES.length - 1, k)); slider.value = String(k); if (k !== current) loadFrame(k); redraw(); }
slider.addEventListener("input", () => show(Number(slider.value)));
window.addEventListener("keydown", (e) => {
  if (e.key === "ArrowRight") show(current + 1);
  else if (e.key === "ArrowLeft") show(current - 1);
  else if (e.key === " ") { e.preventDefault(); togglePlay(); }
});
let timer = null;
function togglePlay() {
  if (timer) { clearInterval(timer); timer = null; $("play").textContent = "play"; return; }
  $("play").textContent = "pause";
  timer = setInterval(() => show(current + 1 >= FRAMES.length ? 0 : current + 1), 250);
}
$("play").addEventListener("click", togglePlay);
$("cutaway").addEventListener("change", redraw);
$("reset").addEventListener("click", () => { resetCamera(); redraw(); });
window.addEventListener("resize", redraw);

$("title").textContent = H.case_name;
for (const s of H.species) {
  const row = document.createElement("div"), sw = document.createElement("span");
  sw.className = "swatch"; sw.style.background = s.colour;
  row.appendChild(sw); row.appendChild(document.createTextNode(s.name)); $("legend").appendChild(row);
}
resetCamera();
const start = new URLSearchParams(location.search).get("frame");
show(start === null ? FRAMES.length - 1 : Number(start));
draw();
document.title = "ready: " + H.case_name;
})();
</script>
</body></html>
"""
