"""pipeline.tools.robust (make robust): its findings are computed from the numbers, and bad arms are one line."""

import subprocess
import sys

import pytest

from pipeline.core.app import ROOT
from pipeline.tools.robust import GOALS, markdown, sentences


def _arm(mean, all66, roa, fail, trials, collapsed, runs=10):
    return {"summary": {"reward_final_mean": mean, "reward_final_ci": [mean - 1, mean + 1], "runs_all_66": all66,
                        "runs": runs, "roa_fraction_median": roa, "perturbation_5pct_failure_median": fail,
                        "perturbation_5pct_return_median": -60.0, "destabilising_change_median": 0.3,
                        "trials_to_62_median": trials, "runs_reaching_62": runs, "collapsed": collapsed}}


def test_sentences_count_the_axes_an_arm_beats_the_paper_on():
    arms = {"paper": _arm(-51.7, 17, 0.46, 0.355, 2102, 0, runs=20),
            "better": _arm(-50.0, 10, 0.9, 0.05, 900, 0),
            "worse": _arm(-80.0, 5, 0.40, 0.5, 3000, 2)}
    lines = sentences(arms, GOALS)
    assert lines[0].startswith("- `paper`: final return -51.7 [-52.7, -50.7], 17/20 runs solve all 66 starts")
    better = next(s for s in lines if s.startswith("- `better` against"))
    assert "better on 5 of 6 axes" in better and "collapsed" not in better  # equal collapses is not better
    assert "better on 0 of 6 axes" in next(s for s in lines if s.startswith("- `worse` against"))
    text = markdown(arms, {"lqr": {"reward_final": -49.0, "roa_fraction": 0.26, "perturbation_5pct_failure": 0.32,
                                   "perturbation_5pct_return": -52.0}}, lines, {n: f"dir/{n}" for n in arms})
    assert "| better | 10 | -50.0 [-51.0, -49.0] | 10/10 | 90.0 % | 5.0 % |" in text
    assert "| lqr | -49.0 | 26.0 % | 32.0 % | -52.0 |" in text


@pytest.mark.parametrize("args, message", [
    (["--arm", "paper"], "--arm must be NAME=DIR"),
    ([], "name at least one --arm"),
    (["--arm", "x=no/such/dir"], "no/such/dir holds no history.npz and summary.json"),
])
@pytest.mark.slow
def test_a_bad_arm_is_one_line(args, message, tmp_path):
    res = subprocess.run([sys.executable, "-m", "pipeline.tools.robust", *args, "--out", str(tmp_path / "out"),
                          "--metrics", str(tmp_path / "m"), "--data", str(ROOT / "data" / "cartpole"),
                          "--references", str(tmp_path / "references.json")],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert res.returncode in (1, 2) and message in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "m").exists()


def test_the_goal_sentence_gives_the_distance_to_each_missed_goal():
    from pipeline.tools.robust import goal_sentence

    s = _arm(-60.0, 20, 0.95, 0.04, 1200, 0, runs=20)["summary"]
    text = goal_sentence(s)
    assert text.startswith("- Goals (issue 22) for `best`: met 3 of 5")
    assert ("reward_final_mean -60 (>= -51.7, 8.3 short)" in text
            and "trials_to_62_median 1200 (<= 1000, 200 short)" in text)
    assert "runs_all_66 20 (>= 20)" in text


def _front_point(floor, ret, roa, feasible=True):
    return {"floor": floor, "feasible": feasible, "gains": [-30.0, -110.0, -25.0, -38.0], "reward_final": ret,
            "search_grid": [11, 11], "roa_fraction_search": roa, "roa_fraction": roa,
            "perturbation_5pct_failure": 0.02, "perturbation_5pct_return": -57.0, "evaluations": 10}


def test_front_sentences_place_the_goals_against_the_static_gain_front():
    from pipeline.tools.robust import front_sentences

    beyond = front_sentences([_front_point(0.5, -52.0, 0.55), _front_point(0.9, -56.0, 0.908)])
    assert beyond[0].startswith("- Static-gain front: the best full-state gain found that succeeds from at least 50 %")
    assert "returns -56 from the training start with a region of attraction of 90.8 %" in beyond[1]
    assert "lies 4.3 steps beyond what that static state feedback reaches" in beyond[2]
    within = front_sentences([_front_point(0.9, -50.0, 0.93)])
    assert "lies within it (1.7 steps to spare)" in within[-1]
    missing = front_sentences([_front_point(0.9, -500.0, 0.6, feasible=False)])
    assert len(missing) == 1 and "was not found (the closest reached 60.0 % of the search grid)" in missing[0]
    arms = {"paper": _arm(-51.7, 17, 0.46, 0.355, 2102, 0, runs=20)}
    text = markdown(arms, {}, [], {"paper": "d"}, [_front_point(0.9, -56.0, 0.908)])
    assert "| 90 % | yes | -30.00, -110.00, -25.00, -38.00 | -56.0 | 90.8 % | 2.0 % | -57.0 |" in text
    assert "the 11 x 11 search grid" in text


@pytest.mark.parametrize("floors", ["1.5", "0.5,x", "-0.1"])
def test_bad_front_floors_are_one_line(floors, tmp_path, capsys):
    from pipeline.tools.robust import main

    # in-process: the floors are checked before any file is read or any work is done
    code = main(["--arm", "paper=data/cartpole/train/reg", "--front-floors", floors, "--out", str(tmp_path / "out"),
                 "--metrics", str(tmp_path / "m"), "--data", str(ROOT / "data" / "cartpole"),
                 "--references", str(tmp_path / "r.json")])
    err = capsys.readouterr().err
    assert code == 2 and "--front-floors must be shares in [0, 1]" in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "out").exists() and not (tmp_path / "m").exists()
