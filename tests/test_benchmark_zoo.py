"""The zoo benchmark's bookkeeping: every row's config builds, records and tables say what the runs gave."""
import json
import os
import sys

import pytest

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.join(REPO, "tools"))
from benchmarks import zoo  # noqa: E402

sys.path.pop(0)


@pytest.mark.parametrize("family,row", [(f, r) for f, fam in zoo.FAMILIES.items() for r in fam.rows],
                         ids=lambda x: x if isinstance(x, str) else x.name)
def test_every_row_config_loads_with_its_overrides(family, row):
    from lidar3d.config import Config

    cfg = Config.fromfile(os.path.join(REPO, row.config))
    cfg.merge_from_dotlist(["seed=3", *row.overrides, *zoo.FAMILIES[family].test_overrides])
    assert cfg.seed == 3
    tc = cfg.train_cfg
    assert not tc.get("by_epoch", True) and int(tc["max_iters"]) > 0, "zoo rows are iteration-based"


def test_row_ids_are_unique_within_the_work_root():
    ids = [r.id for fam in zoo.FAMILIES.values() for r in fam.rows]
    assert len(ids) == len(set(ids))


def _ev(val, test):
    return dict(val=val, test=test, iterations=100, wall_seconds=120.0, params=2_000_000)


def test_records_and_table_mean_and_spread_over_seeds():
    fam = zoo.Family(title="t", rows=[zoo.Row("a", "configs/x/a.py", label="A"), zoo.Row("b", "configs/x/b.py")],
                     metrics=("m", "n"), scale=100.0)
    records = []
    for seed, m in ((0, 0.50), (1, 0.60), (2, 0.70)):
        records += zoo.records_for("fam", fam, fam.rows[0], seed, _ev({"m": m, "n": 0.1}, {"m": m + 0.1, "n": None}))
    assert len(records) == 3 * 4 and {r["split"] for r in records} == {"val", "test"}
    assert all(r["iterations"] == 100 and r["config"] == "configs/x/a.py" for r in records)
    table = zoo.family_table("fam", fam, records)
    lines = table.strip().splitlines()
    assert len(lines) == 3, "row b has no records and is left out"
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[0] == "A" and cells[2] == "3" and cells[3] == "2.00" and cells[5] == "2"
    assert cells[6] == "60.0 ± 10.0"               # val m
    assert cells[8] == "70.0 ± 10.0"               # test m
    assert cells[9] == ""                          # test n: no finite value
    assert cells[10] == "60.0, 70.0, 80.0"         # test m per seed


def test_mean_std_skips_missing_and_nan():
    assert zoo._mean_std([0.5, None, float("nan")]) == "0.5"
    assert zoo._mean_std([]) == ""
    assert zoo._mean_std([1.0, 3.0]) == "2.0 ± 1.4"


@pytest.fixture
def docs(tmp_path, monkeypatch):
    """A repository root in tmp_path whose docs/model_zoo.md has an old Results section."""
    docs = tmp_path / "docs"
    docs.mkdir()
    (docs / "model_zoo.md").write_text("# Zoo\n\n## Results\n\nold table\n\n## After\n\nkept\n")
    monkeypatch.setattr(zoo, "REPO", str(tmp_path))
    monkeypatch.setattr(zoo, "IMG", str(docs / "img"))
    return docs


def test_results_section_keeps_every_family_with_records(tmp_path, docs):
    records = []
    for fam_name in ("minkunet", "pointnet2"):
        fam = zoo.FAMILIES[fam_name]
        records += zoo.records_for(fam_name, fam, fam.rows[0], 0, _ev({"mIoU": 0.8, "acc": 0.9}, {"mIoU": 0.7, "acc": 0.9}))
    zoo.write_results({"minkunet": zoo.FAMILIES["minkunet"]}, records, {})
    text = (docs / "model_zoo.md").read_text()
    assert "old table" not in text and "## After\n\nkept" in text
    assert "### " + zoo.FAMILIES["minkunet"].title in text
    assert "### " + zoo.FAMILIES["pointnet2"].title in text, "a family not run this time keeps its table"
    assert "--families pointnet2 --seeds 0" in text
    missing = text.split("### Families without a finished run")[1].split("## After")[0]
    assert zoo.FAMILIES["centerpoint_jrdb"].title in missing and zoo.FAMILIES["minkunet"].title not in missing


