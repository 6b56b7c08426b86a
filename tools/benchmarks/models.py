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
    parser.add_argument("--vs-spconv", action="store_true",
                        help="time lidar3d's MinkUNet against the same U-Net built with spconv layers instead")
    parser.add_argument("--inputs", default="5:40000,2:40000,2:150000",
                        help="--vs-spconv inputs, comma-separated VOXEL_CM:POINTS")
    parser.add_argument("--block", type=int, default=2, help="--vs-spconv: timed calls per library and round")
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


def room_voxels(scene: int, points: int, voxel_size: float, device):
    """``(coords int32 [V, 4], features [V, 6])``: SimRooms val room ``scene`` of ``points`` points,
    voxelised (batch 1, mean of the points per voxel) at ``voxel_size`` metres, on ``device``."""
    from lidar3d.ops.voxelize import voxelize
    from lidar3d.registry import DATASETS, build

    ds = build(dict(type="SimRooms", split="val", num_samples=scene + 1, num_points=int(points)), DATASETS)
    pts = torch.as_tensor(ds[scene]["points"]).float()
    vox = voxelize(torch.cat([pts.new_zeros(len(pts), 1), pts], 1), [voxel_size] * 3, None)
    return vox.coords.to(device), vox.features.to(device)


def _model(depth, attention, voxel_size):
    from lidar3d.registry import MODELS, build

    att = None
    if attention is not None:  # thesis 7.4.1 block: L = 6, c = 256, c_f = 128, 8 heads
        att = dict(type="AttentionBlock", attention=dict(type=attention), channels=256, ffn_channels=128,
                   num_layers=6, num_heads=8, pos_embed=dict(type="FourierRelative"))
    return build(dict(type="Segmentor", num_classes=20, in_channels=6, voxel_size=voxel_size,
                      backbone=dict(type="MinkUNet", depth=depth, attention=att, attention_stride=2),
                      head=dict(type="SegHead")), MODELS)


STAGE_MODULES = ["stem", "stem_bn"] + [f"{m}.{i}" for i in range(4) for m in ("down", "down_bn", "enc")] \
    + [f"{m}.{i}" for i in range(4) for m in ("up", "up_bn", "dec")]


def _stage_timer(net):
    """Forward hooks summing the wall time of each module of ``STAGE_MODULES`` (eval on CPU is
    synchronous; on CUDA each hook synchronises); what they leave out is the ReLUs and concats."""
    spent, start, handles = {}, {}, []
    for name in STAGE_MODULES:
        module = net.get_submodule(name)

        def pre(m, inputs, name=name):
            sync()
            start[name] = time.perf_counter()

        def post(m, inputs, out, name=name):
            sync()
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - start[name]
        handles += [module.register_forward_pre_hook(pre), module.register_forward_hook(post)]
    return spent, handles


def _stage_rows(spent_ours, spent_sp, total_ours, total_sp):
    """Per-stage milliseconds: stem, strided convs, encoder stages, inverse convs, decoder stages,
    BN of the stem / strided / inverse convs, and the rest (ReLU, concat)."""
    groups = [("stem conv", ["stem"])] + [(f"strided conv {i + 1}", [f"down.{i}"]) for i in range(4)] \
        + [(f"encoder stage {i + 1}", [f"enc.{i}"]) for i in range(4)] \
        + [(f"inverse conv {i + 1}", [f"up.{i}"]) for i in range(4)] \
        + [(f"decoder stage {i + 1}", [f"dec.{i}"]) for i in range(4)] \
        + [("BN after stem / strided / inverse", ["stem_bn"] + [f"{m}.{i}" for i in range(4) for m in ("down_bn", "up_bn")])]
    rows = []
    for label, names in groups:
        a, b = sum(spent_ours[n] for n in names), sum(spent_sp[n] for n in names)
        rows.append(dict(part=label, ours_ms=1e3 * a, spconv_ms=1e3 * b, ratio=a / b if b else None))
    rest_a, rest_b = total_ours - sum(spent_ours.values()), total_sp - sum(spent_sp.values())
    rows.append(dict(part="ReLU + concat (rest)", ours_ms=1e3 * rest_a, spconv_ms=1e3 * rest_b,
                     ratio=rest_a / rest_b if rest_b > 0 else None))
    return rows


