"""Optimisation programs built on drake_slide (ch. 4 and ch. 5 planners)."""
