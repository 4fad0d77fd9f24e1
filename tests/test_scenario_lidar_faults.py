"""The [lidar] fault keys: noise, dropout, outliers, delay, seed and the model shorthand."""

from __future__ import annotations

import pytest

from schemas.scenario import (
    LIDAR_MODELS,
    LidarConfig,
    ScenarioError,
    load_scenario,
    parse_scenario,
    scenario_to_toml,
)

ROBOT = """
[[robots]]
name = "tb0"
start = [0.0, 0.0, 0.0]
goal = [1.0, 0.0]
"""


def with_lidar(body: str, dt: float = 0.02):
    text = f'name = "t"\nduration = 10.0\ndt = {dt}\n[lidar]\n{body}\n{ROBOT}'
    return parse_scenario(text, source="test.toml")


def errors_of(body: str, dt: float = 0.02) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        with_lidar(body, dt)
    return info.value.errors


def test_faults_default_to_none_delay_zero_and_seed_zero():
    lidar = with_lidar("").lidar
    assert (lidar.noise, lidar.dropout, lidar.outliers, lidar.delay, lidar.seed) == (0, 0, 0, 0, 0)
    assert lidar.model is None and not lidar.faulty


def test_explicit_fault_keys_are_stored():
    lidar = with_lidar("noise = 0.05\ndropout = 0.1\noutliers = 0.02\ndelay = 0.06\nseed = 7").lidar
    assert lidar == LidarConfig(noise=0.05, dropout=0.1, outliers=0.02, delay=0.06, seed=7)
    assert lidar.faulty


def test_robotarium_model_sets_the_published_rates():
    lidar = with_lidar('model = "robotarium"').lidar
    assert (lidar.noise, lidar.dropout, lidar.outliers) == (0.03, 0.035, 0.014)
    assert lidar.model == "robotarium"


def test_explicit_rates_win_over_the_model():
    lidar = with_lidar('model = "robotarium"\ndropout = 0.0').lidar
    assert (lidar.noise, lidar.dropout, lidar.outliers) == (0.03, 0.0, 0.014)


def test_unknown_model_is_rejected_naming_the_known_ones():
    (error,) = errors_of('model = "velodyne"')
    assert error.startswith("lidar.model: unknown model")
    assert all(name in error for name in LIDAR_MODELS)


@pytest.mark.parametrize("key", ["dropout", "outliers"])
@pytest.mark.parametrize("value", [-0.1, 1.5])
def test_probabilities_outside_0_1_are_rejected(key, value):
    (error,) = errors_of(f"{key} = {value}")
    assert error.startswith(f"lidar.{key}:")


def test_a_probability_of_one_is_allowed():
    assert with_lidar("dropout = 1.0\noutliers = 1").lidar.dropout == 1.0


def test_negative_noise_is_rejected():
    (error,) = errors_of("noise = -0.01")
    assert error.startswith("lidar.noise: must be >= 0")


def test_non_numeric_rate_is_rejected():
    (error,) = errors_of('noise = "3%"')
    assert error.startswith("lidar.noise: expected a number")


def test_delay_must_be_a_whole_multiple_of_dt():
    (error,) = errors_of("delay = 0.03")
    assert error.startswith("lidar.delay: 0.03 s is not a whole multiple of dt = 0.02 s")
    assert "use e.g. 0.04" in error


def test_negative_delay_is_rejected():
    (error,) = errors_of("delay = -0.02")
    assert error.startswith("lidar.delay: must be >= 0")


def test_delay_in_ticks():
    s = with_lidar("period = 0.05\ndelay = 0.1", dt=0.05)
    assert s.scan_delay_ticks == 2


@pytest.mark.parametrize("seed", ["-1", "1.5", "true", '"a"'])
def test_seed_must_be_a_whole_number_at_least_zero(seed):
    (error,) = errors_of(f"seed = {seed}")
    assert error.startswith("lidar.seed: expected a whole number >= 0")


def test_every_fault_error_is_reported_at_once():
    errors = errors_of('noise = -1\ndropout = 2\nmodel = "x"\ndelay = 0.01\nseed = -3')
    assert sorted(e.split(":")[0] for e in errors) == [
        "lidar.delay",
        "lidar.dropout",
        "lidar.model",
        "lidar.noise",
        "lidar.seed",
    ]


@pytest.mark.parametrize(
    "body",
    [
        'model = "robotarium"',
        'model = "robotarium"\noutliers = 0.1\nseed = 4',
        "noise = 0.01\ndropout = 0.2\ndelay = 0.04\nseed = 9",
    ],
)
def test_fault_keys_round_trip_through_toml(body):
    s = with_lidar(body)
    assert parse_scenario(scenario_to_toml(s), source="again") == s


def test_exact_lidar_writes_no_fault_keys():
    text = scenario_to_toml(load_scenario("swap4"))
    for key in ("noise", "dropout", "outliers", "delay", "seed", "model"):
        assert f"\n{key} =" not in text


def test_with_overrides_switches_on_the_model_and_seed():
    s = load_scenario("swap4").with_overrides(lidar={"model": "robotarium", "seed": 3})
    assert (s.lidar.noise, s.lidar.dropout, s.lidar.outliers, s.lidar.seed) == (
        0.03,
        0.035,
        0.014,
        3,
    )
    assert parse_scenario(s.source_text, source="again") == s


def test_with_overrides_of_the_model_replaces_the_rates_it_had_set():
    s = with_lidar('model = "robotarium"\nnoise = 0.1')
    cleared = s.with_overrides(lidar={"model": None})
    assert cleared.lidar == LidarConfig()


def test_with_overrides_rejects_an_invalid_lidar_key():
    with pytest.raises(ScenarioError, match="lidar.dropout"):
        load_scenario("swap4").with_overrides(lidar={"dropout": 3.0})
