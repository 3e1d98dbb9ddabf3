"""Perception (paper III-A input): the sensor rig (front camera FOV / surround), track memory, eq. 1 graph features."""
