"""ROS-free algorithms of the paper, one sub-package per module (numpy/torch only; imports no other layer)."""
