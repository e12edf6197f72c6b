"""What every experiment offers the stages: built once from its typed config section.

An experiment is a plant, a controller of z-policies, one or more learners, a
demonstrator and its start states. The shared steps (imitation of the
demonstration, its closed-loop check, training a learner) live here; each
experiment module adds its demonstrator, its evaluations and its figures.
"""

from __future__ import annotations

import logging
import warnings
from functools import cached_property

import numpy as np

from pipeline.core.config import ConfigError, typed
from zpolicy import streams
from zpolicy.imitation import UnstableImitationWarning, fit_zpolicy
from zpolicy.learn import History, LearnerConfig
from zpolicy.parallel import train_parallel
from zpolicy.rollout import evaluate

log = logging.getLogger("zpolicy")


class Experiment:
    """Base class of the experiments in :mod:`pipeline.experiments`.

    Subclasses set ``name``, ``schema`` (the dataclass of their config section,
    with fields ``plant``, ``policy``, ``learners``, ``demo``, ``imitate``, ``train``
    and their own) and ``figures`` (the files their ``render`` writes), and
    implement :meth:`make_plant`, :meth:`demonstrate` and :meth:`render`.
    """

    name: str = ""
    schema: type | None = None
    figures: tuple = ()
    input_names: tuple = ()  # what each z-policy reads, for policy files
    linearised: bool = False  # the plant has a linearisation (zpolicy.analysis.linearise_plant): certify works
    has_start_distribution: bool = False  # start_distribution() exists: trial_starts "distribution" works
    perturbable: tuple = ()  # the plant's perturbable physical parameters: perturb > 0 works
    # stage media: clip stem -> its panels side by side, each "imitation", "best:<learner>" or "worst:<learner>"
    # (that learner's run whose last update ranks best or worst by the history field clip_rank)
    clips: dict = {}
    clip_seconds: float = 0.0  # simulated seconds per clip, noise-free from the training start
    clip_rank: str = "eval_reward"
    clip_camera: str | None = "track"  # a camera of the model; None: MuJoCo's free camera

    @classmethod
    def media_outputs(cls) -> tuple:
        """The files stage ``media`` writes (under ``out_dir``): ``media/<clip>.gif`` and ``.mp4`` per clip."""
        return tuple(f"media/{stem}.{ext}" for stem in cls.clips for ext in ("gif", "mp4"))

    def __init__(self, cfg, seed: int):
        self.cfg = cfg
        self.seed = int(seed)

    @classmethod
    def parse(cls, node, path: str):
        """The experiment's config section, typed (see :func:`pipeline.core.config.typed`)."""
        section = typed(cls.schema, node, path)
        for name, learner in section.learners.items():
            key = f"{path}.learners.{name}"
            if learner.certify and not cls.linearised:
                raise ConfigError(f"{key}.certify: a certified step needs the plant's linearisation, which "
                                  f"experiment {path} has not")
            if learner.trial_starts == "distribution" and not cls.has_start_distribution:
                raise ConfigError(f"{key}.trial_starts: experiment {path} has no start distribution to draw from "
                                  "(use point)")
            if learner.perturb > 0 and not cls.perturbable:
                raise ConfigError(f"{key}.perturb: experiment {path}'s plant has no perturbable physical "
                                  "parameters (use 0)")
        clips = cls.clips if isinstance(cls.clips, dict) else {}  # a configured experiment's come from its section
        for stem, specs in clips.items():  # stage media's panels name learners of the section
            for spec in specs:
                kind, _, learner = spec.partition(":")
                if spec != "imitation" and (kind not in ("best", "worst") or learner not in section.learners):
                    raise ConfigError(f"{path}: clip {stem}'s panel {spec!r} must be imitation, best:<learner> or "
                                      f"worst:<learner> with one of {path}.learners ({', '.join(section.learners)})")
        return section

    # ------------------------------------------------------------------ objects
    def make_plant(self):
        raise NotImplementedError

    @cached_property
    def plant(self):
        return self.make_plant()

    @cached_property
    def controller(self):
        controller = self.cfg.policy.controller()
        if controller.n_inputs != self.plant.n_inputs:
            raise ConfigError(f"{self.name}.policy.degrees has {controller.n_inputs} z-policies but the plant has "
                              f"{self.plant.n_inputs} controller inputs")
        return controller

    @property
    def start(self) -> np.ndarray:
        """The training start state (one row in the plant's layout)."""
        return np.asarray(self.cfg.train.start, float)

    def learner(self, variant: str | None = None) -> tuple[str, LearnerConfig]:
        """``(name, config)`` of the learner ``variant`` (default: the first of ``<exp>.learners``)."""
        learners = self.cfg.learners
        name = variant if variant is not None else next(iter(learners))
        if name not in learners:
            raise ConfigError(f"variant {name!r} is not one of {self.name}.learners: {', '.join(learners)}")
        return name, learners[name]

    def history_file(self, learner: str) -> str:
        """Where stage ``train`` leaves ``learner``'s history.npz, relative to the experiment's data folder."""
        return f"train/{learner}/history.npz"

    # stage generalise also tests the imitation (initial.json), beside the trained learners (the configured plants)
    generalise_imitation = False

    @property
    def trained_learners(self) -> tuple:
        """The learners dvc.yaml trains (the stages that read every learner's history read these)."""
        return tuple(sorted(self.cfg.learners))

    def grid_outcomes(self, thetas: np.ndarray, starts: np.ndarray, horizon: int, ends_in_target,
                      nthread: int = 1) -> dict:
        """Every theta row (runs, d) from every start row, ``horizon`` steps: what stage generalise writes.

        A start succeeds when the episode does not fail and ``ends_in_target`` (final states of the episodes
        that did not fail -> bools) holds.
        """
        runs, n_starts = thetas.shape[0], starts.shape[0]
        ep = evaluate(self.plant, self.controller, np.repeat(thetas, n_starts, axis=0), np.tile(starts, (runs, 1)),
                      horizon, nthread=nthread)
        failed = np.asarray(ep.failed)
        success = ~failed
        success[success] = ends_in_target(np.asarray(ep.final_state)[success])
        success = success.reshape(runs, n_starts)
        return {"starts": starts, "success": success, "successes_per_run": success.sum(axis=1),
                "successes": int(success.sum()), "attempts": int(success.size),
                "failed": failed.reshape(runs, n_starts), "returns": np.asarray(ep.returns).reshape(runs, n_starts)}

    # ------------------------------------------------------------------- stages
    def demonstrate(self) -> tuple[dict, dict]:
        """One demonstration: ``(arrays, summary)``, the contents of demo.npz and demo.json."""
        raise NotImplementedError

    def imitate(self, demo: dict) -> dict:
        """Fit one z-policy per controller input to the demonstration (eq. 55-58): initial.json."""
        ctrl = self.controller
        for key in ("e", "u_parts", "alive"):
            if key not in demo:
                raise ValueError(f"the demonstration has no array {key!r}")
        if demo["e"].ndim != 2 or demo["e"].shape != demo["u_parts"].shape:
            raise ValueError(f"demonstration arrays e {demo['e'].shape} and u_parts {demo['u_parts'].shape} "
                             "must both be (H, k)")
        alive = demo["alive"].astype(bool)
        for key in ("e", "u_parts"):
            if not np.all(np.isfinite(demo[key][alive])):
                raise ValueError(f"demonstration array {key!r} contains NaN or inf")
        if demo["e"].shape[1] != ctrl.n_inputs:
            raise ValueError(f"the demonstration has {demo['e'].shape[1]} parts but {self.name}.policy.degrees "
                             f"has {ctrl.n_inputs}")
        parts, thetas = [], []
        for i, degree in enumerate(ctrl.degrees):
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", UnstableImitationWarning)
                fit = fit_zpolicy(demo["e"][alive, i], demo["u_parts"][alive, i], degree,
                                  ridge=self.cfg.imitate.ridge)
            for w in caught:
                log.warning("warning: z-policy %d: %s", i + 1, w.message)
            p = fit.policy
            thetas.append(p.theta)
            parts.append({
                "degree": degree, "theta": p.theta, "b": p.b, "a": p.a,
                "poles": [[z.real, z.imag] for z in p.poles()], "zeros": [[z.real, z.imag] for z in p.zeros()],
                "rank": fit.rank, "n_params": p.n_params, "n_rows": fit.n_rows,
                "rms_teacher_forced": fit.rms_teacher_forced, "rms_free_run": fit.rms_free_run,
                "stable": fit.stable, "spectral_radius": fit.spectral_radius,
            })
        return {"theta": np.concatenate(thetas), "policies": parts, "degrees": list(ctrl.degrees)}

    def check_imitation(self, theta) -> tuple[float, bool]:
        """Return and failure of the imitation's closed loop from the training start (sensor noise seeded)."""
        horizon = self.cfg.imitate.horizon
        rng = streams.generator(self.seed, "imitation_check")
        sensor = self.plant.sample_sensor_noise(rng, 1, horizon)
        ep = evaluate(self.plant, self.controller, np.asarray(theta)[None], self.start[None], horizon,
                      sensor_noise=sensor)
        return float(ep.returns[0]), bool(ep.failed[0])

    def initial(self, demo: dict) -> dict:
        """initial.json: the imitation and its closed-loop check; refuses an imitation that fails."""
        result = self.imitate(demo)
        ret, failed = self.check_imitation(result["theta"])
        result["imitated_return"] = ret
        result["imitated_failed"] = failed
        if failed:
            raise ValueError(f"the imitated controller fails from the training start {self.cfg.train.start} "
                             f"(return {ret}); change the demonstration or the policy degrees")
        return result

    def check_initial(self, initial: dict) -> np.ndarray:
        """theta_0 of an initial.json, checked against this config's controller."""
        if list(initial.get("degrees", [])) != list(self.controller.degrees):
            raise ValueError(f"the imitation was fitted for degrees {initial.get('degrees')}, the config asks for "
                             f"{list(self.controller.degrees)}; run `dvc repro imitate@{self.name}`")
        theta = np.asarray(initial["theta"], float)
        if theta.shape != (self.controller.n_params,):
            raise ValueError(f"the imitation's theta has shape {theta.shape}, the controller of degrees "
                             f"{list(self.controller.degrees)} has {self.controller.n_params} parameters; run "
                             f"`dvc repro imitate@{self.name}`")
        return theta

    def policy_record(self, theta, provenance: dict):
        """A :class:`zpolicy.policy_file.PolicyRecord` of ``theta`` for this experiment's controller and plant."""
        from zpolicy.policy_file import plant_hash, policy_record

        return policy_record(self.controller, theta, experiment=self.name, plant_hash=plant_hash(self.cfg.plant),
                             dt=self.plant.control_period, provenance=provenance, inputs=self.input_names)

    def check_policy(self, record, source: str) -> np.ndarray:
        """theta of a policy file's record, if it was made for this experiment, controller and plant.

        Raises
        ------
        ValueError
            Naming ``source`` and the first field that differs (experiment, degrees, exploration mode or
            the plant's parameter hash).
        """
        from zpolicy.policy_file import plant_hash

        ctrl = self.controller
        for what, got, want in (("experiment", record.experiment, self.name),
                                ("degrees", tuple(record.degrees), tuple(ctrl.degrees)),
                                ("exploration mode", record.mode, ctrl.mode),
                                ("plant (parameter hash)", record.plant_hash, plant_hash(self.cfg.plant))):
            if got != want:
                raise ValueError(f"{source} is a policy for {what} {got!r}, this run's is {want!r}")
        return np.asarray(record.theta, dtype=float)

    def episode_outcome(self, episode) -> dict:
        """What the first trial of ``episode`` came to, for people (``pipeline.tools.play``).

        ``episode``: :func:`zpolicy.rollout.evaluate` with ``record_state=True``. Returns ``return``,
        ``outcome`` (here "failed" or "ran to the horizon") and ``steps`` (control steps taken);
        an experiment adds its task's words and times.
        """
        horizon = episode.alive.shape[1]
        end = int(episode.end_step[0])
        return {"return": float(episode.returns[0]),
                "outcome": "failed" if episode.failed[0] else "ran to the horizon",
                "steps": end + 1 if end < horizon else horizon}

    def start_distribution(self):
        """Where a learner with ``trial_starts: distribution`` starts its trials.

        ``sampler(rng, n) -> (n, start_dim)``.
        """
        raise NotImplementedError

    def linearisation(self, learner: LearnerConfig):
        """The plant's linearisation where ``learner`` certifies its steps, else None."""
        if not learner.certify:
            return None
        from zpolicy.analysis_linear import linearise_plant  # imported by every stage already (zpolicy.certify)

        return linearise_plant(self.plant)

    def train(self, variant: str | None, theta0, workers: int, progress: bool) -> History:
        _, learner = self.learner(variant)
        sampler = self.start_distribution() if learner.trial_starts == "distribution" else None
        return train_parallel(self.plant, self.controller, theta0, self.start, learner, self.seed,
                              range(self.cfg.train.runs), workers=workers, progress=progress, trial_starts=sampler,
                              plant_ss=self.linearisation(learner))

    def render(self, inputs, out) -> dict:
        """Write ``figures`` into ``out`` from the stage outputs in ``inputs``; returns the metrics."""
        raise NotImplementedError
