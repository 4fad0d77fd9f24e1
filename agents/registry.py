"""One registry of controllers: find a controller by name, check its parameters, build it.

A name is one of:

* a built-in: ``ce-cbf`` (default), ``ce-cbf-paper``, ``circulation``, ``cbf-qp``
  (:mod:`agents.builtin`);
* ``module.path:ClassName``: any class (or factory) importable from the Python path;
* a name registered in the entry-point group ``zencbf.controllers`` of an installed
  package, e.g. in its ``pyproject.toml``::

      [project.entry-points."zencbf.controllers"]
      my-filter = "my_package.filters:MyFilter"

The accepted keyword parameters of a class are those of its constructor (keyword
arguments with names), or what its ``parameters()`` class method returns when it
takes ``**kwargs``. A value is checked against the constructor's annotation when that
is ``float``, ``int``, ``bool``, ``str`` (or such a type ``| None``); the constructor
itself may refuse a value by raising ``ValueError`` or ``TypeError``.

>>> spec = resolve("ce-cbf")
>>> spec.name, "k_abs" in spec.parameters
('ce-cbf', True)
>>> build("ce-cbf", {"k_abz": 1})
Traceback (most recent call last):
...
agents.controller.ControllerError: controller 'ce-cbf': unknown parameter 'k_abz'; accepted: a, ...
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import math
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib import metadata
from typing import Any

from agents.controller import Controller, ControllerError
from schemas.actuator import ActuatorConfig

#: The entry-point group third-party packages register controllers in.
ENTRY_POINT_GROUP = "zencbf.controllers"
#: The controller used when none is named.
DEFAULT = "ce-cbf"

_SIMPLE = (bool, int, float, str)


@dataclass(frozen=True)
class ControllerSpec:
    """A controller found by name.

    Attributes:
        name: the name as given (what summaries, records and tables show).
        factory: the class (or callable) that builds one.
        parameters: accepted keyword parameters -> default (``inspect.Parameter.empty``
            when required).
        types: parameter -> the simple type (bool, int, float, str) its value must have;
            parameters without one are not type-checked here.
        open: the factory takes any keyword (``**kwargs`` and no ``parameters()``).
    """

    name: str
    factory: Callable[..., Any]
    parameters: Mapping[str, Any]
    types: Mapping[str, tuple[type, bool]]
    open: bool = False

    def check(self, params: Mapping[str, Any]) -> None:
        """Refuse unknown names and values of the wrong type (:class:`ControllerError`)."""
        unknown = sorted(set(params) - set(self.parameters)) if not self.open else []
        if unknown:
            raise ControllerError(
                f"controller {self.name!r}: unknown parameter{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(map(repr, unknown))}; accepted: {self.accepted()}"
            )
        required = [k for k, d in self.parameters.items() if d is inspect.Parameter.empty]
        missing = sorted(k for k in required if k not in params)
        if missing:
            raise ControllerError(
                f"controller {self.name!r}: missing required parameter(s) "
                f"{', '.join(map(repr, missing))}; set them with --set NAME=VALUE or in the "
                "scenario's [filter] table"
            )
        for key, value in params.items():
            want = self.types.get(key)
            if want is not None and not _has_type(value, *want):
                kind, optional = want
                expected = kind.__name__ + (" or none" if optional else "")
                raise ControllerError(
                    f"controller {self.name!r}: parameter {key!r} must be a {expected}, "
                    f"got {value!r} ({type(value).__name__})"
                )

    def accepted(self) -> str:
        """The accepted parameter names, comma-separated ("none" when there are none)."""
        return ", ".join(sorted(self.parameters)) or "none"

    def build(self, params: Mapping[str, Any] | None = None) -> Controller:
        """A new controller with ``params``, checked first.

        Raises:
            ControllerError: an unknown or ill-typed parameter, a value the constructor
                refused, or a built object that lacks ``reset``/``step``.
        """
        params = dict(params or {})
        self.check(params)
        try:
            obj = self.factory(**params)
        except (ValueError, TypeError) as exc:
            raise ControllerError(f"controller {self.name!r}: {exc}") from exc
        for method in ("reset", "step"):
            if not callable(getattr(obj, method, None)):
                raise ControllerError(
                    f"controller {self.name!r}: {type(obj).__name__} has no {method}() method; "
                    "a controller needs reset(self, *, seed) and step(self, obs) -> Command "
                    "(agents/controller.py)"
                )
        return obj


def _has_type(value: Any, kind: type, optional: bool) -> bool:
    if value is None:
        return optional
    if kind is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _builtins() -> dict[str, type]:
    """The built-in controllers by name, imported on first use: an agent running a
    ``module:Class`` controller does not load the filter (numpy's linear algebra, the GP,
    OSQP) it does not use."""
    from agents.builtin import BUILTINS

    return BUILTINS


def builtin_names() -> tuple[str, ...]:
    """The built-in controller names, the default first."""
    return tuple(_builtins())


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def known_names() -> list[str]:
    """Built-in and entry-point names (``module:Class`` names are not listed)."""
    builtins = _builtins()
    return [*builtins, *sorted(set(_entry_points()) - set(builtins))]


def _load(name: str) -> Callable[..., Any]:
    if ":" not in name and name in _builtins():  # a built-in name has no ":"
        return _builtins()[name]
    if ":" in name:
        module_name, _, attr = name.partition(":")
        if not module_name or not attr:
            raise ControllerError(f"controller {name!r}: write it as module.path:ClassName")
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise ControllerError(
                f"controller {name!r}: cannot import {module_name!r} ({exc}); put its folder "
                "on PYTHONPATH or install its package"
            ) from exc
        obj: Any = module
        for part in attr.split("."):
            obj = getattr(obj, part, None)
            if obj is None:
                raise ControllerError(
                    f"controller {name!r}: module {module_name!r} has no {attr!r}"
                )
        return obj
    eps = _entry_points()
    if name in eps:
        try:
            return eps[name].load()
        except Exception as exc:
            raise ControllerError(
                f"controller {name!r}: its entry point {eps[name].value!r} failed to load: {exc}"
            ) from exc
    raise ControllerError(
        f"unknown controller {name!r}; known: {', '.join(known_names())}, or module.path:ClassName"
    )


def resolve(name: str) -> ControllerSpec:
    """The controller called ``name`` (see the module docstring).

    Raises:
        ControllerError: not found, not importable, or not callable.
    """
    if not isinstance(name, str) or not name.strip():
        raise ControllerError(f"a controller name must be a non-empty string, got {name!r}")
    factory = _load(name)
    if not callable(factory):
        raise ControllerError(f"controller {name!r}: {factory!r} is not a class or function")
    listed = getattr(factory, "parameters", None)
    if callable(listed) and inspect.isclass(factory):
        params = dict(listed())
        return ControllerSpec(name, factory, params, {}, open=False)
    params, types, open_ = _signature(name, factory)
    return ControllerSpec(name, factory, params, types, open=open_)


def _signature(
    name: str, factory: Callable[..., Any]
) -> tuple[dict[str, Any], dict[str, tuple[type, bool]], bool]:
    try:
        sig = inspect.signature(factory)
    except (TypeError, ValueError) as exc:
        raise ControllerError(f"controller {name!r}: cannot read its signature ({exc})") from exc
    target = factory.__init__ if inspect.isclass(factory) else factory
    try:
        hints = typing.get_type_hints(target)
    except Exception:  # unresolvable annotations: no type checks, names still checked
        hints = {}
    params: dict[str, Any] = {}
    types: dict[str, tuple[type, bool]] = {}
    open_ = False
    for p in sig.parameters.values():
        if p.kind is p.VAR_KEYWORD:
            open_ = True
        elif p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY):
            params[p.name] = p.default
            simple = _simple_type(hints.get(p.name))
            if simple is not None:
                types[p.name] = simple
    return params, types, open_


def _simple_type(hint: Any) -> tuple[type, bool] | None:
    """``float`` -> (float, False); ``float | None`` -> (float, True); else None."""
    if hint in _SIMPLE:
        return hint, False
    args = typing.get_args(hint)
    if args and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        if len(rest) == 1 and rest[0] in _SIMPLE:
            return rest[0], True
    return None


def build(name: str, params: Mapping[str, Any] | None = None) -> Controller:
    """``resolve(name).build(params)``: a new, checked controller."""
    return resolve(name).build(params)


def split_filter_table(table: Mapping[str, Any]) -> tuple[str, dict[str, Any]]:
    """A scenario filter mapping -> (controller name, its parameters).

    ``variant`` names the controller (default :data:`DEFAULT`); every other key is a
    parameter of it.
    """
    params = dict(table)
    name = params.pop("variant", DEFAULT)
    return name, params


#: What a controller is told about its own robot: parameter name -> the
#: :class:`schemas.actuator.ActuatorConfig` attribute that gives it. Passed to any
#: controller that takes a parameter of that name, unless its filter table sets one. The
#: rate limits are not among them: in the QP they cost more deadlocks than they save
#: (docs/filter-history.md, "Issue 13: the platform in the QP, obstacles that approach,
#: and ell 0.14 m for ce-cbf"); ``predict`` is how they are accounted for instead.
PLATFORM_PARAMETERS: dict[str, str] = {
    "v_max": "v_max",
    "omega_max": "omega_max",
    "predict": "response_time",
}


def with_platform(
    name: str, params: Mapping[str, Any], actuator: ActuatorConfig
) -> dict[str, Any]:
    """``params`` of controller ``name`` plus what its robot's ``actuator`` model tells
    (:data:`PLATFORM_PARAMETERS`; an infinite or zero value tells nothing and is not
    passed). A value the table sets, 0 included (no limit), wins.

    >>> from schemas.actuator import ACTUATOR_MODELS, ActuatorConfig
    >>> burger = ActuatorConfig(**ACTUATOR_MODELS["turtlebot3-burger"])
    >>> told = with_platform("ce-cbf", {"k_abs": 0.1}, burger)
    >>> {k: round(v, 3) for k, v in told.items()}
    {'k_abs': 0.1, 'v_max': 0.22, 'omega_max': 2.84, 'predict': 0.128}
    >>> with_platform("ce-cbf", {}, ActuatorConfig())  # ideal: nothing to tell
    {}
    """
    spec = resolve(name)
    out = dict(params)
    for key, attribute in PLATFORM_PARAMETERS.items():
        value = float(getattr(actuator, attribute))
        if key in spec.parameters and key not in out and math.isfinite(value) and value:
            out[key] = value
    return out


def check_tables(tables: Mapping[str, Mapping[str, Any]]) -> list[tuple[str, str]]:
    """Check every robot's merged filter mapping; return ``(robot, error)`` pairs.

    Each controller is built once per robot (and discarded), so what its constructor
    refuses is found before anything starts.
    """
    errors = []
    for robot, table in tables.items():
        try:
            name, params = split_filter_table(table)
            build(name, params)
        except ControllerError as exc:
            errors.append((robot, str(exc)))
        except Exception as exc:  # a plug-in's constructor may raise anything
            errors.append((robot, f"controller {table.get('variant')!r} failed to build: {exc!r}"))
    return errors


def parse_set(text: str) -> tuple[str, Any]:
    """``"k_abs=0.1"`` -> ``("k_abs", 0.1)``: the value read as JSON, else kept as text.

    Raises:
        ValueError: no ``=``, or an empty name.
    """
    name, sep, value = text.partition("=")
    if not sep or not name.strip():
        raise ValueError(f"--set must be NAME=VALUE, got {text!r}")
    try:
        return name.strip(), json.loads(value)
    except json.JSONDecodeError:
        return name.strip(), value


def select(
    tables: Mapping[str, Mapping[str, Any]],
    *,
    variant: str | None = None,
    sets: Mapping[str, Any] | None = None,
) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Each robot's filter table after ``--variant`` and ``--set``; and notes on what was dropped.

    ``variant`` replaces every robot's controller but those that are part of the scene
    (a factory with ``part_of_scene = True``, e.g. :class:`agents.traffic.NonReacting`:
    the traffic a controller under test must cope with; ``sets`` leave them alone too).
    A table's parameters were written for the controller it names: they are kept when
    the new controller accepts them (all built-ins share theirs) and dropped otherwise,
    with a note. ``sets`` then apply to every other robot, unchecked here
    (:func:`check_tables` refuses what does not fit).

    Raises:
        ControllerError: ``variant`` cannot be found.
    """
    accepted: frozenset[str] | None = None
    if variant is not None:
        spec = resolve(variant)
        accepted = None if spec.open else frozenset(spec.parameters)
    out: dict[str, dict[str, Any]] = {}
    dropped: set[str] = set()
    for robot, table in tables.items():
        name, params = split_filter_table(table)
        if _part_of_scene(name):
            out[robot] = {"variant": name, **params}
            continue
        if variant is not None and variant != name:
            name = variant
            if accepted is not None:
                dropped |= set(params) - accepted
                params = {k: v for k, v in params.items() if k in accepted}
        params.update(sets or {})
        out[robot] = {"variant": name, **params}
    notes = []
    if dropped:
        notes.append(
            f"the scenario's filter parameters {', '.join(sorted(dropped))} are not parameters "
            f"of {variant!r}: not used"
        )
    return out, notes


def _part_of_scene(name: str) -> bool:
    """Whether the controller called ``name`` is part of the scene (kept by ``--variant``);
    False when it cannot be found (the table's check reports that)."""
    try:
        return bool(getattr(resolve(name).factory, "part_of_scene", False))
    except ControllerError:
        return False


def parse_set_arg(text: str) -> tuple[str, Any]:
    """:func:`parse_set` for argparse's ``type=`` (its error shows the problem)."""
    try:
        return parse_set(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_set_argument(parser: argparse.ArgumentParser, *, scope: str = "every robot") -> None:
    """``--set NAME=VALUE`` (repeatable) on ``parser``: parameters of the controller of
    ``scope``, gathered as a list of (name, value) in ``args.set``."""
    parser.add_argument(
        "--set",
        action="append",
        type=parse_set_arg,
        default=[],
        metavar="NAME=VALUE",
        help=f"set one controller parameter of {scope} (repeatable; JSON values), "
        "e.g. --set k_abs=0.1",
    )
