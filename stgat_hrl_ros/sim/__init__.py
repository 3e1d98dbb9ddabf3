"""highway-env scenarios standing in for CARLA: roundabout and five-way intersection."""
