"""A z-policy controller scored inside Gymnasium, by Gymnasium's own code (optional extra ``gym``).

The library and the paper's pipeline do not need Gymnasium; this module imports it when called.
Per step the controller reads Gymnasium's observation, turned into its inputs
e_i = w_i - y_i (each y_i one observation entry, or an angle from a sine/cosine pair), and
its output, clipped to the action space, is Gymnasium's action; Gymnasium's reward and
termination count. Episode i starts from ``env.reset(seed=first_seed + i)``.

An observation entry is written ``"obs:<i>"``; an angle ``"atan2:<i_sin>:<i_cos>"``
(InvertedDoublePendulum-v5 observes sin and cos of its hinge angles, not the angles).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike

from .controllers import SumController

__all__ = ["GymScore", "parse_observation", "observation_inputs", "score"]


def parse_observation(spec: str) -> tuple[str, tuple[int, ...]]:
    """``"obs:3"`` -> ("obs", (3,)); ``"atan2:1:3"`` -> ("atan2", (1, 3)).

    Raises
    ------
    ValueError
        For any other form.
    """
    parts = spec.split(":") if isinstance(spec, str) else []
    ok = (len(parts) == 2 and parts[0] == "obs") or (len(parts) == 3 and parts[0] == "atan2")
    if not ok or not all(p.isdigit() for p in parts[1:]):
        raise ValueError(f'an observation input must be "obs:<i>" or "atan2:<i_sin>:<i_cos>", got {spec!r}')
    return parts[0], tuple(int(p) for p in parts[1:])


def observation_inputs(specs: Sequence[str], size: int) -> Callable[[np.ndarray], np.ndarray]:
    """A function obs (size,) -> y (k,) reading the entries ``specs`` name.

    Raises
    ------
    ValueError
        If a spec is malformed or names an entry beyond the observation's ``size``.
    """
    parsed = [parse_observation(s) for s in specs]
    for spec, (_, idx) in zip(specs, parsed):
        if max(idx) >= size:
            raise ValueError(f"observation input {spec!r}: the observation has {size} entries")

    def read(obs: np.ndarray) -> np.ndarray:
        return np.array([obs[i[0]] if kind == "obs" else math.atan2(obs[i[0]], obs[i[1]]) for kind, i in parsed])

    return read


@dataclass(frozen=True)
class GymScore:
    """Returns and lengths of the scored episodes (arrays of shape (episodes,))."""

    env_id: str
    returns: np.ndarray
    lengths: np.ndarray
    max_steps: int

    @property
    def full_length(self) -> int:
        """Episodes that ran to the time limit without terminating."""
        return int(np.sum(self.lengths >= self.max_steps))

    def summary(self) -> dict:
        """mean, std (population), min, episodes, full_length."""
        r = self.returns
        return {"mean": float(r.mean()), "std": float(r.std()), "min": float(r.min()), "episodes": int(r.size),
                "full_length": self.full_length}


def score(env_id: str, controller: SumController, theta: ArrayLike, inputs: Sequence[str],
          references: ArrayLike | None = None, episodes: int = 100, first_seed: int = 0,
          progress: Callable[[int], object] | None = None) -> GymScore:
    """Run ``controller`` with ``theta`` for ``episodes`` episodes of ``gymnasium.make(env_id)``.

    Parameters
    ----------
    env_id : str
        A Gymnasium id, e.g. ``"InvertedDoublePendulum-v5"``; its registered time limit applies.
    controller : SumController
        Noise is not added (the deployed policy).
    theta : array_like, shape (controller.n_params,)
    inputs : sequence of str
        One observation input per z-policy (module docstring).
    references : array_like, shape (k,), optional
        The set points w (default 0).
    episodes : int
        >= 1; episode i is ``env.reset(seed=first_seed + i)``.
    progress : callable, optional
        Called with the episode index after each episode.

    Raises
    ------
    ValueError
        If the inputs do not match the controller or the observation, or theta has the wrong shape.
    """
    import gymnasium

    theta = np.asarray(theta, dtype=float)
    if theta.shape != (controller.n_params,):
        raise ValueError(f"theta must have shape ({controller.n_params},), got {theta.shape}")
    if len(inputs) != controller.n_inputs:
        raise ValueError(f"inputs names {len(inputs)} observation inputs, the controller has "
                         f"{controller.n_inputs} z-policies")
    w = np.zeros(controller.n_inputs) if references is None else np.asarray(references, dtype=float)
    if w.shape != (controller.n_inputs,):
        raise ValueError(f"references must have {controller.n_inputs} values, got shape {w.shape}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    env = gymnasium.make(env_id)
    try:
        space = cast("gymnasium.spaces.Box", env.action_space)  # a 1-D Box: checked below (shape, low, high)
        if space.shape != (1,):
            raise ValueError(f"{env_id} has actions of shape {space.shape}; a z-policy controller drives one")
        low, high = float(space.low[0]), float(space.high[0])
        read = observation_inputs(inputs, int(np.prod(cast("tuple[int, ...]", env.observation_space.shape))))
        assert env.spec is not None  # gymnasium.make sets it
        max_steps = env.spec.max_episode_steps
        returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=int)
        for i in range(episodes):
            obs, _ = env.reset(seed=first_seed + i)
            run = controller.start(theta)
            total, steps, done = 0.0, 0, False
            while not done:
                u, _ = run.step((w - read(obs))[None])
                obs, reward, terminated, truncated, _ = env.step(np.array([min(max(float(u[0]), low), high)]))
                total += float(reward)
                steps += 1
                done = terminated or truncated
            returns[i], lengths[i] = total, steps
            if progress is not None:
                progress(i)
    finally:
        env.close()
    return GymScore(env_id, returns, lengths, int(cast(int, max_steps)))  # a registered time limit
