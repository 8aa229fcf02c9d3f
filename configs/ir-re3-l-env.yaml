# IR-RE3-l in furnished layouts (paper Table 1 "IR-RE3-l"): SG-D3QN with the RE3 intrinsic reward (beta 0.1, k 3; no epsilon-greedy, as IR), with the 6.4 m local window.
# The env, imitation and RL budget of configs/hero-v2-l-env.yaml (the density mix). `heronav train --config configs/ir-re3-l-env.yaml`
env:
  action: discrete
  reward: {time_penalty_mode: constant}  # docs/decisions.md "Time penalty"
  scenario: {kind: crowd+env, split: train, n_humans: 10, humans_per_m2_mix: [0.05, 0.1, 0.2], max_humans: 20}
  observation: {local_map: false}
method: ir-re3
graph:
  method: ir-re3
  map_source: local  # docs/decisions.md "Baseline maps"
  avoid_known_obstacles: true  # as HERO's (docs/decisions.md "Known obstacles")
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
  epsilon_start: 0.0
  epsilon_end: 0.0
  epsilon_episodes: 1000
  buffer: 150000
  val_every: 500
  val_episodes: 200
seed: 0
threads: 1
