"""2D-laser person detectors: per-scan latency on CPU (cutout, network, SPAAM, post-processing, end to end).

Streaming, batch 1, ``--threads`` torch / onnxruntime threads, random weights unless ``--rt-checkpoint``
is given (the real-time preset's trained weights make post-processing timings realistic: a random
network votes "person" everywhere). Scans are Sim2DLaser scans (DROW preset: 450 beams; JRDB preset:
1091 beams). Effective GFLOP/s = network FLOPs / network time. ``sgemm`` is a 1024^3 matmul, the
machine's reference. The accuracy of the trained detectors is ``tools/benchmark.py zoo --families sim2d``.
"""
from __future__ import annotations

import os

import torch

from benchmarks.common import markdown_table, median_time, sgemm_gflops, write_section

VARIANTS = {
    "DROW T=1 (thesis)": ("configs/lidar2d/drow_t1_sim2d.py", []),
    "DR-SPAAM (thesis)": ("configs/lidar2d/dr_spaam_sim2d.py", []),
    "DR-SPAAM half width, M=48": ("configs/lidar2d/dr_spaam_sim2d.py",
                                  ["model.channels=((32,32,64),(64,64,128),(128,128,256),(128,64))",
                                   "model.cutout.num_points=48"]),
    "dr_spaam_rt": ("configs/lidar2d/dr_spaam_rt_sim2d.py", []),
    "dr_spaam_rt + stride 2": ("configs/lidar2d/dr_spaam_rt_sim2d.py", ["model.stride=2"]),
}


def add_arguments(p):
    p.add_argument("--repeat", type=int, default=7)
    p.add_argument("--variants", nargs="+", default=list(VARIANTS), help=f"subset of {list(VARIANTS)}")
    p.add_argument("--no-onnx", action="store_true", help="skip the onnxruntime rows")
    p.add_argument("--rt-checkpoint", help="trained weights for the dr_spaam_rt rows")


def _scans(preset: str, n: int = 4):
    from lidar3d.datasets.synthetic.sim2d_laser import Sim2DLaser
    ds = Sim2DLaser(preset=preset, split="test", num_samples=n, seq_len=n, num_scans=1, seed=0)
    samples = [ds[i] for i in range(n)]
    return [torch.from_numpy(s["scans"][-1]) for s in samples], torch.from_numpy(samples[0]["scan_angles"])


def _model(cfg_path: str, options, checkpoint=None):
    from lidar3d.apis import Detector
    return Detector.from_config(cfg_path, checkpoint, cfg_options=list(options), device="cpu").model.eval()


def _time_variant(name, model, scans, angles, repeat, onnx: bool):
    from lidar3d.export.onnx_lidar2d import Lidar2DNetwork, export_lidar2d_onnx, make_session
    from lidar3d.apis import Detector

    idx = model.centre_index(angles)[None]
    scan = scans[0][None]
    ranges = scan[:, idx[0]]
    circular = model.is_circular(angles, idx)
    row = dict(model=name, beams=int(angles.numel()), centres=int(idx.shape[1]))
    flops = model.flops_per_scan(angles)
    row["GFLOP"] = sum(flops.values()) / 1e9
    with torch.no_grad():
        row["cutout ms"] = 1e3 * median_time(lambda: model.cutouts(scan, angles, idx, ranges), repeat)
        net = Lidar2DNetwork(model, circular).eval()
        is_spaam = hasattr(model, "spaam")
        if is_spaam:
            cut = model.cutouts(scan, angles, idx, ranges)[0]
            feat = model.net.stage_a(cut)[None]
            inputs = (cut, feat[0].clone(), torch.zeros(1))
        else:
            window = model._window(scan[:, None])
            t = window.shape[1]
            cut = model.cutouts(window, angles, idx[:, None].expand(-1, t, -1), ranges[:, None].expand(-1, t, -1))[0]
            inputs = (cut,)
        t_net = median_time(lambda: net(*inputs), repeat)
        row["network ms"] = 1e3 * t_net
        row["GFLOP/s"] = row["GFLOP"] / t_net
        if is_spaam:
            template = [model.spaam(feat, None, circular)[1]]

            def spaam_step():   # a streaming step: the template is the one SPAAM returned last
                template[0] = model.spaam(feat, template[0], circular)[1]
            t_spaam = median_time(spaam_step, repeat)
            row["SPAAM ms"] = 1e3 * t_spaam
            row["SPAAM %"] = 100 * t_spaam / t_net
        out, _ = model.step(scan, angles, idx, None)
        row["post ms"] = 1e3 * median_time(lambda: model.detections(out, ranges, angles[idx[0]][None]), repeat)
        det = Detector(model, scan_angles=angles.numpy())
        k = iter(range(10 ** 9))
        row["end-to-end ms"] = 1e3 * median_time(lambda: det(scans[next(k) % len(scans)].numpy()), repeat, warmup=2)
        row["FPS"] = 1e3 / row["end-to-end ms"]
        if onnx:
            import tempfile
            path = os.path.join(tempfile.mkdtemp(prefix="bench_l2d_"), "net.onnx")
            export_lidar2d_onnx(model, path, circular=circular)
            sess = make_session(path, torch.get_num_threads())
            feeds = {i.name: x.numpy() for i, x in zip(sess.get_inputs(), inputs)}
            t_ort = median_time(lambda: sess.run(None, feeds), repeat)
            row["ORT network ms"] = 1e3 * t_ort
            det_ort = Detector(model, scan_angles=angles.numpy(), backend="onnxruntime", onnx_path=path)
            row["ORT end-to-end ms"] = 1e3 * median_time(lambda: det_ort(scans[next(k) % len(scans)].numpy()),
                                                         repeat, warmup=2)
            row["ORT FPS"] = 1e3 / row["ORT end-to-end ms"]
    return row


def run(args):
    rows = []
    data = {p: _scans(p) for p in ("drow", "jrdb")}
    for name in args.variants:
        cfg_path, options = VARIANTS[name]
        ckpt = args.rt_checkpoint if name.startswith("dr_spaam_rt") else None
        model = _model(cfg_path, options, ckpt)
        for preset in ("drow", "jrdb"):
            scans, angles = data[preset]
            rows.append(_time_variant(name, model, scans, angles, args.repeat, not args.no_onnx))
    gemm = sgemm_gflops(args.repeat)
    cols = ["model", "beams", "centres", "GFLOP", "cutout ms", "network ms", "GFLOP/s", "SPAAM ms", "SPAAM %",
            "post ms", "end-to-end ms", "FPS", "ORT network ms", "ORT end-to-end ms", "ORT FPS"]
    body = (f"Streaming, batch 1, {torch.get_num_threads()} threads; sgemm 1024^3 on this machine: "
            f"{gemm:.0f} GFLOP/s. Weights: random"
            + (f" (dr_spaam_rt rows: {args.rt_checkpoint})" if args.rt_checkpoint else "") + ".\n\n"
            + markdown_table(rows, [c for c in cols if any(c in r for r in rows)]))
    if not args.no_write:
        cmd = (f"python tools/benchmark.py lidar2d --threads {torch.get_num_threads()} --repeat {args.repeat}"
               + (f" --rt-checkpoint {args.rt_checkpoint}" if args.rt_checkpoint else "")
               + ("" if args.variants == list(VARIANTS) else " --variants " + " ".join(repr(v) for v in args.variants))
               + (" --no-onnx" if args.no_onnx else ""))
        write_section("2D laser detectors: CPU latency", body, cmd)
    return dict(sgemm_gflops=gemm, rows=rows)
