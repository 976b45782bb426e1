"""Icon readers, normalisation, the paper's filter, deduplication and the split."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from semlayer.data.catalog import build_catalog, normalize_source, split_of, unit_hash
from semlayer.data.geometry import parse_path_data, to_pathops
from semlayer.data.normalize import (
    ReferenceIcon,
    Rejected,
    geometry_key,
    name_stem,
    normalize_color,
    normalize_icon,
)
from semlayer.data.sources import IconSVG, SetInfo, find_icon_sets, iter_icons, iter_svg_folder

RECTS = '<path fill="#f00" d="M0 0h10v10H0"/><path fill="#0f0" d="M5 5h10v10H5"/>' \
        '<path fill="#00f" d="M20 20h8v8h-8"/><rect fill="#ff0" x="2" y="20" width="6" height="6"/>'


def icon(body: str, name: str = "toy", view_box=(0, 0, 32, 32)) -> IconSVG:
    x, y, w, h = view_box
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
           f'viewBox="{x} {y} {w} {h}">{body}</svg>')
    return IconSVG(set="toy", name=name, svg=svg, view_box=view_box, info=SetInfo(prefix="toy"))


def areas(result: ReferenceIcon) -> list[float]:
    return [round(abs(to_pathops(parse_path_data(p.d)).area), 3) for p in result.parts]


def test_four_flat_shapes_pass_in_paint_order_with_dropped_z():
    r = normalize_icon(icon(RECTS))
    assert isinstance(r, ReferenceIcon)
    assert [p.fill for p in r.parts] == ["#ff0000", "#00ff00", "#0000ff", "#ffff00"]
    assert areas(r) == [100.0, 100.0, 64.0, 36.0]
    # Every part is one closed contour.
    for p in r.parts:
        cmds = parse_path_data(p.d)
        assert [c[0] for c in cmds].count("M") == 1 and cmds[-1][0] == "Z"


def test_merged_islands_are_split_into_parts():
    body = ('<path fill="#f00" d="M0 0h4v4H0zM10 0h4v4h-4zM20 0h4v4h-4"/>'
            '<path fill="#0f0" d="M0 10h30v10H0z"/>')
    r = normalize_icon(icon(body))
    assert isinstance(r, ReferenceIcon)
    assert len(r.parts) == 4
    assert [p.element for p in r.parts] == [0, 0, 0, 1]
    assert sorted(areas(r)) == [16.0, 16.0, 16.0, 300.0]


def test_overlapping_subpaths_of_one_path_are_one_part():
    body = '<path fill="#f00" d="M0 0h10v10H0zM5 5h10v10H5z"/>' + RECTS
    r = normalize_icon(icon(body))
    assert isinstance(r, ReferenceIcon)
    assert areas(r)[0] == 175.0  # the union of two overlapping squares


@pytest.mark.parametrize(
    "body, reason",
    [
        ('<path fill="#f00" d="M0 0h20v20H0zM5 5v10h10V5z"/>' + RECTS, "hole"),
        ('<defs><linearGradient id="g"><stop offset="0" stop-color="#f00"/></linearGradient></defs>'
         '<path fill="url(#g)" d="M0 0h4v4H0z"/>' + RECTS, "gradient"),
        ('<path fill="#f00" fill-opacity=".5" d="M0 0h4v4H0z"/>' + RECTS, "translucent"),
        ('<g opacity=".5"><path fill="#f00" d="M0 0h4v4H0z"/></g>' + RECTS, "translucent"),
        ('<path fill="#f00" d="M0 0h4v4H0z"/><path fill="#0f0" d="M6 0h4v4H6z"/>', "fewer than 4"),
        ("".join(f'<path fill="#f00" d="M{3 * i} 0h2v2h-2z"/>' for i in range(11)), "more than 10"),
    ],
)
def test_filter_rejections(body, reason):
    r = normalize_icon(icon(body))
    assert isinstance(r, Rejected)
    assert reason in r.reason


def test_use_and_transforms_are_baked():
    body = ('<defs><path id="a" fill="#f00" d="M0 0h4v4H0z"/></defs><use href="#a"/>'
            '<g transform="translate(10 0)"><use href="#a"/></g>'
            '<rect fill="#0f0" x="0" y="0" width="2" height="2" transform="scale(3)"/>'
            '<circle fill="#00f" cx="20" cy="20" r="5"/>')
    r = normalize_icon(icon(body))
    assert isinstance(r, ReferenceIcon)
    xs = [min(c[0] for _, c in parse_path_data(p.d) if c) for p in r.parts]
    assert xs[:3] == pytest.approx([0.0, 10.0, 0.0], abs=1e-3)
    assert areas(r)[2] == pytest.approx(36.0)
    assert areas(r)[3] == pytest.approx(3.14159 * 25, rel=1e-3)


def test_colors_and_stems_and_geometry_keys():
    assert normalize_color("RED") == "#ff0000"
    assert normalize_color("#abc") == "#aabbcc"
    assert normalize_color("url(#g)") is None and normalize_color("none") is None
    assert name_stem("waving-hand-medium-light-skin-tone") == "waving-hand"
    assert name_stem("man-tone3") == "man"
    a = normalize_icon(icon(RECTS))
    b = normalize_icon(icon(RECTS.replace("#f00", "#123456"), name="toy-dark"))
    c = normalize_icon(icon(RECTS.replace("h8v8h-8", "h9v9h-9")))
    assert geometry_key(a) == geometry_key(b) != geometry_key(c)


def _write_set(root: Path, prefix: str, icons: dict[str, str], *, license: str = "MIT") -> Path:
    pkg = root / prefix / "package"
    pkg.mkdir(parents=True)
    data = {"prefix": prefix, "width": 32, "height": 32, "icons": {k: {"body": v} for k, v in icons.items()},
            "aliases": {"alias-of-a": {"parent": "a"}}}
    (pkg / "icons.json").write_text(json.dumps(data))
    (pkg / "info.json").write_text(json.dumps({"name": prefix.title(), "author": {"name": "Someone", "url": "https://x"},
                                               "license": {"spdx": license}}))
    (pkg / "package.json").write_text(json.dumps({"name": f"@iconify-json/{prefix}", "version": "1.2.3"}))
    return pkg / "icons.json"


def test_iconify_reader_and_source_layouts(tmp_path):
    path = _write_set(tmp_path / "cache", "toyset", {"b": RECTS, "a": RECTS})
    for source in (path, path.parent, path.parent.parent, tmp_path / "cache"):
        assert find_icon_sets(source) == {"toyset": path}
    icons = list(iter_icons(tmp_path / "cache"))
    assert [i.name for i in icons] == ["a", "b"]  # name order, aliases skipped
    assert icons[0].view_box == (0.0, 0.0, 32.0, 32.0)
    assert icons[0].info.license == "MIT" and icons[0].info.version == "1.2.3"
    with pytest.raises(ValueError, match="not found"):
        list(iter_icons(tmp_path / "cache", sets=["other"]))
    with pytest.raises(ValueError, match="reserved"):
        list(iter_icons(tmp_path / "cache", sets=["openmoji"]))


def test_svg_folder_reader(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "x.svg").write_text(icon(RECTS).svg)
    (folder / "y.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="16" height="8"/>')
    icons = list(iter_svg_folder(folder))
    assert [(i.set, i.name, i.view_box) for i in icons] == [
        ("mine", "x", (0.0, 0.0, 32.0, 32.0)), ("mine", "y", (0.0, 0.0, 16.0, 8.0))
    ]


def test_normalize_source_caches_and_catalog_dedupes(tmp_path):
    shifted = RECTS.replace("M20 20h8v8h-8", "M21 20h8v8h-8")
    _write_set(tmp_path / "cache", "toyset", {
        "cat": RECTS,
        "cat-dark-skin-tone": RECTS.replace("#f00", "#420"),    # same geometry: dropped
        "cat-light-skin-tone": shifted,                          # same stem: dropped
        "dog": RECTS.replace("M0 0h10v10H0", "M1 0h10v10H1").replace("M20 20h8v8h-8", "M22 22h8v8h-8"),
        "ring": '<path fill="#f00" d="M0 0h20v20H0zM5 5v10h10V5z"/>' + RECTS,
    })
    cache = tmp_path / "norm"
    first = normalize_source(tmp_path / "cache", cache_dir=cache, jobs=1)
    assert len(list(cache.glob("toyset-*.jsonl"))) == 1
    again = normalize_source(tmp_path / "cache", cache_dir=cache, jobs=1)
    assert [(r.name, type(r).__name__) for r in again] == [(r.name, type(r).__name__) for r in first]
    entries = build_catalog(again)
    assert sorted(e.icon.name for e in entries) == ["cat", "dog"]
    by_name = {e.icon.name: e for e in entries}
    assert by_name["cat"].family == "cat" and by_name["cat"].split == split_of("toyset", "cat")
    # "dog" shares two of its four parts' exact geometry with "cat": one family, one split.
    assert by_name["dog"].family == "cat"


def test_split_is_a_pure_function_of_set_and_family():
    assert split_of("twemoji", "duck") == split_of("twemoji", "duck")
    assert 0.0 <= unit_hash("x") < 1.0
    shares = [split_of("twemoji", f"icon-{i}") for i in range(2000)]
    assert 0.07 < shares.count("dev") / 2000 < 0.13
    fci = [split_of("flat-color-icons", f"icon-{i}") for i in range(2000)]
    assert 0.35 < fci.count("dev") / 2000 < 0.45 and 0.35 < fci.count("tune") / 2000 < 0.45


def test_reserved_sets_are_read_only_for_evaluation_and_then_alone(tmp_path):
    _write_set(tmp_path / "cache", "toyset", {"a": RECTS})
    _write_set(tmp_path / "cache", "openmoji", {"b": RECTS, "c": RECTS.replace("#f00", "#0f0")})
    # Without the flag only the development set is read; with it only the reserved one.
    assert [i.set for i in iter_icons(tmp_path / "cache")] == ["toyset"]
    assert {i.set for i in iter_icons(tmp_path / "cache", evaluation=True)} == {"openmoji"}
    with pytest.raises(ValueError, match="development set"):
        list(iter_icons(tmp_path / "cache", sets=["toyset"], evaluation=True))
    results = normalize_source(tmp_path / "cache", sets=["openmoji"], jobs=1, evaluation=True)
    entries = build_catalog(results)
    assert entries and {e.split for e in entries} == {"eval"}
    assert split_of("fxemoji", "anything") == "eval"
    assert "eval" not in {split_of("twemoji", f"icon-{i}") for i in range(500)}
