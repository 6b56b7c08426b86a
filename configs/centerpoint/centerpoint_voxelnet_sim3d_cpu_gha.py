# centerpoint_voxelnet_sim3d_cpu.py + the CPU-sized GHA block at the end of the sparse encoder (thesis 7.4.2).
_base_ = ['./centerpoint_voxelnet_sim3d_cpu.py', '../_base_/attention/centerpoint_cpu_gha.py']
