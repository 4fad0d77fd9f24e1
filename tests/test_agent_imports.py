"""What an agent process imports: only what its controller uses.

Each check runs in a fresh interpreter, so modules other tests imported do not count.
"""

from __future__ import annotations

import json
import subprocess
import sys

HEAVY = ("scipy", "jinja2", "matplotlib", "mcap", "viser", "pymunk")


def _modules_after(code: str, modules: str = "sys.modules") -> set[str]:
    """The module names ``modules`` (an expression over ``sys.modules`` and ``code``'s
    names) holds after ``code`` ran in a fresh interpreter."""
    out = subprocess.run(
        [sys.executable, "-c", f"import sys, json\n{code}\nprint(json.dumps(sorted({modules})))"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(json.loads(out.stdout.splitlines()[-1]))


def _top(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


def test_a_filter_agent_loads_osqps_solver_without_its_wrapper():
    mods = _modules_after(
        "import dataclasses\nimport agents.node\nfrom agents import registry\n"
        "from agents.controller import Observation\n"
        "c = registry.build('ce-cbf', {})\nc.reset(seed=0)\n"
        "obs = Observation.example()\nranges = obs.ranges.copy()\nranges[:30] = 0.3\n"
        "assert c.step(dataclasses.replace(obs, ranges=ranges)).status == 'solved'"
    )
    assert "osqp.ext_builtin" in mods and "agents.filter" in mods
    assert "osqp.interface" not in mods
    # scipy.sparse comes with OSQP's CSC constructor (the extension imports it)
    assert not _top(mods) & (set(HEAVY) - {"scipy"}), sorted(_top(mods) & set(HEAVY))


def test_a_plug_in_agent_does_not_load_the_filter():
    mods = _modules_after(
        "import agents.node\nfrom agents import registry\n"
        "registry.build('tools.bench.null_controller:ZeroCommand', {})"
    )
    assert not {"agents.filter", "agents.builtin", "agents.qp"} & mods
    assert "osqp" not in _top(mods)


def test_osqps_own_wrapper_still_works_after_the_filter_loaded_its_solver():
    mods = _modules_after(
        "import sys\nimport agents.qp\nimport numpy as np, scipy.sparse as sp, osqp\n"
        "m = osqp.OSQP()\n"
        "m.setup(P=sp.csc_matrix(np.eye(2)), q=-np.ones(2), A=sp.csc_matrix(np.eye(2)),"
        " l=np.zeros(2), u=np.full(2, 0.5), verbose=False)\n"
        "assert np.allclose(m.solve().x, 0.5, atol=1e-3)\n"
        "assert sys.modules['osqp.ext_builtin'] is agents.qp._osqp"
    )
    assert "osqp.interface" in mods


def test_a_built_in_controllers_first_step_imports_nothing():
    # The agent times every step against its deadline (1 s): a module first imported
    # inside a step (scipy.sparse took 2 s at load 10) turns the first command into zero
    # and makes lockstep runs differ from one another.
    new = _modules_after(
        "import dataclasses, sys\nfrom agents import registry\n"
        "from agents.controller import Observation\n"
        "c = registry.build('ce-cbf', {})\nc.reset(seed=0)\n"
        "obs = Observation.example()\nranges = obs.ranges.copy()\nranges[:30] = 0.3\n"
        "before = set(sys.modules)\n"
        "c.step(dataclasses.replace(obs, ranges=ranges))",
        modules="set(sys.modules) - before",
    )
    assert new == set()

