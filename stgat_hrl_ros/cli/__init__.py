"""In-process command-line tools (no ROS needed): `stgat-hrl <subcommand>`."""
