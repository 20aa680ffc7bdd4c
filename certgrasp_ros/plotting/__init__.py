"""Pictures of plans and certificates (matplotlib, Agg backend; no display needed)."""

from certgrasp_ros.plotting.plan_figure import plan_figure, save_plan_figure

__all__ = ["plan_figure", "save_plan_figure"]
