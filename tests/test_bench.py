"""The benchmark runner on tiny cases built in code, with fake pipelines."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from semlayer import bench, registry
from semlayer.data.cases import CaseConfig, make_case, write_case
from semlayer.data.normalize import ReferenceIcon, ReferencePart
from semlayer.data.sources import SetInfo
from semlayer.types import AmodalPart, VectorPath, VisiblePart

BIG = "M100 100L300 100L300 300L100 300Z"
SMALL = "M250 250L400 250L400 400L250 400Z"


def _icon(name: str, *ds: str) -> ReferenceIcon:
    parts = tuple(ReferencePart(d=d, fill="#ff0000", element=i) for i, d in enumerate(ds))
    return ReferenceIcon(set="toy", name=name, view_box=(0, 0, 512, 512), parts=parts, info=SetInfo(prefix="toy", license="MIT"))


def _write_cases(root: Path) -> list[Path]:
    """Two cases: a big square under a small one (one hidden part), and a lone square."""
    config = CaseConfig(padding=0.0, min_occluded_parts=0)
    folders = []
    for icon in (_icon("pair", BIG, SMALL), _icon("single", BIG)):
        case = make_case(icon, stroke_width=6.0, config=config, split="dev")
        assert not isinstance(case, str), case
        folders.append(write_case(case, root))
    return folders


@dataclass
class FakeIcon:
    svg: str
    timings: dict = field(default_factory=lambda: {"segment": 0.25, "total": 0.5})

    def to_svg(self) -> str:
        return self.svg


def test_bench_scores_a_perfect_fake_pipeline_and_lists_failures(tmp_path, monkeypatch):
    cases = tmp_path / "cases"
    _write_cases(cases)
    seen_backends = []

    def fake_decompose(path, *, config):
        seen_backends.append((config.segment.backend, config.complete.backend))
        folder = Path(path).parent
        if folder.name.startswith("toy--single") and (config.segment.backend, config.complete.backend) == ("classical", "none"):
            raise RuntimeError("boom")
        return FakeIcon((folder / "gt.svg").read_text())

    monkeypatch.setattr("semlayer.pipeline.decompose", fake_decompose)
    out = tmp_path / "out"
    code = bench.main([str(cases), "--out", str(out), "--baselines", "--jobs", "1", "-q", "--gallery", "2"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    methods = [r["method"] for r in results["runs"]]
    assert methods == ["semlayer", "no completion", "convex hull", "faces between strokes"]
    assert sorted(set(seen_backends)) == [
        ("classical", "classical"), ("classical", "convex"), ("classical", "none"), ("faces", "none")
    ]
    main = results["runs"][0]
    assert main["summary"]["failed"] == 0
    pair = next(c for c in main["cases"] if c["case"].startswith("toy--pair"))
    # The ground truth scored against itself.
    assert (pair["seg_miou"], pair["seg_pq"], pair["full_miou"], pair["occ_miou"]) == (1.0, 1.0, 1.0, 1.0)
    assert (pair["occ_cd"], pair["order_acc"]) == (0.0, 1.0)
    assert (pair["n_full"], pair["n_occ"], pair["n_pairs"]) == (1, 1, 1)
    assert pair["fidelity"] > 0.98
    assert main["summary"]["seconds_median"] is not None
    assert main["summary"]["stage_seconds_median"] == {"segment": 0.25, "total": 0.5}
    # The failure is counted, listed and scored as an empty prediction.
    nocomp = results["runs"][1]
    assert nocomp["summary"]["failed"] == 1
    failed = next(c for c in nocomp["cases"] if not c["ok"])
    assert failed["error"] == "RuntimeError: boom"
    assert (failed["seg_miou"], failed["seg_pq"], failed["fidelity"]) == (0.0, 0.0, 0.0)
    assert nocomp["summary"]["seg_miou"] == pytest.approx(0.5)
    # One case scores 1 and the other 0: the interval of their mean spans both.
    assert nocomp["summary"]["seg_miou_ci95"] == [0.0, 1.0]
    assert main["summary"]["seg_miou_ci95"] == [1.0, 1.0]
    md = (out / "results.md").read_text()
    assert "| no completion | svg | all | 2 | 0.0-100.0 |" in md
    assert "| no completion | svg | 2 | 1 | 50.0 |" in md
    assert "Failures: 1" in md and "RuntimeError: boom" in md
    assert (out / "gallery" / "worst-01.png").is_file()
    assert (out / "predictions" / "semlayer-svg").is_dir()


def test_bench_rejects_a_folder_without_cases(tmp_path):
    assert bench.main([str(tmp_path), "--out", str(tmp_path / "o"), "-q"]) == 2
    broken = tmp_path / "c" / "x"
    broken.mkdir(parents=True)
    (broken / "gt.svg").write_text("<svg/>")
    assert bench.main([str(tmp_path / "c"), "--out", str(tmp_path / "o"), "-q"]) == 2


# A fake pipeline through the real orchestrator: all ink is one part, its outline is the ink's
# bounding box shrunk by half the stroke width (exact for a lone axis-aligned square).


class InkSegmenter:
    def segment(self, drawing):
        return [VisiblePart(id=0, mask=drawing.ink.copy(), kind="closed")]


class SameCompleter:
    def complete(self, drawing, parts):
        return [AmodalPart(id=p.id, visible=p.mask, amodal=p.mask, fragments=(p.id,)) for p in parts]


class BoxVectorizer:
    def __init__(self, **_):
        pass

    def vectorize(self, drawing, part):
        rows = np.flatnonzero(part.amodal.any(axis=1))
        cols = np.flatnonzero(part.amodal.any(axis=0))
        h = drawing.stroke_width / 2
        x0, x1 = cols[0] + h, cols[-1] + 1 - h
        y0, y1 = rows[0] + h, rows[-1] + 1 - h
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        segs = []
        for (ax, ay), (bx, by) in zip(corners, corners[1:]):
            segs.append([(ax, ay), (ax + (bx - ax) / 3, ay + (by - ay) / 3),
                         (ax + 2 * (bx - ax) / 3, ay + 2 * (by - ay) / 3), (bx, by)])
        pts = drawing.canvas.to_user(np.array(segs, dtype=float).reshape(-1, 2)).reshape(-1, 4, 2)
        return VectorPath(subpaths=(pts,), closed=True)


@pytest.fixture
def fake_backends():
    names = {"segment": "test-ink", "complete": "test-same", "vectorize": "test-box"}
    registry.register("segment", "test-ink", lambda **kw: InkSegmenter())
    registry.register("complete", "test-same", lambda **kw: SameCompleter())
    registry.register("vectorize", "test-box", BoxVectorizer)
    yield names
    for stage, name in names.items():  # leave the registry as the other tests expect it
        registry._REGISTRIES[stage].pop(name, None)


def test_bench_runs_registered_fake_backends_through_the_pipeline(tmp_path, fake_backends):
    cases = tmp_path / "cases"
    _write_cases(cases)
    out = tmp_path / "out"
    code = bench.main([
        str(cases), "--out", str(out), "--jobs", "1", "-q", "--gallery", "0", "--oracle-stroke-width",
        "--backend", "segment=test-ink", "--backend", "complete=test-same", "--backend", "vectorize=test-box",
        "--input", "both",
    ])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert [(r["method"], r["input"]) for r in results["runs"]] == [
        ("semlayer (segment=test-ink, complete=test-same, vectorize=test-box)", "svg"),
        ("semlayer (segment=test-ink, complete=test-same, vectorize=test-box)", "png"),
    ]
    for run in results["runs"]:
        assert run["summary"]["failed"] == 0
        single = next(c for c in run["cases"] if c["case"].startswith("toy--single"))
        # (to the pixel: the drawing's canvas is the box round its ink, not the case's grid)
        assert single["seg_miou"] == pytest.approx(1.0, abs=1e-3) and single["full_miou"] == pytest.approx(1.0, abs=1e-3)
        assert single["fidelity"] > 0.98
        pair = next(c for c in run["cases"] if c["case"].startswith("toy--pair"))
        # One predicted part (the box around both squares) for two GT parts: the PQ has one
        # false negative at best, and the order has no matched pair.
        assert pair["n_pred"] == 1 and pair["pq_fn"] >= 1 and pair["order_acc"] is None
        assert set(single["timings"]) >= {"segment", "complete", "vectorize", "total"}


def test_bench_refuses_an_unknown_option_before_running(tmp_path, capsys):
    dev = Path(__file__).resolve().parents[1] / "benchmarks" / "dev"
    out = tmp_path / "o"
    assert bench.main([str(dev), "--out", str(out), "-q", "--option", "complete.bogus=1"]) == 2
    assert "the complete backend 'classical' has no option 'bogus'" in capsys.readouterr().err
    assert bench.main([str(dev), "--out", str(out), "-q", "--jobs", "-1"]) == 2
    assert "--jobs: must be 0 (one per core) or more" in capsys.readouterr().err
    assert not out.exists()
    out.write_text("a file")
    assert bench.main([str(dev), "--out", str(out / "sub"), "-q", "--limit", "1"]) == 2
    assert f"{out} is a file" in capsys.readouterr().err


def test_bootstrap_interval_holds_the_mean_and_narrows_with_more_cases():
    rng = np.random.default_rng(3)
    few = rng.uniform(0.8, 1.0, size=20)
    many = rng.uniform(0.8, 1.0, size=500)
    lo, hi = bench.bootstrap_interval(few)
    assert lo < few.mean() < hi
    lo2, hi2 = bench.bootstrap_interval(many)
    assert lo2 < many.mean() < hi2
    # The width of a mean's interval falls as one over the square root of the cases.
    assert (hi2 - lo2) < 0.4 * (hi - lo)
    # The normal approximation: about 2 x 1.96 standard errors wide.
    se = many.std(ddof=1) / np.sqrt(many.size)
    assert (hi2 - lo2) == pytest.approx(2 * 1.96 * se, rel=0.15)
    # Reproducible, and missing values are left out.
    assert bench.bootstrap_interval(list(few) + [None]) == (lo, hi)
    assert bench.bootstrap_interval([0.7, 0.7, 0.7]) == (pytest.approx(0.7), pytest.approx(0.7))
    assert bench.bootstrap_interval([]) is None
    assert bench.bootstrap_interval([None]) is None
    with pytest.raises(ValueError, match="level"):
        bench.bootstrap_interval(few, level=1.5)


def test_bench_workers_started_by_spawn_score_as_one_process_does(tmp_path, monkeypatch):
    # Windows has no fork: the pool then spawns its workers, which import everything anew.
    import multiprocessing as mp

    from semlayer import parallel

    cases = tmp_path / "cases"
    _write_cases(cases)
    scores = []
    for jobs in ("1", "2"):
        if jobs == "2":
            monkeypatch.setattr(mp, "get_all_start_methods", lambda: ["spawn"])
            assert parallel.pool_context().get_start_method() == "spawn"
        out = tmp_path / f"out{jobs}"
        assert bench.main([str(cases), "--out", str(out), "--jobs", jobs, "-q", "--gallery", "0"]) == 0
        runs = json.loads((out / "results.json").read_text())["runs"]
        scores.append([(c["case"], c["seg_miou"], c["fidelity"]) for run in runs for c in run["cases"]])
    assert scores[0] == scores[1] and len(scores[0]) == 2


def test_bench_runs_where_skia_cannot_load(tmp_path):
    """No system OpenGL: the cases' masks, the pipeline, the scores and the gallery without skia."""
    import subprocess
    import sys

    cases = tmp_path / "cases"
    _write_cases(cases)
    block = "import sys; sys.modules['skia'] = None; from semlayer.cli import main; sys.exit(main())"
    run = subprocess.run(
        [sys.executable, "-c", block, "bench", str(cases), "--out", str(tmp_path / "out"), "--jobs", "1", "-q"],
        capture_output=True, text=True, timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "internal error" not in run.stderr
    runs = json.loads((tmp_path / "out" / "results.json").read_text())["runs"]
    assert all(c["ok"] for c in runs[0]["cases"]) and len(runs[0]["cases"]) == 2
    assert min(c["seg_miou"] for c in runs[0]["cases"]) > 0.9


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the fake crash reaches the workers by fork")
def test_a_worker_that_dies_fails_its_case_and_the_bench_goes_on(tmp_path, monkeypatch):
    """multiprocessing's Pool waited for ever for a case whose worker died."""
    import signal

    cases = tmp_path / "cases"
    _write_cases(cases)
    import semlayer.pipeline

    real = semlayer.pipeline.decompose

    def dies_on_pair(source, *, config):
        if Path(source).parent.name.startswith("toy--pair"):
            os.kill(os.getpid(), signal.SIGKILL)
        return real(source, config=config)

    monkeypatch.setattr(semlayer.pipeline, "decompose", dies_on_pair)
    out = tmp_path / "out"
    assert bench.main([str(cases), "--out", str(out), "--jobs", "2", "-q", "--gallery", "0"]) == 0
    (run,) = json.loads((out / "results.json").read_text())["runs"]
    by_case = {c["case"].split("--")[1]: c for c in run["cases"]}
    assert not by_case["pair"]["ok"] and by_case["pair"]["error"] == bench.WORKER_DIED
    assert by_case["pair"]["seg_miou"] == 0.0
    assert by_case["single"]["ok"] and by_case["single"]["seg_miou"] > 0.9
