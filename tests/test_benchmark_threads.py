"""The threads benchmark reads a run's time per iteration from its log.jsonl."""
import json

import pytest
from _benchmark_args import load

threads = load("threads")


def test_seconds_per_iter_is_the_logged_mean_at_the_last_iteration(tmp_path):
    records = [dict(mode="train", iter=10, time=2.0), dict(mode="val", iter=20, mIoU=0.5),
               dict(mode="train", iter=20, time=1.25)]
    (tmp_path / "log.jsonl").write_text("\n".join(json.dumps(r) for r in records) + "\n")
    assert threads._seconds_per_iter(str(tmp_path), 20) == 1.25
    with pytest.raises(RuntimeError, match="iteration 30"):
        threads._seconds_per_iter(str(tmp_path), 30)
