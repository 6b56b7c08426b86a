"""models/voxel_encoders: points -> voxel features (MeanVFE, VFE), the first stage of VoxelNet."""
from . import voxel_encoder  # noqa: F401  (registers MeanVFE, VFE)
