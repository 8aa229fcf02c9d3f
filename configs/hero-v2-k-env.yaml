# HERO-k (beyond the paper, labelled): the local map with the whole layout's geodesic goal distance, as configs/hero-l-env.yaml.
# Trained on the protocol's mix of densities (each episode 0.05, 0.1 or 0.2 pedestrians per m² of free floor, at most 10),
# training layouts only (validation on the validation layouts, tests on the test layouts). `heronav train --config configs/hero-v2-k-env.yaml`
env:
  action: discrete
  reward: {time_penalty_mode: constant}  # docs/decisions.md "Time penalty"
  scenario: {kind: crowd+env, split: train, n_humans: 10, humans_per_m2_mix: [0.05, 0.1, 0.2], max_humans: 20}
  observation: {local_map: false}
hero:
  map_source: local
  next_map: exact
  avoid_known_obstacles: true  # docs/decisions.md "Known obstacles"
  goal_distance: geodesic  # docs/decisions.md "Geodesic goal distance"
il:
  episodes: 2000
  expert: planner
  successful_only: true  # the planner succeeds in about 0.38 of them (docs/decisions.md "Imitation")
  time_horizon_obst: 0.5  # the planner's own obstacle horizon (docs/env.md "An honest planner")
  updates: 3000
  lr: 0.001
rl:
  episodes: 4000
  n_env: 16
  lr: 0.00025
  batch_size: 64
  updates_per_step: 0.25
  n_step: 8
  target_every: 200
  epsilon_start: 0.1
  epsilon_end: 0.02
  epsilon_episodes: 1000
  buffer: 150000
  val_every: 500
  val_episodes: 200
seed: 0
threads: 1
