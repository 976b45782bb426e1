"""The segmentation and completion dataset builders, fetch, and the ``semlayer data`` CLI."""

from __future__ import annotations

import json
import stat
import sys
import tarfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from semlayer.data.catalog import CatalogEntry
from semlayer.data.cli import main as data_main
from semlayer.data.completion import CompletionConfig, build_completion, parse_width_range
from semlayer.data.fetch import fetch_sets
from semlayer.data.normalize import ReferenceIcon, ReferencePart
from semlayer.data.palette import PALETTE
from semlayer.data.segmentation import DEFAULT_CAPTION, build_segmentation
from semlayer.data.sources import SetInfo
from semlayer.errors import InputError


def ref_icon(name: str, *ds: str) -> ReferenceIcon:
    parts = tuple(ReferencePart(d=d, fill="#000000", element=i) for i, d in enumerate(ds))
    return ReferenceIcon(set="toy", name=name, view_box=(0, 0, 64, 64), parts=parts, info=SetInfo(prefix="toy"))


def entry(icon: ReferenceIcon, rank: float = 0.0) -> CatalogEntry:
    return CatalogEntry(icon=icon, stem=icon.name, family=icon.name, geometry=icon.name, split="train", rank=rank)


ENTRIES = [
    entry(ref_icon("a", "M8 8H40V40H8Z", "M30 30H56V56H30Z")),
    entry(ref_icon("b", "M4 20H60V44H4Z", "M24 4H40V60H24Z"), 0.5),
    entry(ref_icon("c", "M10 10H54V54H10Z", "M20 20H44V44H20Z"), 0.7),
]


def test_segmentation_dataset_format(tmp_path):
    summary = build_segmentation(ENTRIES[:2], tmp_path, stroke_widths=[6, 14], jobs=1)
    assert summary["rows"] == 2
    rows = [json.loads(line) for line in (tmp_path / "index.jsonl").read_text().splitlines()]
    assert rows[0] == {"source": "source/toy--a--sw6.png", "target": "target/toy--a--sw6.png", "caption": DEFAULT_CAPTION}
    assert rows[1]["source"] == "source/toy--b--sw14.png"
    src = Image.open(tmp_path / rows[0]["source"])
    tgt = Image.open(tmp_path / rows[0]["target"])
    assert (src.mode, src.size, tgt.mode, tgt.size) == ("RGB", (512, 512), "RGB", (512, 512))
    t = np.asarray(tgt)
    assert {tuple(c) for c in t.reshape(-1, 3)} == {(255, 255, 255), PALETTE[0], PALETTE[1]}
    # The view box 0..64 maps to 16..496 (scale 7.5): user (20, 20) is part 0, (50, 50) part 1.
    assert tuple(t[166, 166]) == PALETTE[0] and tuple(t[391, 391]) == PALETTE[1]
    assert np.asarray(src)[166, 166].tolist() == [255, 255, 255]
    assert json.loads((tmp_path / "meta.json").read_text())["stroke_widths"] == [6, 14]


def _completion(out: Path, count: int, **kw) -> dict:
    config = CompletionConfig(size=64, stroke_width=(2.0, 3.0), min_visible_px=40, min_fragment_px=8,
                              shard_size=4, max_attempts=200, **kw)
    return build_completion(ENTRIES, out, count=count, seed=7, config=config, jobs=1, progress=False)


