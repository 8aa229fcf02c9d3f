# HERO-l in the crowd-only setting among pedestrians of varied speeds: each walks at its own speed drawn in
# [0.5, 2.5] m/s (docs/decisions.md "Pedestrian speeds"), otherwise configs/hero-l-crowd.yaml. `heronav train --config configs/hero-l-crowd-speeds.yaml`
env:
  action: discrete
  reward: {time_penalty_mode: constant}  # docs/decisions.md "Time penalty"
  crowd: {nash: false, new_goal_on_arrival: false, v_pref_range: [0.5, 2.5]}
  scenario: {kind: crowd, crowd_rule: circle_crossing, n_humans: 5, max_humans: 20}
  observation: {local_map: false}
hero:
  map_source: local
  next_map: exact
il:
  episodes: 1000
  updates: 3000
  responsibility: 0.5
  successful_only: false
  lr: 0.001
rl:
  episodes: 7000
  n_env: 16
  lr: 0.00025
  batch_size: 64
  updates_per_step: 0.25
  n_step: 8
  target_every: 200
  epsilon_start: 0.1
  epsilon_end: 0.02
  epsilon_episodes: 1000
  buffer: 200000
  val_every: 500
  val_episodes: 200
seed: 0
threads: 1
