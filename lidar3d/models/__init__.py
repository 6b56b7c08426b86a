"""Models: backbones, necks, heads, detectors, losses and the 2D-laser sub-zoo.

Importing this package imports every module that registers a part.
"""
from . import voxel_encoders, backbones, necks, heads, detectors, losses, lidar2d  # noqa: F401
from .fuse_conv_bn import fuse_conv_bn  # noqa: F401