def test_completion_dataset_format_and_masks(tmp_path):
    summary = _completion(tmp_path, 8, fragment_share=0.5)
    assert summary["rows"] == 8 and summary["shards"] == 2 and summary["complete"]
    rows = [json.loads(line) for line in (tmp_path / "index.jsonl").read_text().splitlines()]
    assert len(rows) == 8
    assert set(rows[0]) == {"occluded", "visible", "whole", "object", "occluder", "fragment", "n_fragments", "hidden_fraction"}
    for r in rows:
        occ = Image.open(tmp_path / r["occluded"])
        vis = Image.open(tmp_path / r["visible"])
        whole = Image.open(tmp_path / r["whole"])
        assert (occ.mode, vis.mode, whole.mode) == ("RGB", "L", "L")
        assert occ.size == vis.size == whole.size == (64, 64)
        v, w = np.asarray(vis), np.asarray(whole)
        assert set(np.unique(v)) <= {0, 255} and set(np.unique(w)) <= {0, 255}
        assert not ((v == 255) & (w == 0)).any()  # visible within the whole object
        assert 0.1 <= r["hidden_fraction"] <= 0.7
        assert r["object"].split("#")[0] != r["occluder"].split("#")[0]
        assert 0 <= r["fragment"] < r["n_fragments"]
    # Rows of one multi-fragment sample share the composite and the target; their visible
    # masks are disjoint and together the visible part of the object.
    multi = [r for r in rows if r["n_fragments"] > 1]
    assert multi, "fragment_share=0.5 should give multi-fragment samples"
    group = [r for r in rows if r["occluded"] == multi[0]["occluded"]]
    assert len(group) == multi[0]["n_fragments"] and len({r["whole"] for r in group}) == 1
    masks = [np.asarray(Image.open(tmp_path / r["visible"])) > 0 for r in group]
    assert sum(m.astype(int) for m in masks).max() == 1
    whole = np.asarray(Image.open(tmp_path / group[0]["whole"])) > 0
    hidden = 1 - sum(m.sum() for m in masks) / whole.sum()
    assert hidden == pytest.approx(group[0]["hidden_fraction"], abs=1e-3)


