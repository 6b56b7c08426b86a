"""The point-ops benchmark times FPS, ball query and kNN on the rooms of each case it is given."""
import pytest
from _benchmark_args import load, parse

point_ops = load("point_ops")


def test_point_ops_times_each_op_of_the_chosen_case():
    rows = point_ops.run(parse(point_ops, ["--repeat", "1", "--cases", "pointnet2_cpu"]))["rows"]
    assert [r["op"] for r in rows] == ["fps", "ball_query", "knn"]
    assert all(r["ms"] > 0 and r["rooms"] == 4 and r["points"] == 8192 for r in rows)


def test_point_ops_rejects_an_unknown_case():
    with pytest.raises(KeyError, match="unknown cases"):
        point_ops.run(parse(point_ops, ["--cases", "nope"]))
