"""The HTML kit of the reports: one self-contained page (every image and plot inlined, no network) a person can read.

:func:`page` sets (heading, inner HTML) sections under an exposure slider and carries the scores as JSON; inside
them, :func:`table`, :func:`png_figure` (PNG bytes; :func:`image_png` of a display image), :func:`linear_canvas` (a
linear image drawn on a canvas under the slider: ``L · 2^EV``, then sRGB-encoded, as the PNG previews are) and
:func:`viewer` (zoom, pan, flip, exposure, the value under the cursor). The page records its own health for tests:
``body[data-ready]`` once every image has loaded and every canvas is drawn, ``body[data-images]`` the number of
images loaded, and ``body[data-errors]`` the number of script errors; each canvas keeps the pixels it drew as a PNG
data URL in ``data-drawn``, so a test reads what the browser drew, not a flag.
"""

from __future__ import annotations

import base64
import html
import io
import json

import numpy as np

SCRIPT = """
const errors = [];
window.addEventListener('error', e => {
  errors.push(String(e.message));
  document.body.dataset.errors = errors.length;
});
function half(h) {  // IEEE 754 binary16 → number
  const e = (h >> 10) & 31, m = h & 1023, s = h >> 15 ? -1 : 1;
  if (e === 0) return s * m * Math.pow(2, -24);
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * Math.pow(2, e - 15);
}
function srgb(v) { v = Math.max(0, v); return v <= 0.0031308 ? 12.92 * v : 1.055 * Math.pow(v, 1 / 2.4) - 0.055; }
function draw(canvas, ev) {
  const w = +canvas.dataset.width, h = +canvas.dataset.height;
  if (!canvas._pixels) {
    const bytes = Uint8Array.from(atob(canvas.dataset.linear), c => c.charCodeAt(0));
    canvas._pixels = Array.from(new Uint16Array(bytes.buffer), half);
  }
  const scale = Math.pow(2, ev), ctx = canvas.getContext('2d'), img = ctx.createImageData(w, h), p = canvas._pixels;
  for (let i = 0; i < w * h; i++) {
    for (let c = 0; c < 3; c++) img.data[4 * i + c] = Math.round(255 * Math.min(1, srgb(p[3 * i + c] * scale)));
    img.data[4 * i + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  canvas.dataset.drawn = canvas.toDataURL('image/png');
}
function redraw() {
  const ev = +document.getElementById('ev').value;
  document.getElementById('ev-value').textContent = ev.toFixed(1);
  document.querySelectorAll('canvas[data-linear]').forEach(c => draw(c, ev));
  drawView();
}
const viewer = {index: 0, zoom: 1, x: 0, y: 0, images: [], drag: null};
function viewerSetup() {
  const node = document.getElementById('viewer-data');
  if (!node) return;
  viewer.images = JSON.parse(node.textContent).map(v => {
    const bytes = Uint8Array.from(atob(v.data), c => c.charCodeAt(0));
    return {name: v.name, w: v.width, h: v.height, pixels: Array.from(new Uint16Array(bytes.buffer), half)};
  });
  const canvas = document.getElementById('view');
  viewer.fit = canvas.width / viewer.images[0].w;
  viewer.zoom = viewer.fit;
  window.addEventListener('keydown', viewerKey);
  canvas.addEventListener('wheel', e => {
    e.preventDefault();
    const r = canvas.getBoundingClientRect();
    zoomAbout((e.clientX - r.left) * canvas.width / r.width, (e.clientY - r.top) * canvas.height / r.height,
              e.deltaY < 0 ? 2 : 0.5);
  }, {passive: false});
  canvas.addEventListener('mousedown', e => { viewer.drag = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', () => { viewer.drag = null; });
  canvas.addEventListener('mousemove', e => {
    const r = canvas.getBoundingClientRect(), sx = canvas.width / r.width, sy = canvas.height / r.height;
    if (viewer.drag) {
      viewer.x += (e.clientX - viewer.drag[0]) * sx; viewer.y += (e.clientY - viewer.drag[1]) * sy;
      viewer.drag = [e.clientX, e.clientY]; drawView();
    }
    readout((e.clientX - r.left) * sx, (e.clientY - r.top) * sy);
  });
}
function zoomAbout(cx, cy, factor) {  // the image point under (cx, cy) stays there
  const z = Math.min(64 * viewer.fit, Math.max(viewer.fit / 4, viewer.zoom * factor)), k = z / viewer.zoom;
  viewer.x = cx - (cx - viewer.x) * k; viewer.y = cy - (cy - viewer.y) * k; viewer.zoom = z; drawView();
}
function viewerKey(e) {
  const canvas = document.getElementById('view'), n = viewer.images.length, ev = document.getElementById('ev');
  if (e.key >= '1' && e.key <= '9' && +e.key <= n) viewer.index = +e.key - 1;
  else if (e.key === 'f') viewer.index = viewer.index === 0 ? 1 : 0;
  else if (e.key === 'e') viewer.index = n - 1;
  else if (e.key === '+' || e.key === '=') return zoomAbout(canvas.width / 2, canvas.height / 2, 2);
  else if (e.key === '-') return zoomAbout(canvas.width / 2, canvas.height / 2, 0.5);
  else if (e.key === '0') { viewer.zoom = viewer.fit; viewer.x = viewer.y = 0; }
  else if (e.key === '[' || e.key === ']') { ev.value = +ev.value + (e.key === ']' ? 0.5 : -0.5); return redraw(); }
  else return;
  drawView();
}
function sourcePixel(cx, cy) {  // the image pixel a canvas point shows, or null
  const im = viewer.images[viewer.index];
  const ix = Math.floor((cx - viewer.x) / viewer.zoom), iy = Math.floor((cy - viewer.y) / viewer.zoom);
  return ix >= 0 && iy >= 0 && ix < im.w && iy < im.h ? [ix, iy] : null;
}
function readout(cx, cy) {
  const im = viewer.images[viewer.index], at = sourcePixel(cx, cy), out = document.getElementById('readout');
  if (!at) { out.textContent = im.name; return; }
  const i = 3 * (at[1] * im.w + at[0]), v = [0, 1, 2].map(c => im.pixels[i + c].toPrecision(4));
  out.textContent = `${im.name}  (${at[0]}, ${at[1]})  R ${v[0]}  G ${v[1]}  B ${v[2]}`;
  document.body.dataset.readout = out.textContent;
}
function drawView() {
  const canvas = document.getElementById('view');
  if (!canvas || !viewer.images.length) return;
  const im = viewer.images[viewer.index], w = canvas.width, h = canvas.height;
  const scale = Math.pow(2, +document.getElementById('ev').value), ctx = canvas.getContext('2d');
  const img = ctx.createImageData(w, h);
  for (let cy = 0; cy < h; cy++) {
    for (let cx = 0; cx < w; cx++) {
      const at = sourcePixel(cx + 0.5, cy + 0.5), o = 4 * (cy * w + cx);
      if (at) {
        const i = 3 * (at[1] * im.w + at[0]);
        for (let c = 0; c < 3; c++) img.data[o + c] = Math.round(255 * Math.min(1, srgb(im.pixels[i + c] * scale)));
      } else { img.data[o] = img.data[o + 1] = img.data[o + 2] = 48; }
      img.data[o + 3] = 255;
    }
  }
  ctx.putImageData(img, 0, 0);
  Object.assign(document.body.dataset, {viewerImage: im.name, viewerZoom: viewer.zoom / viewer.fit,
                                        viewerEv: document.getElementById('ev').value});
  document.getElementById('view-name').textContent = `${viewer.index + 1}: ${im.name}`;
}
window.addEventListener('load', () => {
  document.body.dataset.errors = errors.length;
  viewerSetup();
  redraw();
  const images = [...document.images];
  document.body.dataset.images = images.filter(i => i.complete && i.naturalWidth > 0).length;
  document.body.dataset.ready = '1';
});
"""

