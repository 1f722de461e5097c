# Named scenarios of the simulated ERIN pinch station (hardware_sim/scenario.py documents
# every field with its meaning and units; SI except fields ending in _deg).
# Load one with hardware_sim.scenario.load_scenario(scenario_name=..., scenario_text=...).

# The built-in defaults: the thesis' one-shot initial grasp r_init = [-0.011 m, -0.022 m,
# 164 deg] (Sec. 4.7.1), simulated ("true") friction 0.17 (planner: 0.16; 6 % more, inside
# the planner's slip-onset margin of at least 10 %, so the planned slides start and
# undershoot mildly, as the thesis saw), 500 Hz control, 360 Hz vision with the delays of
# Sec. 3.2.1, CAF m = n = 10.
Default: {}

# The object centred between the pads (gamma = 0): no torsion-force coupling, the setting
# of the 1-DOF template (Sec. 4.1).
Centered:
  initial:
    grasp: {x: 0.0, y: 0.0, theta_deg: 180.0}

# Perfect motion capture: no delay, no noise, no spikes (for isolating the physics).
IdealVision:
  vision:
    processing_delay_mean: 0.0
    processing_delay_std: 0.0
    network_delay_mean: 0.0
    network_delay_std: 0.0
    spike_probability: 0.0
    position_noise_std: 0.0
    orientation_noise_std: 0.0

# --- Vision faults (issue 12): the Default station with one motion-capture fault each.
# `drake-slide regrasp --scenario NAME` runs the loop under it; the estimator flags
# stale data (no sample for filter.max_age), a measurement waits up to
# executor.max_stale_wait for fresh data and otherwise the loop stops rather than replan
# from stale data; outliers are gated by filter.outlier_gate.

# Markers lost for 50 ms every 0.5 s (seeded phase): the CAF extrapolates, stale at the
# end of each dropout.
VisionDropout50ms:
  vision: {dropout_period: 0.5, dropout_duration: 0.05}

# Markers lost for 200 ms every 1 s: four times filter.max_age, stale for ~150 ms each.
VisionDropout200ms:
  vision: {dropout_period: 1.0, dropout_duration: 0.2}

# A few 5 cm jumps of the tracked position (p = 0.001 per frame and body: ~4 per body in
# a 3-iteration run), rejected by a 2 cm gate around the CAF's prediction.
VisionOutliers:
  vision: {outlier_probability: 0.001, outlier_magnitude: 0.05}
  filter: {outlier_gate: 0.02}

# The same outliers with no gate (the thesis' filter): what the gate buys.
VisionOutliersNoGate:
  vision: {outlier_probability: 0.001, outlier_magnitude: 0.05}

# Frequent 20 ms delay spikes: one frame in ten held up by 20 ms (Sec. 3.2.1 saw them
# rarely, "up to ~20 ms").
VisionDelaySpikes:
  vision: {spike_probability: 0.1, spike_delay_min: 0.02, spike_delay_max: 0.02}

# A finer pad mesh (slower; for checking that results do not depend on the mesh).
FinePatch:
  contact:
    pad_resolution_hint: 0.005

# Every field set to a non-default value (smoke-tested like Drake's hardware_sim).
OneOfEverything:
  random_seed: 7
  simulation_duration: 0.1
  plane_height: 1.0
  plant_config:
    time_step: 0.0005
    penetration_allowance: 0.002
    stiction_tolerance: 2.0e-6
    contact_model: hydroelastic
    discrete_contact_approximation: lagged
    sap_near_rigid_threshold: 1.0
    contact_surface_representation: polygon
    adjacent_bodies_collision_filters: true
  contact:
    friction: 0.25
    pad_hydroelastic_modulus: 2.0e6
    pad_resolution_hint: 0.01
    pad_hunt_crossley_dissipation: 5.0
  initial:
    hand: {x: 0.85, y: 0.05, theta_deg: -50.0}
    elbow: 1
    grasp: {x: 0.005, y: -0.01, theta_deg: 170.0}
  controller:
    period: 0.001
    kp: [1000.0, 2500.0, 600.0, 500.0, 60.0, 60.0, 8.0]
    kd: [12.0, 20.0, 5.0, 2.0, 0.5, 0.5, 0.05]
    feedback_torque_limits: [20.0, 20.0, 15.0, 15.0, 5.0, 5.0, 5.0]
    feedforward: true
  vision:
    rate: 240.0
    processing_delay_mean: 0.3e-3
    processing_delay_std: 0.1e-3
    network_delay_mean: 0.1e-3
    network_delay_std: 1.0e-3
    spike_probability: 0.01
    spike_delay_min: 2.0e-3
    spike_delay_max: 15.0e-3
    position_noise_std: 0.3e-3
    orientation_noise_std: 0.003
    occlusions:
      - {start: 0.05, end: 0.06}
    dropout_period: 0.5
    dropout_duration: 0.01
    outlier_probability: 0.001
    outlier_magnitude: 0.04
  filter:
    period: 0.001
    m: 12
    n: 8
    max_age: 0.04
    outlier_gate: 0.03
    outlier_max_rejections: 2
    estimate_hand: true
  executor:
    initial_settle_time: 0.02
    approach_max_velocity: 0.2
    approach_max_acceleration: 0.5
    settle_time: 0.05
    grasp_loss_tilt_deg: 15.0
    grasp_loss_height: 0.004
    grasp_check_period: 0.01
    min_clearance: 0.004
    clearance_check_period: 0.02
    max_stale_wait: 0.2
    measure_window: 0.1
    replan_after_approach: true
    replan_tolerance: 0.0002
    replan_tolerance_deg: 0.2
  feedback:
    enabled: true
    natural_frequency: 20.0
    damping_ratio: 0.9
    derivative_time_constant: 0.02
    friction_scale_prior_std: 0.25
    max_friction_scale_error: 0.4
    estimate_noise: 2.0e-3
    angle_length: 0.04
    stop_time: 0.04
    lead_time: 0.02
    decay_frequency: 5.0
    max_estimate_age: 0.03
    use_raw_vision: false
    vision_delay: 0.5e-3
    hold_in_sticking: true
    vision_stamp: frame_counter
    vision_frame_rate: 300.0
    law: tvlqr
    lqr_error_scale: 2.0e-3
    lqr_effort: 0.5
    lqr_terminal_weight: 10.0
    lqr_speed_floor: 0.05
    saturation: task
    saturation_length: 0.08
    stop_profile: ramp
    stop_ramp_after_end: 0.04
    stop_ramp_time: 0.1
    joint_stop_guard: false
  visualization:
    meshcat: false
    replay_html: ""
    publish_period: 0.05
  planning:
    evaluator: jax
    limit_scale: 0.8
    mu: 0.17
    stick_margin: 0.2
    torsion_scale: 0.8
    position_margin: 0.2
