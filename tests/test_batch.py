"""``semlayer batch``: many icons, one bad icon does not stop the rest, outputs never
overwrite inputs, resumable runs, the summary."""

import json
import os

import pytest

import semlayer.pipeline
from semlayer.batch import collect
from semlayer.cli import main
from semlayer.errors import InputError
from tests.conftest import svg_string

CIRCLE_BEHIND_SQUARE = svg_string(
    '<circle cx="200" cy="256" r="110"/>',
    '<rect x="250" y="130" width="200" height="250"/>',
    view_box="0 0 512 512",
)
RING = svg_string('<circle cx="256" cy="256" r="150"/>', '<circle cx="256" cy="256" r="60"/>', view_box="0 0 512 512")


@pytest.fixture
def library(tmp_path):
    root = tmp_path / "icons"
    (root / "sub").mkdir(parents=True)
    (root / "a.svg").write_bytes(CIRCLE_BEHIND_SQUARE)
    (root / "sub" / "b.svg").write_bytes(RING)
    (root / "broken.svg").write_bytes(b"<svg xmlns='http://www.w3.org/2000/svg'><path d='M0 0")
    (root / "notes.txt").write_text("not an icon")
    return root


def summary_of(folder):
    return json.loads((folder / "summary.json").read_text())


def test_folder_with_a_bad_icon_writes_the_others_and_exits_2(library, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["batch", str(library), "-r", "-o", str(out), "--json"]) == 2
    err = capsys.readouterr().err
    assert "broken.svg" in err and "Traceback" not in err
    assert (out / "a.svg").is_file() and (out / "a.json").is_file()
    assert (out / "sub" / "b.svg").is_file()
    assert not list(out.glob("broken*")) and not list(out.glob(".*.tmp"))
    summary = summary_of(out)
    assert (summary["icons"], summary["ok"], summary["bad_input"], summary["errors"]) == (3, 2, 1, 0)
    items = {item["output"]: item for item in summary["items"]}
    assert items["broken.svg"]["status"] == "bad input"
    assert items["a.svg"]["parts"] == 2 and items["sub/b.svg"]["parts"] >= 1
    assert items["a.svg"]["fidelity"] > 0.95 and items["sub/b.svg"]["fidelity"] > 0.95
    assert json.loads((out / "a.json").read_text())["parts"]
    assert "<path" in (out / "a.svg").read_text()


def test_without_recursive_subfolders_are_left_out(library, tmp_path):
    out = tmp_path / "out"
    (library / "broken.svg").unlink()
    assert main(["batch", str(library), "-o", str(out), "-q"]) == 0
    assert (out / "a.svg").is_file() and not (out / "sub").exists()
    assert summary_of(out)["icons"] == 1


def test_parallel_jobs_give_the_same_files(library, tmp_path):
    (library / "broken.svg").unlink()
    one, two = tmp_path / "one", tmp_path / "two"
    assert main(["batch", str(library), "-r", "-o", str(one)]) == 0
    assert main(["batch", str(library), "-r", "-o", str(two), "--jobs", "2"]) == 0
    for name in ("a.svg", "sub/b.svg"):
        assert (one / name).read_bytes() == (two / name).read_bytes()


