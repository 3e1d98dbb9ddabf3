# Training configurations of the hierarchical policies (`stgat-hrl train --config NAME`).
# Not a node parameter file: read by stgat_hrl_ros/training/config.py.
# Units: steps are env frames (0.1 s) for controller/flat, planner decisions (5 frames) for planner.
common:
  seed: 0                      # training episode i uses seed seed_base + i (< 100000)
  seed_base: 1000
  val_seed_base: 50000         # validation seeds (model selection); test seeds are >= 100000
  context: none                # none | stgat | mlp   (c_t of eq. 7)
  prediction: cv               # cv | stgat           (risk module + c_t source)
  sensor: front
  state: map                   # learned state fields: map (map-aware) | mapless (eq. 5 planner, paper) | norisk
                               # (controller without the risk inputs: the eq. 10 safety critic must carry safety)
  vehicles: null               # null = scenario default density
  time_limit_s: null
  checkpoint_every_s: 120      # [s] wall time between checkpoints
  log_every: 200               # [updates] between rows of updates.csv
  demo_steps: 4000             # expert (classical) transitions collected before RL
  bc_updates: 1500             # behaviour-cloning gradient steps on the demonstrations
  bc_log_std: -2.5             # BC pulls log sigma towards this (small exploration noise)
  critic_warmup_updates: 500   # critic-only updates on the demonstrations before actor updates
  bc_weight: 0.5               # weight of the BC regulariser during RL (expert labels on visited states)
  bc_weight_final: 0.05        # ... linearly annealed to this over the run
  update_every: 4              # [env steps] between gradient updates (UTD = updates_per / update_every)
  updates_per: 1
  eval_every: 4000             # [env steps]
  eval_episodes: 4             # per scenario, deterministic policy, validation seeds
  perturb_plans: 0.5           # controller stage: share of episodes with perturbed rule plans
  replay_share: 0.0            # prioritised scenarios (training/scenario_replay.py): share of episodes that
  replay_pool: 500             # replay a training (seed, scenario) that failed; pool size; an entry leaves
  replay_solved: 2             # after this many successes in a row when replayed
  sac:
    hidden: [128, 128]
    batch_size: 128
    policy_lr: 0.0003
    q_lr: 0.001
    gamma: 0.98
    tau: 0.005
    alpha: 0.01
    autotune: true
    learning_starts: 0
    buffer_size: 200000
  wcsac:
    safety_form: hinge         # hinge (eq. 10) | cvar
    safety_target: max         # twin safety critics' aggregation in the hinge target: max (pessimistic) | mean | min
                               # (core/rl/wcsac.py; a manifest without the key was trained with min)
    d: 0.5                     # limit on min_j Q_safe (discounted risk sum)
    beta: 5.0
    risk_level: 0.5
    kappa_lr: 0.01
  planner_terminal:            # R_path addition (eq. 11 has no goal / crash term); eqs. 11/12: params/rewards.yaml
    success: 10.0
    collision: 20.0
    timeout: 5.0
  lat_acc_max: 4.0             # [m/s^2] plan_infeasible threshold of r_lane3
  planner_yield_range: 50.0    # [m] scale of the planner's yield-zone distance input (the feature is 1 beyond it);
                               # recorded in the planner's weights, which load_sac_planner reads back
  planner_time_cost: 0.0       # [1/s] R_path addition: minus this per second of sim time a decision lasts (eq. 11's
                               # r_lane1 pays per metre whatever the speed: only the discount favours a quick route)
