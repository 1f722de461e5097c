# Named scenarios of the soft-catch demo (thesis Sec. 3.4); every field is documented with
# its meaning and units in hardware_sim/soft_catch_scenario.py (SI except fields ending
# in _deg). Load one with hardware_sim.soft_catch_scenario.load_soft_catch_scenario.

# The built-in defaults: a gentle toss from just beyond the palm's far edge (apex ~0.13 m
# above the palm), caught ~0.12 m below the waiting pose at ~2.4 m/s; 500 Hz control,
# 360 Hz vision with the delays of Sec. 3.2.1, CAF m = n = 10.
Default: {}

# Perfect motion capture: no delay, no noise, no spikes (for isolating the arm).
IdealVision:
  vision:
    processing_delay_mean: 0.0
    processing_delay_std: 0.0
    network_delay_mean: 0.0
    network_delay_std: 0.0
    spike_probability: 0.0
    position_noise_std: 0.0
    orientation_noise_std: 0.0

# Eq. (3.5) as printed: every axis stops within d_stop on its own (the default stops all
# axes together after d_stop of travel along the contact velocity). With the default
# throw this is refused: the slow horizontal axes would travel d_stop too, and no catch
# fits the joint limits (a failed catch, by joint limits).
PerAxisStop:
  catch:
    stop_mode: per_axis

# A throw that lands 0.5 m beyond the palm, out of the arm's reach: a failed catch whose
# summary says "catch point ... outside the workspace".
Unreachable:
  simulation_duration: 1.0
  throw:
    release_position: [1.45, 0.35, 1.38]
    release_velocity: [-0.48, -0.08, 1.10]
