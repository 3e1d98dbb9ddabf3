"""One module per node: each reads its parameters, converts messages (ros/codecs/), calls the core
stage it hosts (or, for the bridge, the simulator and the evaluation runner) and publishes."""
