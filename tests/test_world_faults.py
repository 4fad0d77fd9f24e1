"""LiDAR fault model: statistics of each fault, and seeded, deterministic faulty scans in Sim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from schemas.scenario import parse_scenario
from world.lidar import apply_faults
from world.sim import Sim

RANGE = 0.5
TOP = np.float32(RANGE)
N = 200_000  # rays per statistic: 5 sigma of a 3.5 % rate is 0.2 %


def faulty(ranges, seed=0, **rates):
    return apply_faults(
        np.asarray(ranges, np.float32), max_range=RANGE, rng=np.random.default_rng(seed), **rates
    )


def five_sigma(p: float, n: int) -> float:
    return 5 * math.sqrt(p * (1 - p) / n)


def test_all_rates_zero_returns_the_scan_untouched():
    exact = np.array([[0.1, 0.5, 0.3]], np.float32)
    out = apply_faults(exact, max_range=RANGE, rng=np.random.default_rng(0))
    assert out is exact


def test_dropout_fraction_matches_the_rate():
    out = faulty(np.full((1, N), 0.3), dropout=0.035)
    lost = np.mean(out == TOP)
    assert abs(lost - 0.035) < five_sigma(0.035, N)
    assert np.all((out == TOP) | (out == np.float32(0.3)))


def test_dropout_leaves_rays_without_a_return_alone():
    out = faulty(np.full((1, 1000), RANGE), dropout=1.0)
    assert np.all(out == TOP)


def test_dropout_of_one_loses_every_return():
    assert np.all(faulty(np.full((2, 100), 0.2), dropout=1.0) == TOP)


def test_outlier_fraction_matches_the_rate_on_rays_without_a_return():
    out = faulty(np.full((1, N), RANGE), outliers=0.014)
    wild = out < TOP
    assert abs(np.mean(wild) - 0.014) < five_sigma(0.014, N)


def test_outliers_also_replace_returns():
    out = faulty(np.full((1, N), 0.3), outliers=0.014)
    assert abs(np.mean(out != np.float32(0.3)) - 0.014) < five_sigma(0.014, N)


def test_outlier_ranges_are_uniform_over_the_range():
    out = faulty(np.full((1, N), RANGE), outliers=1.0)
    assert out.min() >= 0 and out.max() < TOP
    counts, _ = np.histogram(out, bins=10, range=(0.0, RANGE))
    expected = N / 10
    chi2 = float(np.sum((counts - expected) ** 2 / expected))
    assert chi2 < 30  # 9 degrees of freedom: P(chi2 > 30) ~ 4e-4


def test_relative_noise_has_zero_mean_and_the_given_std():
    r = 0.3
    out = faulty(np.full((1, N), r), noise=0.03)
    e = out.astype(float) / r - 1
    assert abs(e.mean()) < 5 * 0.03 / math.sqrt(N)
    assert e.std() == pytest.approx(0.03, rel=0.02)


def test_noise_scales_with_the_true_range():
    out = faulty(np.array([np.full(N, 0.1), np.full(N, 0.4)]), noise=0.03)
    near, far = out.astype(float).std(axis=1)
    assert far / near == pytest.approx(4.0, rel=0.03)


def test_noise_leaves_rays_without_a_return_alone():
    assert np.all(faulty(np.full((1, 1000), RANGE), noise=0.5) == TOP)


def test_noisy_returns_stay_returns_within_zero_and_the_range():
    out = faulty(np.array([np.full(N, 0.49), np.full(N, 0.01)]), noise=2.0)
    assert np.all(out >= 0) and np.all(out < TOP)
    assert np.any(out == 0) and np.any(out == np.nextafter(TOP, np.float32(0)))


def test_faulty_scans_are_float32():
    assert faulty(np.full((1, 10), 0.3), noise=0.1, dropout=0.1, outliers=0.1).dtype == np.float32


def test_same_seed_same_faults_other_seed_other_faults():
    rates = dict(noise=0.03, dropout=0.035, outliers=0.014)
    exact = np.full((4, 360), 0.3)
    assert np.array_equal(faulty(exact, 1, **rates), faulty(exact, 1, **rates))
    assert not np.array_equal(faulty(exact, 1, **rates), faulty(exact, 2, **rates))


# ---- in the simulator ---------------------------------------------------------------


def boxed(lidar: str = ""):
    text = f"""
