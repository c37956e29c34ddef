"""Test setup: make the sibling pure packages importable without a ROS workspace."""
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
for pkg in ("knit_geometry", "knit_topology", "knit_spline"):
    p = str(SRC / pkg)
    if p not in sys.path:
        sys.path.insert(0, p)
HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)  # the shared helper module tyings.py
