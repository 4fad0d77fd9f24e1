"""A controller step that cannot take the robot down with it.

The agent process and the in-process runner both call controllers through
:func:`guarded_step`: an exception or a non-finite answer becomes the zero command,
with a status the run's outcome counts (:data:`world.outcome.FAULT_STATUSES`). A step
that hangs is the agent's to catch (it runs the controller in a thread of its own and
answers ``controller_timeout`` past the step deadline).
"""

from __future__ import annotations

import traceback

from agents.controller import Command, Controller, Observation


def fault_command(status: str, reason: str) -> Command:
    """The zero command the agent sends in place of a failed controller step."""
    return Command(v=0.0, omega=0.0, status=status, reason=reason)


def guarded_step(controller: Controller, obs: Observation) -> tuple[Command, str | None]:
    """``controller.step(obs)``, made safe: ``(command, fault)``.

    ``fault`` is None for a good answer. A controller that raises, or answers with
    something that is not a :class:`Command` with finite ``v`` and ``omega``, gets the
    zero command (:func:`fault_command`, status ``controller_error`` or
    ``controller_nonfinite``) and ``fault`` says what happened (a traceback for an
    exception). Used by the agent process and the in-process runner alike.
    """
    try:
        cmd = controller.step(obs)
    except Exception as exc:
        tb = traceback.format_exc()
        return fault_command("controller_error", f"{type(exc).__name__}: {exc}"), tb
    if not isinstance(cmd, Command):
        why = f"step() returned {type(cmd).__name__}, not agents.controller.Command"
        return fault_command("controller_error", why), why
    if not cmd.is_finite():
        why = f"non-finite command v={cmd.v!r} omega={cmd.omega!r}"
        return fault_command("controller_nonfinite", why), why
    return cmd, None