STYLE = """
body { font: 14px/1.45 system-ui, sans-serif; margin: 24px auto; max-width: 1400px; color: #222; padding: 0 16px; }
h1 { font-size: 22px; } h2 { font-size: 18px; margin-top: 28px; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 8px 0 16px; } td, th { border: 1px solid #ddd; padding: 3px 8px; }
th { background: #f4f4f4; text-align: left; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
.row { display: flex; flex-wrap: wrap; gap: 16px; } figure { margin: 0; } figcaption { font-size: 12px; color: #555; }
canvas, img { max-width: 100%; image-rendering: pixelated; border: 1px solid #ccc; }
.note { background: #fff7e0; border: 1px solid #e8d28a; padding: 8px 12px; }
"""


def png_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def linear_canvas(image: np.ndarray, caption: str) -> str:
    """A figure whose canvas draws the linear (H, W, 3) image, stored as half floats, under the page's exposure
    slider."""
    h, w = image.shape[:2]
    data = half_floats(image)
    return (
        f'<figure><canvas width="{w}" height="{h}" data-width="{w}" data-height="{h}" data-linear="{data}"></canvas>'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
    )


VIEW_WIDTH = 1024  # the viewer's canvas, in pixels; its height follows the images' aspect


def half_floats(image: np.ndarray) -> str:
    """A linear (H, W, 3) image as base64 little-endian half floats, clipped to [0, 65504] (NaN as 0)."""
    values = np.clip(np.nan_to_num(np.asarray(image, dtype=np.float64)), 0.0, 65504.0)
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f2").tobytes()).decode("ascii")


