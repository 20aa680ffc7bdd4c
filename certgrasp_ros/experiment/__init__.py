"""The paper's robot experiments on the physics twin: placements, scoring, the figure."""
