"""Backend registries: checking names and options without building the backend."""

import pytest

from semlayer import registry
from semlayer.errors import InputError


def test_check_accepts_the_options_a_backend_takes():
    registry.check("complete", "classical", hull=False, settle_hull=True)
    registry.check("vectorize", "reuse", tolerance=0.5)
    registry.check("complete", "refined", grow=0.5)


def test_check_refuses_what_create_refuses():
    with pytest.raises(InputError, match="unknown segment backend 'nope'; available: .*classical"):
        registry.check("segment", "nope")
    with pytest.raises(InputError, match="the complete backend 'classical' has no option 'bogus'"):
        registry.check("complete", "classical", hull=False, bogus=1)
    with pytest.raises(InputError, match="the complete backend 'classical' has no option 'bogus'"):
        registry.create("complete", "classical", bogus=1)


def test_check_does_not_build_the_backend(monkeypatch):
    built = []
    registry.register("complete", "probe", lambda **options: built.append(options))
    try:
        registry.check("complete", "probe", anything=1)  # takes any keyword: the factory checks
        assert built == []
        registry.create("complete", "probe", anything=1)
        assert built == [{"anything": 1}]
    finally:
        registry._REGISTRIES["complete"].pop("probe")


def test_vectorizers_list_their_options_and_bad_values_are_input_errors():
    registry.check("vectorize", "reuse", tolerance=0.5, merge_tolerance=0.0)
    registry.check("vectorize", "fit", tolerance=0.5, corner_angle=30)
    with pytest.raises(InputError, match="the vectorize backend 'potrace' has no option 'merge_tolerance'"):
        registry.check("vectorize", "potrace", tolerance=0.5, merge_tolerance=0.0)
    with pytest.raises(InputError, match="the vectorize backend 'reuse': merge_tolerance must be a number"):
        registry.create("vectorize", "reuse", tolerance=0.5, merge_tolerance=-1)
    with pytest.raises(InputError, match="the vectorize backend 'fit': tolerance must be a positive number"):
        registry.create("vectorize", "fit", tolerance=0)


@pytest.mark.parametrize(
    "option, value, message",
    [
        ("hull_inside", "abc", "option 'hull_inside' must be a number, got 'abc'"),
        ("hull", 2, "option 'hull' must be true or false"),
        ("extension_depths", 3, "option 'extension_depths' must be a list"),
        ("extension_depths", ["a"], "option 'extension_depths' must be a list of numbers"),
        ("hull_evidence", "x", "option 'hull_evidence' must be a number, got 'x'"),
    ],
)
def test_option_values_of_the_wrong_type_are_input_errors(option, value, message):
    with pytest.raises(InputError, match=message):
        registry.check("complete", "classical", **{option: value})


def test_option_values_of_the_right_type_pass():
    registry.check("complete", "classical", hull_inside=1, hull_evidence=None, extension_depths=[0.5, 1])
    registry.check("segment", "classical", thin_radius=0.9)
