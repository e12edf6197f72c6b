"""The cart-pole experiment (paper V-A, Fig. 2-3): two z-policies on position and angle.

Config section ``cartpole`` (schema :class:`CartPoleConfig`); stages: demonstrate,
imitate, train (per learner), anchor (full-state LQR), generalise (66 starts),
render (Figure 3 and ``metrics/cartpole.json``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Dict, List

import numpy as np

from pipeline.reporting import metrics
from pipeline.core.config import Axis, ImitateConfig, PolicyConfig, TrainConfig, check_inputs, finite, need
from pipeline.experiments.base import Experiment
from zpolicy.demonstrators import pd_sample_controllers
from zpolicy.learn import LearnerConfig
from zpolicy.plants.base import UniformStarts
from zpolicy.plants.cartpole import CartPole, CartPoleParams, discrete_lqr, in_target, run_state_feedback
from zpolicy.rollout import evaluate

# Metric and legend names of the paper's two learners; any other learner keeps its own name.
NAMES = {"reg": "regularised", "unreg": "unregularised"}
COLOURS = ("tab:blue", "tab:red", "tab:purple", "tab:orange")


@dataclass
class PDGains:
    """The demonstrator's PD gains: u1 = x * x + x_dot * dx/dt (R1), u2 = angle * angle + angle_dot * dangle/dt."""

    x: float
    x_dot: float
    angle: float
    angle_dot: float


@dataclass
class CartPoleDemo:
    start: List[float]   # (x m, angle rad) of the single demonstration
    horizon: int
    gains: PDGains

    def __post_init__(self):
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)


@dataclass
class AnchorConfig:
    """Full-state discrete LQR on the linearised plant, an upper reference for eq. 67."""

    q: List[float]
    r: float
    horizon: int

    def __post_init__(self):
        need(len(self.q) == 4 and finite(*self.q) and min(self.q) >= 0, "q", "4 finite weights >= 0", self.q)
        need(finite(self.r) and self.r > 0, "r", "finite and > 0", self.r)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)


@dataclass
class ReferencesConfig:
    """The references a learned reward is measured against (stage ``references``)."""

    gain_scale: float              # static-gain search box: each gain between 0 and gain_scale x the LQR's
    maxiter: int                   # differential-evolution generations
    popsize: int                   # scipy's popsize: popsize x 4 gains per generation
    perturbations: List[float]     # relative errors: every gain (or z-policy parameter) x (1 + rel z)
    draws: int                     # perturbed controllers per size
    horizon: int

    def __post_init__(self):
        need(finite(self.gain_scale) and self.gain_scale > 1, "gain_scale", "finite and > 1", self.gain_scale)
        need(self.maxiter >= 0, "maxiter", ">= 0", self.maxiter)
        need(self.popsize >= 1, "popsize", ">= 1", self.popsize)
        need(len(self.perturbations) >= 1 and finite(*self.perturbations) and min(self.perturbations) > 0,
             "perturbations", "a non-empty list of finite numbers > 0", self.perturbations)
        need(self.draws >= 1, "draws", ">= 1", self.draws)
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)


@dataclass
class GeneraliseConfig:
    """The grid of start states (x, angle) the final policies are tested from."""

    positions: Axis
    angles: Axis
    horizon: int

    def __post_init__(self):
        need(self.horizon >= 1, "horizon", ">= 1", self.horizon)

    def starts(self) -> np.ndarray:
        return np.array([(x, a) for a in self.angles.values() for x in self.positions.values()])


@dataclass
class AnalyseConfig:
    """The control analysis (stage ``analyse``, :mod:`pipeline.reporting.analysis`)."""

    long_horizon: int          # steps of the long runs of the final policies (from the start and the disturbance)
    disturbance: List[float]   # (x m, angle rad): the small start near the upright equilibrium of the long run
    roa: GeneraliseConfig      # the region-of-attraction grid and its episode length

    def __post_init__(self):
        need(self.long_horizon >= 1, "long_horizon", ">= 1", self.long_horizon)
        need(len(self.disturbance) == 2 and finite(*self.disturbance), "disturbance", "(x, angle)", self.disturbance)


