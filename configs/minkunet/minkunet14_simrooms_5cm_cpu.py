# minkunet14_simrooms_10cm_cpu.py at 5 cm voxels (the thesis resolution): the row that checks the
# expected SimRooms level of a working MinkUNet. About 2.5x the cost of the 10 cm config per iteration.
_base_ = './minkunet14_simrooms_10cm_cpu.py'

model = dict(voxel_size=0.05)
