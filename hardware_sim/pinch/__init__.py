"""hardware_sim.pinch."""
