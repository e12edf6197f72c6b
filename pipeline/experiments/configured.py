"""Any MuJoCo model as an experiment, from its config section alone (no Python per plant).

Config section ``<name>`` (schema :class:`ConfiguredConfig`): the plant
(:class:`zpolicy.plants.model.ModelParams`), the policy, the learners, the demonstrator
(``demo.kind``: PD gains per input, an LQR split into per-input PD parts, or an LQG controller
split exactly into one z-policy per input, both designed on the plant's own linearisation),
the imitation, the training, the control analysis (``analyse``: a region-of-attraction slice over
two start coordinates) and, optionally, the Gymnasium environment that scores the result
(``gym.env_id``; null: not scored), its clip (``media``), the generalisation test of every run
(``generalise``; null: none) and the references (``references``: a full-state LQR anchor and every
controller under relative errors of its gains; null: none). Stages: demonstrate, imitate, train,
analyse_model, score, media, render, and generalise and references for those that configure them
(params.yaml's ``generalised`` and ``referenced``); anchor by hand, with ``references``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional

import mujoco
import numpy as np

from pipeline.config import Axis, ImitateConfig, PolicyConfig, finite, need
from pipeline.experiments.base import Experiment
from zpolicy.analysis_linear import linearise_plant
from zpolicy.demonstrators import lqg_controllers, lqr_pd_gains, pd_controllers
from zpolicy.learn import LearnerConfig
from zpolicy.plants.model import ModelParams, ModelPlant
from zpolicy.rollout import evaluate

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

    from pipeline.io import ROOT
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
    """The clip of stage ``media``: ``media/<experiment>.gif``, the imitation beside the deployed run."""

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


class ConfiguredExperiment(Experiment):
    """An experiment on a :class:`~zpolicy.plants.model.ModelPlant`; ``name`` is its config section's."""

    schema = ConfiguredConfig
    linearised = True
    has_start_distribution = True
    figures = ()

    def __init_subclass__(cls, **kwargs):
        """The class of one configured experiment (:func:`pipeline.experiments.experiment_class`): its figure."""
        super().__init_subclass__(**kwargs)
        cls.figures = (f"figures/{cls.name}_learning.png",)

    def render(self, inputs, out) -> dict:
        """``figures/<name>_learning.png``: the first learner's returns per update (stage ``render``)."""
        from pipeline import figures  # the reporting, imported by the stages that draw only (dvc.yaml deps)

        name, learner = self.learner()
        h = inputs.npz(self.history_file(name))
        fig = figures.learning_curve(h["trial_reward"], h["eval_reward"], self.name, learner.trials_per_update,
                                     reference=float(h["eval_reward"][:, 0].mean()))
        out.write_figure(self.figures[0], fig)
        figures.close(fig)
        return {}

    @classmethod
    def media_outputs(cls) -> tuple:
        return (f"media/{cls.name}.gif",)

    @property
    def clips(self) -> dict:
        """One clip, named as the experiment: the imitation beside the first learner's deployed run."""
        return {self.name: ("imitation", f"best:{next(iter(self.cfg.learners))}")}

    def history_file(self, learner: str) -> str:
        return "train/history.npz"  # dvc.yaml's train_model trains the first learner into train/

    generalise_imitation = True

    @property
    def trained_learners(self) -> tuple:
        return (next(iter(self.cfg.learners)),)

    def slice_starts(self, grid: RoaConfig) -> np.ndarray:
        """The starts of a slice (``analyse.roa``, ``generalise``): ``grid.first`` varies fastest, every other
        coordinate at ``train.start``; (second.count * first.count, len(train.start))."""
        xs, ys = grid.first.values(), grid.second.values()
        starts = np.tile(np.asarray(self.start, float), (xs.size * ys.size, 1))
        starts[:, grid.first.coordinate] = np.tile(xs, ys.size)
        starts[:, grid.second.coordinate] = np.repeat(ys, xs.size)
        return starts

    @property
    def generalise_rule(self) -> str:
        def rule(b) -> str:
            parts = ([f"{b.low} <="] if b.low is not None else []) + [b.quantity] + \
                ([f"<= {b.high}"] if b.high is not None else [])
            return " ".join(parts)

        rules = ", ".join(rule(b) for b in self.cfg.plant.target.values())
        return f"no failure within the horizon{' and ' + rules + ' at its end' if rules else ''}"

    def generalise(self, thetas: np.ndarray) -> dict:
        """Every theta row (runs, d) from every start of ``generalise`` (:class:`ModelGeneraliseConfig`)."""
        grid = self.cfg.generalise
        return self.grid_outcomes(thetas, self.slice_starts(grid), grid.horizon, self.plant.states_in_target)

    references_outputs = ("references.json",)

    def _lqr(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The full-state LQR of ``references`` on MuJoCo's linearisation: its gain, the linearisation's point and
        ``train.start`` as a full state row (a start of qpos only has qvel 0)."""
        from zpolicy.analysis import linearise_plant
        from zpolicy.references import full_state_lqr

        ref, plant = self.cfg.references, self.plant
        if ref is None:  # one line, exit 2 (pipeline.app)
            raise AttributeError("references", name="references", obj=self.cfg)
        try:
            K = full_state_lqr(linearise_plant(plant), ref.q, ref.r)
        except ValueError as err:
            raise ValueError(f"{self.name}.references: {err}") from None
        start = np.zeros(plant.model.nq + plant.model.nv)
        start[: len(self.start)] = self.start
        return K, plant.params.start.centre(plant.model), start

    def anchor(self) -> dict:
        """anchor.json (a hand run of stage ``anchor``): the return of ``references``' full-state LQR from
        ``train.start``; dvc.yaml's ``references_model`` records the same LQR beside the learned policy."""
        from zpolicy.references import linear_feedback_episodes

        K, point, start = self._lqr()
        ref = self.cfg.references
        returns, _, _ = linear_feedback_episodes(self.plant, K, start[None], ref.horizon, point)
        return {"gain": K.tolist(), "q": list(ref.q), "r": ref.r, "return": float(returns[0]), "horizon": ref.horizon}

    def references(self, inputs) -> dict:
        """``references.json``: the full-state LQR (the anchor), the demonstrator, the imitation and the deployed
        learned run (the best final evaluation, as ``score`` deploys): each one's return from ``train.start`` and,
        per relative error size, the median return and failure fraction of ``draws`` perturbed copies."""
        from zpolicy.controllers import SumController
        from zpolicy.references import linear_feedback_episodes, parameter_perturbation, state_gain_perturbation

        ref, plant = self.cfg.references, self.plant
        K, point, start = self._lqr()
        key = lambda rel: f"perturbed_{rel * 100:g}pct"   # noqa: E731

        def summary(result) -> dict:
            return {"median_return": float(result.median_return), "failure_fraction": float(result.failure_fraction)}

        returns, failed, _ = linear_feedback_episodes(plant, K, start[None], ref.horizon, point)
        lqr = {"gain": K.tolist(), "q": list(ref.q), "r": ref.r, "return": float(returns[0]),
               "failed": bool(failed[0])}
        lqr.update({key(rel): summary(state_gain_perturbation(plant, K, point, start, ref.horizon, rel, ref.draws,
                                                              seed=self.seed)) for rel in ref.perturbations})
        demo = inputs.json("demo.json")
        history = inputs.npz(self.history_file(self.trained_learners[0]))
        best = int(np.argmax(np.asarray(history["eval_reward"])[:, -1]))
        rows = {"demonstrator": (SumController(tuple(demo["degrees"]), self.controller.sigma),
                                 np.asarray(demo["theta"], float)),
                "imitation": (self.controller, self.check_initial(inputs.json("initial.json"))),
                "learned": (self.controller, np.asarray(history["theta"])[best, -1])}
        out = {"lqr": lqr, "start": start.tolist(), "horizon": ref.horizon, "deployed_run": best}
        for what, (ctrl, theta) in rows.items():
            ep = evaluate(plant, ctrl, theta[None], start[None], ref.horizon)
            row = {"return": float(ep.returns[0]), "failed": bool(ep.failed[0])}
            row.update({key(rel): summary(parameter_perturbation(plant, ctrl, theta, start, ref.horizon, rel,
                                                                 ref.draws, seed=self.seed))
                        for rel in ref.perturbations})
            out[what] = row
        return out

    @property
    def clip_seconds(self) -> float:
        return self.cfg.media.seconds

    @property
    def clip_camera(self):
        media = self.cfg.media
        return media.camera if media.camera is not None else media.view.camera()

    @property
    def input_names(self) -> tuple:
        return tuple(f"e{i + 1} = {inp.reference} - {inp.quantity}"
                     for i, inp in enumerate(self.cfg.plant.inputs.values()))

    def make_plant(self) -> ModelPlant:
        return ModelPlant(self.cfg.plant)  # its names and the starts were checked with the config

    def start_distribution(self):
        """The plant's start distribution (``plant.start``: Gymnasium's reset for the examples)."""
        return self.plant.start_states

    def demonstrator(self):
        """``(controller, theta)`` of the configured demonstrator."""
        d, plant = self.cfg.demo, self.plant
        if d.kind == "pd":
            return pd_controllers(plant.control_period, [tuple(g) for g in d.gains])
        ss = linearise_plant(plant)
        where = f"{self.name}.demo"
        try:
            if d.kind == "lqr":
                return pd_controllers(plant.control_period, lqr_pd_gains(ss, d.q, d.r))
            return lqg_controllers(ss, d.q, d.r, d.w, d.v)
        except ValueError as err:
            raise ValueError(f"{where}: {err}") from None

    @property
    def demo_start(self) -> np.ndarray:
        d = self.cfg.demo
        return np.asarray(d.start, float) if d.start is not None else self.plant.params.start.centre(self.plant.model)

    def demonstrate(self) -> tuple[dict, dict]:
        """One demonstration by the configured demonstrator from ``demo.start``, every input's part recorded."""
        plant = self.plant
        ctrl, theta = self.demonstrator()
        ep = evaluate(plant, ctrl, theta[None], self.demo_start[None], self.cfg.demo.horizon, record_state=True)
        alive = ep.alive[0]
        arrays = {"t": np.arange(alive.size) * plant.control_period, "e": ep.e[0], "u_parts": ep.applied[0],
                  "u": ep.u[0], "reward": ep.rewards[0], "alive": alive, "state": ep.extra["states"][0]}
        summary = {"experiment": self.name, "return": float(ep.returns[0]), "failed": bool(ep.failed[0]),
                   "steps": int(alive.sum()), "demonstrator": self.cfg.demo.kind,
                   "controllers": list(self.input_names), "degrees": list(ctrl.degrees), "theta": theta}
        return arrays, summary
