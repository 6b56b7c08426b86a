"""models/lidar2d."""