@dataclass
class CartPoleConfig:
    plant: CartPoleParams
    policy: PolicyConfig
    learners: Dict[str, LearnerConfig]
    demo: CartPoleDemo
    imitate: ImitateConfig
    train: TrainConfig
    anchor: AnchorConfig
    references: ReferencesConfig
    generalise: GeneraliseConfig
    analyse: AnalyseConfig

    def __post_init__(self):
        check_inputs(self.policy, CartPole.n_inputs, "cart-pole")
        p = self.plant
        corners = [(key, (g.positions.low, g.angles.low)) for key, g in
                   (("generalise", self.generalise), ("analyse.roa", self.analyse.roa))]
        corners += [(key, (g.positions.high, g.angles.high)) for key, g in
                    (("generalise", self.generalise), ("analyse.roa", self.analyse.roa))]
        for key, (x, angle) in [("demo.start", self.demo.start), ("train.start", self.train.start),
                                ("analyse.disturbance", self.analyse.disturbance)] + corners:
            need(abs(x) < p.x_limit and abs(angle) < p.angle_limit, key,
                 f"inside the failure limits |x| < {p.x_limit} m, |angle| < {p.angle_limit} rad", [x, angle])
        for key, start in (("demo.start", self.demo.start), ("train.start", self.train.start)):
            need(len(start) == 2, key, "(x, angle)", start)