def test_records_carry_the_commit_the_run_started_at(tmp_path):
    work = tmp_path / "run"
    work.mkdir()
    (work / "zoo_train_commit.txt").write_text("abc1234\n")
    assert zoo.train_commit(str(work)) == "abc1234"
    fam = zoo.FAMILIES["minkunet"]
    recs = zoo.records_for("minkunet", fam, fam.rows[0], 0, _ev({"mIoU": 0.8}, {"mIoU": 0.7}), zoo.train_commit(str(work)))
    assert {r["commit"] for r in recs} == {"abc1234"}
    assert zoo.train_commit(str(tmp_path / "no_record")) == zoo._commit()
    assert zoo.train_commit(str(tmp_path / "no_record"), known="old5678") == "old5678", \
        "a run without the file keeps the commit of its earlier records when collected again"


def test_val_gain_over_the_last_fifth_reads_the_log(tmp_path):
    log = [dict(mode="train", iter=100, loss=1.0)] + [dict(mode="val", iter=i, mIoU=v) for i, v in
                                                       ((300, 0.5), (600, 0.70), (720, 0.74), (800, 0.75), (900, 0.76))]
    (tmp_path / "log.jsonl").write_text("\n".join(json.dumps(r) for r in log) + "\n")
    assert abs(zoo.val_gain_last_fifth(zoo._read_log(str(tmp_path)), "mIoU") - (0.76 - 0.74)) < 1e-12   # 720 <= 4/5 * 900
    assert zoo.val_gain_last_fifth(zoo._read_log(str(tmp_path)), "acc") is None
    fam = zoo.FAMILIES["minkunet"]
    ev = dict(val={"mIoU": 0.76, "acc": 0.9}, test={"mIoU": 0.75, "acc": 0.9}, iterations=900, wall_seconds=1.0,
              params=10)
    recs = zoo.records_for("minkunet", fam, fam.rows[0], 0, ev, "abc", gain=0.02)
    carry = [r for r in recs if "val_gain_last_fifth" in r]
    assert len(carry) == 1 and carry[0]["split"] == "val" and carry[0]["metric"] == "mIoU"
    assert zoo.family_table("minkunet", fam, recs).splitlines()[2].rstrip(" |").endswith("2.0")


def test_train_seconds_is_robust_to_pauses_and_resumes(tmp_path):
    times = {25: 1.0, 50: 1.1, 75: 30.0, 100: 0.9}            # one interval stood paused
    log = [dict(mode="train", iter=i, time=t) for i, t in times.items()]
    log += [dict(mode="val", iter=100, mIoU=0.5), dict(mode="train", iter=75, time=1.0),   # resumed at 50
            dict(mode="train", iter=100, time=1.0)]
    (tmp_path / "log.jsonl").write_text("\n".join(json.dumps(r) for r in log) + "\n")
    # re-logged intervals win: times 1.0, 1.1, 1.0, 1.0 -> median 1.0 per iteration, 100 iterations
    assert zoo.train_seconds(zoo._read_log(str(tmp_path))) == pytest.approx(100.0)
    assert zoo.train_seconds(zoo._read_log(str(tmp_path / "none"))) == 0.0


def test_train_child_gets_the_threads_and_the_family_environment(tmp_path, monkeypatch):
    seen, real_run = {}, zoo.subprocess.run

    def fake_run(cmd, **kwargs):
        if not any(str(c).endswith("train.py") for c in cmd):
            return real_run(cmd, **kwargs)       # the commit lookup
        seen.update(cmd=cmd, env=kwargs["env"])

    monkeypatch.setattr(zoo.subprocess, "run", fake_run)
    monkeypatch.setenv("OMP_NUM_THREADS", "7")
    row = zoo.Row("a", "configs/x/a.py", ("train_cfg.max_iters=3",))
    zoo.train(row, 2, str(tmp_path / "w"), threads=2, extra_env={"MALLOC_TOP_PAD_": "1024"})
    assert seen["env"]["OMP_NUM_THREADS"] == "2" and seen["env"]["MKL_NUM_THREADS"] == "2"
    assert seen["env"]["MALLOC_TOP_PAD_"] == "1024"
    assert seen["cmd"][-3:] == ["--cfg-options", "seed=2", "train_cfg.max_iters=3"]
    zoo.train(row, 2, str(tmp_path / "w"))
    assert seen["env"]["OMP_NUM_THREADS"] == "1" and "MALLOC_TOP_PAD_" not in seen["env"]
    zoo.train(row, 2, str(tmp_path / "w"))
    assert zoo.train_threads_of(str(tmp_path / "w")) == [2, 1], "each start is recorded, repeats folded"
    assert zoo.train_threads_of(str(tmp_path / "never_trained")) == []