def test_completion_is_deterministic_and_resumable(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _completion(a, 8)
    # b: build the first shard only, then "resume" to the full count with the same options
    # (a run killed after shard 0, as far as the files tell).
    _completion(b, 8)
    (b / "shards" / "shard-0001.jsonl").unlink()
    summary = _completion(b, 8)
    assert (summary["shards_built"], summary["shards_reused"]) == (1, 1)
    assert (a / "index.jsonl").read_text() == (b / "index.jsonl").read_text()
    for line in (a / "index.jsonl").read_text().splitlines():
        r = json.loads(line)
        for key in ("occluded", "visible", "whole"):
            assert (a / r[key]).read_bytes() == (b / r[key]).read_bytes()
    with pytest.raises(ValueError, match="other options"):
        build_completion(ENTRIES, b, count=8, seed=8, config=CompletionConfig(size=64, shard_size=4), jobs=1, progress=False)


def test_parse_width_range():
    assert parse_width_range("5") == (5.0, 5.0)
    assert parse_width_range("3:7") == (3.0, 7.0)
    with pytest.raises(ValueError):
        parse_width_range("7:3")


RECTS = '<path fill="#f00" d="M0 0h10v10H0"/><path fill="#0f0" d="M5 5h10v10H5"/>' \
        '<path fill="#00f" d="M20 20h8v8h-8"/><path fill="#ff0" d="M14 3h12v12H14z"/>'


def _icons_json(root: Path) -> Path:
    icons = {}
    for i in range(12):  # distinct geometry per icon (x offset), so none is a duplicate
        icons[f"icon{i}"] = {"body": RECTS.replace("M20 20h8v8h-8", f"M{18 + i / 4:g} 20h8v8h-8")}
    pkg = root / "toyset" / "package"
    pkg.mkdir(parents=True)
    (pkg / "icons.json").write_text(json.dumps({"prefix": "toyset", "width": 32, "height": 32, "icons": icons}))
    (pkg / "info.json").write_text(json.dumps({"author": {"name": "Me"}, "license": {"spdx": "MIT"}}))
    return pkg / "icons.json"


def test_data_cli_cases_and_segmentation(tmp_path, capsys):
    from semlayer.data.catalog import load_catalog

    _icons_json(tmp_path / "icons")
    entries = load_catalog(tmp_path / "icons", cache_dir=None, jobs=1)
    split = max(("dev", "tune", "train"), key=lambda s: sum(e.split == s for e in entries))
    n = sum(e.split == split for e in entries)
    out = tmp_path / "cases"
    args = ["cases", "--source", str(tmp_path / "icons"), "--norm-cache", "", "--jobs", "1", "--split", split,
            "--out", str(out), "--sets", f"toyset={min(n, 2)}", "--stroke-widths", "4,8", "--min-occluded", "0"]
    assert data_main(args) == 0
    listing = json.loads((out / "cases.json").read_text())["cases"]
    assert [c["stroke_width"] for c in listing] == [4.0, 8.0][: min(n, 2)]
    assert data_main(["segmentation", "--source", str(tmp_path / "icons"), "--norm-cache", "", "--jobs", "1",
                      "--split", split, "--out", str(tmp_path / "seg"), "--limit", "1"]) == 0
    assert len((tmp_path / "seg" / "index.jsonl").read_text().splitlines()) == 1
    assert data_main(["cases", "--source", str(tmp_path / "nothing"), "--split", "dev", "--out", str(out),
                      "--sets", "toyset=1"]) == 2
    assert "no such file" in capsys.readouterr().err
    # Evaluation cases come from the reserved sets only.
    assert data_main(["cases", "--source", str(tmp_path / "icons"), "--norm-cache", "", "--jobs", "1",
                      "--split", "eval", "--out", str(tmp_path / "ev"), "--sets", "toyset=1"]) == 2
    assert "development set" in capsys.readouterr().err
    assert not (tmp_path / "ev").exists()


def test_data_builders_run_where_skia_cannot_load(tmp_path):
    """No system OpenGL: cases, segmentation and completion data drawn by resvg; the cases'
    SVG files (exact booleans) are the same as with skia, their bitmaps all but the same."""
    import subprocess

    from semlayer.data.catalog import load_catalog

    _icons_json(tmp_path / "icons")
    entries = load_catalog(tmp_path / "icons", cache_dir=None, jobs=1)
    split = max(("dev", "tune", "train"), key=lambda s: sum(e.split == s for e in entries))
    block = "import sys; sys.modules['skia'] = None; from semlayer.cli import main; sys.exit(main())"
    common = ["--source", str(tmp_path / "icons"), "--norm-cache", "", "--jobs", "1", "--split", split]
    cases = ["cases", *common, "--sets", "toyset=2", "--stroke-widths", "4,8", "--min-occluded", "0", "--variants"]
    for runner, out in ((["-m", "semlayer.cli"], "skia"), (["-c", block], "resvg")):
        for cmd in (cases + ["--out", str(tmp_path / out / "cases")],
                    ["segmentation", *common, "--limit", "1", "--out", str(tmp_path / out / "seg")],
                    ["completion", *common, "--count", "3", "--no-progress", "--out", str(tmp_path / out / "comp")]):
            run = subprocess.run([sys.executable, *runner, "data", *cmd], capture_output=True, text=True, timeout=300)
            assert run.returncode == 0, run.stderr
            assert "error" not in run.stderr
    folders = sorted(p.name for p in (tmp_path / "skia" / "cases").iterdir() if p.is_dir())
    assert folders and folders == sorted(p.name for p in (tmp_path / "resvg" / "cases").iterdir() if p.is_dir())
    for name in folders:
        for f in ("gt.svg", "input.svg", "silhouette.svg", "knockout.svg"):
            assert (tmp_path / "skia" / "cases" / name / f).read_bytes() == (tmp_path / "resvg" / "cases" / name / f).read_bytes()
    pngs = sorted((tmp_path / "skia").rglob("*.png"))
    assert len(pngs) >= 2 + 2 + 3 * 3
    for a in pngs:
        b = tmp_path / "resvg" / a.relative_to(tmp_path / "skia")
        ink_a = np.asarray(Image.open(a).convert("L")) < 128
        ink_b = np.asarray(Image.open(b).convert("L")) < 128
        assert ink_a.shape == ink_b.shape
        assert (ink_a != ink_b).mean() < 0.01, a


@pytest.mark.skipif(sys.platform == "win32", reason="shell script stands in for npm")
def test_fetch_runs_npm_pack_and_unpacks(tmp_path):
    # A stand-in npm: `npm pack PKG --pack-destination DIR --json` writes DIR/<name>.tgz.
    src = tmp_path / "src" / "package"
    src.mkdir(parents=True)
    (src / "icons.json").write_text(json.dumps({"prefix": "toyset", "icons": {}}))
    tgz = tmp_path / "iconify-json-toyset-1.0.0.tgz"
    with tarfile.open(tgz, "w:gz") as tar:
        tar.add(src, arcname="package")
    npm = tmp_path / "npm"
    npm.write_text(f'#!/bin/sh\necho "$@" >> {tmp_path}/calls\ncp {tgz} "$4"/\n'
                   'echo \'[{"filename": "iconify-json-toyset-1.0.0.tgz"}]\'\n')
    npm.chmod(npm.stat().st_mode | stat.S_IEXEC)
    cache = tmp_path / "cache"
    got = fetch_sets(["toyset"], cache, npm=str(npm))
    assert got == {"toyset": cache / "toyset" / "package" / "icons.json"} and got["toyset"].is_file()
    assert (tmp_path / "calls").read_text().split()[:2] == ["pack", "@iconify-json/toyset"]
    fetch_sets(["toyset"], cache, npm=str(npm))  # already there: npm not called again
    assert len((tmp_path / "calls").read_text().splitlines()) == 1
    with pytest.raises(ValueError, match="reserved"):
        fetch_sets(["openmoji"], cache, npm=str(npm))
    with pytest.raises(ValueError, match="development set"):  # evaluation fetches reserved sets only
        fetch_sets(["toyset"], cache, npm=str(npm), evaluation=True)


@pytest.mark.skipif(sys.platform == "win32", reason="shell script stands in for npm")
def test_fetch_names_a_set_npm_does_not_have(tmp_path, capsys):
    npm = tmp_path / "npm"
    npm.write_text("#!/bin/sh\necho 'npm error code E404' >&2\necho 'npm error 404 Not Found' >&2\nexit 1\n")
    npm.chmod(npm.stat().st_mode | stat.S_IEXEC)
    with pytest.raises(InputError, match="no icon set 'nonesuch' on npm: @iconify-json/nonesuch does not exist"):
        fetch_sets(["nonesuch"], tmp_path / "cache", npm=str(npm))
    offline = tmp_path / "npm-offline"
    offline.write_text("#!/bin/sh\necho 'npm error code ENOTFOUND' >&2\necho 'npm error network' >&2\nexit 1\n")
    offline.chmod(offline.stat().st_mode | stat.S_IEXEC)
    with pytest.raises(RuntimeError, match=r"failed: npm error code ENOTFOUND \| npm error network$"):
        fetch_sets(["twemoji"], tmp_path / "cache", npm=str(offline))


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="the fake crash reaches the workers by fork")
def test_an_icon_whose_worker_dies_is_rejected_and_the_set_is_read(tmp_path, monkeypatch):
    """multiprocessing's Pool waited for ever for an icon whose worker died."""
    import os
    import signal

    import semlayer.data.catalog as catalog

    _icons_json(tmp_path / "icons")
    real = catalog.normalize_icon

    def dies_on_icon7(icon, *, config):
        if icon.name == "icon7":
            os.kill(os.getpid(), signal.SIGKILL)
        return real(icon, config=config)

    monkeypatch.setattr(catalog, "normalize_icon", dies_on_icon7)
    monkeypatch.setattr(catalog, "run_parallel", _at_least_16(catalog.run_parallel))
    results = catalog.normalize_source(tmp_path / "icons", cache_dir=None, jobs=2)
    by_name = {r.name: r for r in results}
    assert len(by_name) == 12
    assert isinstance(by_name["icon7"], catalog.Rejected) and by_name["icon7"].reason == catalog.WORKER_DIED
    assert sum(isinstance(r, catalog.Rejected) for r in results) == 1


