"""Renders, benchmark cases and reading layered SVGs by the output contract."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from semlayer.data.cases import CaseConfig, find_cases, load_case, make_case, select_cases, write_cases
from semlayer.data.catalog import CatalogEntry
from semlayer.data.contract import amodal_masks, layer_masks, read_layered_svg
from semlayer.data.geometry import parse_path_data, to_pathops
from semlayer.data.normalize import ReferenceIcon, ReferencePart
from semlayer.data.palette import PALETTE
from semlayer.data.render import (
    colorized,
    ink_path,
    knockout_path,
    line_art,
    painted_masks,
    place_shapes,
    silhouette_path,
)
from semlayer.data.sources import SetInfo

BIG = "M100 100H300V300H100Z"
SMALL = "M250 250H400V400H250Z"
COVER = "M80 80H320V320H80Z"


def cmds(*ds: str):
    return [parse_path_data(d) for d in ds]


def ref_icon(*ds: str, name: str = "toy") -> ReferenceIcon:
    parts = tuple(ReferencePart(d=d, fill="#123456", element=i) for i, d in enumerate(ds))
    return ReferenceIcon(set="toy", name=name, view_box=(0, 0, 512, 512), parts=parts,
                         info=SetInfo(prefix="toy", license="MIT", author="Me", version="1.0.0"))


def rounded_square_area(side: float, w: float) -> float:
    """Area of a square of ``side`` grown by ``w / 2`` with round corners."""
    return (side + w) ** 2 - (4 - math.pi) * (w / 2) ** 2


def test_ink_of_one_square_is_its_stroke_ring():
    s, w = 200.0, 6.0
    ink = ink_path(cmds(BIG), w)
    assert abs(ink.area) == pytest.approx(rounded_square_area(s, w) - (s - w) ** 2, rel=1e-4)


def test_hidden_outlines_vanish_from_the_ink():
    w = 6.0
    # The lower square lies wholly under the upper one: only the upper outline remains.
    covered = ink_path(cmds(BIG, COVER), w)
    alone = ink_path(cmds(COVER), w)
    assert abs(covered.area) == pytest.approx(abs(alone.area), rel=1e-6)
    # Partly covered: the lower ring loses what the upper part paints.
    both = ink_path(cmds(BIG, SMALL), w)
    big_ring = rounded_square_area(200, w) - 194 ** 2
    small_ring = rounded_square_area(150, w) - 144 ** 2
    assert abs(both.area) < big_ring + small_ring
    assert abs(both.area) > small_ring + 0.6 * big_ring


def test_silhouette_and_knockout_areas():
    w = 6.0
    assert abs(silhouette_path(cmds(BIG), w).area) == pytest.approx(rounded_square_area(200, w), rel=1e-4)
    # Knockout: the top square whole, the bottom one minus the top grown by the gap.
    gap = 4.0
    # The grown top square [246, 404]^2 (round corners of radius 4) cuts [246, 300]^2 out of
    # the bottom one, less the rounded-off corner (1 - pi/4) * 4^2.
    cut = (300 - (250 - gap)) ** 2 - (1 - math.pi / 4) * gap**2
    assert abs(knockout_path(cmds(BIG, SMALL), gap).area) == pytest.approx(150 * 150 + 200 * 200 - cut, rel=1e-5)


def test_line_art_and_masks_agree_with_the_geometry():
    w = 6.0
    art = line_art(cmds(BIG, SMALL), w, 512)
    assert art.dtype == np.uint8 and art.shape == (512, 512)
    assert art[200, 200] == 255 and art[100, 200] == 0 and art[10, 10] == 255
    # The big square's outline under the small square is hidden (white).
    assert art[300, 320] == 255
    amodal = painted_masks(cmds(BIG, SMALL), w, 512)
    assert amodal[0].sum() == pytest.approx(rounded_square_area(200, w), abs=40)
    target = colorized(np.stack([amodal[0] & ~amodal[1], amodal[1]]))
    colours = {tuple(c) for c in target.reshape(-1, 3)}
    assert colours == {(255, 255, 255), PALETTE[0], PALETTE[1]}  # hard edges, no blending
    assert tuple(target[150, 150]) == PALETTE[0] and tuple(target[350, 350]) == PALETTE[1]


def test_make_case_files_and_ground_truth(tmp_path):
    case = make_case(ref_icon(BIG, SMALL), stroke_width=6.0, config=CaseConfig(padding=0.0))
    assert not isinstance(case, str)
    assert case.id == "toy--toy--sw6"
    assert sorted(case.files) == ["gt.svg", "input.png", "input.svg", "meta.json"]
    meta = json.loads(case.files["meta.json"])
    assert meta["stroke_width"] == 6.0 and meta["n_parts"] == 2 and meta["n_occluded"] == 1
    assert meta["parts"][1]["hidden_fraction"] == 0.0
    folder = tmp_path / case.id
    folder.mkdir()
    for name, data in case.files.items():
        (folder / name).write_bytes(data)
    loaded = load_case(folder)
    # gt.svg read back by the output contract gives the renderer's masks exactly.
    np.testing.assert_array_equal(loaded.gt_amodal, painted_masks(cmds(BIG, SMALL), 6.0, 512))
    assert [p["visible_px"] for p in meta["parts"]] == [int(v) for v in loaded.gt_visible.sum(axis=(1, 2))]
    # input.svg (one black compound path) and input.png draw the same ink.
    doc = read_layered_svg(case.files["gt.svg"])
    assert [p.id for p in doc.parts] == ["0", "1"] and doc.parts[0].spec.stroke_width == 6.0
    ink_cmds = parse_path_data(case.files["input.svg"].decode().split(' d="')[1].split('"')[0])
    from semlayer.data.geometry import PaintSpec, coverage, to_skia

    ink = coverage([(to_skia(ink_cmds), PaintSpec())], (512, 512)) >= 0.5
    png = np.asarray(Image.open(folder / "input.png"))
    assert png.shape == (512, 512)
    dark = png < 128
    assert (ink & dark).sum() / (ink | dark).sum() > 0.99
    # Deterministic: the same call gives the same bytes.
    again = make_case(ref_icon(BIG, SMALL), stroke_width=6.0, config=CaseConfig(padding=0.0))
    assert again.files == case.files


def test_case_filter_reasons():
    hidden = make_case(ref_icon(BIG, COVER), stroke_width=6.0, config=CaseConfig(padding=0.0))
    assert isinstance(hidden, str) and "visible px" in hidden
    apart = make_case(ref_icon(BIG, "M400 400H450V450H400Z"), stroke_width=6.0, config=CaseConfig(padding=0.0))
    assert isinstance(apart, str) and "partly hidden" in apart


def test_a_case_whose_flattened_ink_draws_something_else_is_refused(monkeypatch):
    """The last guard against a wrong path boolean: input.svg must draw input.png's ink."""
    import semlayer.data.cases as cases

    monkeypatch.setattr(cases, "ink_svg", lambda shapes, w, size, decimals=2: cases.compound_svg(
        to_pathops(parse_path_data("M100 100H300V300H100Z")), size))
    refused = make_case(ref_icon(BIG, SMALL), stroke_width=6.0, config=CaseConfig(padding=0.0))
    assert isinstance(refused, str) and "draws something else than its line drawing" in refused