class CartPoleExperiment(Experiment):
    name = "cartpole"
    schema = CartPoleConfig
    linearised = True
    has_start_distribution = True
    perturbable = CartPole.perturbable
    input_names = ("e1 = -x (cart position, m)", "e2 = -angle (pole angle, rad)")
    figures = ("figures/fig3.png", "plots/fig3.csv", "metrics/cartpole.json")
    clips, clip_seconds = {"cartpole_reg": ("imitation", "best:reg"), "cartpole_unreg": ("worst:unreg",)}, 3.5
    analysis_figures = ("figures/analysis_spectral_radius.png", "figures/analysis_poles.png",
                        "figures/analysis_bode.png", "figures/analysis_roa.png", "metrics/analysis.json")

    def make_plant(self) -> CartPole:
        return CartPole(self.cfg.plant)

    def start_distribution(self) -> UniformStarts:
        """Uniform over the box of the generalisation grid (its 66 starts' corners), (x, angle) at rest."""
        g = self.cfg.generalise
        return UniformStarts((g.positions.low, g.angles.low), (g.positions.high, g.angles.high))

    def demonstrate(self) -> tuple[dict, dict]:
        """The PD sample controllers from ``demo.start``, both parts recorded (section V-A)."""
        plant, demo, g = self.plant, self.cfg.demo, self.cfg.demo.gains
        ctrl, theta = pd_sample_controllers(plant.control_period, g.x, g.x_dot, g.angle, g.angle_dot)
        ep = evaluate(plant, ctrl, theta[None], np.asarray(demo.start, float)[None], demo.horizon, record_state=True)
        alive = ep.alive[0]
        arrays = {"t": np.arange(alive.size) * plant.control_period, "e": ep.e[0], "u_parts": ep.applied[0],
                  "u": ep.u[0], "reward": ep.rewards[0], "alive": alive, "state": ep.extra["states"][0]}
        summary = {"experiment": "cartpole", "return": float(ep.returns[0]), "failed": bool(ep.failed[0]),
                   "steps": int(alive.sum()),
                   "controllers": ["R1: cart position, e1 = -x", "R2: pole angle, e2 = -angle"],
                   "sample_theta": theta}
        return arrays, summary

    def anchor(self) -> dict:
        """anchor.json: the full-state LQR's return from the training start."""
        a = self.cfg.anchor
        K, _ = discrete_lqr(self.cfg.plant, a.q, a.r)
        start = list(self.cfg.train.start) + [0.0, 0.0]
        ret = float(run_state_feedback(self.plant, K, [start], a.horizon)[0])
        return {"gain": K, "q": a.q, "r": a.r, "return": ret, "horizon": a.horizon}

    def references(self, history: dict, generalised: dict, variant: str) -> dict:
        """references.json: the LQR anchor, the best static full-state gain and the best, median and worst
        learned run, each with its return from the training start, its generalisation successes and the
        median return and failure fraction under random relative gain (parameter) errors."""
        from zpolicy.plants.cartpole import state_feedback_episodes
        from zpolicy.references import best_static_gain, gain_perturbation, parameter_perturbation

        ref, a, grid = self.cfg.references, self.cfg.anchor, self.cfg.generalise
        start = np.array(list(self.cfg.train.start) + [0.0, 0.0])
        starts = grid.starts()
        K_lqr, _ = discrete_lqr(self.cfg.plant, a.q, a.r)
        K_lqr = np.asarray(K_lqr, float).ravel()
        bounds = np.sort(np.column_stack([np.zeros(4), ref.gain_scale * K_lqr]), axis=1)
        search = best_static_gain(self.plant, start, ref.horizon, bounds, seed=self.seed, maxiter=ref.maxiter,
                                  popsize=ref.popsize, x0=K_lqr)

        def perturbed(result) -> dict:
            return {"median_return": float(result.median_return), "failure_fraction": float(result.failure_fraction)}

        def key(rel: float) -> str:
            return f"perturbed_{rel * 100:g}pct"

        def gain_entry(K, ret) -> dict:
            _, failed, final = state_feedback_episodes(self.plant, K, np.column_stack([starts, np.zeros_like(starts)]),
                                                       grid.horizon)
            success = ~failed & in_target(self.cfg.plant, final)
            out = {"return": float(ret), "generalisation_successes": int(success.sum()), "gains": [float(k) for k in K]}
            for rel in ref.perturbations:
                out[key(rel)] = perturbed(gain_perturbation(self.plant, K, start, ref.horizon, rel, ref.draws,
                                                            seed=self.seed))
            return out

        lqr_return = float(run_state_feedback(self.plant, K_lqr, [start], ref.horizon)[0])
        result: Dict[str, Any]
        result = {"horizon": ref.horizon, "starts": int(starts.shape[0]),
                  "lqr": gain_entry(K_lqr, lqr_return),
                  "static_gain": {**gain_entry(search.gains, search.return_), "evaluations": int(search.evaluations),
                                  "generations": int(search.generations)}}
        final = np.asarray(history["eval_reward"], float)[:, -1]
        order = np.argsort(final, kind="stable")  # worst first
        picks = {"best": int(order[-1]), "median": int(order[len(order) // 2]), "worst": int(order[0])}
        per_run = generalised["variants"][variant]["successes_per_run"]
        learned = {}
        for name, run_index in picks.items():
            theta = np.asarray(history["theta"][run_index, -1], float)
            entry: Dict[str, Any]
            entry = {"run": run_index, "return": float(final[run_index]),
                     "generalisation_successes": int(per_run[run_index])}
            for rel in ref.perturbations:
                entry[key(rel)] = perturbed(parameter_perturbation(self.plant, self.controller, theta, start,
                                                                   ref.horizon, rel, ref.draws, seed=self.seed))
            learned[name] = entry
        result["learned"] = learned
        # steps (reward units) by which the learned runs trail the references from the training start
        result["steps_behind_static_gain"] = {n: result["static_gain"]["return"] - e["return"]
                                              for n, e in learned.items()}
        result["steps_behind_lqr"] = {n: lqr_return - e["return"] for n, e in learned.items()}
        return result

    generalise_rule = "no failure within the horizon and |x| <= target_x, |angle| <= target_angle at its end"

    def generalise(self, thetas: np.ndarray, grid: GeneraliseConfig | None = None) -> dict:
        """Every theta row (runs, d) from every start of ``grid`` (default ``generalise``).

        Success: no failure within ``grid.horizon`` steps and the final state in
        the target region of eq. 67 (:func:`zpolicy.plants.cartpole.in_target`).
        """
        grid = grid or self.cfg.generalise
        return self.grid_outcomes(thetas, grid.starts(), grid.horizon, lambda final: in_target(self.cfg.plant, final),
                                  nthread=2)

    def episode_outcome(self, episode) -> dict:
        """Return, outcome ("failed", "reached target" or "did not reach the target"), steps, the first
        state in the target region of eq. 67 (``target_step`` control steps from the start,
        ``time_to_target_s``; None if never) and the generalisation rule's success at the end."""
        out = super().episode_outcome(episode)
        states = episode.extra["states"][0, : out["steps"] + 1]  # the start, then the state after each step
        inside = np.flatnonzero(in_target(self.cfg.plant, states))
        failed = bool(episode.failed[0])
        out["outcome"] = "failed" if failed else "reached target" if inside.size else "did not reach the target"
        out["target_step"] = int(inside[0]) if inside.size else None
        out["time_to_target_s"] = float(inside[0] * self.plant.control_period) if inside.size else None
        out["in_target_at_end"] = bool(not failed and in_target(self.cfg.plant, episode.final_state[:1])[0])
        return out

    def analyse(self, inputs) -> tuple[dict, dict]:
        """analysis.json and analysis.npz: the control analysis of the imitation, the learners and the anchor."""
        from pipeline.reporting.analysis import analyse

        histories = {v: inputs.npz(f"train/{v}/history.npz") for v in self.cfg.learners}
        return analyse(self, inputs.json("initial.json"), inputs.json("anchor.json"), histories)

    def render_analysis(self, inputs, out) -> dict:
        """The analysis figures and ``metrics/analysis.json``."""
        from pipeline.reporting import figures  # imported by the stages that draw only (dvc.yaml deps)
        from zpolicy.policy import ZPolicy

        summary, arrays = inputs.json("analysis.json"), inputs.npz("analysis.npz")
        initial = inputs.json("initial.json")
        names = [v for v in self.cfg.learners if f"{v}_spectral_radius" in arrays]
        labels = {v: NAMES.get(v, v) for v in names}
        fig = figures.spectral_radius_over_updates({v: arrays[f"{v}_spectral_radius"] for v in names}, labels)
        out.write_figure("figures/analysis_spectral_radius.png", fig)
        figures.close(fig)
        degrees = self.controller.degrees
        split = np.cumsum([2 * d - 1 for d in degrees])[:-1]

        def parts(theta):
            return [ZPolicy(th, d) for th, d in zip(np.split(np.asarray(theta, float), split), degrees)]

        policies = {"imitation": parts(initial["theta"])}
        for v in names:
            h = inputs.npz(f"train/{v}/history.npz")
            median_run = int(np.argsort(h["eval_reward"][:, -1], kind="stable")[h["eval_reward"].shape[0] // 2])
            policies[f"{labels[v]} (median run {median_run})"] = parts(h["theta"][median_run, -1])
        for name, draw in (("poles", figures.pole_zero_maps), ("bode", None)):
            fig = draw(policies) if draw else figures.bode(policies, self.plant.control_period)
            out.write_figure(f"figures/analysis_{name}.png", fig)
            figures.close(fig)
        g = self.cfg.generalise
        maps = {k[4:]: arrays[k] for k in arrays if k.startswith("roa_") and k not in ("roa_positions", "roa_angles")}
        fig = figures.region_of_attraction(maps, arrays["roa_positions"], arrays["roa_angles"],
                                           ((g.positions.low, g.positions.high), (g.angles.low, g.angles.high)))
        out.write_figure("figures/analysis_roa.png", fig)
        figures.close(fig)
        out.write_metrics("analysis", summary)
        return summary

    def render(self, inputs, out) -> dict:
        from pipeline.reporting import figures, stats  # imported by the stages that draw only (dvc.yaml deps)
        import pandas as pd  # here, not at the top: pandas costs half a second to import, and only render needs it

        names = list(self.cfg.learners)
        hist = {v: inputs.npz(f"train/{v}/history.npz") for v in names}
        summaries = {v: inputs.json(f"train/{v}/summary.json") for v in names}
        gen, anchor = inputs.json("generalise.json"), inputs.json("anchor.json")
        initial, demo = inputs.json("initial.json"), inputs.json("demo.json")
        first = self.cfg.learners[names[0]]
        updates = np.arange(hist[names[0]]["eval_reward"].shape[1])
        table = {"update": updates}
        for v, h in hist.items():
            table[f"{v}_mean"] = h["eval_reward"].mean(axis=0)
            table[f"{v}_std"] = h["eval_reward"].std(axis=0)
            table[f"{v}_min"] = h["eval_reward"].min(axis=0)
            table[f"{v}_trial_mean"] = h["trial_reward"].mean(axis=0)
            if h["eval_reward"].shape[0] >= 2:  # 95% bootstrap band of the mean over runs
                band = stats.curve_band(h["eval_reward"])
                table[f"{v}_ci_low"], table[f"{v}_ci_high"] = band["low"], band["high"]
        table["lqr_anchor"] = np.full(updates.size, anchor["return"])
        frame = pd.DataFrame(table)
        out.write_csv("plots/fig3.csv", frame)
        alphas = {v: summaries[v]["learner"]["alpha"] for v in names}
        labels = {v: (f"{NAMES.get(v, v)} (alpha = {alphas[v]:g})", hist[v]["eval_reward"].shape[0],
                      COLOURS[i % len(COLOURS)]) for i, v in enumerate(names)}
        fig = figures.fig3(frame, labels, anchor["return"], initial["imitated_return"], first.horizon,
                           first.trials_per_update)
        out.write_figure("figures/fig3.png", fig)
        figures.close(fig)
        result = {"trials_per_update": first.trials_per_update, "updates": first.updates,
                  "runs": int(hist[names[0]]["eval_reward"].shape[0]), "horizon": first.horizon,
                  "demo_reward": demo["return"], "imitation_reward": initial["imitated_return"],
                  "lqr_anchor_reward": anchor["return"]}
        for v in names:
            cfg = self.cfg.learners[v]
            result[NAMES.get(v, v)] = learner_metrics(hist[v], gen["variants"].get(v), cfg.horizon,
                                                      cfg.trials_per_update, gen["starts"])
        result["alpha"] = alphas
        if "reg" in hist and "unreg" in hist:  # the paper's comparison, on the final rewards
            result["reg_vs_unreg"] = metrics.comparison(hist["reg"]["eval_reward"][:, -1],
                                                        hist["unreg"]["eval_reward"][:, -1])
        out.write_metrics("cartpole", result)
        return result


def learner_metrics(h: dict, gen: dict | None, horizon: int, trials_per_update: int, starts=None) -> dict:
    """One learner's outcome over its runs (history.npz) and its generalisation test."""
    ev, tr = h["eval_reward"], h["trial_reward"]
    drops = ev[:, :-1] - ev[:, 1:]
    out = {
        "reward_initial_mean": float(ev[:, 0].mean()),
        "reward_final_mean": float(ev[:, -1].mean()),
        "reward_final_std": float(ev[:, -1].std()),
        "reward_final_best": float(ev[:, -1].max()),
        "reward_final_worst": float(ev[:, -1].min()),
        "reward_best_any_update": float(ev.max()),
        "trial_reward_initial_mean": float(tr[:, 0].mean()),
        "trial_reward_final_mean": float(tr[:, -1].mean()),
        "reward_min": float(ev[:, 1:].min()) if ev.shape[1] > 1 else float(ev[:, 0].min()),
        "largest_one_update_drop": float(np.max(drops)) if ev.shape[1] > 1 else 0.0,
        # the reward reached right after that largest single-update drop (the paper's "-370")
        "reward_after_largest_drop": (float(ev[:, 1:].ravel()[np.argmax(drops.ravel())])
                                      if ev.shape[1] > 1 else float(ev[0, 0])),
        "mean_curve_min": float(ev.mean(axis=0).min()),
        "mean_curve_argmin": int(ev.mean(axis=0).argmin()),
        "runs_collapsed": int(metrics.collapsed(ev, horizon).sum()),
        "runs_ending_below_initial": int(metrics.below_start(ev).sum()),
        "runs_failing_at_end": int(np.sum(h["eval_failed"][:, -1])),
        "mean_step_norm": metrics.mean_over_taken(h["step_norm"], h["method"]),
        **metrics.lam_metrics(h["lam"], h["method"]),
        "max_rank": int(h["rank"].max()) if h["rank"].size else 0,
        "guard_events": int((h["guard"] > 0).sum()),
        **metrics.learning_faults(h),
        "statistics": metrics.learner_statistics(ev, horizon, trials_per_update),
    }
    if gen is not None:
        out["generalisation_successes"] = int(gen["successes"])
        out["generalisation_starts"] = int(gen["attempts"])
        out["generalisation_per_run"] = list(gen["successes_per_run"])
        out["generalisation_runs_all_starts"] = int(sum(s == len(starts) for s in gen["successes_per_run"]))
        fails = (~np.asarray(gen["success"], bool)).sum(axis=0)
        # which starts failed, and in how many runs: [x, angle, runs]
        out["generalisation_failed_starts"] = [[float(x), float(a), int(c)] for (x, a), c in zip(starts, fails) if c]
    return out


EXPERIMENT = CartPoleExperiment
