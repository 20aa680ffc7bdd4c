"""The plan picture (after the paper's figs. 2 and 12): why a grasp is, or is not, certified.

Left: the object at the goal (bold), certified initial poses (light grey), finger paths
coloured by time with markers at waypoints and the finger discs at the end. Middle: the
C-space slice at t = 1, θ = 0 with the C-obstacles and the caging component that holds q*.
Right: the verifier's reachable orientations over time (limit orientations).
"""

from __future__ import annotations

import math

import numpy as np

from certgrasp_ros.plan_file import certified_box


def plan_figure(
    pieces: list[np.ndarray],
    finger_radius: float,
    waypoints: np.ndarray,
    cert: dict,
    samples: np.ndarray,
    slice_data: dict | None = None,
    layer_ranges: list[tuple[float, float, float, float]] | None = None,
    footprints: list[list[np.ndarray]] | None = None,
):
    """Build the figure. cert: Certificate.to_dict()-like; samples: (n,3) poses of Q0;
    slice_data: {"obstacles": shapely geometry, "cage": shapely polygon or None};
    layer_ranges: (t_a, t_b, θ_lo, θ_hi) per time cell (radians, t from 1); footprints: per
    waypoint, each gripper's footprint polygon (a robot plan: the hands must stay apart)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 5.2), gridspec_kw={"width_ratios": [1.2, 1, 1]})
    _workspace_panel(
        axes[0], pieces, finger_radius, np.asarray(waypoints, float), samples, footprints
    )
    _slice_panel(axes[1], cert, slice_data)
    _orientation_panel(axes[2], cert, layer_ranges)
    verdict = "CERTIFIED" if cert.get("certified") else "NOT CERTIFIED"
    reasons = cert.get("reasons") or []
    why = reasons[0] if reasons else _certified_line(cert)
    fig.suptitle(
        f"{verdict}: {why}", fontsize=11, color="#1a7f37" if cert.get("certified") else "#b42318"
    )
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    return fig


def _workspace_panel(
    ax,
    pieces: list[np.ndarray],
    finger_radius: float,
    wp: np.ndarray,
    samples: np.ndarray,
    footprints: list[list[np.ndarray]] | None,
) -> None:
    """Left: the object at the goal over its Q0 samples, the gripper footprints and the
    finger paths coloured by time."""
    _draw_samples(ax, pieces, samples)
    for piece in pieces:
        ax.fill(piece[:, 0], piece[:, 1], color="#f3d9e6", zorder=2)
    _outline(ax, pieces, color="#7a1f5c", lw=2.2, zorder=3)
    _draw_footprints(ax, footprints or [])
    _draw_finger_paths(ax, finger_radius, wp)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_title(
        "workspace: goal (bold), Q0 samples (grey), finger paths (colour = time)"
        + (
            ",\ngripper footprints at every waypoint (orange right, green left)"
            if footprints
            else ""
        ),
        fontsize=9,
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_samples(ax, pieces: list[np.ndarray], samples: np.ndarray) -> None:
    """The object's outline at every sampled initial pose (x, y, θ), light grey."""
    for q in samples:
        c, s = math.cos(q[2]), math.sin(q[2])
        rot = np.array([[c, -s], [s, c]])
        for piece in pieces:
            ring = np.vstack([piece, piece[:1]]) @ rot.T + q[:2]
            ax.plot(ring[:, 0], ring[:, 1], color="0.75", lw=0.5, zorder=1)


def _draw_footprints(ax, footprints: list[list[np.ndarray]]) -> None:
    """Each gripper's footprint at every waypoint (orange the first gripper, green the
    second), bold at the last one."""
    for t, hands in enumerate(footprints):
        for k, poly in enumerate(hands):
            ring = np.vstack([poly, poly[:1]])
            ax.plot(
                ring[:, 0],
                ring[:, 1],
                color=("#c05621", "#2f855a")[k % 2],
                lw=1.6 if t == len(footprints) - 1 else 0.6,
                alpha=0.9,
                zorder=3,
            )


