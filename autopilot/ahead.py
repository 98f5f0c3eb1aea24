"""Work of a component's next update done ahead of it: one contract for the whole control loop.

The autopilot answers each HIL state as soon as it has the rotor commands; the simulator then
integrates the next step, and the autopilot waits for it. Part of what the *next* control step
computes is already determined at that point, by the current state and the command just sent:
the rotor model's mean torque over the step (eq. 7), a linear observer's state transition over
the step (``observers/linear.py``, Timing), a command filter's state transition. The daemon calls
``FlightController.finish_step()`` once its answer has gone, and each component computes that
part then, off the lockstep's critical path.

The contract
------------
A component that opts in subclasses :class:`Ahead` and implements :meth:`Ahead.part`:

- ``part(key)`` returns the part of its next update that depends only on its current state and
  on ``key``, the inputs of that update already known (``None`` if there are none besides the
  state), or ``None`` if there is nothing to compute yet. It changes nothing: it is a pure
  function of the state and ``key``.
- ``prepare(key)`` (the hook the owner calls after the answer) computes ``part(key)`` and keeps
  it, with ``key``.
- The next update calls ``take(key)`` with the inputs it actually got: the kept part if it was
  prepared for ``key`` (the same object) and nothing dropped it since, otherwise ``part(key)``
  computed there and then. Either way the update continues with the same values, so its results
  are the same to the bit whether ``prepare`` ran or not; a part prepared for other inputs is
  thrown away, never undone (nothing was changed).
- Whatever sets the state other than the update (a reset, a bumpless start, a hold) calls
  ``drop()``: the kept part described a state that is gone.

The identity test on ``key`` is cheap and errs only towards computing again: equal inputs in
another object are not recognised. Owners pass on the very objects the next update will get
(the flight controller prepares the observer with the torque tuple it will hand to its update).

An owner of components (the flight controller) prepares them from its own ``finish_step`` in the
order their inputs become known (rotor model, then the observer with its torque, then the
command filters), and each component's update falls back on its own: a caller that never calls
``finish_step`` (the in-process harness, the benchmarks) gets everything computed in the step.

A component that does not opt in needs nothing: :class:`~autopilot.observers.base.Observer`
derives from :class:`Ahead` with no part, so ``prepare`` does nothing and an observer that only
implements ``update`` is correct as it stands.
"""
from __future__ import annotations

__all__ = ["Ahead"]


class Ahead:
    """Base of a component whose next update has a part that can be computed before it.

    Subclasses implement :meth:`part`; the update obtains that part with :meth:`take`, and every
    other change of the state calls :meth:`drop` (see the module docstring for the contract).

    Examples
    --------
    An accumulator whose update adds the next input to the square of its state: the square
    depends only on the state, so it can be computed ahead.

    >>> class Squares(Ahead):
    ...     def __init__(self):
    ...         self.x = 2.0
    ...     def part(self, key):
    ...         return self.x * self.x
    ...     def update(self, w):
    ...         self.x = self.take() + w
    ...         return self.x
    >>> eager, lazy = Squares(), Squares()
    >>> _ = eager.prepare()
    >>> eager.update(1.0) == lazy.update(1.0) == 5.0
    True
    """

    _ahead_key = None
    _ahead_part = None

    def part(self, key):
        """The part of the next update for the known inputs ``key``; ``None`` if there is none.

        Must not change the component: :meth:`prepare` may call it for inputs the update never
        gets. The default has no part (a component that does not opt in).
        """
        return None

    def prepare(self, key=None):
        """Compute the part of the next update for ``key`` now and keep it; return it.

        Calling it again with the same ``key`` returns the part already kept.
        """
        part = self._ahead_part
        if part is None or self._ahead_key is not key:
            part = self._ahead_part = self.part(key)
            self._ahead_key = key
        return part

    def take(self, key=None):
        """The part for ``key``: the one kept by :meth:`prepare` for the same ``key`` object,
        else computed now. Called by the update; nothing stays kept afterwards."""
        part = self._ahead_part
        if part is not None:
            self._ahead_part = None
            if self._ahead_key is key:
                return part
        return self.part(key)

    def drop(self) -> None:
        """Forget the kept part (the state it was computed from has been set otherwise)."""
        self._ahead_part = None
