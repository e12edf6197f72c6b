"""The ball-interception experiment (paper V-B, Fig. 4-5): one degree-4 z-policy, distance -> speed.

Config section ``robot`` (schema :class:`RobotConfig`); stages: demonstrate (a scripted
teleoperator), imitate, train, evaluate (noise-seeded trials before and after
learning), render (Figures 4 and 5 and ``metrics/robot.json``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import asdict, dataclass
from typing import Any, Dict

import numpy as np

from pipeline.reporting import metrics
from pipeline.core.config import ImitateConfig, PolicyConfig, TrainConfig, check_inputs, finite, need
from pipeline.experiments.base import Experiment
from zpolicy import streams
from zpolicy.demonstrators import teleoperator_demo
from zpolicy.learn import LearnerConfig
from zpolicy.plants.ball_interception import BallInterception, BallInterceptionParams
from zpolicy.rollout import evaluate


@dataclass
class TeleoperatorConfig:
    """The scripted teleoperator (:func:`zpolicy.demonstrators.teleoperator_demo`)."""

    cruise_speed: float    # m/s the operator wants far from the ball
    creep_speed: float     # m/s wanted at contact
    brake_gain: float      # 1/s, wanted speed = creep + brake_gain * distance (up to cruise)
    hand_rate: float       # m/s^2, fastest stick movement
    reaction_delay: float  # s
    jitter_std: float      # m/s, hand tremor (AR(1))
    jitter_time: float     # s, tremor correlation time
    max_time: float        # s, the demonstration stops here if the ball was not captured

    def __post_init__(self):
        for name, value in asdict(self).items():
            low = 0.0 if name in ("reaction_delay", "jitter_std") else None
            if low is None:
                need(finite(value) and value > 0, name, "finite and > 0", value)
            else:
                need(finite(value) and value >= low, name, "finite and >= 0", value)


@dataclass
class EvaluateConfig:
    trials: int    # noise-seeded evaluation episodes per run, before and after learning
    horizon: int   # control steps per evaluation episode
    # other capture rules the same trials are judged by: name -> plant parameters replaced
    # (e.g. legacy: {capture_rule: proximity, capture_gap: 0.03, ...}); same physics, same noise draws
    rules: Dict[str, Any]

    def __post_init__(self):
        need(self.trials >= 1, "trials", ">= 1", self.trials)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)
        for name, overrides in self.rules.items():
            need(isinstance(overrides, dict), f"rules.{name}", "a mapping of plant parameters", overrides)


@dataclass
class RobotConfig:
    plant: BallInterceptionParams
    policy: PolicyConfig
    learners: Dict[str, LearnerConfig]
    demo: TeleoperatorConfig
    imitate: ImitateConfig
    train: TrainConfig
    evaluate: EvaluateConfig

    def __post_init__(self):
        check_inputs(self.policy, BallInterception.n_inputs, "ball interception")
        fields = {f.name for f in dataclasses.fields(BallInterceptionParams)}
        for name, overrides in self.evaluate.rules.items():
            for key in overrides:
                need(key in fields, f"evaluate.rules.{name}.{key}", "a plant parameter (a field of "
                     "BallInterceptionParams)", key)
            try:
                dataclasses.replace(self.plant, **overrides)
            except (TypeError, ValueError) as err:
                raise ValueError(f"evaluate.rules.{name}: {err}") from None
        start = self.train.start
        need(len(start) == 1 and start[0] >= 0, "train.start", "[d] with the ball distance d >= 0 m", start)
        centre = start[0] + BallInterception(self.plant).touch_distance
        need(centre < self.plant.lose_distance, "train.start",
             f"closer than plant.lose_distance {self.plant.lose_distance} m (centre distance {centre:.2f} m)", start)


class RobotExperiment(Experiment):
    name = "robot"
    input_names = ("e1 = estimated ball distance, bumper to ball surface (m)",)
    # the imitation beside the seed whose training ended best (7 s: the imitated robot captures after 6.2 s)
    clips, clip_seconds, clip_rank = {"robot": ("imitation", "best:enac")}, 7.0, "trial_reward"
    schema = RobotConfig
    figures = ("figures/fig4.png", "figures/fig4_time.png", "plots/fig4.csv", "figures/fig5.png", "plots/fig5.csv",
               "metrics/robot.json")

    def make_plant(self) -> BallInterception:
        return BallInterception(self.cfg.plant)

    def demonstrate(self) -> tuple[dict, dict]:
        """One teleoperated trial from ``train.start`` with the plant's sensor noise (Fig. 4, red)."""
        plant = self.plant
        rng = streams.generator(self.seed, "demonstration")
        demo = teleoperator_demo(plant, rng, start_distance=float(self.start[0]), **asdict(self.cfg.demo))
        steps = demo.e.size
        arrays = {"t": np.arange(steps) * plant.control_period, "e": demo.e[:, None], "u_parts": demo.u[:, None],
                  "u": demo.u, "reward": demo.rewards, "alive": np.ones(steps, bool),
                  "robot_speed": demo.robot_speed, "ball_distance": demo.ball_distance}
        summary = {"experiment": "robot", "return": demo.total_reward, "failed": not demo.captured,
                   "captured": demo.captured, "capture_time_s": demo.capture_time, "steps": steps,
                   "controllers": ["R1: estimated ball distance (bumper to ball surface, m) -> desired speed (m/s)"]}
        return arrays, summary

    def rule_plant(self, rule: str | None = None) -> BallInterception:
        """The plant judging captures by ``rule``: None is the experiment's own plant (its ``capture_rule``,
        the one learning used), a name of ``evaluate.rules`` that plant with those parameters replaced."""
        if rule is None:
            return self.plant
        if rule not in self.cfg.evaluate.rules:
            raise ValueError(f"no capture rule {rule!r} in robot.evaluate.rules ({', '.join(self.cfg.evaluate.rules)})")
        return BallInterception(dataclasses.replace(self.cfg.plant, **self.cfg.evaluate.rules[rule]))

    def evaluate(self, thetas: np.ndarray, rule: str | None = None) -> dict:
        """``evaluate.trials`` noise-seeded episodes (sensor noise, no exploration) of each theta row, captures
        judged by ``rule`` (:meth:`rule_plant`). Every rule sees the same noise draws. With the dribbler, each
        captured trial also runs the plant's keep test from its state at capture (``kept``)."""
        plant = self.rule_plant(rule)
        trials, horizon = self.cfg.evaluate.trials, self.cfg.evaluate.horizon
        n = thetas.shape[0] * trials
        sensor = plant.sample_sensor_noise(streams.generator(self.seed, "evaluation"), n, horizon)
        starts = np.tile(self.start, (n, 1))
        ep = evaluate(plant, self.controller, np.repeat(thetas, trials, axis=0), starts, horizon, nthread=2,
                      sensor_noise=sensor)
        captured, time_s = self.captures(ep)
        shape = (thetas.shape[0], trials)
        out = {"returns": ep.returns.reshape(shape), "captured": captured.reshape(shape),
               "capture_time_s": time_s.reshape(shape),
               "example": {"e": ep.e[0, :, 0][ep.alive[0]], "u": ep.u[0][ep.alive[0]]}}
        if plant.params.dribbler:
            kept = np.zeros(n, dtype=bool)
            if captured.any():
                kept[captured] = plant.keep_test(ep.final_state[captured], nthread=2)
            out["kept"] = kept.reshape(shape)
        return out

    def captures(self, episodes) -> tuple[np.ndarray, np.ndarray]:
        """Per trial: captured (ended before the horizon without failing) and the capture time, s
        (the end of the capturing step; NaN if not captured)."""
        captured = (episodes.end_step < episodes.alive.shape[1]) & ~episodes.failed
        return captured, np.where(captured, (episodes.end_step + 1) * self.plant.control_period, np.nan)

    def episode_outcome(self, episode) -> dict:
        """Return, outcome ("captured", "lost the ball", "diverged" or "not captured within the horizon"),
        steps and ``capture_time_s`` (None if not captured)."""
        out = super().episode_outcome(episode)
        captured, time_s = self.captures(episode)
        out["outcome"] = ("captured" if captured[0] else "diverged" if episode.diverged[0]
                          else "lost the ball" if episode.failed[0] else "not captured within the horizon")
        out["capture_time_s"] = float(time_s[0]) if captured[0] else None
        return out

    def render(self, inputs, out) -> dict:
        """Figures 4 (and its twin against time) and 5, ``plots/fig4.csv`` and ``fig5.csv``, and
        ``metrics/robot.json`` from the first learner (the paper's eNAC) and, as ``no_line_search``, the
        learner of that name (the KL step alone, the paper's stated trial budget) when configured."""
        from pipeline.reporting import figures  # imported by the stages that draw only (dvc.yaml deps)
        import pandas as pd  # here, not at the top: pandas costs half a second to import, and only render needs it

        variant, learner = self.learner()
        ev = inputs.json(f"evaluate/{variant}/evaluate.json")
        demo = inputs.npz("demo.npz")
        h = inputs.npz(f"train/{variant}/history.npz")
        demo_json, initial = inputs.json("demo.json"), inputs.json("initial.json")
        dt = self.plant.control_period
        curves = [("demonstration", demo["e"][:, 0], demo["u"])]
        curves += [(label, np.asarray(ev[key]["example"]["e"]), np.asarray(ev[key]["example"]["u"]))
                   for label, key in (("initial imitation", "initial"), ("optimised", "final"))]
        rows = [{"curve": name, "step": i, "time": i * dt, "distance": x, "speed": y} for name, es, us in curves
                for i, (x, y) in enumerate(zip(es, us))]
        out.write_csv("plots/fig4.csv", pd.DataFrame(rows))
        for name, draw in (("figures/fig4.png", lambda: figures.fig4(curves)),
                           ("figures/fig4_time.png", lambda: figures.fig4_time(curves, dt))):
            fig = draw()
            out.write_figure(name, fig)
            figures.close(fig)

        trial_reward = h["trial_reward"]
        table = pd.DataFrame({"update": np.arange(trial_reward.shape[1]), "mean": trial_reward.mean(axis=0),
                              "std": trial_reward.std(axis=0), "min": trial_reward.min(axis=0),
                              "max": trial_reward.max(axis=0)})
        for s in range(trial_reward.shape[0]):
            table[f"seed_{s}"] = trial_reward[s]
        out.write_csv("plots/fig5.csv", table)
        fig = figures.fig5(trial_reward, table["mean"], table["std"], learner.trials_per_update)
        out.write_figure("figures/fig5.png", fig)
        figures.close(fig)

        result: dict[str, Any]
        result = {**self.learner_metrics(learner, h, ev),
                  "demo_reward": demo_json["return"],
                  "demo_capture_time_s": demo_json["capture_time_s"],
                  "imitation_rms_free_run": initial["policies"][0]["rms_free_run"],
                  "imitation_spectral_radius": initial["policies"][0]["spectral_radius"]}
        if "no_line_search" in self.cfg.learners and variant != "no_line_search":
            other = self.cfg.learners["no_line_search"]
            m = self.learner_metrics(other, inputs.npz("train/no_line_search/history.npz"),
                                     inputs.json("evaluate/no_line_search/evaluate.json"))
            result["no_line_search"] = {k: v for k, v in m.items() if k != "statistics"}
        out.write_metrics("robot", result)
        return result

    def learner_metrics(self, learner: LearnerConfig, h: dict, ev: dict) -> dict:
        """One learner's robot metrics: its trial budget, rewards (exploring trials and noise-free evaluation),
        interception time and capture rate under every rule, the keep test, faults and statistics."""
        episode_s = self.cfg.evaluate.horizon * self.plant.control_period

        def nanmean(x):
            """Mean interception time over the captured trials; the episode length when none was captured
            (the capture rate says how many were), so that the metric stays a finite number."""
            x = np.asarray(x, float)
            return float(np.nanmean(x)) if np.any(np.isfinite(x)) else episode_s

        trial_reward = h["trial_reward"]
        updates, trials = learner.updates, learner.trials_per_update
        search = len(learner.line_search_scales) * learner.line_search_trials if learner.step_rule == "line_search" \
            else 0
        result: dict[str, Any]
        result = {
            "trials_per_update": trials, "updates": updates,
            "seeds": int(trial_reward.shape[0]),
            # per seed: the rollouts learning used (the exploring trials of every update's estimate and the
            # line search's), and those only measured (the final round's trials, one evaluation per round)
            "line_search_rollouts_per_update": search,
            "exploring_trials_total": updates * trials,
            "line_search_rollouts_total": updates * search,
            "trials_total": updates * (trials + search),
            "monitoring_rollouts_total": trials + updates + 1,
            "reward_initial_mean": float(trial_reward[:, 0].mean()),
            "reward_final_mean": float(trial_reward[:, -1].mean()),
            "reward_final_std": float(trial_reward[:, -1].std()),
            "seeds_improved": int(np.sum(trial_reward[:, -1] > trial_reward[:, 0])),
            "eval_reward_initial_mean": float(np.mean(ev["initial"]["returns"])),
            "eval_reward_final_mean": float(np.mean(ev["final"]["returns"])),
            "eval_trials_per_seed": int(ev["trials"]),
        }
        for when in ("initial", "final"):
            result[f"intercept_time_{when}_s"] = nanmean(ev[when]["capture_time_s"])
            result[f"capture_rate_{when}"] = float(np.mean(ev[when]["captured"]))
            if "kept" in ev[when]:
                captured = np.asarray(ev[when]["captured"], bool)
                kept = np.asarray(ev[when]["kept"], bool)
                # of the captured trials, the fraction that kept the ball; 0 when none was captured
                result[f"kept_rate_{when}"] = float(kept[captured].mean()) if captured.any() else 0.0
            for rule, judged in ev[when].get("rules", {}).items():
                result[f"intercept_time_{when}_s_{rule}"] = nanmean(judged["capture_time_s"])
                result[f"capture_rate_{when}_{rule}"] = float(np.mean(judged["captured"]))
        result.update({
            "guard_events": int((h["guard"] > 0).sum()),
            **metrics.lam_metrics(h["lam"], h["method"]),
            **metrics.learning_faults(h),
        })
        # over seeds: the final trial reward, and each seed's mean interception time over its evaluation trials
        times = np.asarray(ev["final"]["capture_time_s"], float)
        per_seed = np.array([np.nanmean(row) if np.any(np.isfinite(row)) else episode_s for row in times])
        result["statistics"] = {**metrics.summary_metrics("reward_final", trial_reward[:, -1]),
                                **metrics.summary_metrics("intercept_time_final_s", per_seed)}
        return result


EXPERIMENT = RobotExperiment
