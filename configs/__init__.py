"""Shipped YAML presets: training configs and game profiles."""
