"""knit_spline: the yarns' cubic 4-point spline curves (numpy only): bases, evaluation, derivatives, sampling; grouping equal rows."""
from .basis import (CARDINAL_CONST, CARDINAL_TENSION, SplineBasis, cardinal_weights, catmull_rom, combine, powers,
                    uniform_bspline)
from .grouping import same_rows
from .sampling import grid, midpoints, params, polyline, polyline_length, segment_weights, stacked_segments

__all__ = ["CARDINAL_CONST", "CARDINAL_TENSION", "SplineBasis", "cardinal_weights", "catmull_rom", "combine",
           "powers", "uniform_bspline", "grid", "midpoints", "polyline", "polyline_length", "params",
           "same_rows", "segment_weights", "stacked_segments"]
