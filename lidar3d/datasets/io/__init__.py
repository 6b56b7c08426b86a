"""Readers for the on-disk point formats (.bin, .pcd incl. binary_compressed, .ply) and their errors."""
from .bin_reader import read_points_bin, write_points_bin  # noqa: F401
from .errors import DataFormatError  # noqa: F401
from .pcd_reader import pcd_points, read_pcd, write_pcd  # noqa: F401
from .ply_reader import read_ply_vertices, write_ply_vertices  # noqa: F401