configs:
  smoke:                       # CI: < 2 minutes for one stage
    steps: 300
    time_limit_s: 8.0
    vehicles: 6
    demo_steps: 150
    bc_updates: 40
    critic_warmup_updates: 10
    eval_every: 200
    eval_episodes: 1
    checkpoint_every_s: 0
    log_every: 10
    sac: {hidden: [32, 32], batch_size: 32, buffer_size: 5000}
  default: {}
  planner:                     # planner level: steps are planner decisions (5 frames each)
    demo_steps: 600
    bc_updates: 1500
    critic_warmup_updates: 500
    update_every: 2
    eval_every: 1200
    eval_episodes: 4
  planner_v2:                  # planner, second recipe: v1 (`planner`) learned to stop and time out
    demo_steps: 600            # (-20 per colliding plan dominated R_path), so: lighter plan-collision
    bc_updates: 1500           # penalty, stronger progress / timeout terms, a BC pull that stays
    critic_warmup_updates: 500 # (0.5 at the end instead of 0.05)
    update_every: 2
    eval_every: 1000
    eval_episodes: 4
    bc_weight: 1.0
    bc_weight_final: 0.5
    planner_terminal: {success: 10.0, collision: 20.0, timeout: 20.0}
    path_reward_overrides: {unsafe: 5.0, lane_keep: 1.0}
  controller_v2:               # controller, second recipe : c_t from ST-GAT (eq. 7 for s^c),
    demo_steps: 8000           # risk boxes from ST-GAT as deployed, density 28, twice the demonstrations,
    bc_updates: 4000           # a BC pull that stays (0.3 at the end): v1's BC-then-free-RL controller
    critic_warmup_updates: 1000  # collided 3x as often as the Stanley expert it was cloned from
    bc_weight: 1.0
    bc_weight_final: 0.3
    eval_every: 6000
    eval_episodes: 6
  planner_v3:                  # planner against the controller_v2 controller: planner_v2's
    extends: planner_v2        # rewards with 2.5x the demonstrations, twice the RL decisions and a
    demo_steps: 1500           # larger validation set (12 episodes) for model selection
    bc_updates: 3000
    critic_warmup_updates: 1000
    eval_every: 2000
    eval_episodes: 6
  flat_v2:                     # flat-sac ablation with controller_v2's recipe
    extends: controller_v2
  controller_v2_surround:      # controller_v2 with the 360 deg sensor: does a stack trained
    extends: controller_v2     # with no blind spots beat the front-camera weights run zero-shot on it?
    sensor: surround
  planner_v3_surround:         # planner_v3 with the 360 deg sensor, against controller_v2_surround
    extends: planner_v3
    sensor: surround
  planner_v3_bc0:              # planner_v3 with the BC pull annealed to zero by the end of the RL phase
    extends: planner_v3        # (issue: does the planner need the expert to the end? chosen on validation)
    bc_weight_final: 0.0
  controller_v2_bc0:           # controller_v2 with the BC pull annealed to zero by the end of the RL phase
    extends: controller_v2     # (is the expert needed to the end? chosen on validation)
    bc_weight_final: 0.0
  controller_v2_bc0_surround:  # the shipped front-camera controller recipe (controller_v2_bc0) with the 360 deg
    extends: controller_v2_bc0 # sensor: the surround pair retrained with the recipe gat-hrl ships, three seeds
    sensor: surround
  controller_v2_bc0_long:      # controller_v2_bc0 at a budget that can learn (500k+ RL frames, rollouts on Ray):
    extends: controller_v2_bc0 # evaluation every 50k frames on 10 validation episodes per scenario
    eval_every: 50000
    eval_episodes: 10
  controller_v2_bc0_dens:      # controller_v2_bc0 over a range of densities: 16-40 background vehicles, drawn
    extends: controller_v2_bc0 # per training episode from its seed (trained at 28 alone, gat-hrl is 4.0 / 5.3
    vehicles: [16, 40]         # points behind classical at 40 vehicles, roundabout / five-way)
  planner_v3_dens:             # planner_v3 over the same range of densities (trained against the shipped controller,
    extends: planner_v3        # so that the two density recipes are validated one stage at a time)
    vehicles: [16, 40]
  planner_v3_time:             # planner_v3 with a time cost: the shipped planner crawls at 2-4 m/s over the 50 m
    extends: planner_v3        # before a ring exit it must yield at (risk 0; the rule plans 6.7 m/s), t50 1.6x
    planner_time_cost: 0.2     # classical's in the roundabout; 0.2 per second = 1.8 for the 9 s that crawl costs
  planner_v3_near:             # planner_v3 that sees a yield zone from 20 m instead of 50 m: enough to stop from
    extends: planner_v3        # 10 m/s at the plans' 2.5 m/s^2, and the shipped planner's crawl toward the ring
    planner_yield_range: 20.0  # exit's zone (FINDINGS 27) spans the whole 50 m
  planner_v3_replay:           # planner_v3 with prioritised scenarios: half of the training episodes replay
    extends: planner_v3        # a training (seed, scenario) that failed, until it succeeds twice in a row
    replay_share: 0.5          # (training/scenario_replay.py); compared with planner_v3 at the same budget
  controller_v2_bc0_nodist:    # controller_v2_bc0 without min_dist in its state (risk and time to conflict stay):
    extends: controller_v2_bc0 # the shipped controller brakes to a standstill for a car in the other ring lane
    state: nodist              # (min_dist 5.7 m, risk 0) and drives 5.8 m/s where its plans ask 6.8-7.0
                               # (docs/FINDINGS.md 27)
  controller_v2_bc0_track:     # controller_v2_bc0 with three times eq. 12's speed-tracking weight r_v (0.5 -> 1.5):
    extends: controller_v2_bc0 # 1 m/s below a 7 m/s plan costs 0.035 per frame at 0.5, about what 0.1 m of
    control_reward_overrides: {speed: 1.5}   # lateral error costs (r_lat2); the shipped controller tracks 1 m/s below its plans
