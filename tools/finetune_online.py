#!/usr/bin/env python
"""Online fine-tuning of a 2D-laser person detector on pseudo-labels (thesis 5.5.4).

    python tools/finetune_online.py CONFIG [--checkpoint PRETRAINED.pth] [--lr 5e-5] [--batch-size 8] \
        [--buffer-size 256] [--no-replay] [--eval-every K] [--max-frames N] [--out history.json]

Streams ``train_dataloader.dataset`` in order (a ``PseudoLabelDataset`` there is unwrapped: the labels
are made on the fly from the camera, as a robot would), pseudo-labels each frame, keeps a replay buffer
so batches mix scenes, runs one small update (eq. 5.2's split when the model uses mixup) per
``--update-every`` labelled frames, and logs the distance AP on ``val_dataloader`` every K updates.
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from lidar3d.utils import strict_json  # noqa: E402


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="Online pseudo-label fine-tuning of a 2D-laser detector.")
    p.add_argument("config")
    p.add_argument("--checkpoint", help="pretrained weights (default: the config's load_from, else random)")
    p.add_argument("--lr", type=float, default=5e-5)
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--buffer-size", type=int, default=256)
    p.add_argument("--no-replay", action="store_true", help="batches of the last frames only (in-sequence)")
    p.add_argument("--update-every", type=int, default=1, help="labelled frames per update")
    p.add_argument("--eval-every", type=int, default=10, help="updates between held-out evaluations")
    p.add_argument("--max-frames", type=int, help="stream only the first N frames")
    p.add_argument("--max-eval-frames", type=int, help="evaluate on the first N held-out frames")
    p.add_argument("--source", default="detections", choices=["detections", "annotations"])
    p.add_argument("--device")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", help="write the AP history as JSON here")
    p.add_argument("--cfg-options", nargs="+", default=[], metavar="KEY=VALUE")
    return p.parse_args(argv)


def main(argv=None):
    args = parse_args(argv)
    import torch
    from lidar3d.config import Config
    from lidar3d.datasets.collate import collate, move_to
    from lidar3d.registry import DATASETS, METRICS, MODELS, build
    from lidar3d.selfsup.online import DROP_KEYS, OnlineFinetuner

    torch.manual_seed(args.seed)
    cfg = Config.fromfile(args.config)
    cfg.merge_from_dotlist(args.cfg_options)
    plain = lambda v: v.to_dict() if hasattr(v, "to_dict") else dict(v)  # noqa: E731
    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    model = build(plain(cfg.model), MODELS).to(device)
    ckpt = args.checkpoint or cfg.get("load_from")
    if ckpt:
        from lidar3d.engine.checkpoint import load_model_weights
        load_model_weights(model, ckpt, strict=True)
    stream_cfg = plain(cfg.train_dataloader["dataset"])
    pseudo = {}
    if stream_cfg.get("type") == "PseudoLabelDataset":
        pseudo = dict(stream_cfg.get("pseudo_label") or {})
        stream_cfg = plain(stream_cfg["dataset"])
    stream = build(stream_cfg, DATASETS)
    heldout = build(plain(cfg.val_dataloader["dataset"]), DATASETS)
    n_eval = len(heldout) if args.max_eval_frames is None else min(args.max_eval_frames, len(heldout))
    held = []
    for i in range(n_eval):
        s = heldout[i]
        held.append({k: v for k, v in s.items() if k not in DROP_KEYS})
    metric_cfg = plain(cfg.get("val_evaluator") or dict(type="DistanceAP", radii=(0.3, 0.5)))

    def evaluate(m):
        metric = build(dict(metric_cfg), METRICS)
        with torch.no_grad():
            for i in range(0, len(held), 8):
                batch = collate(held[i:i + 8])
                metric.process(m.predict(move_to(batch, device)), batch)
        return metric.compute(metric.results)

    opt = torch.optim.Adam(model.parameters(), lr=args.lr)
    tuner = OnlineFinetuner(model, opt, batch_size=args.batch_size, buffer_size=args.buffer_size,
                            replay=not args.no_replay, update_every=args.update_every, eval_every=args.eval_every,
                            evaluate=evaluate, source=args.source, pseudo_label=pseudo, seed=args.seed,
                            device=device)
    n = len(stream) if args.max_frames is None else min(args.max_frames, len(stream))
    for i in range(n):
        tuner.observe(stream[i])
    if not tuner.history or tuner.history[-1]["updates"] != tuner.updates:
        tuner._log_eval()
    out = dict(history=tuner.history, updates=tuner.updates, frames=tuner.frames, labelled=tuner.labelled,
               replay=not args.no_replay, lr=args.lr, batch_size=args.batch_size, losses=tuner.losses)
    for h in tuner.history:
        print(strict_json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in h.items()}))
    if args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        with open(args.out, "w") as f:
            strict_json.dump(out, f, indent=1)
    return out


if __name__ == "__main__":
    main()
