import numpy as np
import pytest

from semlayer.backends.learned import features as ft
from semlayer.backends.learned.completer import WEIGHTS, RefinedCompleter, refine_stack
from semlayer.backends.learned.net import SKIP, RefinerNet, layer_shapes
from semlayer.types import AmodalPart
from tests.conftest import drawing_of, iou, painted_mask

DISC = '<circle cx="200" cy="260" r="120"/>'
COVER = '<rect x="230" y="120" width="200" height="280"/>'


def _disc_stack():
    """A disc cut flat by the square above it, completed as seen (the right half hidden)."""
    from semlayer.backends.classical import shapes as geo
    from semlayer.backends.classical.masks import erode

    drawing = drawing_of(DISC, COVER)
    disc, cover = painted_mask(DISC), painted_mask(COVER)
    seen = disc & ~cover
    shape = erode(seen, 3.0)
    ring = RefinedCompleter._traced_outline(shape, np.array([[0, 0], [0, 1], [1, 1]], float))
    part = AmodalPart(id=0, visible=seen, amodal=seen, fragments=(0,), shape=shape, outline=(ring,), method="visible")
    top = AmodalPart(id=1, visible=cover, amodal=cover, fragments=(1,), method="visible")
    assert geo.signed_area(ring) != 0
    return drawing, part, top, disc


def test_area_resample_is_the_mean_over_each_cell():
    mask = np.zeros((512, 512), np.float32)
    mask[100:228, 100:164] = 1.0  # 128 x 64 px: the left half of a 128 px crop
    crop = ft.Crop(y0=100, x0=100, side=128)
    out = ft.area_resample(mask, crop)
    assert out.shape == (ft.RESOLUTION, ft.RESOLUTION)
    assert np.allclose(out[:, :32], 1.0) and np.allclose(out[:, 32:], 0.0)
    # Off the canvas counts as empty; the mean stays a coverage.
    off = ft.area_resample(np.ones((512, 512), np.float32), ft.Crop(y0=-64, x0=-64, side=128))
    assert np.allclose(off[32:, 32:], 1.0) and np.allclose(off[:32], 0.0)


