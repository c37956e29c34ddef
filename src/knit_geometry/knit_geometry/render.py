"""Render a rest state to a PNG with the rerun viewer (offscreen, under Xvfb).

    render_png(rest, "jersey.png")            # writes jersey.rrd next to it, then screenshots it
    python -m knit_geometry.render OUT_DIR [names...]   # every named tying (or the test set) -> OUT_DIR/*.png

Each stitch is drawn as a tube (rr.LineStrips3D with the yarn radius), face (front-bed) stitches in
warm colours, reverse (back-bed) stitches in cool colours, alternating shades by row; selvedge turns
grey.  The camera looks at the technical face (+z) from slightly below.  Data are logged in metres.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from knit_spline import catmull_rom, polyline

FRONT_COLOURS = np.array([[222, 96, 52], [240, 170, 60]], dtype=np.uint8)
BACK_COLOURS = np.array([[52, 110, 200], [90, 190, 210]], dtype=np.uint8)
TURN_COLOUR = np.array([150, 150, 150], dtype=np.uint8)


def rerun_binary() -> str:
    """The rerun viewer next to the running interpreter (the venv's bin/), else on PATH."""
    cand = Path(sys.executable).parent / "rerun"
    if cand.exists():
        return str(cand)
    found = shutil.which("rerun")
    if not found:
        raise FileNotFoundError("rerun viewer binary not found next to sys.executable nor on PATH")
    return found


def strips(rest, per_segment: int = 10, rows=None):
    """(list of (m,3) polylines, colours (k,3) uint8, radii (k,)) for every stitch and turn."""
    out, cols, rad = [], [], []
    nst = len(rest.stitch_loop)
    row_of = np.asarray(rest.stitch_row if rows is None else rows, dtype=int)
    beds = rest.bonding_bed[:, 0] if nst else np.zeros(0, int)
    for y, q in enumerate(rest.yarns):
        basis = catmull_rom(float(rest.tension[y]))
        mine = np.nonzero(rest.stitch_yarn == y)[0]
        mine = mine[np.argsort(rest.stitch_segment_begin[mine])]
        spans = [(int(rest.stitch_segment_begin[k]), int(rest.stitch_segment_end[k]), k) for k in mine]
        # fill gaps (selvedge turns) between stitches
        full, cur = [], 0
        for b, e, k in spans:
            if b > cur:
                full.append((cur, b, -1))
            full.append((b, e, k))
            cur = e
        if cur < len(q) - 3:
            full.append((cur, len(q) - 3, -1))
        for b, e, k in full:
            out.append(polyline(basis, q, per_segment, b, e))
            if k < 0:
                cols.append(TURN_COLOUR)
            else:
                pal = FRONT_COLOURS if int(beds[k]) == 0 else BACK_COLOURS
                cols.append(pal[row_of[k] % 2])
            rad.append(float(rest.radius[y]))
    return out, np.array(cols, dtype=np.uint8).reshape(-1, 3), np.array(rad)


def write_rrd(rest, path, rows=None, name: str = "knit_geometry") -> Path:
    """Log the rest state to an .rrd file (with a blueprint camera facing the fabric)."""
    import rerun as rr
    import rerun.blueprint as rrb

    path = Path(path)
    s, c, r = strips(rest, rows=rows)
    pts = rest.points
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    look = centre
    span = float(max(hi[0] - lo[0], hi[1] - lo[1]))
    rec = rr.RecordingStream(name)
    rec.save(str(path))
    view = rrb.Spatial3DView(
        origin="/", name=name, background=[255, 255, 255], line_grid=False,
        eye_controls=rrb.EyeControls3D(position=look + np.array([0.12 * span, -0.40 * span, 1.15 * span]),
                                       look_target=look, eye_up=[0.0, 1.0, 0.0]))
    rec.send_blueprint(rrb.Blueprint(view, collapse_panels=True))
    rec.log("fabric", rr.LineStrips3D(s, radii=r, colors=c))
    rec.flush()
    del rec
    return path


def _postprocess(path: Path, window_w: int, margin_right: int, max_width: int = 960) -> None:
    """Crop the viewer chrome (top bars, bottom time panel, the right strip where start-up
    notifications appear), downscale and palette-quantize so the PNG stays small (needs Pillow)."""
    try:
        from PIL import Image
    except ImportError:  # pragma: no cover - Pillow ships with the venv; keep the raw screenshot
        return
    im = Image.open(path).convert("RGB")
    sc = im.width / float(window_w)
    box = (int(margin_right * sc), int(95 * sc), int(im.width - margin_right * sc), int(im.height - 50 * sc))
    im = im.crop(box)
    if im.width > max_width:
        im = im.resize((max_width, int(im.height * max_width / im.width)), Image.LANCZOS)
    im = im.quantize(colors=96, method=Image.Quantize.MEDIANCUT)
    im.save(path, optimize=True)


def render_png(rest, path, rows=None, window_size: str = "1400x760", timeout: float = 120.0,
               crop: bool = True) -> Path:
    """Render ``rest`` to the PNG ``path`` (an .rrd with the same stem is written next to it).

    Runs ``xvfb-run -a <rerun> x.rrd --new --screenshot-to x.png --window-size WxH``, then (``crop``) cuts
    the viewer chrome and notification strip and shrinks the file.  Raises RuntimeError with the
    viewer's output if no PNG was produced.
    """
    path = Path(path)
    rrd = write_rrd(rest, path.with_suffix(".rrd"), rows=rows, name=path.stem)
    xvfb = shutil.which("xvfb-run")
    cmd = [rerun_binary(), str(rrd), "--new", "--hide-welcome-screen", "--screenshot-to", str(path), "--window-size", window_size]
    if xvfb:
        # a screen much larger than the window keeps the (centred) pointer off the view: no hover tooltip
        cmd = [xvfb, "-a", "-s", "-screen 0 4000x3000x24"] + cmd
    if path.exists():
        path.unlink()
    env = dict(os.environ)
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    if not path.exists():
        raise RuntimeError(f"rerun produced no screenshot (exit {proc.returncode}): "
                           f"{(proc.stderr or proc.stdout)[-2000:]}")
    if crop:
        _postprocess(path, int(window_size.split("x")[0]), margin_right=350)
    return path


def main(argv=None) -> int:
    import argparse

    import knit_geometry as kg
    import knit_topology as kt

    ap = argparse.ArgumentParser(prog="knit render", description="Render the rest states of named tyings to PNG "
                                 "(rerun viewer under Xvfb): OUT_DIR/<tying>.png.")
    ap.add_argument("out_dir", metavar="OUT_DIR", help="directory for the PNGs (created if missing)")
    ap.add_argument("tyings", nargs="*", metavar="TYING",
                    help=f"named tyings (default: all of {', '.join(kt.named_tyings())})")
    args = ap.parse_args(list(sys.argv[1:] if argv is None else argv))
    out = Path(args.out_dir)
    try:
        topologies = [(n, kt.load_named(n)) for n in (args.tyings or kt.named_tyings())]  # names checked first
        out.mkdir(parents=True, exist_ok=True)
        for name, topo in topologies:
            rest = kg.build_rest_state(topo, kg.GeometryParams())
            png = render_png(rest, out / f"{name}.png")
            png.with_suffix(".rrd").unlink(missing_ok=True)
            print(f"{png} ({png.stat().st_size // 1024} KiB)")
    except (kt.PatternError, OSError, RuntimeError, subprocess.SubprocessError) as exc:
        print(f"knit render: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
