"""Keyword arguments → simulator config.

Every value of the simulator's ``EnvConfig`` (SPEC.md §1–5) is a flat keyword argument named
like its field, e.g. ``kappa=0.05`` (``fire.kappa``), ``d_sight=10`` (``sensor.d_sight``),
``length=320`` (``episode.length``), ``size=32, scales=[1, 4]`` (``observation.*``); optional
values take ``None`` for "not set" (e.g. ``wind_speed=None`` draws the wind speed). Some names
differ from the field: ``uav`` is ``uav.kind`` (``"fixed-wing"`` or ``"multi-copter"``),
``max_cycles`` (PettingZoo's name) is an alias of ``length``, and the keys of the sections
``comm``, ``localisation`` and ``start`` carry their section's name (the dotted key with an
underscore for the dot): restricted communication (SPEC §8) ``comm_range`` (cells; ``math.inf``
or ``"inf"``, the default, for no limit), ``comm_loss`` (in ``[0, 1)``) and ``comm_relay``
(bool); position error (SPEC §10) ``localisation_sigma`` and ``localisation_correlation``; the
start (SPEC §10) ``start_mode`` (``"uniform"`` or ``"base"``), ``start_base`` (a cell
``[i, j]``) and ``start_launch_interval``. The other SPEC §10 keys are named like their field:
``detection``, ``false_alarm``, ``detection_edge``, ``belief`` (``"last"`` or ``"bayes"``),
``action_noise``, ``wind_drift``, ``loss_rate``, ``wind_change``, ``ignitions``, ``breaks``,
``break_width``, ``kappa_variation``. Missing keys keep the paper preset.

``scenario`` (a path) reads a scenario file (SPEC §10, e.g. ``scenarios/gusts.toml``): its
``[env]`` overrides apply over the paper preset, as ``firefront eval --scenario`` applies them,
and the other keyword arguments on top (a keyword for a key the scenario draws as a
``[lo, hi]`` range fixes that key; the scenario's other ranges draw as without it). The file's
text travels with the config, so a pickled environment does not need the file again.

The field list and the defaults come from the Rust core itself (``_firefront.default_config``),
so this module never goes out of date; the Rust side validates the values and reports a bad
one as a ``ValueError`` naming its key.
"""

from __future__ import annotations

import json
import math
import operator
import os
from pathlib import Path
from typing import Any

import numpy as np

from . import _firefront

#: The paper preset, ``{section: {field: default}}``.
PAPER_PRESET: dict[str, dict[str, Any]] = json.loads(_firefront.default_config())


#: Sections whose keyword arguments carry the section's name (``comm_range``,
#: ``localisation_sigma``, ``start_mode``): their field names alone say too little.
PREFIXED = ("comm", "localisation", "start")


def _flat_names() -> dict[str, tuple[str, str]]:
    names: dict[str, tuple[str, str]] = {}
    for section, fields in PAPER_PRESET.items():
        for field in fields:
            key = "uav" if (section, field) == ("uav", "kind") else field
            if section in PREFIXED:
                key = f"{section}_{field}"
            if key in names:
                raise RuntimeError(f"config field `{field}` appears in two sections: {names[key][0]} and {section}")
            names[key] = (section, field)
    return names


#: Keyword argument → ``(section, field)`` of the config.
KEYS: dict[str, tuple[str, str]] = _flat_names()


def _plain(key: str, value: Any) -> Any:
    """A JSON-serialisable form of ``value``: NumPy scalars and arrays and tuples become
    Python numbers and lists; NaN and infinities (which JSON cannot carry) are rejected."""
    if isinstance(value, (np.generic, np.ndarray)):
        value = value.tolist()
    if isinstance(value, (tuple, list)):
        return [_plain(key, v) for v in value]
    if key == "comm_range" and isinstance(value, float) and value == math.inf:
        return "inf"  # how the core reads an infinite range (JSON has no infinity)
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"`{key}` must be a finite number, got {value}")
    return value


def scenario_entry(scenario: Any) -> dict[str, str]:
    """The ``"scenario"`` entry of the core's config JSON for the scenario file at ``scenario``:
    its name (the file's stem), path and text; ``ValueError`` if it cannot be read."""
    try:
        path = Path(os.fspath(scenario))
    except TypeError:
        raise ValueError(f"scenario must be the path of a scenario file, got {scenario!r}") from None
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"cannot read the scenario file {path}: {e}") from None
    return {"name": path.stem, "file": str(path), "text": text}


def scenario_name(config: str) -> str | None:
    """The scenario's name (its file's stem) in the core's config JSON ``config``, if any."""
    entry = json.loads(config).get("scenario")
    return entry["name"] if entry else None


def config_json(**kwargs: Any) -> str:
    """The config overrides ``{section: {field: value}}`` (and ``"scenario"``, see
    :func:`scenario_entry`) as JSON for the Rust core.

    Raises ``ValueError`` for an unknown key, listing the valid ones.
    """
    scenario = kwargs.pop("scenario", None)
    if "max_cycles" in kwargs:
        if "length" in kwargs:
            raise ValueError("give either `max_cycles` or `length` (the same setting), not both")
        kwargs["length"] = kwargs.pop("max_cycles")
    nested: dict[str, dict[str, Any]] = {}
    for key, value in kwargs.items():
        if key not in KEYS:
            valid = ", ".join(sorted([*KEYS, "max_cycles", "scenario"]))
            raise ValueError(f"unknown config key `{key}`; valid keys: {valid}")
        section, field = KEYS[key]
        nested.setdefault(section, {})[field] = _plain(key, value)
    if scenario is not None:
        nested["scenario"] = scenario_entry(scenario)
    try:
        return json.dumps(nested)
    except TypeError as e:
        raise ValueError(f"config values must be numbers, strings or lists: {e}") from None


def check_seed(seed: Any) -> int:
    """``seed`` as an episode seed, an integer in ``[0, 2**64)``; else ``ValueError``."""
    try:
        s = operator.index(seed)
    except TypeError:
        raise ValueError(f"a seed must be a non-negative integer, got {seed!r}") from None
    if not 0 <= s < 2**64:
        raise ValueError(f"a seed must be in [0, 2**64), got {s}")
    return s


def keyword_arguments(nested: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The keyword arguments of a full config ``{section: {field: value}}`` (what the core's
    ``config_json`` gives): the inverse of :func:`config_json`."""
    by_field = {where: key for key, where in KEYS.items()}
    return {by_field[(section, field)]: v for section, fields in nested.items() for field, v in fields.items()}
