# Node-graph parameters for the fiveway scenario (one section per node; `--ros-args --params-file`).
# Defaults of the stages equal the in-process `classical` policy (core/stack.py), so the graph
# reproduces `stgat-hrl evaluate --policy classical` seed for seed in synchronous mode.
sim_bridge_node:
  ros__parameters:
    use_sim_time: false            # the bridge *is* the clock
    scenario: fiveway
    vehicles: -1                   # -1 = the scenario's default density
    time_limit_s: 0.0              # [s] 0 = the scenario's default
    episodes: 1
    seed_start: 100000
    mode: synchronous              # synchronous | real_time
    real_time_factor: 1.0          # real_time: sim seconds per wall second
    command_timeout_s: 5.0         # [s] wall time the bridge waits for frame k's command
    startup_timeout_s: 60.0        # [s] wall time to wait for the five stage nodes
    settle_s: 0.5                  # [s] wait between "graph ready" and frame 0 (outside tools discover topics)
    camera_enabled: true
    camera_period: 5               # [frames] -> 2 Hz sim time
    camera_downsample: 2           # 640x480 render -> 320x240 image
    results_json: ""
    policy: classical
    sensor: front
    memory_s: 2.0                  # [s] recorded only (perception_node's memory_s drives)
    diagnostics_period_s: 1.0      # [s]
perception_node:
  ros__parameters:
    use_sim_time: true
    sensor: front                  # front | surround
    fov_deg: 90.0                  # [deg]
    range_m: 50.0                  # [m]
    memory_s: 2.0                  # [s] coast a lost track this long (0 = the paper's memoryless camera)
    T_h: 10                        # [frames]
    max_agents: 64
prediction_node:
  ros__parameters:
    use_sim_time: true
    kind: cv                       # cv | ctrv | stgat
    T_f: 30                        # [frames]
    weights: ""
    marker_period: 5               # [frames] 0 = off
planner_node:
  ros__parameters:
    use_sim_time: true
    kind: rule                     # rule | sac
    period: 5                      # [frames] replanning period (2 Hz)
    scenario: fiveway
    sac:
      weights: ""                  # "" = weights/hrl_planner_<context>_<scenario|both>.pt
      context: stgat               # stgat | none (c_t of eq. 7: /prediction/latent)
risk_node:
  ros__parameters:
    use_sim_time: true
    T_f: 30                        # [frames]
    motion_check: false            # AEB time (motion_conflict_time); the launcher sets it for gat-hrl
controller_node:
  ros__parameters:
    use_sim_time: true
    kind: stanley                  # stanley | wcsac
    stale_timeout_s: 1.0           # [s] wall time before braking on missing inputs
    scenario: fiveway
    wcsac:
      weights: ""                  # "" = weights/hrl_controller_<context>_<scenario|both>.pt
      context: none                # none | stgat
      aeb_time: 0.0                # [s] AEB shield (0 = off; the launcher's gat-hrl sets 1.0)
      stall_s: 0.0                 # [s] standoff release (0 = off; needs aeb_time; the launcher's gat-hrl sets 4.0)
