# Node-graph parameters for the fiveway scenario (one section per node; `--ros-args --params-file`).
# The stages run the in-process `gat-hrl` policy (config.DEFAULT_POLICY: ST-GAT prediction, SAC
# planner, WCSAC controller with the AEB shield and the standoff release), so the graph reproduces
# `stgat-hrl evaluate --policy gat-hrl` seed for seed in synchronous mode; tests/ros/test_ros_params.py
# checks these values against the driver (ros/policy_params.py). `stgat-hrl-launch --policy classical`
# (or the kinds cv / rule / stanley, motion_check false) runs the rule-based stack.
# A weights value: "" = the stage's packaged default, a bare file name = that file of the package's
# stgat_hrl_ros/weights/, else a path.
/**/sim_bridge_node:
  ros__parameters:
    use_sim_time: false            # the bridge *is* the clock
    scenario: fiveway
    vehicles: -1                   # -1 = the scenario's default density
    time_limit_s: 0.0              # [s] 0 = the scenario's default
    episodes: 1
    seed_start: 100000
    mode: synchronous              # synchronous | real_time
    real_time_factor: 1.0          # real_time: sim seconds per wall second
    command_timeout_s: 0.2         # [s sim] real_time: newest valid command older -> watchdog take-over (MRM)
    command_resume_s: 0.3          # [s sim] real_time: valid commands in a row before control is handed back
    realtime_fault_s: 30.0         # [s sim] real_time: one take-over this long -> outcome fault
    sync_timeout_s: 5.0            # [s] synchronous: wall time before frame k is published again
    sync_fault_s: 60.0             # [s] synchronous: wall time without frame k's command -> outcome fault
    fault_exit: false              # after a fault episode: exit 75 for a fresh bridge that resumes (stgat-hrl-launch: true)
    startup_timeout_s: 60.0        # [s] wall time to wait for the five stage nodes
    settle_s: 0.5                  # [s] wait between "graph ready" and frame 0 (outside tools discover topics)
    camera_enabled: true
    camera_period: 5               # [frames] -> 2 Hz sim time
    camera_downsample: 2           # 640x480 render -> 320x240 image
    results_json: ""
    policy: gat-hrl                # recorded in the evaluation record (the stages below decide what runs)
    sensor: front
    memory_s: 2.0                  # [s] recorded only (perception_node's memory_s drives)
    diagnostics_period_s: 1.0      # [s]
/**/perception_node:
  ros__parameters:
    use_sim_time: true
    sensor: front                  # front | surround
    fov_deg: 90.0                  # [deg]
    range_m: 50.0                  # [m]
    memory_s: 2.0                  # [s] coast a lost track this long (0 = the paper's memoryless camera)
    T_h: 10                        # [frames]
    max_agents: 64
/**/prediction_node:
  ros__parameters:
    use_sim_time: true
    kind: stgat                    # cv | ctrv | stgat
    T_f: 30                        # [frames]
    weights: hrl_stgat_context.pt  # the ST-GAT whose c_t the SAC planner was trained on
    marker_period: 5               # [frames] 0 = off
/**/planner_node:
  ros__parameters:
    use_sim_time: true
    kind: sac                      # rule | sac
    period: 5                      # [frames] replanning period (2 Hz)
    scenario: fiveway
    pass_blocked: true             # pass a vehicle standing in the route lane (core.planning.blocked);
                                   # needs /perception/graph (drivers.registry.SWITCH_DEFAULTS: on)
    sac:
      weights: hrl_planner_stgat_both.pt   # "" = weights/hrl_planner_<context>_<scenario|both>.pt
      context: stgat               # stgat | none (c_t of eq. 7: /prediction/latent)
/**/risk_node:
  ros__parameters:
    use_sim_time: true
    T_f: 30                        # [frames]
    motion_check: true             # AEB time (motion_conflict_time), read by wcsac.aeb_time
    crossing_check: false          # the yield gate's gap test (crossing_conflict_time, needs the route), read by wcsac.yield_gate_s
    anomaly:
      enabled: false               # the risk-constrained response (core.anomaly): vehicles that do not move as
                                   # predicted are checked at constant velocity too; stgat-hrl-launch --risk-response on
/**/controller_node:
  ros__parameters:
    use_sim_time: true
    kind: wcsac                    # stanley | wcsac
    stale_timeout_s: 0.3           # [s sim] real_time: inputs this far behind the ego state -> safe stop
    stale_wall_timeout_s: 1.0      # [s] wall time before braking on missing inputs (synchronous)
    scenario: fiveway
    wcsac:
      weights: hrl_controller_stgat_both.pt   # "" = weights/hrl_controller_<context>_<scenario|both>.pt
      context: stgat               # none | stgat
      aeb_time: 1.0                # [s] AEB shield (0 = off; drivers.registry.AEB_TIME_S)
      stall_s: 4.0                 # [s] standoff release (0 = off; needs aeb_time; drivers.registry.STALL_S)
      aeb_hold_s: 0.0              # [s] AEB hold after the AEB acted (0 = off; off in every policy, FINDINGS §26)
      aeb_hold_queue: false        # the hold only after stops behind a vehicle standing in the ego's lane ahead
      breaker_reads_map: true      # StallBreaker keeps still before yield zones (false: gat-hrl-mapless)
      yield_gate_s: 0.0            # [s] gap acceptance at yield lines (core.control.shield.YieldGate; 0 = off)
