"""Measure the bridge's logging cost for a 20x20 swatch (20 yarns x 163 control points).

    source ros_ws/install/setup.bash
    .venv/bin/python src/knit_bridge/test/bench_bridge.py [--frames 200]
Prints ms per YarnState for: message -> SceneLogger.log (yarn / strain colours) with an .rrd FileSink,
rclpy (de)serialization of the message, and bag2rrd of a bag of those frames.
"""
import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]
import conftest  # noqa: E402,F401  (paths, analytics off)
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

import synth  # noqa: E402
from knit_bridge import bag2rrd, bagformat, rrd_build, rrd_sinks  # noqa: E402
from knit_bridge.bag_writer import BagWriter  # noqa: E402
from knit_interfaces.msg import YarnState  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument('--frames', type=int, default=200)
a = ap.parse_args()
NY, NP = 20, 163
msgs = [synth.yarn_state(NY, NP, i / 30) for i in range(a.frames)]
rest = synth.rest_state(NY, NP)
tmp = Path(tempfile.mkdtemp())
for mode in ('yarn', 'strain'):
    rec = rrd_sinks.new_recording()
    sinks = rrd_sinks.Sinks(rec, viewer='none', rrd_path=str(tmp / f'{mode}.rrd'))
    lg = rrd_build.SceneLogger(rec, color_mode=mode)
    lg.log('/knit/rest_state', rest)
    t = time.perf_counter()
    for m in msgs:
        lg.log('/knit/yarn_state', m)
        lg.log('/knit/sim_diagnostics', synth.diagnostics(m.sim_time))
    dt = time.perf_counter() - t
    sinks.close()
    print(f'SceneLogger {mode:6s}: {dt / a.frames * 1e3:.2f} ms/frame (YarnState + SimDiagnostics), '
          f'{(tmp / f"{mode}.rrd").stat().st_size / a.frames / 1e3:.0f} kB/frame in .rrd')
data = [serialize_message(m) for m in msgs]
t = time.perf_counter()
for b in data:
    deserialize_message(b, YarnState)
print(f'deserialize YarnState ({len(data[0]) / 1e3:.0f} kB): '
      f'{(time.perf_counter() - t) / a.frames * 1e3:.2f} ms/frame')
w = BagWriter(tmp / 'bag')
w.add_topic('/knit/yarn_state', 'knit_interfaces/msg/YarnState', [bagformat.qos_dict()])
t = time.perf_counter()
for i, b in enumerate(data):
    w.write('/knit/yarn_state', b, 10**9 + i * 33_000_000)
w.close()
print(f'BagWriter: {(time.perf_counter() - t) / a.frames * 1e3:.2f} ms/frame')
t = time.perf_counter()
bag2rrd.convert(tmp / 'bag', tmp / 'off.rrd')
print(f'bag2rrd: {a.frames} frames in {time.perf_counter() - t:.2f} s')
