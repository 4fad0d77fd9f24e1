"""FilterParams: defaults, presets, validation messages, round trip."""

import math

import pytest

from agents.params import VARIANTS, FilterParams, ParamError


def test_defaults_are_the_multi_robot_set():
    p = FilterParams()
    assert p.variant == "ce-cbf"
    assert p.speed_limit == pytest.approx(0.2 * math.sqrt(2))
    assert p.k_abs == pytest.approx(0.14)
    assert (p.gp_length_scale, p.offset, p.h_c0) == (0.0, 0.4, 0.9)
    assert p.b == pytest.approx(0.7492265086143071)


def test_length_scale_zero_is_the_variants_own():
    assert FilterParams().length_scale == 0.14
    for variant in ("cbf-qp", "circulation", "ce-cbf-paper"):
        assert FilterParams(variant=variant).length_scale == 0.18


def test_a_set_length_scale_is_used_by_every_variant():
    for variant in VARIANTS:
        assert FilterParams(variant=variant, gp_length_scale=0.2).length_scale == 0.2


def test_static_preset_is_the_nonconvex_set():
    p = FilterParams.preset("static")
    assert p.k_abs == pytest.approx(p.inf_norm_bound)
    assert (p.gp_length_scale, p.offset, p.h_c0) == (0.14, 0.3, 0.8)
    assert p.b == pytest.approx(0.6733815834630369)


def test_moving_preset_equals_defaults():
    assert FilterParams.preset("moving") == FilterParams()


def test_from_mapping_applies_values_over_base():
    base = FilterParams.preset("static")
    p = FilterParams.from_mapping({"variant": "cbf-qp", "k_abs": 0.1}, base=base)
    assert (p.variant, p.k_abs, p.gp_length_scale) == ("cbf-qp", 0.1, 0.14)


def test_to_dict_round_trips():
    p = FilterParams(variant="circulation", offset=0.25)
    assert FilterParams.from_mapping(p.to_dict()) == p


def test_unknown_key_is_named_with_the_allowed_names():
    with pytest.raises(ParamError, match=r"'k_ab'.*allowed:.*k_abs"):
        FilterParams.from_mapping({"k_ab": 0.1})


def test_unknown_variant_lists_the_variants():
    with pytest.raises(ParamError, match="variant must be one of " + ", ".join(VARIANTS)):
        FilterParams(variant="ce")


@pytest.mark.parametrize(
    ("name", "value", "allowed"),
    [
        ("gp_length_scale", -0.1, r"gp_length_scale must be in \[0, inf\)"),
        ("min_sample_distance", -1.0, r"min_sample_distance must be in \[0, inf\)"),
        ("h_c0", 1.5, r"h_c0 must be in \(0, 1\]"),
        ("psi_1", 2.0, r"psi_1 must be in \(0, 1.5708\)"),
        ("lookahead", 0.0, r"lookahead must be in \(0, inf\)"),
    ],
)
def test_out_of_range_value_names_parameter_and_range(name, value, allowed):
    with pytest.raises(ParamError, match=allowed):
        FilterParams.from_mapping({name: value})


def test_k_abs_above_the_input_bound_is_rejected():
    with pytest.raises(ParamError, match=r"k_abs must be in \(0, 0.2\].*speed_limit/sqrt\(2\)"):
        FilterParams(k_abs=0.25)


def test_k_abs_equal_to_the_input_bound_is_allowed():
    p = FilterParams(k_abs=FilterParams().inf_norm_bound)
    assert p.k_abs == pytest.approx(0.2)


@pytest.mark.parametrize("value", [math.nan, math.inf, "0.1", True, None])
def test_non_numbers_are_rejected(value):
    with pytest.raises(ParamError, match="offset must be a finite number"):
        FilterParams(offset=value)


def test_unknown_preset_is_an_error():
    with pytest.raises(ParamError, match="unknown preset 'fast'"):
        FilterParams.preset("fast")
