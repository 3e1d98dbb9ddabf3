"""The ROS 2 layer: one module per node (nodes/), the codecs (codecs/), what the nodes share (node,
params, diagnostics, framesync, transport) and the launcher. No algorithms here."""
