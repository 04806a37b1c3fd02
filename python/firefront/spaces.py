"""Gymnasium spaces of the Firefront environments, derived from a resolved config and the
image shape the Rust core reports (``observation_shape`` of ``_firefront.Simulator`` and
``_firefront.Batch``).

One UAV observes (SPEC §5):

- ``image``: ``Box(0, 1, (channels, size, size), float32)``, per view scale a belief layer and a
  coverage layer;
- ``vector``: ``Box(low, high, (vector_len,), float32)``. Multi-copter: own ``[x, y]``, then per
  other UAV ``[Δx, Δy, d, last action]`` (``vector_len = 2 + 4 (N − 1)``). Fixed-wing: own
  ``[φ]``, then per other UAV ``[d, Δβ, Δψ, φ_j]`` (``vector_len = 1 + 4 (N − 1)``). Lengths in
  cells, angles in radians.

Angles are wrapped to ``[−π, π)`` in f64; rounded to f32 they stay within ``±f32(π)``, the
bound. The bounds are exact consequences of the config: a fixed-wing flies at most
``length · speed · step_duration / cell_size`` cells from its start cell in an episode, so
even outside the forest every value is finite and inside its box.

Under restricted communication (SPEC §8: ``comm_range`` finite or ``comm_loss`` above 0) the
image is rendered from the UAV's own map, and the block of a teammate the UAV does not reach
is zeros; so is the block of a teammate that is absent (SPEC §10: not launched yet, or lost;
``start_launch_interval`` above 0 or ``loss_rate`` above 0). In either world the ``"dict"``
layout of a team (N > 1) has a third key, ``present``: ``MultiBinary(N − 1)`` (int8), 1 where
the teammate block of the same index is present. The ``"flat"`` and ``"image"`` layouts keep
their shapes and carry no flags (a zero block is the only sign), so that their spaces do not
depend on these settings. With perfect communication and a fixed team (the default) there is
no ``present`` key and everything is as in the paper.

The global ``state`` (for centralised training) is belief and coverage of every cell, then
``[x, y, ψ, φ]`` per UAV: ``2 · height · width + 4 N`` floats; under restricted communication
the belief and coverage are the team knowledge, every UAV's map merged.

:class:`Layout` offers the same observation in the layouts that the default models of other
libraries take (the ``obs_format`` keyword of every environment):

- ``"dict"`` (default): the ``{"image", "vector"}`` ``Dict`` above (SB3's ``MultiInputPolicy``);
- ``"flat"``: one ``Box((C·S·S + V,))``, the image flattened in ``(C, S, S)`` order followed by
  the vector, with the bounds of both (SB3's ``MlpPolicy``, RLlib's default MLP encoder);
- ``"image"``: one channels-last ``Box(0, 1, (S, S, C + V))``: the ``C`` image layers, then one
  constant plane per vector component, scaled from its bounds to ``[0, 1]`` (RLlib's default
  CNN encoder, which wants ``H × W × C``; its default filters exist for sides 10, 42, 64, 84
  and 96, other sides need ``conv_filters`` in the model config).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

#: The accepted values of the ``obs_format`` keyword, the default first.
OBS_FORMATS = ("dict", "flat", "image")


def _reach(cfg: dict[str, Any]) -> tuple[float, float]:
    """Lowest and highest coordinate offset a UAV can reach outside the grid, in cells."""
    u, e = cfg["uav"], cfg["episode"]
    if u["kind"] == "multi-copter":
        return 0.0, 0.0
    travel = e["length"] * u["speed"] * u["step_duration"] / u["cell_size"]
    return -(travel + 1.0), travel + 1.0


def vector_bounds(cfg: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of one UAV's vector observation, float32."""
    f, u = cfg["fire"], cfg["uav"]
    h, w, others = float(f["height"]), float(f["width"]), u["agents"] - 1
    if u["kind"] == "multi-copter":
        own = ([0.0, 0.0], [h, w])
        per_other = ([-h, -w, 0.0, -1.0], [h, w, math.hypot(h, w), 3.0])
    else:
        phi = math.radians(u["bank_max_deg"])
        lo, hi = _reach(cfg)
        d_max = math.hypot(h + hi - lo, w + hi - lo)
        own = ([-phi], [phi])
        per_other = ([0.0, -math.pi, -math.pi, -phi], [d_max, math.pi, math.pi, phi])
    low = np.array(own[0] + per_other[0] * others, dtype=np.float32)
    high = np.array(own[1] + per_other[1] * others, dtype=np.float32)
    return low, high


def observation_space(cfg: dict[str, Any], shape: tuple[int, int, int], lead: tuple[int, ...] = ()) -> spaces.Dict:
    """The ``{"image", "vector"}`` space of one UAV, with ``lead`` extra leading dimensions;
    ``shape`` is the core's ``observation_shape``, ``(channels, size, vector_len)``."""
    channels, size = shape[:2]
    low, high = vector_bounds(cfg)
    vector_shape = (*lead, low.size)
    return spaces.Dict(
        {
            "image": spaces.Box(np.float32(0.0), np.float32(1.0), (*lead, channels, size, size), np.float32),
            "vector": spaces.Box(
                np.broadcast_to(low, vector_shape).copy(), np.broadcast_to(high, vector_shape).copy(), dtype=np.float32
            ),
        }
    )