def test_files_as_inputs_and_a_name_clash(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    first, second = tmp_path / "a.svg", tmp_path / "x" / "a.svg"
    first.write_bytes(CIRCLE_BEHIND_SQUARE)
    second.write_bytes(RING)
    out = tmp_path / "out"
    assert main(["batch", str(first), "-o", str(out)]) == 0
    assert (out / "a.svg").is_file()
    assert main(["batch", str(first), str(second), "-o", str(tmp_path / "out2")]) == 2
    assert "would both write a.svg" in capsys.readouterr().err
    assert not (tmp_path / "out2").exists()


def test_never_overwrites_an_input(tmp_path, capsys):
    icon = tmp_path / "a.svg"
    icon.write_bytes(CIRCLE_BEHIND_SQUARE)
    assert main(["batch", str(tmp_path), "-o", str(tmp_path)]) == 2
    assert "refusing to overwrite the input file" in capsys.readouterr().err
    assert icon.read_bytes() == CIRCLE_BEHIND_SQUARE
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.svg"]


def test_output_folder_inside_the_input_folder_is_not_read_back(library, tmp_path):
    (library / "broken.svg").unlink()
    out = library / "layered"
    assert main(["batch", str(library), "-r", "-o", str(out)]) == 0
    assert main(["batch", str(library), "-r", "-o", str(out)]) == 0
    assert summary_of(out)["icons"] == 2
    assert not (out / "layered").exists()


def test_skip_existing_resumes_and_keeps_the_summary(library, tmp_path, capsys):
    (library / "broken.svg").unlink()
    out = tmp_path / "out"
    assert main(["batch", str(library), "-r", "-o", str(out)]) == 0
    (out / "sub" / "b.svg").unlink()
    stamp = os.stat(out / "a.svg").st_mtime_ns
    assert main(["batch", str(library), "-r", "-o", str(out), "--skip-existing"]) == 0
    assert "1 already done" in capsys.readouterr().err
    assert os.stat(out / "a.svg").st_mtime_ns == stamp
    assert (out / "sub" / "b.svg").is_file()
    summary = summary_of(out)
    assert (summary["icons"], summary["ok"], summary["skipped_existing"]) == (2, 2, 1)
    assert all("fidelity" in item for item in summary["items"])


def test_an_internal_error_is_reported_per_icon_and_exits_1(library, tmp_path, monkeypatch, capsys):
    (library / "broken.svg").unlink()

    def boom(*args, **kwargs):
        raise RuntimeError("backend exploded")

    monkeypatch.setattr(semlayer.pipeline, "decompose", boom)
    out = tmp_path / "out"
    assert main(["batch", str(library), "-r", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "RuntimeError: backend exploded" in err and "Traceback" not in err
    assert summary_of(out)["errors"] == 2
    assert not (out / "a.svg").exists()


@pytest.mark.parametrize(
    "args, message",
    [
        (["/no/such/icons"], "no such file or folder"),
        (["EMPTY"], "no icon files (SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO, ICNS) in"),
        (["-"], "not stdin"),
    ],
)
def test_bad_batch_inputs(tmp_path, capsys, args, message):
    (tmp_path / "empty").mkdir()
    args = [str(tmp_path / "empty") if a == "EMPTY" else a for a in args]
    assert main(["batch", *args, "-o", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_negative_jobs_is_a_usage_error(library, tmp_path, capsys):
    assert main(["batch", str(library), "-o", str(tmp_path / "out"), "--jobs", "-1"]) == 2
    assert "--jobs" in capsys.readouterr().err


def test_collect_names_outputs_by_relative_path(library):
    tasks = collect([str(library)], recursive=True)
    assert sorted(t.name for t in tasks) == ["a", "broken", "sub/b"]
    (library / "a.png").write_bytes(b"x")
    with pytest.raises(InputError, match="would both write a.svg"):
        collect([str(library)])


def test_compressed_svgs_and_other_bitmaps_are_found_and_decomposed(tmp_path):
    import gzip
    import io

    import numpy as np
    from PIL import Image

    root = tmp_path / "icons"
    root.mkdir()
    (root / "a.svgz").write_bytes(gzip.compress(CIRCLE_BEHIND_SQUARE))
    yy, xx = np.mgrid[0:512, 0:512]
    ring = np.where(np.abs(np.hypot(yy - 256, xx - 256) - 150) < 5, 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(ring).save(buf, format="WEBP", lossless=True)
    (root / "b.webp").write_bytes(buf.getvalue())
    Image.fromarray(ring).save(root / "c.gif")
    assert sorted(t.name for t in collect([str(root)])) == ["a", "b", "c"]
    out = tmp_path / "out"
    assert main(["batch", str(root), "-o", str(out), "-q"]) == 0
    items = {i["output"]: i for i in summary_of(out)["items"]}
    assert set(items) == {"a.svg", "b.svg", "c.svg"}
    assert all(i["status"] == "ok" for i in items.values())
    assert items["a.svg"]["parts"] == 2 and min(i["fidelity"] for i in items.values()) > 0.95


@pytest.mark.parametrize(
    "args, message",
    [
        (["--option", "complete.bogus=1"], "the complete backend 'classical' has no option 'bogus'"),
        (["--option", "vectorize.bogus=1"], "the vectorize backend 'reuse' has no option 'bogus'"),
        (["--backend", "complete=nonesuch"], "unknown complete backend 'nonesuch'"),
    ],
)
def test_a_bad_backend_or_option_is_reported_once_before_any_output(library, tmp_path, capsys, args, message):
    out = tmp_path / "out"
    assert main(["batch", str(library), "-r", "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count(message) == 1 and "Traceback" not in err
    assert not out.exists()


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the fake crash reaches the workers by fork")
@pytest.mark.parametrize("jobs", ["2", "3"])
def test_a_worker_that_dies_costs_only_its_icon(tmp_path, monkeypatch, capsys, jobs):
    """A segmentation fault or the out-of-memory killer takes the worker process with it; the
    batch names that icon and decomposes every other one."""
    import multiprocessing as mp
    import signal

    import semlayer.batch as batch

    if mp.get_start_method(allow_none=True) not in (None, "fork"):
        pytest.skip("workers are not forked here")
    icons = tmp_path / "icons"
    icons.mkdir()
    for k in range(7):
        (icons / f"i{k}.svg").write_bytes(CIRCLE_BEHIND_SQUARE if k % 2 else RING)
    real = batch.run_one

    def dies_on_i3(task, outputs, config, timeout=None):
        if task.name == "i3":
            os.kill(os.getpid(), signal.SIGKILL)
        return real(task, outputs, config, timeout)

    monkeypatch.setattr(batch, "run_one", dies_on_i3)
    out = tmp_path / "out"
    assert main(["batch", str(icons), "-o", str(out), "--jobs", jobs]) == 1
    err = capsys.readouterr().err
    assert "i3.svg: the worker process died" in err and "Traceback" not in err
    summary = summary_of(out)
    assert [item["input"].rsplit("/", 1)[-1] for item in summary["items"]] == [f"i{k}.svg" for k in range(7)]
    assert summary["ok"] == 6 and summary["errors"] == 1
    assert [item["status"] for item in summary["items"]][3] == "error"
    assert sorted(p.name for p in out.glob("*.svg")) == [f"i{k}.svg" for k in range(7) if k != 3]


@pytest.mark.skipif(not hasattr(__import__("signal"), "setitimer"), reason="no SIGALRM (Windows)")
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_an_icon_past_the_time_limit_is_stopped_and_the_others_go_on(tmp_path, monkeypatch, capsys, jobs):
    import time

    icons = tmp_path / "icons"
    icons.mkdir()
    for k in range(4):
        (icons / f"i{k}.svg").write_bytes(RING)
    (icons / "slow.svg").write_bytes(CIRCLE_BEHIND_SQUARE)
    real = semlayer.pipeline.decompose

    def slow_on_one(source, *, config):
        if str(source).endswith("slow.svg"):
            while True:  # Python steps, as the pipeline's own loops
                time.sleep(0.01)
        return real(source, config=config)

    monkeypatch.setattr(semlayer.pipeline, "decompose", slow_on_one)
    out = tmp_path / "out"
    start = time.perf_counter()
    assert main(["batch", str(icons), "-o", str(out), "--jobs", jobs, "--timeout", "1.5", "--json"]) == 2
    assert time.perf_counter() - start < 30
    err = capsys.readouterr().err
    assert "slow.svg: stopped after 1.5 s (--timeout)" in err and "1 over the time limit" in err
    summary = summary_of(out)
    assert summary["ok"] == 4 and summary["timed_out"] == 1
    assert not (out / "slow.svg").exists() and not (out / "slow.json").exists()
    assert sorted(p.name for p in out.glob("*.svg")) == [f"i{k}.svg" for k in range(4)]
    # The clock stops with each icon: no alarm is left to go off later.
    import signal

    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@pytest.mark.parametrize("value", ["0", "-1", "abc", "inf"])
def test_a_timeout_that_is_not_a_positive_number_is_a_usage_error(library, tmp_path, capsys, value):
    assert main(["batch", str(library), "-o", str(tmp_path / "out"), "--timeout", value]) == 2
    assert "argument --timeout" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
