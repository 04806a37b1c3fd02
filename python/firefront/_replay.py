"""Pickling and copying of the environments by replay.

The Rust core (``_firefront.Simulator``, ``_firefront.Batch``) cannot be pickled, but it needs
not be: the simulator is deterministic, so its state is fixed by the config, the episode seed(s)
and the actions applied since the reset. :class:`Replayable` pickles an environment's Python
attributes as usual (spaces, generators, agents, anything a wrapper or ``gymnasium.make`` set)
without the core, and rebuilds the core on unpickling by resetting to the same seed(s) and
replaying the recorded actions. A copy made mid-episode therefore continues exactly like the
original: the same observations, rewards and infos for the same actions. ``pickle``,
``copy.deepcopy`` and cloudpickle all go through these methods (``copy.copy`` too, which, being
shallow, shares the generators and spaces with the original but gets its own core and action
log). The cost of a copy is one replay of the episode so far (at most ``length`` steps).
"""

from __future__ import annotations

from typing import Any

from . import _firefront


class Replayable:
    """Mixin of the environment classes. A subclass keeps ``_config_json`` (what its core was
    built from), ``_episode`` (the seed of the current episode, ``None`` before the first reset)
    and ``_log`` (the actions applied since that reset, one entry per step) up to date, and keeps
    its core in the attribute named by ``_core``; :class:`firefront.vector.FirefrontVectorEnv`
    overrides :meth:`_new_core` for its batch."""

    _core = "_sim"
    _config_json: str
    _episode: Any
    _log: list

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state[self._core]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._log = list(self._log)  # a shallow copy's own log (its entries are never mutated)
        setattr(self, self._core, self._replay())

    def _new_core(self) -> Any:
        """A new core, before its first reset."""
        return _firefront.Simulator(self._config_json)

    def _replay(self) -> Any:
        """A new core in the state of the recorded episode."""
        core = self._new_core()
        if self._episode is not None:
            core.reset(self._episode)
            for actions in self._log:
                core.step(actions)
        return core
