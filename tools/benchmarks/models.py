"""MinkUNet18/34 with no / local / GHA attention: parameters, forward latency, fwd+bwd memory on a 5 cm
ScanNet-sized room (a SimRooms scene of ~50k-100k voxels).

Memory is what autograd saves for backward during one training-mode forward (unique storages, via
``saved_tensors_hooks``), plus the CUDA allocator peak of forward + backward when run on a GPU.
"""
from __future__ import annotations

import time

import torch

from benchmarks.common import SavedTensorBytes, markdown_table, median_time, sync, write_section

ATTENTION = {
    "none": None,
    "local": "Local",
    "gha": "GHA",
}


def add_arguments(parser):
    parser.add_argument("--depths", default="18,34", help="MinkUNet depths (comma separated)")
    parser.add_argument("--attention", default="none,local,gha", help="subset of none,local,gha")
    parser.add_argument("--points", type=int, default=200000, help="points sampled in the room")
    parser.add_argument("--scene", type=int, default=1, help="SimRooms val index (150k points: ~47k voxels at 5 cm)")
    parser.add_argument("--note", default="", help="a sentence added to the docs section (e.g. machine load)")
    parser.add_argument("--voxel-size", type=float, default=0.05)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")


def _scene(args):
    from lidar3d.registry import DATASETS, build
    from lidar3d.datasets.collate import collate

    ds = build(dict(type="SimRooms", split="val", num_samples=args.scene + 1, num_points=args.points), DATASETS)
    s = ds[args.scene]
    return collate([dict(points=s["points"], pts_semantic_mask=s["pts_semantic_mask"])])


def _model(depth, attention, voxel_size):
    from lidar3d.registry import MODELS, build

    att = None
    if attention is not None:  # thesis 7.4.1 block: L = 6, c = 256, c_f = 128, 8 heads
        att = dict(type="AttentionBlock", attention=dict(type=attention), channels=256, ffn_channels=128,
                   num_layers=6, num_heads=8, pos_embed=dict(type="FourierRelative"))
    return build(dict(type="Segmentor", num_classes=20, in_channels=6, voxel_size=voxel_size,
                      backbone=dict(type="MinkUNet", depth=depth, attention=att, attention_stride=2),
                      head=dict(type="SegHead")), MODELS)


def run(args):
    from lidar3d.datasets.collate import move_to
    from lidar3d.sparse import downsample_coords

    device = torch.device(args.device)
    batch = move_to(_scene(args), device)
    rows = []
    for depth in [int(d) for d in args.depths.split(",")]:
        for name in args.attention.split(","):
            torch.manual_seed(0)
            model = _model(depth, ATTENTION[name], args.voxel_size).to(device)
            coords, _, _ = model.voxelize(batch["points"], 1)
            tokens = downsample_coords(coords, 2)[0].shape[0]
            model.eval()

            def forward():
                with torch.no_grad():
                    model.predict(batch)

            latency = median_time(forward, repeat=args.repeat, warmup=1, device=device)
            model.train()
            if device.type == "cuda":
                torch.cuda.reset_peak_memory_stats(device)
                base = torch.cuda.memory_allocated(device)
            t0 = time.perf_counter()
            with SavedTensorBytes() as saved:
                loss = model.loss(batch)["loss_sem"]
            loss.backward()
            sync(device)
            fwd_bwd = time.perf_counter() - t0
            row = dict(model=f"MinkUNet{depth}", attention=name,
                       params_M=sum(p.numel() for p in model.parameters()) / 1e6,
                       voxels=int(coords.shape[0]), attn_tokens=tokens if name != "none" else None,
                       forward_s=latency, fwd_bwd_s=fwd_bwd, saved_MiB=saved.bytes / 2 ** 20)
            if device.type == "cuda":
                row["cuda_peak_MiB"] = (torch.cuda.max_memory_allocated(device) - base) / 2 ** 20
            rows.append(row)
            print(row, flush=True)
            del model, loss
    if not args.no_write:
        body = ("MinkUNet on one SimRooms room (val scene %d, %d points, %.0f cm voxels), batch 1, device %s. "
                "Attention: 6 layers, c = 256, c_f = 128, 8 heads, after the decoder's 2x-stride stage "
                "(`attn_tokens` voxels). `forward_s`: median eval-mode forward (predict, incl. voxelisation); "
                "`fwd_bwd_s`: one training forward + backward; `saved_MiB`: tensors autograd saves for "
                "backward.\n\n" % (args.scene, args.points, args.voxel_size * 100, device.type)
                + (args.note.strip() + "\n\n" if args.note.strip() else "") + markdown_table(rows))
        cmd = (f"python tools/benchmark.py models --depths {args.depths} --attention {args.attention} "
               f"--points {args.points} --scene {args.scene} --repeat {args.repeat} --threads {args.threads}")
        write_section("Models: MinkUNet (+ attention)", body, cmd)
    return dict(rows=rows)
