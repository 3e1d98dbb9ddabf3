"""ROS-free algorithms: features, prediction, risk, planning, control, RL. numpy/torch only."""
