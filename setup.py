from setuptools import find_packages, setup

setup(
    name="lidar3d",
    version="0.1.0",
    description="A pure-PyTorch model zoo for LiDAR point clouds: sparse voxel UNets, PointNet++, "
                "CenterPoint, 3DETR, GHA attention, and 2D-laser person detectors (DROW, DR-SPAAM).",
    packages=find_packages(include=["lidar3d", "lidar3d.*"]),
    python_requires=">=3.9",
    install_requires=["torch>=2.1", "numpy", "pyyaml", "scipy", "tqdm"],
    extras_require={
        "nuscenes": ["nuscenes-devkit"],   # the official nuScenes detection metric (mAP, NDS)
        "export": ["onnx", "onnxruntime"],  # ONNX export and inference of deployable detectors
        "viz": ["matplotlib"],             # BEV / plot PNGs
        "tensorboard": ["tensorboard"],    # optional TensorBoard logging (LoggerHook(tensorboard=True))
        "dev": ["pytest", "shapely", "matplotlib", "onnx", "onnxruntime"],
    },
)
