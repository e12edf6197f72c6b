"""A plant added by configuration alone runs under DVC and stales only its own stages (issue 21).

In a copy of the session's reproduced smoke repository (``tests/smoke/smoke_run.py``): a copy of the
inverted pendulum's experiment file under a new name, one line in ``conf/config.yaml`` and its smoke
sizes, no Python and no ``dvc.yaml`` edit; then ``dvc status`` names exactly its stages (and
``gym_metrics``, which reads every configured experiment), and ``dvc repro`` runs them.
"""

from __future__ import annotations

import json

import pytest
from smoke_run import dvc_status, own_copy, probed, run_ok  # noqa: F401  (probed: the session's smoke run, a fixture)

from conftest import BIN, PY


@pytest.mark.slow
def test_a_plant_added_by_configuration_alone_runs_and_stales_only_its_own_stages(probed, tmp_path):
    """One YAML file and one list entry in conf/config.yaml: no Python, no dvc.yaml edit (issue 21)."""
    repo = own_copy(probed[0], tmp_path / "repo")
    assert dvc_status(repo) == set()
    text = (repo / "conf/experiment/inverted_pendulum.yaml").read_text()
    (repo / "conf/experiment/pendulum_copy.yaml").write_text(
        text.replace("env_id: InvertedPendulum-v5", "env_id: null")
        .replace("configured.inverted_pendulum: configured", "configured.pendulum_copy: configured"))
    config = repo / "conf/config.yaml"
    config.write_text(config.read_text().replace(
        "  - experiment@inverted_double_pendulum: inverted_double_pendulum",
        "  - experiment@inverted_double_pendulum: inverted_double_pendulum\n"
        "  - experiment@pendulum_copy: pendulum_copy"))
    smoke = (repo / "conf/profile/smoke.yaml").read_text()
    block = smoke[smoke.index("inverted_pendulum:"):smoke.index("inverted_double_pendulum:")]
    (repo / "conf/profile/smoke.yaml").write_text(smoke + block.replace("inverted_pendulum:", "pendulum_copy:"))
    run_ok([PY, "-m", "pipeline.tools.compose", "profile=smoke"], repo)
    new = {f"{g}@pendulum_copy"
           for g in ("demonstrate_model", "imitate_model", "train_model", "analyse_model", "generalise_model",
                         "references_model", "score",
                     "media_model", "render_model")}
    assert dvc_status(repo) == new | {"gym_metrics"}
    run_ok([str(BIN / "dvc"), "repro"], repo)
    assert dvc_status(repo) == set()
    score = json.loads((repo / "data/gym/pendulum_copy/score.json").read_text())
    assert score == {"env_id": None, "experiment": "pendulum_copy", "scored": False}  # not scored, recorded
    gym = json.loads((repo / "reports/metrics/gym.json").read_text())["gym"]
    assert sorted(gym) == ["InvertedDoublePendulum-v5", "InvertedPendulum-v5"]
    assert (repo / "reports/media/pendulum_copy.gif").stat().st_size > 0  # its clip, named in the report
    report = (repo / "reports/REPORT.md").read_text()
    assert "(media/pendulum_copy.gif)" in report and "(figures/pendulum_copy_learning.png)" in report
