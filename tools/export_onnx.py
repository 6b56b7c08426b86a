#!/usr/bin/env python
"""Export a 2D-laser detector's network (DROW / DR-SPAAM) to ONNX and check it against PyTorch.

    python tools/export_onnx.py CONFIG CKPT --out model.onnx [--beams 450] [--circular] [--no-check]

Inputs/outputs of the graph are described in ``lidar3d/export/onnx_lidar2d.py`` (cutouts in; for
DR-SPAAM the template is an explicit state input and output). The check streams a few random scans
through PyTorch and onnxruntime and prints the largest output difference (must be < 1e-4).
"""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config")
    p.add_argument("checkpoint", help="weights, or 'none' for a randomly initialised network")
    p.add_argument("--out", required=True)
    p.add_argument("--beams", type=int, default=450, help="scan length used for the check (N is dynamic)")
    p.add_argument("--circular", action="store_true", help="360 deg sensor: the SPAAM window wraps around")
    p.add_argument("--opset", type=int, default=17)
    p.add_argument("--no-check", action="store_true")
    args = p.parse_args(argv)

    import torch
    from lidar3d.export.onnx_lidar2d import OnnxStreamer, export_lidar2d_onnx
    from lidar3d.apis import Detector

    ckpt = None if args.checkpoint.lower() == "none" else args.checkpoint
    model = Detector.from_config(args.config, ckpt, device="cpu").model
    export_lidar2d_onnx(model, args.out, circular=args.circular, opset=args.opset)
    print(f"wrote {args.out}")
    if args.no_check:
        return
    if args.circular:
        angles = torch.arange(args.beams) * (2 * math.pi / args.beams) - math.pi
    else:
        angles = torch.linspace(-math.radians(112.25), math.radians(112.25), args.beams)
    idx = model.centre_index(angles)[None]
    streamer = OnnxStreamer(model, None if args.circular else args.out)
    state, worst = None, 0.0
    g = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for _ in range(5):
            scan = 0.5 + 8 * torch.rand(1, args.beams, generator=g)
            ref, state = model.step(scan, angles, idx, state)
            out = streamer.step(scan, angles, idx)
            worst = max(worst, *(float((out[k] - ref[k]).abs().max()) for k in ("cls_logits", "offsets")))
    print(f"max |onnxruntime - pytorch| over 5 streamed scans: {worst:.2e}")
    if worst > 1e-4:
        raise SystemExit("ONNX outputs differ from PyTorch by more than 1e-4")


if __name__ == "__main__":
    main()
