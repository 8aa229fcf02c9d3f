# SG-D3QN-g in furnished layouts (paper Table 1 "SG-D3QN-g"): graph attention + dueling double DQN, its tree search (d = 1, w = 10), with the cumulative map.
# The env, imitation and RL budget of configs/hero-v2-g-env.yaml (the density mix). `heronav train --config configs/sg-d3qn-g-env.yaml`
env:
  action: discrete
  reward: {time_penalty_mode: constant}  # docs/decisions.md "Time penalty"
  scenario: {kind: crowd+env, split: train, n_humans: 10, humans_per_m2_mix: [0.05, 0.1, 0.2], max_humans: 20}
  observation: {local_map: false, cumulative_map: true}
method: sg-d3qn
graph:
  method: sg-d3qn
  map_source: cumulative  # docs/decisions.md "Baseline maps"
  avoid_known_obstacles: true  # as HERO's (docs/decisions.md "Known obstacles")
il:
  episodes: 2000
  expert: planner
  successful_only: true  # the planner succeeds in about 0.38 of them (docs/decisions.md "Imitation")
  time_horizon_obst: 0.5  # the planner's own obstacle horizon (docs/env.md "An honest planner")
  updates: 3000
  lr: 0.001
rl:
  episodes: 4000  # HERO's budget (docs/decisions.md "Training length")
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
