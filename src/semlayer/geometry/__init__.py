"""Generic geometry on numpy arrays: cubic Bezier maths (:mod:`.bezier`), polyline
utilities such as corner detection (:mod:`.polyline`) and raster-to-contour helpers
(:mod:`.contours`).

Conventions: points are ``(N, 2)`` float64 arrays in ``(x, y)`` order, cubic Bezier batches
are ``(N, 4, 2)`` float64 (control points ``P0..P3`` of each segment). The functions are
unit-agnostic (pixels or user units), pure, and return new arrays.
"""
