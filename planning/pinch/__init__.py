"""planning.pinch."""