def _at_least_16(run_parallel):
    """``run_parallel`` with its items repeated to 16 or more (fewer run in this process)."""

    def run(fn, items, **kw):
        k = -(-16 // max(1, len(items)))
        return run_parallel(fn, list(items) * k, **kw)[: len(items)]

    return run


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="the fake crash reaches the workers by fork")
def test_a_completion_shard_whose_worker_dies_is_an_error_and_a_rerun_resumes(tmp_path, monkeypatch):
    import os
    import signal

    import semlayer.data.completion as completion

    real = completion.make_sample

    def dies_in_shard_1(rng, *, want_fragments):
        if sys._getframe(1).f_locals.get("index") == 1:
            os.kill(os.getpid(), signal.SIGKILL)
        return real(rng, want_fragments=want_fragments)

    config = CompletionConfig(size=64, stroke_width=(2.0, 3.0), min_visible_px=40, min_fragment_px=8,
                              shard_size=4, max_attempts=200)
    monkeypatch.setattr(completion, "make_sample", dies_in_shard_1)
    with pytest.raises(RuntimeError, match="shard 1 died .* run the same command again to resume"):
        build_completion(ENTRIES, tmp_path, count=12, seed=7, config=config, jobs=2, progress=False)
    monkeypatch.setattr(completion, "make_sample", real)
    summary = build_completion(ENTRIES, tmp_path, count=12, seed=7, config=config, jobs=2, progress=False)
    assert summary["complete"] and summary["rows"] == 12
    # shard 1, and any shard the broken pool had not finished, built now; the rest reused
    assert summary["shards_built"] >= 1 and summary["shards_reused"] >= 1
    assert summary["shards_built"] + summary["shards_reused"] == 3
