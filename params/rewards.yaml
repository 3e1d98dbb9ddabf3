# Reward weights of the paper's eq. 11 (R_path, planner) and eq. 12 (R_con, controller).
# Every weight is >= 0; each term carries its own sign (core/rl/rewards.py, one function per term).
# Loaded by RewardWeights.from_yaml(); the ROS nesting lets planner_node / controller_node read
# the same file (`rewards.path.*`, `rewards.control.*`).
/**:
  ros__parameters:
    rewards:
      path:
        lane_keep: 0.5               # r_lane1: per step, x along-lane speed / v_ref
        v_ref: 10.0                  # [m/s] speed that earns the full r_lane1
        lane_change: 1.0             # r_lane2: +w if the change gains >= threshold, else -w
        speed_gain_threshold: 2.0    # [m/s] r_lane2 speed-variation threshold
        unsafe: 20.0                 # r_lane3: colliding / kinematically infeasible plan
        route_deviation: 1.0         # r_lane3: per m beyond route_tolerance
        route_tolerance: 1.0         # [m]
        frequent_change: 1.0         # r_lane4: change within min_change_interval of the last
        min_change_interval: 3.0     # [s]
        distance: 0.5                # r_dis: per tracking_scale of deviation from the plan
        tracking_scale: 1.0          # [m]
      control:
        success: 1.0                 # r_suc: plan segment completed
        collision: 10.0              # r_suc: x (1 + impact_speed / impact_scale)
        impact_scale: 10.0           # [m/s]
        offroad: 5.0                 # r_suc
        speed: 0.5                   # r_v: along-lane speed vs the plan's reference
        steer: 0.05                  # r_steer: steer^2
        steer_rate: 0.2              # r_steer: (delta steer)^2
        yaw: 0.2                     # r_yaw: (preview yaw error / yaw_scale)^2
        yaw_scale: 0.5               # [rad]
        lat_velocity: 0.1            # r_lat1: |v_lat| / scale
        lat_velocity_scale: 1.0      # [m/s]
        lat_distance: 0.3            # r_lat2: |D| / scale
        lat_distance_scale: 1.0      # [m]
        lat_rate: 0.2                # r_lat3: |dD/dt| / scale
        lat_rate_scale: 1.0          # [m/s]
