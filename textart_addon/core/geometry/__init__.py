"""Geometry kernels: B-spline basis and knots, Bézier toolbox, NURBS surfaces, exact composition
of page/parameter-space Bézier curves with surfaces, tessellation, exact patch merging.

Stateless kernels over arrays (shapes in each docstring) with thin validating classes on top
(:class:`~.surface.NurbsSurface`)."""
