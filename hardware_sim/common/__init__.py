"""hardware_sim.common."""