def test_select_and_write_cases(tmp_path):
    entries = [
        CatalogEntry(icon=ref_icon(BIG, SMALL, name=f"i{k}"), stem=f"i{k}", family=f"i{k}", geometry=str(k),
                     split="dev", rank=k / 10)
        for k in range(3)
    ]
    entries.append(CatalogEntry(icon=ref_icon(BIG, COVER, name="bad"), stem="bad", family="bad", geometry="b",
                                split="dev", rank=0.05))
    sel = select_cases(entries, quotas={"toy": 3}, split="dev", stroke_widths=[6, 14])
    assert [c.id for c in sel.cases] == ["toy--i0--sw6", "toy--i1--sw14", "toy--i2--sw6"]
    assert [k for k, _ in sel.skipped] == ["toy/bad"]
    (tmp_path / "toy--old--sw6").mkdir()
    (tmp_path / "toy--old--sw6" / "meta.json").write_text(json.dumps({"generator": {"name": "semlayer data cases"}}))
    write_cases(sel, tmp_path)
    assert [p.name for p in find_cases(tmp_path)] == ["toy--i0--sw6", "toy--i1--sw14", "toy--i2--sw6"]
    listing = json.loads((tmp_path / "cases.json").read_text())
    assert [c["stroke_width"] for c in listing["cases"]] == [6.0, 14.0, 6.0]
    assert "## toy" in (tmp_path / "LICENSES.md").read_text()
    with pytest.raises(ValueError, match="only 3 of 5"):
        select_cases(entries, quotas={"toy": 5}, split="dev", stroke_widths=[6])


def test_contract_reader_defaults_style_and_viewbox_scaling():
    svg = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 64 64">'
           '<path data-part="a" d="M8 8H24V24H8Z"/>'
           '<path data-part="b" style="fill:none;stroke:#000;stroke-width:2" d="M40 40H56V56H40Z"/>'
           '<path d="M0 0H64V64H0Z"/></svg>')
    doc = read_layered_svg(svg)
    assert [p.id for p in doc.parts] == ["a", "b"]  # paths without data-part are not parts
    assert doc.parts[0].spec.fill and doc.parts[0].spec.stroke_width == 0
    assert not doc.parts[1].spec.fill and doc.parts[1].spec.stroke_width == 2
    masks = amodal_masks(doc, 512)  # 8 px per user unit
    assert masks[0].sum() == 128 * 128
    # A 2-unit (16 px) stroke around a 16-unit square, miter joins: outer 144^2 minus inner 112^2.
    assert masks[1].sum() == 144 * 144 - 112 * 112
    amodal, visible = layer_masks(svg, 64)
    assert visible[0].sum() == 16 * 16
    with pytest.raises(ValueError, match="transform"):
        read_layered_svg('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 8 8">'
                         '<path data-part="0" transform="scale(2)" d="M0 0H1V1Z"/></svg>')


