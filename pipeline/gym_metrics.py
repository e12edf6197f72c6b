"""Stage `gym_metrics`: every configured experiment's Gymnasium score in ``metrics/gym.json``.

Reads ``<in_dir>/<experiment>/score.json`` and ``policy.json`` (stage ``score``) for each experiment of
``configured`` that names a Gymnasium environment, and writes ``metrics/gym.json`` as
``{"gym": {"<env id>": {mean, std, min, episodes, full_length, env_steps, demonstrator_mean,
imitation_mean}}}`` (numbers only, as DVC's metrics are; which experiment scored an environment is in
the stage's log and in each policy file) and ``policies/<experiment>.json``, the deployed policy file byte for
byte, so that anyone can score it in Gymnasium without running the pipeline.
"""

from __future__ import annotations

import logging

from pipeline import app

OUTPUTS = ("metrics/gym.json", "policies/")
KEYS = ("mean", "std", "min", "episodes", "full_length", "env_steps", "demonstrator_mean", "imitation_mean")
log = logging.getLogger(__name__)


@app.stage("gym_metrics", OUTPUTS)
def main(run: app.Run) -> None:
    """Collect the scores of the configured experiments."""
    inputs = run.require_inputs("the scores of stage score (data/gym)")
    table, scored_by = {}, {}
    for name in run.config.configured:
        score = inputs.json(f"{name}/score.json")
        if score.get("env_id") is None:
            log.info("%s names no Gymnasium environment: not scored", name)
            continue
        missing = [k for k in KEYS if k not in score]
        if missing:
            raise ValueError(f"{inputs.path(f'{name}/score.json')} lacks {', '.join(missing)}; "
                             f"rerun `dvc repro score@{name}`")
        if score["env_id"] in scored_by:
            raise ValueError(f"experiments {scored_by[score['env_id']]} and {name} both score {score['env_id']}; "
                             "metrics/gym.json keys by environment")
        scored_by[score["env_id"]] = name
        table[score["env_id"]] = {k: score[k] for k in KEYS}
        run.out.write_bytes(f"policies/{name}.json", inputs.path(f"{name}/policy.json").read_bytes())
    run.out.write_metrics("gym", table)
    for env_id, row in table.items():
        log.info("%s (%s): mean %.1f, %d/%d episodes to the time limit, %d environment steps", env_id,
                 scored_by[env_id], row["mean"], row["full_length"], row["episodes"], row["env_steps"])


if __name__ == "__main__":
    main()
