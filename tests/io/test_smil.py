"""SMIL animations are settled to the drawing they end on (animated icon sets draw their
strokes in: the static document alone shows little or nothing)."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from semlayer import decompose
from semlayer.errors import InputError
from semlayer.io.smil import clock_seconds, settle_animations
from semlayer.io.svg_safe import local_name, parse_svg
from semlayer.stages.rasterize import make_canvas, render_svg

NS = 'xmlns="http://www.w3.org/2000/svg"'


def settled(body: str) -> tuple[ET.Element, list[str]]:
    return parse_svg(f'<svg {NS} viewBox="0 0 24 24">{body}</svg>'.encode())


def by_id(root: ET.Element, ident: str) -> ET.Element:
    return next(el for el in root.iter() if el.get("id") == ident)


@pytest.mark.parametrize(
    "text,seconds",
    [("2s", 2.0), ("300ms", 0.3), ("1.5", 1.5), ("1min", 60.0), ("0.1h", 360.0), ("01:02", 62.0), ("1:00:01", 3601.0), ("x", None)],
)
def test_clock_values(text, seconds):
    assert clock_seconds(text) == (pytest.approx(seconds) if seconds is not None else None)


def test_a_stroke_drawn_in_is_drawn_whole_and_the_animation_removed():
    svg = (
        f'<svg {NS} viewBox="0 0 24 24"><path d="M4 12h16" fill="none" stroke="#000" stroke-width="2" '
        'stroke-dasharray="16" stroke-dashoffset="16"><animate fill="freeze" attributeName="stroke-dashoffset" '
        'dur="0.4s" values="16;0"/></path></svg>'
    ).encode()
    canvas = make_canvas((0, 0, 24, 24), 96)
    assert (render_svg(svg, canvas) > 0.5).sum() == 0  # the static document draws nothing
    root, warnings = parse_svg(svg)
    path = next(el for el in root.iter() if local_name(el.tag) == "path")
    assert path.get("stroke-dashoffset") == "0"
    assert not [el for el in root.iter() if local_name(el.tag) == "animate"]
    assert any("SMIL" in w for w in warnings)
    icon = decompose(svg)
    assert len(icon.layers) == 1 and icon.layers[0].part.kind in ("open", "thin")


def test_the_animation_that_begins_last_wins_following_syncbase_references():
    root, _ = settled(
        '<path id="p" d="M0 0H9" stroke-dashoffset="4">'
        '<animate id="a" fill="freeze" attributeName="stroke-dashoffset" begin="0.7s;a.begin+6s" dur="0.4s" values="4;0"/>'
        '<animate fill="freeze" attributeName="stroke-dashoffset" begin="a.begin+1.2s" dur="0.4s" values="0;4"/>'
        '<animate fill="freeze" attributeName="stroke-dashoffset" begin="a.end+2s" dur="0.4s" to="1"/>'
        '<set fill="freeze" attributeName="d" begin="a.begin+1.8s" to="M1 1H9"/></path>'
    )
    p = by_id(root, "p")
    assert p.get("stroke-dashoffset") == "1" and p.get("d") == "M1 1H9"


def test_animations_that_let_go_repeat_for_ever_or_wait_for_an_event_leave_the_document_value():
    root, _ = settled(
        '<circle id="c" r="3" opacity="0.5" fill="#000">'
        '<animate attributeName="opacity" dur="1s" values="0.5;1"/>'  # fill="remove": lets go
        '<animate attributeName="r" dur="1s" values="3;5" repeatCount="indefinite" fill="freeze"/>'
        '<set attributeName="fill" to="#f00" begin="click"/></circle>'
    )
    c = by_id(root, "c")
    assert (c.get("opacity"), c.get("r"), c.get("fill")) == ("0.5", "3", "#000")


def test_a_set_without_dur_holds_its_value_and_overrides_the_style():
    root, _ = settled('<path id="p" d="M0 0H9" style="opacity:0;stroke:#000"><set attributeName="opacity" begin="0.9s" to="1"/></path>')
    p = by_id(root, "p")
    assert p.get("opacity") == "1" and "opacity" not in p.get("style", "")


def test_href_targets_transforms_and_self_references():
    root, warnings = settled(
        '<rect id="r" width="4" height="4" transform="scale(2)"/>'
        '<animate href="#r" attributeName="width" dur="1s" to="8" fill="freeze"/>'
        '<g id="g"><animateTransform attributeName="transform" type="translate" dur="1s" values="0 0;3 4" fill="freeze" additive="sum"/></g>'
        '<g id="loop"><animate id="x" attributeName="opacity" begin="x.end" dur="1s" to="0" fill="freeze"/></g>'
        '<path id="m" d="M0 0H1"><animateMotion dur="1s" path="M0 0H9" fill="freeze"/></path>'
    )
    assert by_id(root, "r").get("width") == "8"
    assert by_id(root, "g").get("transform") == "translate(3 4)"
    assert by_id(root, "loop").get("opacity") is None  # begins only after itself ends: never
    assert any("animateMotion" in w for w in warnings)


def test_without_animations_nothing_changes():
    root = ET.fromstring(f'<svg {NS} viewBox="0 0 4 4"><path d="M0 0H4" stroke-dashoffset="2"/></svg>')
    before = ET.tostring(root)
    warnings: list[str] = []
    settle_animations(root, warnings)
    assert ET.tostring(root) == before and warnings == []


def test_an_animated_line_md_style_icon_gives_its_whole_drawing():
    """A stroke drawn in, then a badge faded in (the pattern of Iconify's line-md set)."""
    svg = (
        f'<svg {NS} viewBox="0 0 24 24"><g fill="none" stroke="#000" stroke-width="2" stroke-linecap="round">'
        '<path stroke-dasharray="64" stroke-dashoffset="64" d="M4 4h12v16h-12Z">'
        '<animate fill="freeze" attributeName="stroke-dashoffset" dur="0.6s" values="64;0"/></path>'
        '<circle cx="17" cy="17" r="4" fill="#fff" opacity="0"><set fill="freeze" attributeName="opacity" begin="0.6s" to="1"/></circle>'
        "</g></svg>"
    ).encode()
    icon = decompose(svg)
    canvas = make_canvas((0, 0, 24, 24), 512)
    root, _ = parse_svg(svg)
    from semlayer.io.svg_safe import to_bytes

    want = render_svg(to_bytes(root), canvas) >= 0.5
    got = render_svg(icon.to_svg().encode(), canvas) >= 0.5
    assert want.sum() > 0.05 * want.size
    assert np.logical_and(want, got).sum() / np.logical_or(want, got).sum() > 0.95
    assert len(icon.layers) == 2
    assert not math.isnan(icon.stroke_width_user)



def test_animations_cannot_bring_in_references_the_sanitizer_refuses():
    root, warnings = settled(
        '<defs><rect id="a" width="2" height="2"/></defs>'
        '<rect id="r" width="4" height="4" fill="#000">'
        '<set attributeName="onclick" to="alert(1)" fill="freeze"/></rect>'
        '<g id="g"><set attributeName="fill" to="url(#a)" fill="freeze"/></g>'
        '<use href="#a"><set attributeName="href" to="http://example.com/x.svg#a" fill="freeze"/>'
        '<set attributeName="xlink:href" to="file:///etc/passwd" fill="freeze"/></use>'
    )
    text = ET.tostring(root).decode()
    assert "example.com" not in text and "passwd" not in text and "onclick" not in text
    assert by_id(root, "r").get("fill") == "#000" and by_id(root, "g").get("fill") == "url(#a)"
    assert any("not applied" in w and "href" in w for w in warnings)
    with pytest.raises(InputError, match="external reference"):
        settled('<rect width="4" height="4"><set attributeName="fill" to="url(http://example.com/p.svg#g)" fill="freeze"/></rect>')


def test_an_exit_animation_that_ends_on_nothing_reads_the_document_as_it_stands():
    """line-md's "-out" icons draw themselves away: the end is empty, so the reader takes
    the document as it stands (with a warning) instead of refusing an empty drawing."""
    from semlayer.io.read import read_icon

    svg = (
        f'<svg {NS} viewBox="0 0 24 24"><rect x="4" y="4" width="16" height="16" fill="none" stroke="#000" '
        'stroke-width="2" stroke-dasharray="64"><animate fill="freeze" attributeName="stroke-dashoffset" '
        'begin="0.7s" dur="0.5s" values="0;64"/></rect></svg>'
    ).encode()
    icon = read_icon(svg)
    assert any("exit animation" in w for w in icon.warnings) and b"animate" not in icon.svg_bytes
    assert b'stroke-dashoffset' not in icon.svg_bytes
    layered = decompose(svg)
    assert len(layered.layers) == 1 and layered.layers[0].part.kind == "closed"


@pytest.mark.parametrize(
    "attrs,fraction,value",
    [
        ('values="0;11"', 0.5, "5.5"),
        ('values="12 12;0 0"', 0.25, "9 9"),
        ('values="0;2;0" keyTimes="0;.2;1"', 0.1, "1"),
        ('values="0;2;0" keyTimes="0;.2;1"', 0.6, "1"),
        ('values="0;1" calcMode="discrete"', 0.7, "0"),
        ('from="1" to="3"', 0.5, "2"),
        ('values="red;blue"', 0.6, "red"),
        ('values="0;11"', 1.0, "11"),
    ],
)
def test_a_frame_interpolates_key_values(attrs, fraction, value):
    from semlayer.io.smil import _value_at

    el = ET.fromstring(f'<animate {NS} attributeName="r" dur="1s" {attrs}/>')
    assert _value_at(el, fraction) == value


PULSE = (
    '<circle cx="12" cy="12" r="0" fill="#000"><animate attributeName="r" dur="1.2s" repeatCount="indefinite" '
    'values="0;11"/><animate attributeName="opacity" dur="1.2s" repeatCount="indefinite" values="1;0"/></circle>'
)
RING = (
    '<path fill="#000" d="M12,1A11,11,0,1,0,23,12,11,11,0,0,0,12,1Zm0,20a9,9,0,1,1,9-9A9,9,0,0,1,12,21Z" '
    'transform="matrix(0 0 0 0 12 12)"><animateTransform attributeName="transform" dur="1.2s" repeatCount="indefinite" '
    'type="translate" values="12 12;0 0"/><animateTransform additive="sum" attributeName="transform" dur="1.2s" '
    'repeatCount="indefinite" type="scale" values="0;1"/></path>'
)


@pytest.mark.parametrize("body", [PULSE, RING, PULSE.replace('dur="1.2s"', 'begin="-0.5s" dur="1.2s"')])
def test_animations_that_never_rest_on_a_drawing_give_their_busiest_frame(body):
    """svg-spinners' pulses loop for ever from nothing (r 0, or scaled to 0): neither the
    end nor the document draws anything, so the frame of the first cycle with the most ink
    is read, with a warning that names its time."""
    from semlayer.io.read import read_icon

    svg = f'<svg {NS} viewBox="0 0 24 24">{body}</svg>'.encode()
    icon = read_icon(svg)
    assert any("the frame at" in w for w in icon.warnings) and b"animate" not in icon.svg_bytes
    ink = render_svg(icon.svg_bytes, make_canvas((0, 0, 24, 24), 96)) >= 0.5
    assert ink[48, 48] == (body is not RING)  # a disc; the ring is hollow
    assert 10 < np.count_nonzero(ink[48]) < 96  # grown part of the way, not to nothing
    assert len(decompose(svg).layers) == 1


def test_a_frame_composes_additive_transforms_in_begin_order():
    root, warnings = parse_svg(f'<svg {NS} viewBox="0 0 24 24">{RING}</svg>'.encode(), animations=0.6)
    assert by_id_free_path(root).get("transform") == "translate(6 6) scale(0.5)"
    assert any("the frame at 0.6 s" in w for w in warnings)


def by_id_free_path(root: ET.Element) -> ET.Element:
    return next(el for el in root.iter() if local_name(el.tag) == "path")


def test_animations_that_end_faint_read_the_document_instead():
    """Dots that fade to 20 % opacity end on no ink the rasterizer sees: the document (its
    first dot at full opacity) is read, not refused as empty."""
    from semlayer.io.read import read_icon

    svg = (
        f'<svg {NS} viewBox="0 0 24 24"><circle cx="4" cy="12" r="3"><animate fill="freeze" attributeName="opacity" '
        'dur="0.75s" values="1;.2"/></circle><circle cx="12" cy="12" r="3" opacity=".4"><animate fill="freeze" '
        'attributeName="opacity" dur="0.75s" begin="0.15s" values="1;.2"/></circle></svg>'
    ).encode()
    icon = read_icon(svg)
    assert any("exit animation" in w for w in icon.warnings)
    assert len(decompose(svg).layers) == 1
