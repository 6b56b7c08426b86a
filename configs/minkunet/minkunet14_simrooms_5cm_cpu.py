# minkunet14_simrooms_10cm_cpu.py at 5 cm voxels (the thesis resolution): the row that checks the
# expected SimRooms level of a working MinkUNet. It trains in about 1.6x the time of the 10 cm config
# (42 against 27 min for 1500 iterations, one thread beside another run).
_base_ = './minkunet14_simrooms_10cm_cpu.py'

model = dict(voxel_size=0.05)
