import os
import sys

# plain pytest without colcon: make this package (and its pure sibling libraries) importable from the tree
_SRC = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
for _pkg in ("knit_topology", "knit_geometry", "knit_sim", "knit_spline"):
    sys.path.insert(0, os.path.join(_SRC, _pkg))