def write_vs_spconv(rows, stages, info, command):
    """The docs section of ``--vs-spconv``: the timing table, and the eval forward by part with one
    column per network and input (``ours / spconv ms``, ratio)."""
    cases = list(dict.fromkeys((r["model"], r["input"]) for r in stages))
    parts = list(dict.fromkeys(r["part"] for r in stages))
    cell = {(r["model"], r["input"], r["part"]): r for r in stages}
    pivot = []
    for part in parts:
        row = dict(part=part)
        for model, inp in cases:
            r = cell[(model, inp, part)]
            ratio = f" ({r['ratio']:.2f})" if r["ratio"] is not None else ""
            row[f"{model.replace('MinkUNet', 'MU')} {inp}"] = f"{r['ours_ms']:.0f} / {r['spconv_ms']:.0f}{ratio}"
        pivot.append(row)
    body = (f"lidar3d `MinkUNet(depth)` against the same U-Net written with spconv {info['version']} layers "
            f"(`tools/benchmarks/spconv_unet.py`: same modules and parameter count), device {info['device']}, "
            f"{info['threads']} threads, batch 1, SimRooms val scene {info['scene']} voxelised at each size. "
            "`eval`: no-grad forward; `train`: forward + backward of a feature loss; each builds every kernel "
            f"map in the call, as a real step does. Medians of {info['repeat']} rounds x {info['block']} calls, "
            "the libraries alternating in blocks (one untimed call per block); ratio = ours / spconv (< 1 is "
            "faster).\n\n" + markdown_table(rows)
            + "\nEval forward by part, `ours / spconv` ms (ratio), MU = MinkUNet: one forward per library with "
              "per-module hooks, after the timed calls; a stage includes its blocks' convs, BN and ReLU:\n\n"
            + markdown_table(pivot))
    threads = "" if info["threads"] == 2 else f", {info['threads']} thread{'s' if info['threads'] > 1 else ''}"
    write_section("Whole networks: MinkUNet vs spconv" + threads, body, command)


def _vs_spconv(args):
    """lidar3d MinkUNet vs the same U-Net on spconv: eval forward and train step, side by side."""
    import importlib.metadata
    import sys
    from benchmarks.sparse import _spconv
    from benchmarks.spconv_unet import build_spconv_unet
    from lidar3d.models.backbones.minkunet import DEPTHS, MinkUNet
    from lidar3d.sparse import SparseTensor

    spconv = _spconv()     # the spconv.pytorch module
    if spconv is None:
        raise RuntimeError("models --vs-spconv needs spconv: pip install -r requirements/bench.txt")
    device = torch.device(args.device)
    inputs = [tuple(float(v) for v in item.split(":")) for item in args.inputs.split(",")]
    rooms = {inp: room_voxels(args.scene, int(inp[1]), inp[0] / 100, device) for inp in inputs}
    rows, stages = [], []
    for depth in [int(d) for d in args.depths.split(",")]:
        for voxel_cm, points in inputs:
            coords, feats = rooms[(voxel_cm, points)]
            torch.manual_seed(0)
            ours = MinkUNet(in_channels=feats.shape[1], depth=depth).to(device)
            ref = build_spconv_unet(spconv, feats.shape[1], DEPTHS[depth], ours.planes).to(device)
            params = sum(p.numel() for p in ours.parameters())
            assert params == sum(p.numel() for p in ref.parameters()), "the two U-Nets differ"
            ind = coords[:, [0, 3, 2, 1]].contiguous()
            shape = (coords[:, 1:].max(0).values + 1).tolist()[::-1]

            def make(lib):
                if lib == "ours":
                    return SparseTensor(feats, coords)
                return spconv.SparseConvTensor(feats, ind, shape, 1)

            def call(lib, train):
                net = ours if lib == "ours" else ref
                net.train(train)
                if train:
                    net(make(lib)).features.square().mean().backward()
                    return
                with torch.no_grad():
                    net(make(lib))
            row = dict(model=f"MinkUNet{depth}", voxel_cm=voxel_cm, points=int(points), voxels=len(coords),
                       params_M=params / 1e6)
            for case, train in (("eval", False), ("train", True)):
                times = {"ours": [], "spconv": []}
                for r in range(args.repeat):
                    for lib in (("ours", "spconv") if r % 2 == 0 else ("spconv", "ours")):
                        call(lib, train)           # untimed: the other library's OpenMP workers settle
                        times[lib] += [median_time(lambda: call(lib, train), repeat=1, warmup=0, device=device)
                                       for _ in range(args.block)]
                med = {k: sorted(v)[len(v) // 2] for k, v in times.items()}
                row[f"{case}_ours_ms"], row[f"{case}_spconv_ms"] = 1e3 * med["ours"], 1e3 * med["spconv"]
                row[f"{case}_ratio"] = med["ours"] / med["spconv"]
            # eval-forward breakdown: one hooked call per library after the timed ones
            spent, total = {}, {}
            for lib, net in (("ours", ours), ("spconv", ref)):
                call(lib, False)
                spent[lib], handles = _stage_timer(net)
                t0 = time.perf_counter()
                call(lib, False)
                sync()
                total[lib] = time.perf_counter() - t0
                for h in handles:
                    h.remove()
            for srow in _stage_rows(spent["ours"], spent["spconv"], total["ours"], total["spconv"]):
                stages.append(dict(model=row["model"], input=f"{voxel_cm:g} cm, {int(points) // 1000}k", **srow))
            rows.append(row)
            print(rows[-1], flush=True)
    if not args.no_write:
        write_vs_spconv(rows, stages, dict(version=importlib.metadata.version("spconv"), device=device.type,
                                           threads=torch.get_num_threads(), scene=args.scene, repeat=args.repeat,
                                           block=args.block),
                        "python tools/benchmark.py models " + " ".join(sys.argv[2:]))
    return dict(rows=rows, stages=stages)


def run(args):
    if args.vs_spconv:
        return _vs_spconv(args)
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
