"""The config schema of a configured experiment (section ``<name>``, :class:`ConfiguredConfig`), checked
against the compiled model before any work; the experiment itself is :mod:`pipeline.experiments.configured`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional

import mujoco
import numpy as np

from pipeline.core.config import Axis, ImitateConfig, PolicyConfig, finite, need
from zpolicy.learn import LearnerConfig
from zpolicy.plants.model import ModelParams, ModelPlant

DEMO_KINDS = ("pd", "lqr", "lqg")


def tracked_model_file(spec) -> str:
    """The MJCF file ``plant.model`` names, as a path that dvc.yaml's deps can name.

    Relative to the repository, or, for a file of an installed package (``"gymnasium:..."``),
    under ``.venv/``: the environment every stage runs (``"$DVC_ROOT"/.venv/bin/python``).

    Raises
    ------
    ValueError
        If the file does not exist, or lies neither in the repository nor in the environment.
    """
    import os
    import sys
    from pathlib import Path

    from pipeline.core.io import ROOT
    from zpolicy.plants.model import model_path

    path = Path(os.path.abspath(model_path(spec)))
    for base, prefix in ((Path(sys.prefix), Path(".venv")), (ROOT, Path("."))):
        try:
            return (prefix / path.relative_to(os.path.abspath(base))).as_posix()
        except ValueError:
            continue
    raise ValueError(f"model {spec!r}: {path} is neither in the repository nor in the environment {sys.prefix}, "
                     "so no dvc.yaml dep can name it")


@dataclass
class DemoConfig:
    """The demonstrator (``kind``) and its one demonstration from the plant's start point."""

    kind: str                  # "pd": gains; "lqr": q, r (split into PD parts); "lqg": q, r, w, v
    gains: List[List[float]]   # pd: one [kp, kd] per input (u_i = kp y_i + kd dy_i/dt)
    q: List[float]             # lqr/lqg: diagonal state weights (2 nv: dq then qvel)
    r: float                   # lqr/lqg: control weight
    w: List[float]             # lqg: process-noise variances (2 nv)
    v: List[float]             # lqg: measurement-noise variances (one per input)
    horizon: int               # steps of the demonstration
    start: Optional[List[float]]  # its start state (qpos, or qpos then qvel); null: the start distribution's centre

    def __post_init__(self):
        need(self.kind in DEMO_KINDS, "kind", f"one of {', '.join(DEMO_KINDS)}", self.kind)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)
        need(finite(self.r) and self.r > 0, "r", "finite and > 0", self.r)
        for key in ("q", "w", "v"):
            need(finite(*getattr(self, key)), key, "a list of finite numbers", getattr(self, key))
        need(all(len(g) == 2 and finite(*g) for g in self.gains), "gains", "one finite [kp, kd] per input", self.gains)


@dataclass
class GymConfig:
    """The Gymnasium environment that scores the deployed policy (stage ``gym``; extra ``gym``)."""

    env_id: Optional[str]      # e.g. InvertedPendulum-v5; null: not scored
    inputs: List[str]          # per z-policy: "obs:<i>" or "atan2:<i_sin>:<i_cos>" (zpolicy.gym)
    episodes: int              # scored episodes, reset seeds first_seed .. first_seed + episodes - 1
    first_seed: int

    def __post_init__(self):
        need(self.episodes >= 1, "episodes", ">= 1", self.episodes)
        if self.env_id is not None:
            from zpolicy.gym import parse_observation

            for spec in self.inputs:
                try:
                    parse_observation(spec)
                except ValueError:
                    need(False, "inputs", 'observation inputs "obs:<i>" or "atan2:<i_sin>:<i_cos>"', self.inputs)


@dataclass
class RoaAxis(Axis):
    """One coordinate of the start state (its index in ``train.start``) swept over ``count`` values."""

    coordinate: int = 0

    def __post_init__(self):
        need(self.coordinate >= 0, "coordinate", "an index >= 0 into train.start", self.coordinate)
        super().__post_init__()


@dataclass
class RoaConfig:
    """A region-of-attraction slice: ``first`` x ``second`` starts, every other coordinate at ``train.start``."""

    first: RoaAxis
    second: RoaAxis
    horizon: int

    def __post_init__(self):
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)
        need(self.first.coordinate != self.second.coordinate, "second.coordinate", "another coordinate than first's",
             self.second.coordinate)


@dataclass
class ModelGeneraliseConfig(RoaConfig):
    """The generalisation test (stage ``generalise``): every run's final policy from each start of the slice
    ``first`` x ``second`` (every other coordinate at ``train.start``) for ``horizon`` steps; a start succeeds
    when the episode does not fail and ends inside the plant's target rules (with none: does not fail)."""


@dataclass
class ModelAnalyseConfig:
    """The control analysis (stage ``analyse_model``)."""

    roa: RoaConfig


