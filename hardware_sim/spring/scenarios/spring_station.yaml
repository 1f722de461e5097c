# Named scenarios of the chapter-5 Allegro spring station (hardware_sim/spring/scenario.py
# documents every field with its meaning and units; SI).
# Load one with hardware_sim.spring.scenario.load_spring_scenario(scenario_name=...).

# The built-in defaults: Table 5.1's fingers programmed at 333 Hz, simulated finger
# friction 0.2502 (Table 5.1), mu_e = 1, the grasp at S = [0.1684, 0.169] m.
Default: {}

# Perfect motion capture (no delay, noise or spikes): isolates the physics from the
# sensor in the identification.
IdealVision:
  vision:
    processing_delay_mean: 0.0
    processing_delay_std: 0.0
    network_delay_mean: 0.0
    network_delay_std: 0.0
    spike_probability: 0.0
    position_noise_std: 0.0
    orientation_noise_std: 0.0

# The WAM as the pinch station runs it: PD + feed-forward, no integral correction of the
# joint reference (the hand then sags 2-4 mm under the contact loads).
NoIntegral:
  wam:
    reference_integral_rate: 0.0

# Joint friction in the hand (unknown to the controller) and no gravity compensation.
HandImperfections:
  hand:
    gravity_compensation: false
    joint_friction: 0.005

# Every field set to a non-default value (smoke-tested like Drake's hardware_sim).
OneOfEverything:
  random_seed: 3
  simulation_duration: 0.05
  settle_time: 0.5
  plant_config:
    time_step: 0.001
    stiction_tolerance: 2.0e-6
    contact_model: hydroelastic_with_fallback
    discrete_contact_approximation: lagged
  object_position: [0.84, 0.01]
  contact_depth: -0.01
  extruded_object:
    waist_half_width: 0.04
    waist_height: 0.13
    left_flare: 1.59
    right_flare: 1.958
    side_height: 0.2
    cap_height: 0.021
    min_contact_height: 0.006
  initial_heights: [0.16, 0.165]
  contact:
    finger_friction: 0.3
    table_friction: 0.9
    fingertip_contact_stiffness: 6.0e4
    base_contact_stiffness: 3.0e5
    hunt_crossley_dissipation: 4.0
  hand:
    period: 0.003
    finger_1: ring
    finger_2: index
    stiffness_1: [[150.0, 0.0], [0.0, 100.0]]
    stiffness_2: [[150.0, 0.0], [0.0, 100.0]]
    rest_point_1: [-0.025, 0.04]
    rest_point_2: [0.0, 0.04]
    out_of_plane_stiffness: 250.0
    frame_in_palm: [0.114, 0.0145, 0.086]
    null_space_kp: 0.06
    null_space_kd: 0.003
    parked_kp: 0.6
    parked_kd: 0.012
    parked_middle: [0.0, 1.45, 1.5, 1.2]
    parked_thumb: [0.35, 0.0, 0.0, 0.0]
    gravity_compensation: false
    joint_friction: 0.002
  wam:
    shoulder_height: 0.36
    nominal_posture: [0.3, 1.55, -0.6, 1.3, 0.3, -1.1, -1.0]
    knot_period: 0.05
    position_limit_margin: 0.01
    reference_integral_rate: 8.0
    controller:
      period: 0.002
      kp: [1000.0, 2500.0, 600.0, 500.0, 60.0, 60.0, 10.0]
      kd: [12.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.06]
  vision:
    rate: 300.0
    position_noise_std: 0.0004
  filter:
    period: 0.002
    m: 12
    n: 10
  identification:
    initial_heights: [0.185, 0.185]
    travel: 0.14
    duration: 9.0
    samples: 4500
  regrasp:
    start: [0.165, 0.165]
    goal: [0.06, 0.04]
    sticking_time: 4.0
    sliding_time: 14.0
    kappa: 0.4
    grid_size: 50
  visualization:
    publish_period: 0.05

# Half the plant step: the lagged (SAP) contact's regularised friction creeps ~dt-
# proportionally; 0.5 ms keeps the sticking fingertips below 1 um/s (0.5 and 0.8 um/s
# measured, against 0.85 and 1.3 um/s at 1 ms), at twice the cost.
FineStep:
  plant_config:
    time_step: 0.0005
