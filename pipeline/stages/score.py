"""Stage `score`: Gymnasium's own score of a configured experiment's demonstrator, imitation and learned policy.

For an experiment with ``gym.env_id`` (extra ``gym``): reads from ``in_dir`` the demonstration
(``demo.json``: the demonstrator's parameters), the imitation (``initial.json``) and the
training of the experiment's learner (``train/history.npz`` and its policy files, as
dvc.yaml's ``train_model`` writes them), takes
the run with the best final evaluation return as the deployed policy and runs each of the three
for ``gym.episodes`` episodes in ``gymnasium.make(gym.env_id)`` (:func:`zpolicy.gym.score`).
Writes ``score.json`` (mean, std, min, episodes, full_length for each, and the environment steps
the pipeline used: the demonstration, the imitation's check, every exploring trial and every
line-search rollout of every run; the evaluation episodes listed apart) and ``policy.json``, the
deployed run's policy file byte for byte.
"""

from __future__ import annotations

import logging

import numpy as np

from pipeline.core import app
from pipeline.core.config import ConfigError

OUTPUTS = ("score.json", "policy.json")
log = logging.getLogger(__name__)


def _bar(run: app.Run, what: str, total: int):
    if not run.progress:
        return None
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc=what, dynamic_ncols=True, leave=False)
    return lambda i: bar.update(1) if i < total - 1 else (bar.update(1), bar.close())


@app.stage("score", OUTPUTS)
def main(run: app.Run) -> None:
    """Score the selected configured experiment in Gymnasium."""
    from zpolicy.gym import score
    from zpolicy.policy_file import from_json

    exp = run.experiment
    gym_cfg = getattr(exp.cfg, "gym", None)
    if gym_cfg is None:
        raise ConfigError(f"exp={exp.name}: stage score runs configured experiments (their gym section), "
                          f"{exp.name!r} has none")
    if gym_cfg.env_id is None:  # left out, recorded: gym_metrics skips it
        run.out.write_json("score.json", {"env_id": None, "experiment": exp.name, "scored": False})
        run.out.write_bytes("policy.json", b"{}\n")
        log.info("%s.gym.env_id is null: not scored in Gymnasium", exp.name)
        return
    inputs = run.require_inputs("the demonstration, the imitation and the training")
    variant, learner = exp.learner(run.config.variant)
    demo = inputs.json("demo.json")
    if list(demo.get("degrees", [])) == []:
        raise ValueError(f"{inputs.path('demo.json')} records no demonstrator parameters; rerun `dvc repro "
                         f"demonstrate@{exp.name}`")
    from zpolicy.controllers import SumController

    demonstrator = SumController(tuple(demo["degrees"]), exp.controller.sigma)
    theta_imitation = exp.check_initial(inputs.json("initial.json"))
    history = inputs.npz("train/history.npz")
    final = np.asarray(history["eval_reward"])[:, -1]
    best = int(np.argmax(final))
    seed_index = int(np.asarray(history["seed_index"])[best])
    policy_name = f"train/policies/run_{seed_index:02d}.json"
    policy_bytes = inputs.path(policy_name).read_bytes()
    theta_learned = exp.check_policy(from_json(policy_bytes.decode()), str(inputs.path(policy_name)))
    references = [i.reference for i in exp.cfg.plant.inputs.values()]
    scores = {}
    for what, ctrl, theta in (("demonstrator", demonstrator, demo["theta"]),
                              ("imitation", exp.controller, theta_imitation),
                              ("learned", exp.controller, theta_learned)):
        s = score(gym_cfg.env_id, ctrl, np.asarray(theta, float), gym_cfg.inputs, references, gym_cfg.episodes,
                  gym_cfg.first_seed, progress=_bar(run, f"{exp.name} {what}", gym_cfg.episodes))
        scores[what] = s.summary()
        log.info("%s %s in %s: mean %.1f (std %.1f, min %.1f), %d/%d episodes to %d steps", exp.name, what,
                 gym_cfg.env_id, s.returns.mean(), s.returns.std(), s.returns.min(), s.full_length, s.returns.size,
                 s.max_steps)
    steps = {"demonstration": int(demo["steps"]), "imitation_check": int(exp.cfg.imitate.horizon),
             "trials": int(np.asarray(history["trial_steps"]).sum()),
             "line_search": int(np.asarray(history["search_steps"]).sum())}
    result = {
        "env_id": gym_cfg.env_id, **scores["learned"],
        "env_steps": sum(steps.values()), "env_steps_parts": steps,
        "evaluation_steps": int(np.asarray(history["eval_steps"]).sum()),
        "demonstrator": scores["demonstrator"], "imitation": scores["imitation"],
        "demonstrator_mean": scores["demonstrator"]["mean"], "imitation_mean": scores["imitation"]["mean"],
        "variant": variant, "deployed_run": seed_index, "runs": int(final.size),
        "first_seed": gym_cfg.first_seed, "learner_updates": int(learner.updates),
    }
    run.out.write_json("score.json", result)
    run.out.write_bytes("policy.json", policy_bytes)
    log.info("%s: learned policy (run %d) mean %.1f in %s; %d environment steps used -> %s", exp.name, seed_index,
             result["mean"], gym_cfg.env_id, result["env_steps"], run.out.root)


if __name__ == "__main__":
    main()