def test_runs_trained_with_other_threads_are_named_under_the_table(docs):
    fam = zoo.FAMILIES["3detr"]
    full, m = fam.rows[0], [r for r in fam.rows if r.name == "m"][0]
    ev = _ev({k: 0.3 for k in fam.metrics}, {k: 0.2 for k in fam.metrics})
    records = zoo.records_for("3detr", fam, full, 0, ev)                        # no record: the family's threads
    records += zoo.records_for("3detr", fam, full, 1, ev, threads=[2])
    records += zoo.records_for("3detr", fam, m, 1, ev, threads=[1])
    records += zoo.records_for("3detr", fam, m, 2, ev, threads=[2, 1])
    assert all(r["train_threads"] == [1] for r in records if r["row"] == "m" and r["seed"] == 1)
    assert all("train_threads" not in r for r in records if r["row"] == "full" and r["seed"] == 0)
    assert zoo.other_thread_runs("3detr", fam, records) == \
        "3DETR-m seed 1 with 1 torch thread; 3DETR-m seed 2 with 2, then 1 torch threads"
    zoo.write_results({}, records, {})
    text = (docs / "model_zoo.md").read_text()
    assert "trained with other thread counts, so their `train min` is not comparable: 3DETR-m seed 1 with 1 " \
           "torch thread;" in text
    assert zoo.other_thread_runs("3detr", fam, [r for r in records if r["row"] == "full"]) == "", \
        "runs at the family's threads, recorded or not, are not named"


def test_a_family_trained_otherwise_says_so_in_its_command(tmp_path, docs):
    fam = zoo.FAMILIES["3detr"]
    assert fam.train_env, "3DETR trains with glibc malloc keeping freed memory"
    records = zoo.records_for("3detr", fam, fam.rows[0], 0, _ev({m: 0.3 for m in fam.metrics}, {m: 0.2 for m in fam.metrics}))
    records += zoo.records_for("pointnet2", zoo.FAMILIES["pointnet2"], zoo.FAMILIES["pointnet2"].rows[0], 0,
                               _ev({"mIoU": 0.8, "acc": 0.9}, {"mIoU": 0.7, "acc": 0.9}))
    zoo.write_results({}, records, {})
    text = (docs / "model_zoo.md").read_text()
    detr, pn2 = text.split("### " + fam.title)[1], text.split("### " + fam.title)[0]
    assert "--families 3detr --seeds 0 --jobs 1 --train-threads 2`" in detr
    assert "(2 torch threads, each run alone on the machine (`--jobs 1 --train-threads 2`), in the environment " \
           "`MALLOC_MMAP_THRESHOLD_=" in detr
    assert "--train-threads" not in pn2 and "one torch thread, two runs at a time" in pn2


def test_a_run_trains_with_its_familys_threads_unless_told_otherwise(tmp_path, monkeypatch):
    import argparse

    threads = []
    monkeypatch.setattr(zoo, "train", lambda row, seed, work, n, env: threads.append((row.name, n, bool(env))))
    monkeypatch.setattr(zoo, "finished", lambda work, row: False)
    parser = argparse.ArgumentParser()
    zoo.add_arguments(parser)
    for argv, want in (([], 2), (["--train-threads", "1"], 1)):
        threads.clear()
        args = parser.parse_args(["--families", "3detr", "--rows", "full", "--seeds", "0",
                                  "--work-root", str(tmp_path), *argv])
        args.no_write = True
        assert zoo.run(args) == {"3detr/full/s0": "not finished"}
        assert threads == [("full", want, True)]
    assert zoo.FAMILIES["minkunet"].train_threads == 1


@pytest.mark.parametrize("code,stops", [(130, True), (143, True), (1, False)])
def test_a_training_stopped_by_a_signal_ends_the_command_and_starts_no_further_run(tmp_path, monkeypatch, code, stops):
    import argparse
    import subprocess

    started = []

    def train(row, seed, work, n, env):
        started.append(seed)
        raise subprocess.CalledProcessError(code, ["train.py"])

    monkeypatch.setattr(zoo, "train", train)
    monkeypatch.setattr(zoo, "finished", lambda work, row: False)
    parser = argparse.ArgumentParser()
    zoo.add_arguments(parser)
    args = parser.parse_args(["--families", "3detr", "--rows", "full", "--seeds", "0,1", "--jobs", "1",
                              "--work-root", str(tmp_path)])
    args.no_write = True
    if stops:   # tools/train.py saved latest.pth and exited 128 + signal number
        with pytest.raises(SystemExit, match="same command resumes"):
            zoo.run(args)
        assert started == [0], "the second seed must not start after a stop"
    else:       # a failed training is an error, not a stop
        with pytest.raises(subprocess.CalledProcessError):
            zoo.run(args)


