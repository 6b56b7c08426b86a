"""nuScenes relational tables (``<root>/<version>/*.json``) with the token indices a loader needs.

A light reader (plain json, no devkit): every table as ``{token: record}``, plus the reverse maps
``sample -> {channel: keyframe sample_data token}`` and ``sample -> [annotation tokens]``.
"""
from __future__ import annotations

import json
import os
from typing import Dict, List

from .io.errors import DataFormatError, require_file

TABLES = ("category", "attribute", "instance", "sensor", "calibrated_sensor", "ego_pose", "log", "scene",
          "sample", "sample_data", "sample_annotation")

# nuScenes general categories -> the 10 detection classes (the benchmark's published mapping)
CATEGORY_TO_DETECTION = {
    "vehicle.car": "car", "vehicle.truck": "truck", "vehicle.construction": "construction_vehicle",
    "vehicle.bus.bendy": "bus", "vehicle.bus.rigid": "bus", "vehicle.trailer": "trailer",
    "movable_object.barrier": "barrier", "vehicle.motorcycle": "motorcycle", "vehicle.bicycle": "bicycle",
    "human.pedestrian.adult": "pedestrian", "human.pedestrian.child": "pedestrian",
    "human.pedestrian.construction_worker": "pedestrian", "human.pedestrian.police_officer": "pedestrian",
    "movable_object.trafficcone": "traffic_cone"}


class NuScenesTables:
    """Load the tables of ``root/version`` and index them by token."""

    def __init__(self, root: str, version: str):
        self.root, self.version = root, version
        folder = os.path.join(root, version)
        if not os.path.isdir(folder):
            raise DataFormatError(folder, "nuScenes table folder not found (expected <root>/<version>/*.json)")
        self.tables: Dict[str, Dict[str, dict]] = {}
        for name in TABLES:
            path = os.path.join(folder, f"{name}.json")
            require_file(path)
            try:
                with open(path) as f:
                    records = json.load(f)
            except json.JSONDecodeError as err:
                raise DataFormatError(path, f"invalid JSON: {err.msg}", line=err.lineno) from None
            try:
                self.tables[name] = {r["token"]: r for r in records}
            except (TypeError, KeyError):
                raise DataFormatError(path, "expected a list of records with a 'token'") from None
        self.sample_data_of: Dict[str, Dict[str, str]] = {t: {} for t in self.tables["sample"]}
        for sd in self.tables["sample_data"].values():
            if sd.get("is_key_frame"):
                channel = self.channel(sd)
                self.sample_data_of[sd["sample_token"]][channel] = sd["token"]
        self.anns_of: Dict[str, List[str]] = {t: [] for t in self.tables["sample"]}
        for ann in self.tables["sample_annotation"].values():
            self.anns_of[ann["sample_token"]].append(ann["token"])

    def get(self, table: str, token: str) -> dict:
        try:
            return self.tables[table][token]
        except KeyError:
            raise DataFormatError(os.path.join(self.root, self.version, f"{table}.json"),
                                  f"token {token!r} not found") from None

    def channel(self, sample_data: dict) -> str:
        cs = self.get("calibrated_sensor", sample_data["calibrated_sensor_token"])
        return self.get("sensor", cs["sensor_token"])["channel"]

    def scene_samples(self, scene_token: str) -> List[str]:
        """Sample tokens of a scene in time order (following ``next``)."""
        out, tok = [], self.get("scene", scene_token)["first_sample_token"]
        while tok:
            out.append(tok)
            tok = self.get("sample", tok)["next"]
        return out

    def category_name(self, ann: dict) -> str:
        inst = self.get("instance", ann["instance_token"])
        return self.get("category", inst["category_token"])["name"]
