"""Planar geometry core: objects, convex decomposition, facets, offsets and free-space covers.

Everything is plain NumPy/Shapely in metres, in the object (= goal) frame. Convex polygons
are `(k, 2)` float arrays with counter-clockwise vertices and no repeated closing vertex.
"""