def test_a_curve_keeps_the_relogged_iteration_and_drops_non_finite_values():
    log = [dict(mode="train", iter=25, loss=2.0), dict(mode="train", iter=50, loss=1.0),
           dict(mode="val", iter=50, mIoU=0.123456), dict(mode="train", iter=50, loss=0.5),   # resumed at 25
           dict(mode="train", iter=75, loss=float("nan")), dict(mode="val", iter=75, mIoU=0.5, acc=0.9)]
    curve = zoo.curve_of(log, "mIoU")
    assert curve == dict(train=[[25, 2.0], [50, 0.5]], val=[[50, 0.1235], [75, 0.5]])
    assert zoo.curve_of(log, "acc")["val"] == [[75, 0.9]]


def test_curves_are_stored_one_run_per_line(tmp_path, monkeypatch):
    monkeypatch.setattr(zoo, "CURVES", str(tmp_path / "results" / "zoo_curves.json"))
    assert zoo._load_curves() == {}
    curves = {zoo.run_key("minkunet", "none", 1): dict(train=[[25, 1.0]], val=[]),
              zoo.run_key("minkunet", "gha", 0): dict(train=[[25, 2.0]], val=[[25, 0.5]])}
    zoo._save_curves(curves)
    assert zoo._load_curves() == curves
    lines = (tmp_path / "results" / "zoo_curves.json").read_text().splitlines()
    assert len(lines) == 4 and lines[1].startswith('"minkunet/gha/s0": ') and lines[2].startswith('"minkunet/none/s1"')


def test_the_plot_is_drawn_from_stored_curves_and_never_loses_a_run(docs):
    fam = zoo.FAMILIES["minkunet"]
    curve = dict(train=[[25, 1.0], [50, 0.5]], val=[[50, 0.6]])
    curves = {zoo.run_key("minkunet", "none", 0): curve, zoo.run_key("minkunet", "gha", 0): curve}
    png = docs / "img" / "zoo_minkunet.png"
    assert zoo.plot_curves("minkunet", fam, curves, [("none", 0), ("gha", 0)]) == str(png)
    drawn = png.read_bytes()
    assert drawn.startswith(b"\x89PNG")
    png.write_bytes(b"earlier plot")
    assert zoo.plot_curves("minkunet", fam, curves, [("none", 0), ("gha", 0), ("none", 1)]) is None
    assert png.read_bytes() == b"earlier plot", "a run without a stored curve keeps the earlier plot"
    png.unlink()
    assert zoo.plot_curves("minkunet", fam, curves, [("none", 0), ("none", 1)]) == str(png), \
        "without an earlier plot, the runs that have curves are drawn"


def test_rows_with_a_figure_are_drawn_apart_and_both_plots_are_shown(docs):
    fam = zoo.FAMILIES["minkunet"]
    ev = _ev({"mIoU": 0.8, "acc": 0.9}, {"mIoU": 0.7, "acc": 0.9})
    records = zoo.records_for("minkunet", fam, fam.rows[0], 0, ev)
    five = next(r for r in fam.rows if r.name == "5cm")
    records += zoo.records_for("minkunet", fam, five, 0, ev)
    (docs / "img").mkdir()
    main = docs / "img" / "zoo_minkunet.png"
    main.write_bytes(b"earlier plot")
    curves = {zoo.run_key("minkunet", "5cm", 0): dict(train=[[25, 1.0], [50, 0.5]], val=[[50, 0.6]])}
    zoo.write_results({"minkunet": fam}, records, curves)
    assert main.read_bytes() == b"earlier plot", "the 10 cm run has no stored curve"
    apart = docs / "img" / f"zoo_minkunet_{five.figure}.png"
    assert five.figure and apart.read_bytes().startswith(b"\x89PNG")
    text = (docs / "model_zoo.md").read_text()
    assert "](img/zoo_minkunet.png)" in text and f"](img/zoo_minkunet_{five.figure}.png)" in text
    alt = text.split(f"](img/zoo_minkunet_{five.figure}.png)")[0].rsplit("![", 1)[1]
    local = next(r for r in fam.rows if r.name == "local")
    assert five.label in alt and local.label not in alt, "each plot's alt text names the rows it draws"
    alt = text.split("](img/zoo_minkunet.png)")[0].rsplit("![", 1)[1]
    assert local.label in alt and five.label not in alt
