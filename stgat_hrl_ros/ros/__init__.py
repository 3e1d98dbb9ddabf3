"""Thin rclpy adapters: one module per node, one codec, the launcher. No algorithms here."""