def _draw_finger_paths(ax, finger_radius: float, wp: np.ndarray) -> None:
    """Every finger's path over the waypoints `wp` (time steps, fingers, 2), coloured by
    time, with its disc (a dot for point fingers) and number at the end."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    n_t, n_f = wp.shape[:2]
    cmap = plt.get_cmap("viridis")
    for i in range(n_f):
        pts = wp[:, i, :]
        if n_t > 1:
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            lc = LineCollection(segs, cmap=cmap, norm=plt.Normalize(0, n_t - 1), lw=2.0, zorder=4)
            lc.set_array(np.arange(n_t - 1) + 0.5)
            ax.add_collection(lc)
        ax.scatter(
            pts[:, 0], pts[:, 1], c=np.arange(n_t), cmap=cmap, vmin=0, vmax=n_t - 1, s=14, zorder=5
        )
        end = pts[-1]
        if finger_radius > 0:
            ax.add_patch(Circle(end, finger_radius, fc="#2b6cb0", ec="k", lw=0.8, zorder=6))
        else:
            ax.plot(*end, "o", color="#2b6cb0", mec="k", ms=6, zorder=6)
        ax.annotate(str(i + 1), end, textcoords="offset points", xytext=(6, 6), fontsize=9)


def _slice_panel(ax, cert: dict, slice_data: dict | None) -> None:
    """Middle: the C-space slice at t = 1, θ = 0 with q*'s component and the Q0 box."""
    if slice_data is not None:
        _fill(ax, slice_data.get("obstacles"), color="0.55", alpha=0.9)
        cage = slice_data.get("cage")
        if cage is not None:
            _fill(ax, cage, color="#e05d9a", alpha=0.9)
            x0, y0, x1, y1 = cage.bounds
            pad = max(x1 - x0, y1 - y0) * 1.2 + 2e-3
            ax.set_xlim(x0 - pad, x1 + pad)
            ax.set_ylim(y0 - pad, y1 + pad)
        box = certified_box(cert)
        if box:
            (bx0, bx1), (by0, by1) = box["x"], box["y"]
            ax.plot(
                [bx0, bx1, bx1, bx0, bx0],
                [by0, by0, by1, by1, by0],
                "k--",
                lw=1,
                label=f"Q0 box, θ ∈ [{box['theta_deg'][0]:.1f}°, {box['theta_deg'][1]:.1f}°]",
            )
            ax.legend(loc="upper right", fontsize=8)
    ax.plot(0, 0, "k*", ms=10)
    ax.annotate("q*", (0, 0), textcoords="offset points", xytext=(5, -12))
    ax.set_aspect("equal")
    ax.set_title(
        "C-space slice t = 1, θ = 0: C-obstacles (grey), q*'s component (pink)", fontsize=9
    )
    ax.set_xlabel("object x [m]")
    ax.set_ylabel("object y [m]")


def _orientation_panel(
    ax, cert: dict, layer_ranges: list[tuple[float, float, float, float]] | None
) -> None:
    """Right: the verifier's reachable orientations per time cell and per waypoint."""
    if layer_ranges:
        for ta, tb, lo, hi in layer_ranges:
            ax.fill_between(
                [ta, tb], math.degrees(lo), math.degrees(hi), color="#e05d9a", alpha=0.35, lw=0
            )
    lims = cert.get("limit_orientations_deg") or []
    ts = [w + 1 for w, x in enumerate(lims) if x is not None]
    if ts:
        lo = [x[0] for x in lims if x is not None]
        hi = [x[1] for x in lims if x is not None]
        ax.plot(ts, lo, "o-", color="#7a1f5c", label="θ_l")
        ax.plot(ts, hi, "s-", color="#7a1f5c", label="θ_u")
        ax.legend(fontsize=8)
    if not ts and not layer_ranges:
        ax.text(
            0.5,
            0.5,
            "no caging component to follow",
            ha="center",
            va="center",
            transform=ax.transAxes,
            color="#b42318",
        )
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("t (waypoint)")
    ax.set_ylabel("reachable θ [deg]")
    ax.set_title("limit orientations (verifier, conservative)", fontsize=9)


def save_plan_figure(path, *args, **kwargs) -> None:
    import matplotlib.pyplot as plt

    fig = plan_figure(*args, **kwargs)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _certified_line(cert: dict) -> str:
    q0 = cert.get("q0") or {}
    lo, hi = q0.get("theta_range_deg", [0, 0])
    margin = cert.get("form_closure_margin", 0.0)
    return (
        f"caged at t = 1 for θ ∈ [{lo:.1f}°, {hi:.1f}°], converges to q*, "
        f"form-closure margin {margin:.2f}"
    )


def _outline(ax, pieces, **style):
    import shapely
    from shapely.geometry import Polygon

    union = shapely.union_all([Polygon(p) for p in pieces])
    for poly in getattr(union, "geoms", [union]):
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)
            ax.plot(xy[:, 0], xy[:, 1], **style)


def _fill(ax, geom, **style):
    if geom is None or geom.is_empty:
        return
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path

    for poly in getattr(geom, "geoms", [geom]):
        if not hasattr(poly, "exterior"):
            continue
        verts, codes = [], []
        for ring in (poly.exterior, *poly.interiors):
            xy = np.asarray(ring.coords)
            verts.extend(xy)
            codes.extend([Path.MOVETO] + [Path.LINETO] * (len(xy) - 2) + [Path.CLOSEPOLY])
        ax.add_patch(PathPatch(Path(np.array(verts), codes), lw=0, **style))