name = "t"
duration = 100.0
[lidar]
{lidar}
[[obstacles]]
segment = [[0.3, -1.0], [0.3, 1.0]]
[[obstacles]]
circle = {{ center = [-0.2, 0.25], radius = 0.05 }}
[[robots]]
name = "r0"
start = [0.0, 0.0, 0.3]
goal = [0.0, 0.5]
[[robots]]
name = "r1"
start = [0.0, -0.3, 0.0]
goal = [0.0, -0.8]
"""
    return parse_scenario(text, source="test")


ROBOTARIUM = 'model = "robotarium"'
COMMANDS = np.array([[0.1, 0.5], [0.05, -0.3]])


def test_rates_of_zero_give_exact_scans_bit_for_bit():
    zero = Sim(boxed("noise = 0.0\ndropout = 0\noutliers = 0\nseed = 8"))
    assert np.array_equal(zero.scans(), Sim(boxed()).scans())


def test_faulty_scans_differ_from_exact_ones():
    assert not np.array_equal(Sim(boxed(ROBOTARIUM)).scans(), Sim(boxed()).scans())


def test_same_scenario_and_commands_give_identical_scans_and_poses():
    runs = []
    for _ in range(2):
        sim = Sim(boxed(ROBOTARIUM))
        scans = []
        for _ in range(20):
            scans.append(sim.scans().copy())
            sim.step(COMMANDS)
        runs.append((np.array(scans), sim.poses()))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


def test_faults_are_fresh_every_tick():
    sim = Sim(boxed(ROBOTARIUM))
    first = sim.scans().copy()
    sim.step(np.zeros((2, 2)))  # same poses, next tick
    assert not np.array_equal(sim.scans(), first)


def test_a_scan_depends_on_the_tick_not_on_which_scans_were_read():
    every, last = Sim(boxed(ROBOTARIUM)), Sim(boxed(ROBOTARIUM))
    for _ in range(10):
        every.scans()
        every.step(COMMANDS)
        last.step(COMMANDS)
    assert np.array_equal(every.scans(), last.scans())


def test_the_scenario_seed_chooses_the_faults():
    a = Sim(boxed(ROBOTARIUM + "\nseed = 1")).scans()
    assert np.array_equal(a, Sim(boxed(ROBOTARIUM), seed=1).scans())
    assert not np.array_equal(a, Sim(boxed(ROBOTARIUM)).scans())


def test_reset_without_a_seed_repeats_the_constructor_seed():
    sim = Sim(boxed(ROBOTARIUM), seed=5)
    first = sim.scans().copy()
    sim.reset()
    assert np.array_equal(sim.scans(), first)
    sim.reset(seed=6)
    assert sim.seed == 6 and not np.array_equal(sim.scans(), first)


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_a_bad_seed_is_rejected(seed):
    with pytest.raises(ValueError, match="seed must be a whole number >= 0"):
        Sim(boxed(), seed=seed)


def test_faults_do_not_move_the_robots():
    exact, noisy = Sim(boxed()), Sim(boxed(ROBOTARIUM))
    for _ in range(20):
        noisy.scans()
        exact.step(COMMANDS)
        noisy.step(COMMANDS)
    assert np.array_equal(exact.poses(), noisy.poses())


def test_robotarium_dropout_rate_over_a_run():
    exact, noisy = Sim(boxed()), Sim(boxed().with_overrides(lidar={"model": "robotarium"}))
    hits = lost = 0
    for _ in range(50):
        e, f = exact.scans(), noisy.scans()
        returns = e < TOP
        hits += int(returns.sum())
        lost += int((returns & (f == TOP)).sum())
        exact.step(np.zeros((2, 2)))
        noisy.step(np.zeros((2, 2)))
    # A lost return is a dropout (3.5 %) not replaced by an outlier (1.4 %).
    p = 0.035 * (1 - 0.014)
    assert hits > 5000 and abs(lost / hits - p) < five_sigma(p, hits)
