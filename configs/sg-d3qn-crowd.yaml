# SG-D3QN in CrowdNav's crowd-only setting (paper Table 2 "SG-D3QN-crowd"): graph attention + dueling double DQN, its tree search (d = 1, w = 10).
# The env, imitation and RL budget of configs/hero-l-crowd.yaml. `heronav train --config configs/sg-d3qn-crowd.yaml`
env:
  action: discrete
  reward: {time_penalty_mode: constant}  # docs/decisions.md "Time penalty"
  crowd: {nash: false, new_goal_on_arrival: false}
  scenario: {kind: crowd, crowd_rule: circle_crossing, n_humans: 5, max_humans: 20}
  observation: {local_map: false}
method: sg-d3qn
graph:
  method: sg-d3qn
  map_source: none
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