def test_variants_are_flattened_svgs():
    case = make_case(ref_icon(BIG, SMALL), stroke_width=6.0, config=CaseConfig(padding=0.0, variants=True))
    assert {"silhouette.svg", "knockout.svg"} <= set(case.files)
    for name in ("silhouette.svg", "knockout.svg"):
        text = case.files[name].decode()
        assert text.count("<path") == 1 and 'viewBox="0 0 512 512"' in text
    d = case.files["silhouette.svg"].decode().split(' d="')[1].split('"')[0]
    # The painted squares [97, 303]^2 and [247, 403]^2 overlap in [247, 303]^2, less the two
    # rounded-off corners (1 - pi/4) * 3^2 that fall inside it.
    overlap = 56**2 - 2 * (1 - math.pi / 4) * 9
    union = rounded_square_area(200, 6) + rounded_square_area(150, 6) - overlap
    assert abs(to_pathops(parse_path_data(d)).area) == pytest.approx(union, rel=1e-5)


def test_case_folders_and_map_cases(tmp_path):
    from semlayer.data.cases import case_folders, map_cases

    for name in ("b", "a", "c"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "gt.svg").write_text("<svg/>")
    (tmp_path / "not-a-case").mkdir()
    (tmp_path / "cases.json").write_text("{}")
    assert [p.rsplit("/", 1)[-1] for p in case_folders(tmp_path)] == ["a", "b", "c"]
    assert [p.rsplit("/", 1)[-1] for p in case_folders(tmp_path, limit=2)] == ["a", "b"]
    assert map_cases(abs, [-3, 2, -1]) == [3, 2, 1]
    assert map_cases(abs, [-3, 2, -1], jobs=2) == [3, 2, 1]


def test_add_case_arguments():
    import argparse

    from semlayer.data.cases import add_case_arguments

    ap = argparse.ArgumentParser()
    add_case_arguments(ap)
    args = ap.parse_args(["cases", "--input", "png", "--limit", "3"])
    assert (args.folder, args.input, args.jobs, args.limit) == ("cases", "png", 2, 3)


def test_every_dev_case_draws_the_same_ink_as_svg_and_as_png():
    """The committed benchmark's two inputs of each case show one drawing (a wrong path
    boolean once made a case's input.svg a black silhouette of its input.png)."""
    from pathlib import Path

    from semlayer.data.cases import INK_AGREEMENT, _drawn_alike

    root = Path(__file__).resolve().parents[2] / "benchmarks" / "dev"
    folders = sorted(p for p in root.iterdir() if (p / "input.svg").exists())
    assert len(folders) == 100
    low = {
        p.name: agreement
        for p in folders
        if (agreement := _drawn_alike((p / "input.svg").read_text(), np.asarray(Image.open(p / "input.png").convert("L")), 512))
        < INK_AGREEMENT
    }
    assert not low


def test_contract_masks_where_skia_cannot_load_match_skias(monkeypatch):
    """Without system OpenGL, resvg draws each part: the same masks up to edge pixels."""
    import sys

    from semlayer import raster

    svg = ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 64 32">'
           '<path data-part="a" d="M8 8H24V24H8Z"/>'
           '<path data-part="b" style="fill:none;stroke:#000;stroke-width:2" d="M40 4H56V28H40Z"/>'
           '<path data-part="c" fill="#fff" stroke="#000" stroke-width="3" stroke-linejoin="round" '
           'stroke-linecap="round" fill-rule="evenodd" d="M30 16C30 6 50 6 50 16C50 26 30 26 30 16ZM36 16H44"/></svg>')
    doc = read_layered_svg(svg)
    with_skia = amodal_masks(doc, 256)
    monkeypatch.setenv("SEMLAYER_RENDERER", "fallback")
    monkeypatch.setattr(raster, "_skia", raster._UNSET)
    monkeypatch.setitem(sys.modules, "skia", None)  # import skia now raises ImportError
    assert raster.skia_or_none() is None
    without = amodal_masks(doc, 256)
    assert without.shape == with_skia.shape
    assert without[0].sum() == 64 * 64  # 4 px per unit, the view box centred: rows 64 on
    assert without[0, 96:160, 32:96].all()
    for a, b in zip(with_skia, without):
        assert (a & b).sum() / (a | b).sum() > 0.98
