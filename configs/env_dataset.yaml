# heronav env preset 'dataset' (heronav.envs.PRESETS); load with HeroNavEnv(config=PATH)
dt_s: 0.25
max_steps: 50
action: discrete
robot:
  radius_m: 0.3
  v_pref: 1.0
  kinematics: holonomic
  rotation_max_rad: 0.7853981633974483
  goal_tolerance_m: 0.3
reward:
  goal: 5.0
  collision_human: -0.5
  collision_obstacle: -0.25
  time_penalty: 0.005
  time_penalty_mode: elapsed
  discomfort_weight: 1.0
  discomfort_dist_m: 0.5
  gamma: 0.9
crowd:
  radius_m: 0.3
  orca_safety_m: 0.01
  v_pref: 1.0
  nash: false
  personality_seed: 0
  new_goal_on_arrival: false
  arrival_m: 0.3
  attractor_prob: 0.5
  contact_guard: true
scenario:
  kind: dataset
  crowd_rule: circle_crossing
  n_humans: 64
  humans_per_m2: 0.2
  max_humans: 64
  circle_radius_m: 4.0
  square_width_m: 10.0
  layouts:
  - procthor/house_100
  split: test
  scene: all
  max_layouts: 0
  min_geodesic_m: 4.0
  max_geodesic_m: 8.0
  clearance_m: 0.35
  spawn_separation_m: 0.2
  replay_margin_m: 1.0
  replay_gap_m: 0.5
observation:
  history: 8
  velocities: false
  local_map: false
  map_cells: 64
  window_m: 6.4
  cumulative_map: false
  relative: false
personal_space_m: 0.2
