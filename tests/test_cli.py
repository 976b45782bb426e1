"""The command line: outputs, the output contract, exit codes and bad input."""

import json
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from semlayer.cli import main
from semlayer.stages.rasterize import make_canvas, render_svg
from tests.conftest import full_disk_for, iou, skia_draws, skia_drawn, svg_string

ICON = svg_string(
    '<circle cx="200" cy="256" r="110"/>',
    '<rect x="250" y="130" width="200" height="250"/>',
    '<circle cx="350" cy="255" r="40"/>',
    view_box="0 0 512 512",
)


@pytest.fixture
def icon_file(tmp_path):
    path = tmp_path / "icon.svg"
    path.write_bytes(ICON)
    return path


def ink_of(svg: bytes) -> np.ndarray:
    return render_svg(svg, make_canvas((0, 0, 512, 512), 512)) >= 0.5


def test_decompose_writes_a_layered_svg_report_and_preview(icon_file, tmp_path, capsys):
    out, report, preview = tmp_path / "out.svg", tmp_path / "out.json", tmp_path / "prev.png"
    code = main(["decompose", str(icon_file), "-o", str(out), "--json", str(report), "--preview", str(preview)])
    assert code == 0
    root = ET.fromstring(out.read_bytes())
    assert root.attrib["viewBox"] == "0 0 512 512"
    paths = [e for e in root.iter() if e.tag.endswith("path")]
    assert len(paths) == 3
    assert all(p.attrib["data-part"] for p in paths)
    assert [p.attrib["id"] for p in paths] == [f'part-{p.attrib["data-part"]}' for p in paths]
    assert all(p.attrib["stroke-linejoin"] == "round" and p.attrib["stroke-linecap"] == "round" for p in paths)
    assert {p.attrib["fill"] for p in paths} == {"#fff"}
    # Rendering the output reproduces the input drawing.
    assert iou(ink_of(out.read_bytes()), ink_of(ICON)) > 0.95
    data = json.loads(report.read_text())
    assert [p["order"] for p in data["parts"]] == [0, 1, 2]
    assert [str(p["id"]) for p in data["parts"]] == [p.attrib["data-part"] for p in paths]
    circle = max(data["parts"], key=lambda p: p["completion_added_area"])
    assert circle["order"] == 0 and circle["completion_added_area"] > 3000
    for key in ("bbox", "visible_area", "complete_area", "fragments"):
        assert key in data["parts"][0]
    assert set(data["timings"]) >= {"rasterize", "segment", "complete", "merge", "order", "vectorize"}
    assert data["stroke_width"] == pytest.approx(6.0, abs=0.1)
    assert preview.read_bytes().startswith(b"\x89PNG")


def test_output_to_stdout(icon_file, capsys):
    assert main(["decompose", str(icon_file), "-o", "-", "-q"]) == 0
    assert capsys.readouterr().out.startswith("<svg")


def test_png_input_gives_the_same_layers(icon_file, tmp_path):
    from PIL import Image

    png = tmp_path / "icon.png"
    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    cov = rasterize(read_icon(icon_file)).coverage
    gray = np.clip(255 - cov * 255, 0, 255).astype(np.uint8)
    Image.fromarray(gray).save(png)
    out_svg, out_png = tmp_path / "a.svg", tmp_path / "b.svg"
    assert main(["decompose", str(icon_file), "-o", str(out_svg), "-q"]) == 0
    assert main(["decompose", str(png), "-o", str(out_png), "-q"]) == 0
    assert out_png.read_text().count("<path") == out_svg.read_text().count("<path") == 3
    assert iou(ink_of(out_png.read_bytes()), ink_of(out_svg.read_bytes())) > 0.93


def test_svgz_input_gives_the_same_output_and_is_left_as_it_was(icon_file, tmp_path):
    import gzip

    packed = tmp_path / "icon.svgz"
    packed.write_bytes(gzip.compress(ICON, mtime=0))
    before = packed.read_bytes()
    out_svg, out_svgz = tmp_path / "a.svg", tmp_path / "b.svg"
    assert main(["decompose", str(icon_file), "-o", str(out_svg), "-q"]) == 0
    assert main(["decompose", str(packed), "-o", str(out_svgz), "-q"]) == 0
    assert out_svgz.read_bytes() == out_svg.read_bytes()
    assert packed.read_bytes() == before
    # An output named .svgz is written compressed.
    compressed = tmp_path / "c.svgz"
    assert main(["decompose", str(icon_file), "-o", str(compressed), "-q"]) == 0
    assert gzip.decompress(compressed.read_bytes()) == out_svg.read_bytes()


