"""Render the settled 20x20 hanging swatch to bench/swatch_hang.png (no plotting dependency: numpy + zlib PNG).

    .venv/bin/python bench/swatch_png.py
Left: front view (x-z) of the rest state (grey) and the settled state (colour per row) with the displacement
magnified (factor printed in the image caption below / on stdout). Right: side view (y-z) of the settled state.
"""
from __future__ import annotations

import os
import struct
import sys
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
for _pkg in ("knit_sim", "knit_spline"):
    sys.path.insert(0, os.path.join(HERE, "..", "src", _pkg))

from knit_sim import Simulator  # noqa: E402
from knit_sim.synthetic import hanging_swatch  # noqa: E402
from knit_spline import catmull_rom  # noqa: E402


def write_png(path, img):
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))
    chunk = lambda t, d: struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def draw(img, xy, color, box, origin):
    """Polyline xy (k,2) in metres into img region box=(x0,y0,w,h) pixels with world origin/scale."""
    (wx0, wy0, s) = origin
    x0, y0, w, h = box
    px = x0 + (xy[:, 0] - wx0) * s
    py = y0 + (wy0 - xy[:, 1]) * s
    for a in range(len(px) - 1):
        n = int(max(abs(px[a + 1] - px[a]), abs(py[a + 1] - py[a]))) + 2
        t = np.linspace(0, 1, n)
        xx = np.round(px[a] + t * (px[a + 1] - px[a])).astype(int)
        yy = np.round(py[a] + t * (py[a + 1] - py[a])).astype(int)
        ok = (xx >= x0) & (xx < x0 + w) & (yy >= y0) & (yy < y0 + h)
        img[yy[ok], xx[ok]] = color


def main():
    m, _ = hanging_swatch(20, 20)
    sim = Simulator(m, dt=0.02)
    sim.advance(1.0)
    rest, q = m.disc.rest_q, sim.state.q
    disp = np.abs(q - rest).max()
    mag = 0.1 * np.ptp(rest[:, 2]) / disp
    shown = rest + mag * (q - rest)
    W, H = 1200, 440
    img = np.full((H, W, 3), 255, np.uint8)
    basis = catmull_rom(0.5)
    off = m.disc.yarn_offsets
    s_front = 520 / np.ptp(rest[:, 0])
    front = (rest[:, 0].min() - 0.004, rest[:, 2].max() + 0.004, s_front)
    side = (-0.012, rest[:, 2].max() + 0.004, s_front)
    for y in range(len(off) - 1):
        P0, P = rest[off[y]:off[y + 1]], shown[off[y]:off[y + 1]]
        col = np.array([40 + 200 * (y % 2), 60 + 8 * y, 220 - 180 * (y % 2)], np.uint8)
        draw(img, basis.sample(P0, 6)[:, [0, 2]], np.array([200, 200, 200], np.uint8), (0, 0, 700, H), front)
        draw(img, basis.sample(P, 6)[:, [0, 2]], col, (0, 0, 700, H), front)
        draw(img, basis.sample(P, 6)[:, [1, 2]], col, (720, 0, 480, H), side)
    out = os.path.join(HERE, "swatch_hang.png")
    write_png(out, img)
    print(f"wrote {out}: settled at t={sim.state.t:.2f} s, max displacement {disp * 1e3:.3f} mm, shown x{mag:.0f}; "
          f"constraint residual {m.constraint_residual(q, sim.state.t):.1e} m")


if __name__ == "__main__":
    main()
