"""Stage `gym_metrics`: every configured experiment's Gymnasium score in ``metrics/gym.json`` and its control
analysis in ``metrics/models.json``.

Reads ``<in_dir>/gym/<experiment>/score.json`` and ``policy.json`` (stage ``score``) for each experiment of
``configured`` that names a Gymnasium environment, and writes ``metrics/gym.json`` as
``{"gym": {"<env id>": {mean, std, min, episodes, full_length, env_steps, demonstrator_mean,
imitation_mean}}}`` (numbers only, as DVC's metrics are; which experiment scored an environment is in
the stage's log and in each policy file) and ``policies/<experiment>.json``, the deployed policy file byte for
byte, so that anyone can score it in Gymnasium without running the pipeline.

Reads ``<in_dir>/analysis/<experiment>/analysis.json`` (stage ``analyse_model``) for every configured
experiment and writes ``metrics/models.json`` as ``{"models": {"<experiment>": {"<policy>": {spectral_radius,
disk_margin_alpha, gain_margin_lower, gain_margin_upper, phase_margin_deg, roa_fraction}}}}`` for the
demonstrator, the imitation and the deployed learned run (numbers only; a margin that does not exist is left
out). For the experiments of ``generalised`` it adds ``generalise_successes`` and ``generalise_attempts`` to
the imitation's row and to the learned row (every run's final policy) from every start of the experiment's
generalisation slice (``<in_dir>/analysis/<experiment>/generalise.json``, stage ``generalise_model``).

For the experiments of ``referenced`` it reads ``<in_dir>/analysis/<experiment>/references.json`` (stage
``references_model``) and writes ``metrics/model_references.json`` as ``{"model_references": {"<experiment>":
{"<policy>": {return, perturbed_<p>pct_median_return, perturbed_<p>pct_failure_fraction}}}}`` for the full-state
LQR, the demonstrator, the imitation and the deployed learned run.
"""

from __future__ import annotations

import logging
from typing import Any

from pipeline.core import app

OUTPUTS = ("metrics/gym.json", "metrics/models.json", "metrics/model_references.json", "policies/")
REFERENCE_ROWS = ("lqr", "demonstrator", "imitation", "learned")
MARGINS = ("disk_margin_alpha", "gain_margin_lower", "gain_margin_upper", "phase_margin_deg")
KEYS = ("mean", "std", "min", "episodes", "full_length", "env_steps", "demonstrator_mean", "imitation_mean")
log = logging.getLogger(__name__)


@app.stage("gym_metrics", OUTPUTS)
def main(run: app.Run) -> None:
    """Collect the scores of the configured experiments."""
    inputs = run.require_inputs("the scores of stage score and the analyses of stage analyse_model (data/)")
    table: dict[str, dict[str, Any]]
    scored_by: dict[str, str]
    row: Any  # a name of the models' rows, then one of the table's
    table, scored_by = {}, {}
    models = {name: _analysis(inputs.json(f"analysis/{name}/analysis.json")) for name in run.config.configured}
    for name in run.config.generalised:
        variants = inputs.json(f"analysis/{name}/generalise.json")["variants"]
        learned = [v for k, v in variants.items() if k != "imitation"]
        for row, parts in (("imitation", [variants["imitation"]]), ("learned", learned)):
            models[name][row].update(generalise_successes=sum(v["successes"] for v in parts),
                                     generalise_attempts=sum(v["attempts"] for v in parts))
    run.out.write_metrics("models", models)
    references = {name: _references(inputs.json(f"analysis/{name}/references.json"))
                  for name in run.config.referenced}
    run.out.write_metrics("model_references", references)
    for name in run.config.configured:
        score = inputs.json(f"gym/{name}/score.json")
        if score.get("env_id") is None:
            log.info("%s names no Gymnasium environment: not scored", name)
            continue
        missing = [k for k in KEYS if k not in score]
        if missing:
            raise ValueError(f"{inputs.path(f'gym/{name}/score.json')} lacks {', '.join(missing)}; "
                             f"rerun `dvc repro score@{name}`")
        if score["env_id"] in scored_by:
            raise ValueError(f"experiments {scored_by[score['env_id']]} and {name} both score {score['env_id']}; "
                             "metrics/gym.json keys by environment")
        scored_by[score["env_id"]] = name
        table[score["env_id"]] = {k: score[k] for k in KEYS}
        run.out.write_bytes(f"policies/{name}.json", inputs.path(f"gym/{name}/policy.json").read_bytes())
    run.out.write_metrics("gym", table)
    for env_id, row in table.items():
        log.info("%s (%s): mean %.1f, %d/%d episodes to the time limit, %d environment steps", env_id,
                 scored_by[env_id], row["mean"], row["full_length"], row["episodes"], row["env_steps"])


def _references(result: dict) -> dict:
    """The numbers of one references.json (references_model): return and perturbed returns of each controller."""
    out = {}
    for what in REFERENCE_ROWS:
        entry = result[what]
        row = {"return": entry["return"]}
        for k, v in entry.items():
            if k.startswith("perturbed_"):
                row[f"{k}_median_return"] = v["median_return"]
                row[f"{k}_failure_fraction"] = v["failure_fraction"]
        out[what] = row
    return out


def _analysis(result: dict) -> dict:
    """The numbers of one analysis.json (analyse_model) for the demonstrator, the imitation and the deployed run."""
    loops = {"demonstrator": result["demonstrator"], "imitation": result["imitation"],
             "learned": result["learned"][result["deployed_run"]]}
    out = {}
    for what, loop in loops.items():
        row = {"spectral_radius": loop["spectral_radius"]}
        row.update({k: loop["margins"][k] for k in MARGINS if loop["margins"].get(k) is not None})
        row["roa_fraction"] = result["roa"][what]["fraction"]
        out[what] = row
    return out


if __name__ == "__main__":
    main()