@pytest.mark.parametrize(
    "content,message",
    [
        (b"<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 10 10'><circle", "malformed SVG"),
        (b"\x1f\x8b\x08\x00" + b"\x00" * 30, "not a valid gzip file"),
        (svg_string('<rect width="5" height="5" stroke="none" fill="#fff"/>'), "draws nothing"),
        (b"\x89PNG\r\n\x1a\nthis is not really a png", "not a readable image"),
        (b"", "empty"),
        # a grid of 150 dots (a dithered bitmap gives thousands: the order is cubic in them)
        (svg_string(*(f'<circle cx="{20 + 36 * (k % 13)}" cy="{20 + 36 * (k // 13)}" r="8"/>' for k in range(150))),
         "visible parts found; at most 128"),
        (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path fill="none" stroke="#000" stroke-width="2" '
         b'stroke-linecap="round" d="M12 17v4"/><style>path{stroke-width:1e9}</style></svg>',
         "ink covers the whole" if skia_draws() else "beyond its reach"),  # resvg is not asked to draw it
    ],
)
def test_bad_input_exits_2_with_one_line_and_no_output(tmp_path, capsys, content, message):
    src = tmp_path / "bad.svg"
    src.write_bytes(content)
    out = tmp_path / "out.svg"
    report = tmp_path / "out.json"
    assert main(["decompose", str(src), "-o", str(out), "--json", str(report)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists() and not report.exists()
    assert list(tmp_path.iterdir()) == [src]  # no temporary files left either


def test_failed_run_leaves_an_existing_output_untouched(tmp_path):
    src = tmp_path / "bad.svg"
    src.write_bytes(b"<svg")
    out = tmp_path / "out.svg"
    out.write_text("previous")
    assert main(["decompose", str(src), "-o", str(out)]) == 2
    assert out.read_text() == "previous"


def test_never_overwrites_the_input(icon_file, capsys):
    before = icon_file.read_bytes()
    assert main(["decompose", str(icon_file), "-o", str(icon_file)]) == 2
    assert "overwrite the input" in capsys.readouterr().err
    assert icon_file.read_bytes() == before


def test_input_is_not_modified(icon_file, tmp_path):
    before = icon_file.read_bytes()
    assert main(["decompose", str(icon_file), "-o", str(tmp_path / "o.svg"), "-q"]) == 0
    assert icon_file.read_bytes() == before


def test_missing_input_and_missing_output_folder(tmp_path, capsys):
    assert main(["decompose", str(tmp_path / "none.svg"), "-o", str(tmp_path / "o.svg")]) == 2
    assert "no such file" in capsys.readouterr().err
    src = tmp_path / "i.svg"
    src.write_bytes(ICON)
    assert main(["decompose", str(src), "-o", str(tmp_path / "nofolder" / "o.svg")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--preview", "FOLDER"], "it is a folder"),
        (["--json", "FOLDER"], "it is a folder"),
        (["--preview", "prev.jpg"], "--preview writes a PNG; name it .png"),
    ],
)
def test_unwritable_outputs_are_refused_before_the_work(icon_file, tmp_path, capsys, extra, message):
    (tmp_path / "FOLDER").mkdir()
    extra = [str(tmp_path / a) if a in ("FOLDER", "prev.jpg") else a for a in extra]
    assert main(["decompose", str(icon_file), "-o", str(tmp_path / "o.svg"), *extra]) == 2
    assert message in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FOLDER", "icon.svg"]


def test_an_output_named_as_a_bitmap_is_refused(icon_file, tmp_path, capsys):
    assert main(["decompose", str(icon_file), "-o", str(tmp_path / "o.png")]) == 2
    assert "the output is an SVG; name it .svg or .svgz" in capsys.readouterr().err
    assert not (tmp_path / "o.png").exists()


def test_an_output_that_fails_to_write_leaves_no_other_output(icon_file, tmp_path, capsys, monkeypatch):
    full_disk_for(monkeypatch, "o.json")
    args = ["decompose", str(icon_file), "-o", str(tmp_path / "o.svg"), "--json", str(tmp_path / "o.json")]
    assert main([*args, "--preview", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err
    assert "o.json: No space left on device" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["icon.svg"]


def test_solid_glyph_gives_output_with_a_warning(tmp_path, capsys):
    src = tmp_path / "glyph.svg"
    src.write_bytes(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path d="M4 4h16v16H4z"/></svg>'
    )
    out = tmp_path / "o.svg"
    assert main(["decompose", str(src), "-o", str(out)]) == 0
    assert "does not look like line art" in capsys.readouterr().err
    assert out.read_text().count("<path") >= 1


def test_a_dusty_bitmap_gives_the_clean_layers_and_warns_of_the_specks(tmp_path, capsys):
    from PIL import Image

    ink = ink_of(ICON)
    rng = np.random.default_rng(3)
    paper = np.argwhere(~ink)
    dusty = ink.copy()
    for y, x in paper[rng.choice(len(paper), 25, replace=False)]:
        dusty[y, x] = True
    outs = []
    for name, mask in (("clean.png", ink), ("dusty.png", dusty)):
        Image.fromarray(np.where(mask, 0, 255).astype(np.uint8)).save(tmp_path / name)
        out = tmp_path / (name + ".svg")
        assert main(["decompose", str(tmp_path / name), "-o", str(out)]) == 0
        outs.append(out.read_text().count("data-part="))
    err = capsys.readouterr().err
    assert outs[0] == outs[1] == 3
    assert re.search(r"warning: \d+ specks of ink \(\d+ px", err)


def test_stroked_lines_without_a_face_are_line_art_but_a_bitmap_of_them_warns(tmp_path, capsys):
    # An equal sign drawn with strokes of one declared width is line art though it has no
    # closed face: no warning. As a bitmap nothing declares its strokes, and with no face
    # it may be a solid glyph's bars: the warning stays.
    from tests.conftest import bitmap_of

    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round"><path d="M5 9h14M5 15h14"/></svg>'
    )
    src = tmp_path / "equal.svg"
    src.write_bytes(svg)
    assert main(["decompose", str(src), "-o", str(tmp_path / "o.svg")]) == 0
    assert "line art" not in capsys.readouterr().err
    (tmp_path / "equal.png").write_bytes(bitmap_of(svg))
    assert main(["decompose", str(tmp_path / "equal.png"), "-o", str(tmp_path / "p.svg")]) == 0
    assert "does not look like line art" in capsys.readouterr().err
    assert (tmp_path / "o.svg").read_text().count("<path") == 2


def test_backend_selection_and_errors(icon_file, tmp_path, capsys):
    out = tmp_path / "o.svg"
    assert main(["decompose", str(icon_file), "-o", str(out), "--backend", "complete=none", "-q"]) == 0
    assert main(["decompose", str(icon_file), "-o", str(out), "--backend", "segment=nope"]) == 2
    assert "unknown segment backend 'nope'" in capsys.readouterr().err
    assert main(["decompose", str(icon_file), "-o", str(out), "--backend", "nonsense"]) == 2
    capsys.readouterr()
    for backend in ("classical", "refined"):
        args = ["decompose", str(icon_file), "-o", str(out), "--backend", f"complete={backend}"]
        assert main([*args, "--option", "complete.bogus=1"]) == 2
        assert f"the complete backend '{backend}' has no option 'bogus'" in capsys.readouterr().err
    assert main(["backends"]) == 0
    listing = capsys.readouterr().out
    assert re.search(r"segment: .*classical", listing) and "diffusion" in listing


def test_usage_errors_exit_2(capsys):
    assert main(["decompose"]) == 2
    assert main(["frobnicate"]) == 2
    assert main([]) == 2


BALL_AND_BAND = svg_string(
    '<circle cx="256" cy="256" r="160"/>',
    '<path d="M216 99.1 L296 99.1 L296 412.9 L216 412.9 Z" fill="none"/>',
)


@skia_drawn
def test_above_holds_parts_in_the_users_order(tmp_path, capsys):
    from pathlib import Path

    src = Path(__file__).resolve().parent.parent / "examples" / "ball-and-band.svg"  # the README's example
    first, second = tmp_path / "first.json", tmp_path / "second.json"
    assert main(["decompose", str(src), "-o", str(tmp_path / "a.svg"), "--json", str(first), "-q"]) == 0
    parts = json.loads(first.read_text())["parts"]
    band = min(parts, key=lambda p: p["visible_area"])["id"]
    caps = sorted(p["id"] for p in parts if p["id"] != band)
    args = ["decompose", str(src), "-o", str(tmp_path / "b.svg"), "--json", str(second)]
    for cap in caps:  # as ids, and as the layer names design tools show
        args += ["--above", f"{band}:{cap}" if cap == caps[0] else f"part-{band}:part-{cap}"]
    assert main(args) == 0
    report = json.loads(second.read_text())
    assert report["held_above"] == [[band, cap] for cap in caps]
    assert json.loads(first.read_text())["held_above"] == []
    held = report["parts"]
    # The band on top hides the caps' seams: they are one ball under it, and the drawing
    # is the same.
    assert (band, caps) == (0, [1, 2])  # the ids the README gives
    assert [p["id"] for p in held] == [caps[0], band]
    assert held[0]["fragment_ids"] == caps and held[0]["completion"] == "ellipse"
    assert iou(ink_of((tmp_path / "b.svg").read_bytes()), ink_of(src.read_bytes())) > 0.95


@pytest.mark.parametrize(
    "pins, message",
    [
        (["0:9"], "--above names no part 9: this input's parts are 0, 1, 2"),
        (["0:1", "1:2", "2:0"], "--above holds parts above each other in a cycle"),
        (["0-1"], "--above expects UPPER:LOWER part ids"),
        (["1:1"], "a part cannot lie above itself"),
    ],
)
def test_bad_above_exits_2_without_output(tmp_path, capsys, pins, message):
    src = tmp_path / "ball.svg"
    src.write_bytes(BALL_AND_BAND)
    out = tmp_path / "out.svg"
    args = ["decompose", str(src), "-o", str(out)]
    for pin in pins:
        args += ["--above", pin]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


@skia_drawn
def test_a_pin_between_fragments_that_merge_is_left_out_with_a_warning():
    from dataclasses import replace

    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose

    plain = decompose(BALL_AND_BAND)
    band = min(plain.layers, key=lambda layer: layer.part.visible.sum()).part.id
    left, right = sorted(layer.part.id for layer in plain.layers if layer.part.id != band)
    # The band above both caps makes them one ball; "right above left" then names one part.
    config = PipelineConfig()
    pins = ((band, left), (band, right), (right, left))
    icon = decompose(BALL_AND_BAND, config=replace(config, order=replace(config.order, above=pins)))
    assert [(layer.part.id, layer.part.fragments) for layer in icon.layers] == [(left, (left, right)), (band, (band,))]
    assert icon.warnings == (
        f"--above {right}:{left} left out: parts {right} and {left} are fragments of one part, {left}",
    )


def test_pins_are_reported_held_only_while_the_final_layers_keep_them():
    from types import SimpleNamespace

    from semlayer.pipeline import _still_held

    def layer(order, *fragments):
        return SimpleNamespace(order=order, part=SimpleNamespace(fragments=fragments))

    layers = [layer(0, 1, 2), layer(1, 0), layer(2, 5)]
    assert _still_held(((0, 1), (0, 2), (5, 0), (0, 5), (7, 0)), layers) == ((0, 1), (0, 2), (5, 0))


def test_one_decompose_call_imports_neither_the_process_pool_nor_xml_sax(icon_file, tmp_path):
    # Start-up counts in the one-second budget of a CLI call: modules only batch runs or
    # nothing needs stay out of a plain decompose.
    import subprocess
    import sys

    out = tmp_path / "out.svg"
    code = (
        "import sys\n"
        "from semlayer.cli import main\n"
        f"rc = main(['decompose', {str(icon_file)!r}, '-o', {str(out)!r}, '-q'])\n"
        "print(rc, sorted(m for m in ('concurrent.futures.process', 'xml.sax.saxutils', 'statistics') if m in sys.modules))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout.split("\n")[-2] == "0 []", done.stdout + done.stderr
    assert out.exists()


def test_the_background_of_a_negative_tile_can_be_given(tmp_path, capsys):
    # A white bar cut out of a black tile that fills the frame: read as light ink on dark
    # it is the bar (with a warning that says how to keep the tile); --background light
    # keeps the tile, a solid glyph with the bar as its hole.
    import io

    import numpy as np
    from PIL import Image

    img = np.zeros((96, 96), np.uint8)
    img[40:56, 20:76] = 255
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    src = tmp_path / "tile.png"
    src.write_bytes(buf.getvalue())
    assert main(["decompose", str(src), "-o", str(tmp_path / "bar.svg")]) == 0
    assert "--background light" in capsys.readouterr().err
    assert main(["decompose", str(src), "-o", str(tmp_path / "tile.svg"), "--background", "light"]) == 0
    assert "dark background" not in capsys.readouterr().err
    from semlayer.bench import render_dark

    bar, tile = (render_dark((tmp_path / f"{n}.svg").read_text()) for n in ("bar", "tile"))
    assert 0.08 < bar.mean() < 0.12 and tile.mean() > 0.85  # the bar is 9.7 % of the frame
    assert main(["decompose", str(src), "-o", str(tmp_path / "x.svg"), "--background", "grey"]) == 2
    assert not (tmp_path / "x.svg").exists()


def test_a_system_library_that_will_not_load_gets_a_hint_not_an_internal_error(monkeypatch, tmp_path, capsys):
    import semlayer.pipeline

    def no_gl(*args, **kwargs):
        raise ImportError("libEGL.so.1: cannot open shared object file: No such file or directory")

    monkeypatch.setattr(semlayer.pipeline, "decompose", no_gl)
    out = tmp_path / "o.svg"
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "examples" / "camera.svg"
    code = main(["decompose", str(example), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and not out.exists()
    assert err.count("\n") == 1 and "internal error" not in err
    assert "libEGL.so.1" in err and "apt-get install libgl1 libegl1" in err
