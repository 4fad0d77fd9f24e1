"""Both published step-vector files verify (the logic of ``zencbf verify-steps``)."""

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from tools.bench import filter as bench_filter
from tools.bench import verify_steps

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module", params=["nonconvex_steps.npz", "swap4_steps.npz"])
def agreement(request):
    sf = verify_steps.load_step_file(DATA / request.param)
    return verify_steps.compare(sf, variant="ce-cbf-paper", name=request.param)


def test_u_agrees_on_99_percent_of_steps_within_1e_5(agreement):
    assert agreement.steps_compared > 1000
    assert agreement.p99_abs_du <= 1e-5


def test_hold_is_identical_on_every_compared_step(agreement):
    assert agreement.hold_mismatches == 0


def test_k_cir_agrees_within_1e_5(agreement):
    assert agreement.max_abs_dk_cir <= 1e-5


def test_worst_step_is_as_close_as_an_independent_implementation(agreement):
    assert agreement.max_abs_du <= 1e-4


def test_the_four_barely_feasible_nonconvex_steps_keep_the_previous_input():
    sf = verify_steps.load_step_file(DATA / "nonconvex_steps.npz")
    out = verify_steps.replay(sf)
    assert np.flatnonzero(out["infeasible"][:, 0]).tolist() == [453, 863, 961, 964]
    for t in (453, 863, 961, 964):
        assert out["u"][t, 0].tolist() == out["u"][t - 1, 0].tolist()


def test_cli_json_reports_agreement_and_exits_zero(capsys):
    ns = argparse.Namespace(file=str(DATA / "swap4_steps.npz"), variant="ce-cbf-paper", json=True)
    assert verify_steps.main(ns) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is True
    for key in ("steps_compared", "max_abs_du", "p99_abs_du", "max_abs_dk_cir", "hold_mismatches"):
        assert key in out


def test_cli_fails_with_exit_one_for_a_variant_that_disagrees(capsys):
    ns = argparse.Namespace(file=str(DATA / "swap4_steps.npz"), variant="cbf-qp", json=True)
    assert verify_steps.main(ns) == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False


def test_cli_missing_file_is_a_clear_error_with_exit_two(tmp_path, capsys):
    ns = argparse.Namespace(file=str(tmp_path / "nope.npz"), variant="ce-cbf-paper", json=False)
    assert verify_steps.main(ns) == 2
    assert "no such file" in capsys.readouterr().err


def test_cli_non_npz_file_is_a_clear_error_with_exit_two(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_text("not an archive")
    ns = argparse.Namespace(file=str(bad), variant="ce-cbf-paper", json=False)
    assert verify_steps.main(ns) == 2
    assert "not a NumPy .npz archive" in capsys.readouterr().err


def test_npz_without_the_step_arrays_is_a_clear_error(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, x=np.zeros(3))
    with pytest.raises(verify_steps.StepFileError, match="lacks array"):
        verify_steps.load_step_file(path)


def test_bench_reports_the_statistics(capsys):
    ns = argparse.Namespace(
        file=str(DATA / "swap4_steps.npz"),
        variant="ce-cbf-paper",
        qp_backend="exact",
        repeat=1,
        json=True,
    )
    assert bench_filter.main(ns) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"] == 1048
    assert 0 < out["median_us"] <= out["p99_us"]
    assert out["mean_us"] > 0
    assert out["cpu_mean_us"] > 0 and out["cpu_mean_us_all_steps"] > 0
    # u_nom clipped to the box meets every row in 240 of them: no solver needed
    assert out["qp_solver_counts"] == {"exact": 808, "box": 240}
    assert set(out["median_us_by_solver"]) == {"exact", "box"}


def test_bench_times_several_variants_in_one_command(capsys):
    ns = argparse.Namespace(
        file=str(DATA / "swap4_steps.npz"),
        variant=["ce-cbf", "ce-cbf-paper", "ce-cbf"],
        qp_backend="exact",
        repeat=1,
        json=True,
    )
    assert bench_filter.main(ns) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["variant"] for d in lines] == ["ce-cbf", "ce-cbf-paper"]  # each once
    assert all(d["steps"] == 1048 and d["median_us"] > 0 for d in lines)
