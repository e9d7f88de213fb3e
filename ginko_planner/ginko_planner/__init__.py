"""Orthogonal-Qualitative Backprojection (OQB) planner, plan service and navigation action server
of GINKO."""