def test_upsample_puts_cells_back_at_their_pixels():
    crop = ft.Crop(y0=-20, x0=300, side=256)  # runs off the top and the right
    cells = np.zeros((ft.RESOLUTION, ft.RESOLUTION))
    cells[:, : ft.RESOLUTION // 2] = 1.0
    values, (rows, cols) = ft.upsample(cells, crop, (512, 512))
    assert (rows.start, rows.stop, cols.start, cols.stop) == (0, 236, 300, 512)
    assert values.shape == (236, 212)
    assert np.all(values[:, :120] > 0.99) and np.all(values[:, 136:] < 0.01)  # the edge at x = 428


def test_crop_covers_the_part_and_the_upper_area_near_it():
    amodal = np.zeros((512, 512), bool)
    amodal[200:300, 100:160] = True
    above = np.zeros((512, 512), bool)
    above[220:280, 150:400] = True  # runs on to the right, beyond half the part's size
    above[500:, 500:] = True  # far away
    crop = ft.crop_for(amodal, above)
    assert crop.y0 <= 200 and crop.x0 <= 100 and crop.y0 + crop.side >= 300
    assert 210 <= crop.x0 + crop.side <= 215  # the box reaches 50 px (half of 100) beyond the part
    assert crop.side == 110
    assert ft.crop_for(np.zeros((512, 512), bool), above) is None


def test_stack_context():
    a = np.zeros((4, 4), bool)
    a[:, :3] = True
    b = np.zeros((4, 4), bool)
    b[:, 2:] = True
    visible, above, below = ft.stack_context([a, b])
    assert (visible[0] == (a & ~b)).all() and (visible[1] == b).all()
    assert (above[0] == b).all() and not above[1].any()
    assert not below[0].any() and (below[1] == a).all()


def _constant_net(value: float):
    def net(x):
        return np.full((len(x), ft.RESOLUTION, ft.RESOLUTION), value, np.float32)

    return net


def test_refine_grows_a_part_only_under_the_parts_above_it():
    drawing, part, top, disc = _disc_stack()
    grown, same = refine_stack(drawing, [part, top], _constant_net(10.0))
    assert same is top
    added = grown.amodal & ~part.amodal
    assert added.any() and not (added & ~top.amodal).any()
    assert (grown.amodal & ~top.amodal == part.amodal & ~top.amodal).all()  # the drawing is the same
    assert grown.method == "visible+refined" and grown.outline is not None and len(grown.outline) == 1
    # A net that agrees with the completion changes nothing.
    assert refine_stack(drawing, [part, top], _constant_net(-10.0))[0] is part


def test_refine_drops_slivers_along_the_outlines_above():
    drawing, part, top, _ = _disc_stack()

    def blurred(x):  # "in" only within a cell of the part: the blur of resampling
        return np.where(x[:, 0] > 0.05, 10.0, -10.0).astype(np.float32)

    assert refine_stack(drawing, [part, top], blurred)[0] is part


def test_the_shipped_refiner_grows_the_cut_disc_towards_its_whole_under_the_square():
    from semlayer.stages.complete import settle

    drawing, part, top, disc = _disc_stack()
    before = iou(part.amodal, disc)
    refined, same = settle(drawing, [part, top], backend=RefinedCompleter())
    assert same is top
    assert iou(refined.amodal, disc) > before + 0.02
    # A lower bar for growing grows it further; the ellipse prior's parts are kept.
    bolder = settle(drawing, [part, top], backend=RefinedCompleter(grow=0.0))[0]
    assert iou(bolder.amodal, disc) > iou(refined.amodal, disc) + 0.03
    from dataclasses import replace

    fitted = replace(part, method="ellipse")
    assert settle(drawing, [fitted, top], backend=RefinedCompleter(grow=0.0))[0] is fitted


def test_settle_accepts_shrinking_under_the_parts_above_but_nothing_outside():
    from dataclasses import replace

    from semlayer.stages.complete import settle

    drawing, part, top, disc = _disc_stack()
    grown = replace(part, amodal=disc)

    class Shrink:
        def settle(self, drawing, stack):
            return [replace(stack[0], amodal=stack[0].visible), stack[1]]

    assert settle(drawing, [grown, top], backend=Shrink())[0].amodal.sum() < disc.sum()

    class Cut:
        def settle(self, drawing, stack):
            return [replace(stack[0], amodal=stack[0].amodal & ~painted_mask('<rect x="60" y="200" width="40" height="40"/>')), stack[1]]

    with pytest.raises(ValueError, match="outside the parts above it"):
        settle(drawing, [grown, top], backend=Cut())


def test_refiner_weights_must_fit_the_network(tmp_path):
    shapes = layer_shapes(len(ft.CHANNELS))
    weights = {k: np.zeros(s, np.float32) for k, s in shapes.items()}
    net = RefinerNet(weights, len(ft.CHANNELS))
    x = np.zeros((2, len(ft.CHANNELS), 16, 16), np.float32)
    x[:, 1, :8] = 1.0
    out = net(x)
    assert out.shape == (2, 16, 16)
    assert np.allclose(out[:, :8], SKIP) and np.allclose(out[:, 8:], -SKIP)  # zero weights: the completion
    del weights["d1a.w"]
    with pytest.raises(ValueError, match="d1a.w"):
        RefinerNet(weights, len(ft.CHANNELS))
    assert WEIGHTS.is_file()
    RefinerNet.load(WEIGHTS, len(ft.CHANNELS))


def test_numpy_network_matches_the_torch_one():
    torch = pytest.importorskip("torch")
    from semlayer.training.refine import torch_refiner

    torch.manual_seed(0)
    model = torch_refiner(len(ft.CHANNELS))
    x = np.random.default_rng(0).random((2, len(ft.CHANNELS), 32, 32), dtype=np.float32)
    with torch.no_grad():
        want = model(torch.from_numpy(x)).numpy()
    got = RefinerNet(model.numpy_weights(), len(ft.CHANNELS))(x)
    assert np.abs(got - want).max() < 1e-4
