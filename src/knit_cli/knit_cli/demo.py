"""run a scene end to end for a bounded time; leave an .rrd, a bag and a screenshot in bags/"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import yaml

from . import up


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Run the whole graph (pattern -> rest state -> DMS sim -> rerun bridge + MCAP recorder) on a scene, the\n"
        "embedded default when none is given, for --duration wall seconds. It writes bags/<name>/ (rosbag2 MCAP),\n"
        "bags/<name>.rrd (Rerun recording) and bags/<name>.png (a screenshot, when Xvfb is available), and opens a\n"
        "viewer when a display exists.")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.add_argument("scene", nargs="?", help="scene file or built-in name (default: the embedded default)")
    parser.add_argument("--duration", type=float, default=30.0, help="wall seconds to run (default 30)")
    parser.add_argument("--name", help="session name (default demo-YYYYmmdd-HHMMSS)")
    parser.add_argument("--out", default="bags", help="where sessions go (default bags/)")
    parser.add_argument("--no-screenshot", action="store_true", help="skip the PNG")


def run(args: argparse.Namespace) -> int:
    name = args.name or time.strftime("demo-%Y%m%d-%H%M%S")
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    bag, rrd, png = os.path.join(out, name), os.path.join(out, name + ".rrd"), os.path.join(out, name + ".png")
    viewer = "spawn" if os.environ.get("DISPLAY") else "none"
    params = {"rerun": {"ros__parameters": {"rrd_path": rrd, "viewer": viewer}},
              "recorder": {"ros__parameters": {"bag_dir": bag}}}
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="knit-demo-", delete=False) as f:
        yaml.safe_dump(params, f)
    print(f"knit demo: scene {args.scene or '(embedded default)'}, {args.duration:g} s, viewer={viewer}", flush=True)
    up_args = argparse.Namespace(scene=args.scene, params_file=[f.name], graph=None, only=None,
                                 duration=args.duration, sigint_timeout=10.0, sigterm_timeout=5.0)
    try:
        rc = up.run(up_args)
    finally:
        os.unlink(f.name)
    png_ok = os.path.exists(rrd) and not args.no_screenshot and _screenshot(rrd_parts(rrd), png)
    text, ok = report(rrd, bag, png if png_ok else None)
    print(text)
    return 0 if ok and rc == 0 else (rc or 1)


def report(rrd: str, bag: str, png: str | None = None) -> tuple[str, bool]:
    """What the demo produced, from what is on disk: a bag counts only when the recorder finalized it
    (metadata.yaml written on a clean close); (text, every output ok)."""
    bag_ok = os.path.isfile(os.path.join(bag, "metadata.yaml"))
    parts = rrd_parts(rrd)
    rrd_ok = bool(parts)
    lines = ["", "knit demo produced:" if (rrd_ok or bag_ok) else "knit demo produced nothing usable:"]
    lines.append(f"  {'Rerun recording':<26} {rrd}" + ("" if rrd_ok else "  (missing!)")
                 + (f"  (+ {len(parts) - 1} more part(s), split at the bridge's rrd_max_size)"
                    if len(parts) > 1 else ""))
    if bag_ok:
        lines.append(f"  {'MCAP bag (rosbag2 layout)':<26} {bag}")
    elif os.path.isdir(bag) and any(f.endswith(".mcap") for f in os.listdir(bag)):
        lines.append(f"  {'MCAP bag':<26} {bag}  (NOT finalized: the recorder did not close it; "
                     f"knit bag-recover {os.path.relpath(bag)} rebuilds what was flushed)")
    else:
        lines.append(f"  {'MCAP bag':<26} {bag}  (missing: the recorder wrote nothing)")
    if png:
        lines.append(f"  {'screenshot':<26} {png}")
    if rrd_ok or bag_ok:
        lines += ["", "open them with:"]
    if rrd_ok:
        lines.append(f"  rerun {' '.join(os.path.relpath(p) for p in parts)}              # the recording in the viewer")
    if bag_ok:
        lines.append(f"  knit replay {os.path.relpath(bag)}        # republish the bag on ROS topics")
        lines.append(f"  knit bag2rrd {os.path.relpath(bag)} -o x.rrd")
    return "\n".join(lines), rrd_ok and bag_ok


def rrd_parts(rrd: str) -> list[str]:
    from knit_bridge.rrd_sinks import parts_on_disk
    return [str(p) for p in parts_on_disk(rrd)]


def _screenshot(rrds: list[str], png: str) -> bool:
    rerun = os.path.join(os.path.dirname(sys.executable), "rerun")
    if not (shutil.which("xvfb-run") and os.path.exists(rerun)):
        return False
    try:
        # The virtual screen is larger than the window so that Xvfb's pointer (at the screen centre) sits at
        # the window's corner instead of raising a hover tooltip over the fabric.
        subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 2600x1700x24", rerun, *rrds, "--screenshot-to", png, "--window-size", "1280x800",
                        "--bind", "127.0.0.1", "--port", "auto"],
                       check=True, timeout=120, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except (subprocess.SubprocessError, OSError):
        return False
    return os.path.exists(png)
