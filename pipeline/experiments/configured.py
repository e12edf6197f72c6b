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
(params.yaml's ``generalised`` and ``referenced``); anchor by hand, with ``references``. The schema, checked
against the compiled model: :mod:`pipeline.experiments.configured_schema`.
"""

from __future__ import annotations

from typing import Any, Dict

import numpy as np

from pipeline.experiments.base import Experiment
from pipeline.experiments.configured_schema import (DEMO_KINDS, ConfiguredConfig, ConfiguredTrain, DemoConfig,
                                                    GymConfig, ModelAnalyseConfig, ModelGeneraliseConfig,
                                                    ModelMediaConfig, ModelReferencesConfig, RoaAxis, RoaConfig,
                                                    ViewConfig, tracked_model_file)
from zpolicy.analysis_linear import linearise_plant
from zpolicy.demonstrators import lqg_controllers, lqr_pd_gains, pd_controllers
from zpolicy.plants.model import ModelPlant
from zpolicy.rollout import evaluate

__all__ = ["ConfiguredExperiment", "ConfiguredConfig", "ConfiguredTrain", "DemoConfig", "GymConfig",
           "ModelAnalyseConfig", "ModelGeneraliseConfig", "ModelMediaConfig", "ModelReferencesConfig", "RoaAxis",
           "RoaConfig", "ViewConfig", "DEMO_KINDS", "tracked_model_file"]


class ConfiguredExperiment(Experiment):
    """An experiment on a :class:`~zpolicy.plants.model.ModelPlant`; ``name`` is its config section's."""

    schema = ConfiguredConfig
    linearised = True
    has_start_distribution = True
    figures: tuple = ()

    def __init_subclass__(cls, **kwargs):
        """The class of one configured experiment (:func:`pipeline.experiments.experiment_class`): its figure."""
        super().__init_subclass__(**kwargs)
        cls.figures = (f"figures/{cls.name}_learning.png",)

    def render(self, inputs, out) -> dict:
        """``figures/<name>_learning.png``: the first learner's returns per update (stage ``render``)."""
        from pipeline.reporting import figures  # imported by the stages that draw only (dvc.yaml deps)

        name, learner = self.learner()
        h = inputs.npz(self.history_file(name))
        fig = figures.learning_curve(h["trial_reward"], h["eval_reward"], self.name, learner.trials_per_update,
                                     reference=float(h["eval_reward"][:, 0].mean()))
        out.write_figure(self.figures[0], fig)
        figures.close(fig)
        return {}

    @classmethod
    def media_outputs(cls) -> tuple:
        return (f"media/{cls.name}.gif", f"media/{cls.name}.mp4")

    @property
    def clips(self) -> dict:  # type: ignore[override]  # read-only by design: derived from cfg, never assigned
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
        from zpolicy.state_feedback import full_state_lqr

        ref, plant = self.cfg.references, self.plant
        if ref is None:  # one line, exit 2 (pipeline.core.app)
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
        from zpolicy.state_feedback import linear_feedback_episodes

        K, point, start = self._lqr()
        ref = self.cfg.references
        returns, _, _ = linear_feedback_episodes(self.plant, K, start[None], ref.horizon, point)
        return {"gain": K.tolist(), "q": list(ref.q), "r": ref.r, "return": float(returns[0]), "horizon": ref.horizon}

    def references(self, inputs) -> dict:
        """``references.json``: the full-state LQR (the anchor), the demonstrator, the imitation and the deployed
        learned run (the best final evaluation, as ``score`` deploys): each one's return from ``train.start`` and,
        per relative error size, the median return and failure fraction of ``draws`` perturbed copies."""
        from zpolicy.controllers import SumController
        from zpolicy.references import parameter_perturbation
        from zpolicy.state_feedback import linear_feedback_episodes, state_gain_perturbation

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
            row: Dict[str, Any]
            row = {"return": float(ep.returns[0]), "failed": bool(ep.failed[0])}
            row.update({key(rel): summary(parameter_perturbation(plant, ctrl, theta, start, ref.horizon, rel,
                                                                 ref.draws, seed=self.seed))
                        for rel in ref.perturbations})
            out[what] = row
        return out

    @property
    def clip_seconds(self) -> float:  # type: ignore[override]  # read-only by design: derived from cfg, never assigned
        return self.cfg.media.seconds

    @property
    def clip_camera(self):
        media = self.cfg.media
        return media.camera if media.camera is not None else media.view.camera()

    @property
    def input_names(self) -> tuple:  # type: ignore[override]  # read-only by design: derived from cfg, never assigned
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
