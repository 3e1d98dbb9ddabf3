"""GAT-HRL driving stack: ST-GAT prediction + hierarchical SAC/WCSAC on highway-env, as ROS 2 nodes."""
__version__ = "0.1.0"
