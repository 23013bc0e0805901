"""``report.html``: one self-contained page (every image and plot inlined, no network) a person can read.

Sections: what was compared; the score tables; realtime and reference side by side: radiance drawn on canvases
under one exposure slider (``L · 2^EV``, then sRGB-encoded, as the PNG previews are), display images (albedo,
normals) as PNG; the error heatmaps; the
setting sweeps when there are any. The page records its own health for tests: ``body[data-ready]`` once every image
has loaded and every canvas is drawn, ``body[data-images]`` the number of images loaded, and ``body[data-errors]``
the number of script errors.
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
}
function redraw() {
  const ev = +document.getElementById('ev').value;
  document.getElementById('ev-value').textContent = ev.toFixed(1);
  document.querySelectorAll('canvas[data-linear]').forEach(c => draw(c, ev));
}
window.addEventListener('load', () => {
  document.body.dataset.errors = errors.length;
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
    values = np.clip(np.nan_to_num(np.asarray(image, dtype=np.float64)), 0.0, 65504.0)
    data = base64.b64encode(np.ascontiguousarray(values, dtype="<f2").tobytes()).decode("ascii")
    return (
        f'<figure><canvas width="{w}" height="{h}" data-width="{w}" data-height="{h}" data-linear="{data}"></canvas>'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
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