def viewer(images: list[tuple[str, np.ndarray]]) -> str:
    """An image viewer over linear (H, W, 3) images of one size, the last an error image: one canvas with zoom
    (wheel, + and -, about the cursor or the centre; 0 resets) and pan (drag) kept as you flip (keys 1–9, f between
    the first two, e for the error), the page's exposure ([ and ] step it), and the linear value under the cursor.
    For tests it records ``body[data-viewer-image]``, ``[data-viewer-zoom]`` (× the fit), ``[data-viewer-ev]`` and
    ``[data-readout]``."""
    h, w = images[0][1].shape[:2]
    height = max(1, round(VIEW_WIDTH * h / w))
    data = [{"name": n, "width": w, "height": h, "data": half_floats(im)} for n, im in images]
    keys = " · ".join(f"{i + 1} {html.escape(n)}" for i, (n, _) in enumerate(images))
    return (
        f"<p>Keys: {keys} · f flip 1/2 · e error · wheel or +/- zoom · drag to pan · 0 fit · [ ] exposure.</p>"
        f"<p><b id='view-name'></b> <span id='readout'></span></p>"
        f'<canvas id="view" width="{VIEW_WIDTH}" height="{height}" style="cursor: crosshair"></canvas>'
        f"<script type='application/json' id='viewer-data'>{json.dumps(data)}</script>"
    )


def image_png(image: np.ndarray) -> bytes:
    """A display image (H, W, 3) in [0, 1] as PNG bytes."""
    from PIL import Image

    rgb = np.round(np.clip(np.nan_to_num(image), 0.0, 1.0) * 255).astype(np.uint8)
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="PNG")
    return buffer.getvalue()


def png_figure(data: bytes, caption: str) -> str:
    text = html.escape(caption)
    return f'<figure><img src="{png_uri(data)}" alt="{text}"><figcaption>{text}</figcaption></figure>'


def table(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
    """An HTML table of ``rows`` with (key, heading, format) columns; None prints as '-'."""
    head = "".join(f"<th>{html.escape(h)}</th>" for _, h, _ in columns)
    body = []
    for row in rows:
        cells = []
        for key, _, fmt in columns:
            value = row.get(key)
            text = "-" if value is None else (fmt.format(value) if fmt else str(value))
            cls = ' class="n"' if isinstance(value, (int, float)) and not isinstance(value, bool) else ""
            cells.append(f"<td{cls}>{html.escape(text)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><tr>{head}</tr>{''.join(body)}</table>"


def page(title: str, sections: list[tuple[str, str]], scores: dict) -> str:
    """The whole document: ``sections`` are (heading, inner HTML); the scores travel along as JSON."""
    parts = [f"<h2>{html.escape(h)}</h2>{inner}" for h, inner in sections]
    slider = (
        '<p><label>exposure (EV) <input id="ev" type="range" min="-6" max="6" step="0.5" value="0" '
        'oninput="redraw()"></label> <span id="ev-value">0.0</span></p>'
    )
    data = json.dumps(scores, allow_nan=False).replace("</", "<\\/")  # JSON stays JSON; no "</script>" inside
    return (
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>"
        f"<body data-ready='0' data-errors='0'><h1>{html.escape(title)}</h1>{slider}{''.join(parts)}"
        f"<script type='application/json' id='scores'>{data}</script><script>{SCRIPT}</script></body></html>"
    )