def state_space(cfg: dict[str, Any]) -> spaces.Box:
    """The box of the global state vector."""
    f, u = cfg["fire"], cfg["uav"]
    cells, n = f["height"] * f["width"], u["agents"]
    lo, hi = _reach(cfg)
    phi = math.radians(u["bank_max_deg"]) if u["kind"] == "fixed-wing" else 0.0
    pose_low = [lo, lo, -math.pi, -phi]
    pose_high = [f["height"] + hi, f["width"] + hi, math.pi, phi]
    low = np.array([0.0] * (2 * cells) + pose_low * n, dtype=np.float32)
    high = np.array([1.0] * (2 * cells) + pose_high * n, dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def restricted(cfg: dict[str, Any]) -> bool:
    """Whether the resolved config restricts communication (SPEC §8)."""
    comm = cfg.get("comm")
    return comm is not None and not (comm["range"] == "inf" and comm["loss"] == 0)


def team_changes(cfg: dict[str, Any]) -> bool:
    """Whether UAVs can be absent in the resolved config (SPEC §10: launches or losses)."""
    start = cfg.get("start") or {}
    agents = cfg["uav"]["agents"]
    return cfg["uav"].get("loss_rate", 0) > 0 or (start.get("launch_interval", 0) > 0 and agents > 1)


class Layout:
    """One UAV's observation in the layout ``obs_format`` (one of :data:`OBS_FORMATS`), with
    ``lead`` extra leading dimensions in its space (a team axis): ``space``, and ``encode``,
    which turns the simulator's arrays into that layout. ``shape`` as for
    :func:`observation_space`. ``present`` says whether the layout carries the teammate
    presence flags (``"dict"`` under restricted communication or with team changes, N > 1)."""

    def __init__(
        self, cfg: dict[str, Any], shape: tuple[int, int, int], obs_format: str = "dict", lead: tuple[int, ...] = ()
    ):
        if obs_format not in OBS_FORMATS:
            raise ValueError(
                f"unknown obs_format {obs_format!r}; accepted: {', '.join(map(repr, OBS_FORMATS))} (default 'dict')"
            )
        self.name = obs_format
        self._channels, self._size = shape[:2]
        self._low, high = vector_bounds(cfg)
        width = high - self._low
        # A component whose bounds coincide carries no information: its plane is 0.
        self._inv_width = np.divide(1.0, width, out=np.zeros_like(width), where=width > 0).astype(np.float32)
        c, s, v = self._channels, self._size, self._low.size
        others = cfg["uav"]["agents"] - 1
        self.present = obs_format == "dict" and (restricted(cfg) or team_changes(cfg)) and others > 0
        if obs_format == "dict":
            self.space: spaces.Space = observation_space(cfg, shape, lead)
            if self.present:
                self.space = spaces.Dict({**self.space.spaces, "present": spaces.MultiBinary([*lead, others])})
        elif obs_format == "flat":
            low = np.concatenate([np.zeros(c * s * s, np.float32), self._low])
            high = np.concatenate([np.ones(c * s * s, np.float32), high])
            flat_shape = (*lead, low.size)
            self.space = spaces.Box(
                np.broadcast_to(low, flat_shape).copy(), np.broadcast_to(high, flat_shape).copy(), dtype=np.float32
            )
        else:
            self.space = spaces.Box(np.float32(0.0), np.float32(1.0), (*lead, s, s, c + v), np.float32)

    def encode(
        self, images: np.ndarray, vectors: np.ndarray, present: np.ndarray | None = None
    ) -> dict[str, np.ndarray] | np.ndarray:
        """``images (…, C, S, S)`` and ``vectors (…, V)`` with any common leading dimensions in
        this layout, and where the layout carries them the presence flags ``present (…, N − 1)``
        (the core's ``reachable()``). ``"dict"`` returns the arrays themselves (no copy); the
        others new arrays."""
        if self.name == "dict":
            if self.present:
                return {"image": images, "vector": vectors, "present": np.asarray(present, dtype=np.int8)}
            return {"image": images, "vector": vectors}
        lead = images.shape[:-3]
        if self.name == "flat":
            return np.concatenate([images.reshape(*lead, -1), vectors], axis=-1)
        scaled = np.clip((vectors - self._low) * self._inv_width, np.float32(0.0), np.float32(1.0))
        planes = np.broadcast_to(scaled[..., None, None, :], (*lead, self._size, self._size, scaled.shape[-1]))
        return np.concatenate([np.moveaxis(images, -3, -1), planes], axis=-1)

    def decode(self, observation: Any) -> tuple[np.ndarray, np.ndarray]:
        """The simulator's ``(images (…, C, S, S), vectors (…, V))`` back from an observation in
        this layout (the inverse of :meth:`encode`). ``"dict"`` and ``"flat"`` give the arrays
        exactly; ``"image"`` gives the image exactly and the vector from its scaled planes, to
        within float rounding (its ``[0, 1]`` scaling is not exactly invertible in float32)."""
        c, s = self._channels, self._size
        if self.name == "dict":
            return np.asarray(observation["image"], np.float32), np.asarray(observation["vector"], np.float32)
        obs = np.asarray(observation, np.float32)
        if self.name == "flat":
            lead = obs.shape[:-1]
            return obs[..., : c * s * s].reshape(*lead, c, s, s), obs[..., c * s * s :]
        width = np.divide(1.0, self._inv_width, out=np.zeros_like(self._inv_width), where=self._inv_width > 0)
        vectors = obs[..., 0, 0, c:] * width + self._low
        return np.moveaxis(obs[..., :c], -1, -3), vectors.astype(np.float32)
