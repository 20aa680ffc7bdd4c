"""Planar geometry core: objects, convex decomposition, facets, offsets and free-space covers.

Everything is plain NumPy/Shapely in metres, in the object (= goal) frame. Convex polygons
are `(k, 2)` float arrays with counter-clockwise vertices and no repeated closing vertex.

Where to find what:
- `objects`: `PlanarObject`, `load_object(spec)`, `object_from_polygon`, `object_from_pieces`,
  `benchmark_names()`; validation of user files (one-line `InputError`).
- `decomposition`: `decompose(polygon)` (few convex pieces), `piece_adjacency(pieces)`.
- `facets`: `boundary_facets(obj)` (outward normals, piece index), `facet_relations`.
- `minkowski`: `minkowski_difference(Pa, Pb)` = Pa ⊕ (−Pb), `halfplanes(poly)` -> (A, b).
- `offset`: `offset_pieces(pieces, r, segments_per_quarter, mode="outer"|"inner")`.
- `free_space`: `free_space_cover(obj, r, box)` -> few `ConvexRegion`s covering box \\ O_r.
- `random_polygons`, `benchmark_set`: the RPG generator and config/objects.yaml writer.
"""
