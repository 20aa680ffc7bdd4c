"""Distances between disc fingers and a union of convex pieces, vectorised for the simulator.

The simulator resolves contacts thousands of times per run, so the geometry is packed once
(`PackedPieces`) and every query is a few numpy operations over (finger, piece, edge) arrays.
A disc of radius r does not penetrate the object iff its centre is at distance >= r from every
convex piece; the per-piece distance (negative inside, with the least-penetration facet normal)
is what the contact constraints are linearised from.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from certgrasp_ros.errors import InputError


@dataclass(frozen=True)
class PackedPieces:
    """Convex pieces padded to a common edge count: starts/edges (P,K,2), normals, offsets."""

    starts: np.ndarray  # (P,K,2) edge start vertices
    edges: np.ndarray  # (P,K,2) edge vectors (end - start)
    normals: np.ndarray  # (P,K,2) outward unit normals
    offsets: np.ndarray  # (P,K) n . start
    valid: np.ndarray  # (P,K) bool, False for padding edges
    edge_len2: np.ndarray  # (P,K) squared lengths (1 for padding, avoids division by 0)


def _as_ccw_piece(piece: object, index: int) -> np.ndarray:
    arr = np.asarray(piece, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3:
        raise InputError(f"piece {index} must be a list of at least 3 [x, y] vertices")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"piece {index} has non-finite coordinates")
    x, y = arr[:, 0], arr[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    if abs(area2) < 1e-14:
        raise InputError(f"piece {index} has zero area")
    if area2 < 0:
        arr = arr[::-1].copy()
    edges = np.roll(arr, -1, axis=0) - arr
    cross = (
        edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1]
        - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    )
    if np.any(cross < -1e-12 * max(1.0, float(np.max(np.abs(arr))) ** 2)):
        raise InputError(f"piece {index} is not convex")
    return arr


def pack_pieces(pieces: list) -> PackedPieces:
    """Validate convex pieces (either orientation) and pack them for vectorised queries."""
    if not isinstance(pieces, (list, tuple)) or len(pieces) == 0:
        raise InputError("object needs at least one convex piece")
    polys = [_as_ccw_piece(p, i) for i, p in enumerate(pieces)]
    n_p, k_max = len(polys), max(len(p) for p in polys)
    starts = np.zeros((n_p, k_max, 2))
    edges = np.zeros((n_p, k_max, 2))
    valid = np.zeros((n_p, k_max), dtype=bool)
    for i, poly in enumerate(polys):
        k = len(poly)
        e = np.roll(poly, -1, axis=0) - poly
        starts[i, :k], edges[i, :k], valid[i, :k] = poly, e, np.linalg.norm(e, axis=1) > 1e-12
        starts[i, k:] = poly[-1]
    len2 = np.einsum("pkd,pkd->pk", edges, edges)
    len2 = np.where(valid, len2, 1.0)
    normals = np.stack([edges[..., 1], -edges[..., 0]], axis=-1) / np.sqrt(len2)[..., None]
    offsets = np.einsum("pkd,pkd->pk", normals, starts)
    return PackedPieces(starts, edges, normals, offsets, valid, len2)


def piece_distances(
    packed: PackedPieces, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance of each point to each piece, with normal and nearest point.

    points: (N,2) in the object frame. Returns d (N,P) (negative inside), outward unit
    normals (N,P,2) and nearest boundary points (N,P,2), all in the object frame. The
    distance to a convex piece is convex in the point, so its linearisation never
    overestimates the true gap.
    """
    p = points[:, None, None, :]  # (N,1,1,2)
    rel = p - packed.starts[None]  # (N,P,K,2)
    s = np.einsum("npkd,pkd->npk", rel, packed.normals)
    s = np.where(packed.valid[None], s, -np.inf)  # (N,P,K) facet-plane signed distances
    inside = np.all(s <= 0.0, axis=2)  # (N,P)
    # Outside: nearest point on each edge segment.
    t = np.clip(np.einsum("npkd,pkd->npk", rel, packed.edges) / packed.edge_len2[None], 0.0, 1.0)
    closest = packed.starts[None] + t[..., None] * packed.edges[None]  # (N,P,K,2)
    diff = p - closest
    dist = np.sqrt(np.einsum("npkd,npkd->npk", diff, diff))
    dist = np.where(packed.valid[None], dist, np.inf)
    k_out = np.argmin(dist, axis=2)  # (N,P)
    k_in = np.argmax(s, axis=2)
    k = np.where(inside, k_in, k_out)
    n_idx, p_idx = np.indices(k.shape)
    d_out = dist[n_idx, p_idx, k_out]
    d_in = s[n_idx, p_idx, k_in]
    d = np.where(inside, d_in, d_out)
    facet_normal = packed.normals[p_idx, k]
    diff_k = diff[n_idx, p_idx, k_out]
    safe = d_out[..., None] > 1e-12
    out_normal = np.where(safe, diff_k / np.where(safe, d_out[..., None], 1.0), facet_normal)
    normal = np.where(inside[..., None], facet_normal, out_normal)
    nearest = np.where(
        inside[..., None],
        points[:, None, :] - d_in[..., None] * facet_normal,
        closest[n_idx, p_idx, k_out],
    )
    return d, normal, nearest


def object_distance(packed: PackedPieces, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to the whole object (min over pieces) and the outward normal."""
    d, normal, _ = piece_distances(packed, points)
    j = np.argmin(d, axis=1)
    idx = np.arange(points.shape[0])
    return d[idx, j], normal[idx, j]