@dataclass
class ModelReferencesConfig:
    """What the learned policy is measured against (stage ``references_model``): a full-state discrete LQR on
    MuJoCo's linearisation (the anchor: it reads every position and velocity, the z-policies only their inputs),
    and every controller's fragility under random relative errors of its parameters (gains)."""

    q: List[float]                 # the LQR's diagonal state weights, 2 nv values (dq then qvel)
    r: float                       # its control weight
    perturbations: List[float]     # relative errors: every z-policy parameter (LQR gain) x (1 + rel z), z ~ N(0, 1)
    draws: int                     # perturbed controllers per size, noise-free from train.start
    horizon: int                   # steps of every episode

    def __post_init__(self):
        need(len(self.q) >= 1 and finite(*self.q) and min(self.q) >= 0, "q", "a list of finite weights >= 0",
             self.q)
        need(finite(self.r) and self.r > 0, "r", "finite and > 0", self.r)
        need(len(self.perturbations) >= 1 and finite(*self.perturbations) and min(self.perturbations) > 0,
             "perturbations", "a non-empty list of finite numbers > 0", self.perturbations)
        need(self.draws >= 1, "draws", ">= 1", self.draws)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)


@dataclass
class ViewConfig:
    """A free camera: it looks at ``lookat`` from ``distance``, turned by ``azimuth`` and ``elevation`` (degrees)."""

    lookat: List[float]
    distance: float
    azimuth: float
    elevation: float

    def __post_init__(self):
        need(len(self.lookat) == 3 and finite(*self.lookat), "lookat", "three finite coordinates", self.lookat)
        need(finite(self.distance) and self.distance > 0, "distance", "finite and > 0", self.distance)
        need(finite(self.azimuth, self.elevation), "azimuth", "finite (and elevation too)",
             [self.azimuth, self.elevation])

    def camera(self):
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = self.lookat
        cam.distance, cam.azimuth, cam.elevation = self.distance, self.azimuth, self.elevation
        return cam


@dataclass
class ModelMediaConfig:
    """The clip of stage ``media``: ``media/<experiment>.gif`` (and ``.mp4``), the imitation beside the deployed run."""

    seconds: float             # simulated seconds, noise-free from the training start
    camera: Optional[str]      # a camera of the model; null: the free camera of ``view``
    view: ViewConfig           # with camera null: where the free camera stands

    def __post_init__(self):
        need(finite(self.seconds) and self.seconds > 0, "seconds", "finite and > 0", self.seconds)


@dataclass
class ConfiguredTrain:
    """Independent learning runs (seeds 0..runs-1) and their training start."""

    runs: int
    start: List[float]      # the evaluation episode's start (and every trial's, with learners.*.trial_starts: point)

    def __post_init__(self):
        need(self.runs >= 1, "runs", ">= 1", self.runs)
        need(len(self.start) >= 1 and finite(*self.start), "start", "a non-empty list of finite numbers", self.start)


@dataclass
class ConfiguredConfig:
    plant: ModelParams
    policy: PolicyConfig
    learners: Dict[str, LearnerConfig]
    demo: DemoConfig
    imitate: ImitateConfig
    train: ConfiguredTrain
    gym: GymConfig
    analyse: ModelAnalyseConfig
    media: ModelMediaConfig
    generalise: Optional[ModelGeneraliseConfig] = None   # null: the experiment has no stage generalise
    references: Optional[ModelReferencesConfig] = None   # null: the experiment has no stage references_model

    def __post_init__(self):
        try:  # every name the plant section uses, checked against the compiled model before any work
            plant = ModelPlant(self.plant)
        except ValueError as err:
            raise ValueError(f"plant.{err}") from None
        full = plant.model.nq + plant.model.nv
        distributed = [n for n, learner in self.learners.items() if learner.trial_starts == "distribution"]
        need(not distributed or len(self.train.start) == full, "train.start",
             f"a full state of {full} values (qpos then qvel) for learners.{distributed[0] if distributed else ''}"
             ".trial_starts: distribution", self.train.start)
        for key, start in (("demo.start", self.demo.start), ("train.start", self.train.start)):
            if start is not None:
                try:
                    plant.check_starts(np.asarray(start, float)[None])
                except ValueError as err:
                    raise ValueError(f"{key}: {err}") from None
        camera = self.media.camera
        if camera is not None and mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            names = [plant.model.camera(i).name for i in range(plant.model.ncam)]
            need(False, "media.camera", f"a camera of the model (it has {names or 'none'}) or null", camera)
        k = len(self.plant.inputs)
        need(len(self.policy.degrees) == k, "policy.degrees", f"{k} degrees (one z-policy per input of "
             f"plant.inputs: {', '.join(self.plant.inputs)})", self.policy.degrees)
        if self.demo.kind == "pd":
            need(len(self.demo.gains) == k, "demo.gains", f"{k} [kp, kd] pairs (one per input)", self.demo.gains)
        slices = [("analyse.roa", self.analyse.roa)] + ([("generalise", self.generalise)] if self.generalise else [])
        axes = [(f"{k}.{which}", getattr(grid, which)) for k, grid in slices for which in ("first", "second")]
        for key, axis in axes:
            need(axis.coordinate < len(self.train.start), f"{key}.coordinate",
                 f"an index into train.start ({len(self.train.start)} values)", axis.coordinate)
        if self.references is not None:
            full = 2 * plant.model.nv
            need(len(self.references.q) == full, "references.q", f"{full} weights (2 nv: dq then qvel)",
                 self.references.q)
            need(plant.model.nq == plant.model.nv, "references", "a model with nq == nv (hinge and slide joints: "
                 f"full-state feedback on qpos), the model has nq={plant.model.nq}, nv={plant.model.nv}",
                 "set")
        if self.gym.env_id is not None:
            need(len(self.gym.inputs) == k, "gym.inputs", f"{k} observation inputs (one per z-policy)", self.gym.inputs)
