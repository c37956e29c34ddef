"""Plain pytest from a source checkout: this package and its pure siblings importable without colcon."""
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
for pkg in ("knit_machine", "knit_topology", "knit_geometry", "knit_sim", "knit_bridge", "knit_spline"):
    p = str(SRC / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)
HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)  # machine_testutil.py
