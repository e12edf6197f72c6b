"""Watching a controller: rendered frames, deterministic GIFs, unchanged physics and ``pipeline.tools.play``.

Oracles: the pixel where MuJoCo's camera pose projects the cart (pole, floor) has that geom's
colour; two renders give the same frames and GIF bytes; the plants' models simulate bit for bit
like the same models stripped of their scenery (lights, cameras, visual settings, non-colliding
world geoms); ``pipeline.tools.play`` prints the return :func:`zpolicy.rollout.evaluate` gives for the
same theta, start and horizon, and for a history the return the training recorded.
"""

from __future__ import annotations

import dataclasses
import io
import json
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from PIL import Image

from pipeline import experiments
from pipeline.tools import play
from pipeline.core.app import CONF, load
from pipeline.core.io import json_bytes, npz_bytes
from zpolicy import policy_file
from zpolicy.learn import train
from zpolicy.plants import cartpole
from zpolicy.plants.ball_interception import model as ball_interception_model
from zpolicy.plants.ball_interception import BallInterception
from zpolicy.render import gif_bytes, render_episode, write_gif
from zpolicy.rollout import evaluate

START = (0.5, 0.05)  # the cart-pole's training start (conf/experiment/cartpole.yaml)


def _experiment(name: str = "cartpole", overrides=()):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose(config_name="config", overrides=list(overrides))
    run, sections = load(cfg)
    return experiments.get(name)(sections[name], run.seed), cfg


@pytest.fixture(scope="module")
def cart():
    """The cart-pole experiment of conf/ and its imitation (initial.json), built in-process."""
    exp, _ = _experiment()
    return exp, exp.initial(exp.demonstrate()[0])


@pytest.fixture(scope="module")
def short_render(cart):
    exp, initial = cart
    return render_episode(exp.plant, exp.controller, initial["theta"], START, 20, width=80, height=60)


# ------------------------------------------------------------------------------------------ frames
@pytest.mark.slow
def test_short_render_has_a_frame_per_state_and_is_not_blank(short_render):
    frames, episode = short_render
    assert not episode.failed[0]
    assert frames.shape == (21, 60, 80, 3) and frames.dtype == np.uint8  # the start and 20 steps
    assert frames.std() > 20  # not one colour (a blank frame has std 0)
    assert np.mean(frames[0] != frames[-1]) > 0.01  # the camera and the pole moved
    assert len({f.tobytes() for f in frames}) > 10


@pytest.mark.slow
def test_fps_keeps_every_kth_state(cart, short_render):
    exp, initial = cart
    frames, _ = render_episode(exp.plant, exp.controller, initial["theta"], START, 20, width=80, height=60, fps=10)
    assert frames.shape[0] == 5  # 50 Hz control, a frame every 5 steps: states 0, 5, 10, 15, 20
    np.testing.assert_array_equal(frames, short_render[0][::5])
    with pytest.raises(ValueError, match="fps must divide the control rate 50 Hz"):
        render_episode(exp.plant, exp.controller, initial["theta"], START, 20, fps=7)


def _project(model, data, camera: str, point, width: int, height: int) -> tuple[int, int]:
    """(row, column) of a world point in a pinhole camera at MuJoCo's camera pose (x right, y up, looking
    along -z), vertical field of view ``cam_fovy``: an independent check of what the renderer drew where."""
    cam = model.camera(camera).id
    x, y, z = data.cam_xmat[cam].reshape(3, 3).T @ (np.asarray(point, float) - data.cam_xpos[cam])
    focal = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
    return int(height / 2 - focal * y / -z), int(width / 2 + focal * x / -z)


def test_the_cart_pole_and_floor_are_where_the_camera_sees_them(cart):
    exp, initial = cart
    width, height = 160, 120
    frames, episode = render_episode(exp.plant, exp.controller, initial["theta"], START, 1, width=width,
                                     height=height)
    model, data = exp.plant.model, mujoco.MjData(exp.plant.model)
    x, angle = episode.extra["states"][0, 0, :2]
    data.qpos[:] = [x, angle]
    mujoco.mj_forward(model, data)

    def pixel(point):
        return frames[0][_project(model, data, "track", point, width, height)].astype(int)

    cart_px = pixel((x, -0.1, 0.0))  # the cart's front face (box 0.4 x 0.2 x 0.1 m, rgba 0.3 0.3 0.8)
    pole_px = pixel((x + 0.5 * np.sin(angle), 0.0, 0.5 * np.cos(angle)))  # pole middle (0.8 0.5 0.2)
    floor_px = pixel((x + 0.8, -0.5, -0.06))  # floor in front of the cart (0.55 0.55 0.5)
    # colour dominance survives the lighting; margins of 50/255 are well above anti-aliasing blur
    assert cart_px[2] - max(cart_px[:2]) > 50, cart_px
    assert pole_px[0] - pole_px[2] > 50, pole_px
    assert abs(floor_px[0] - floor_px[2]) < 30 and floor_px.min() > 60, floor_px
    assert np.abs(cart_px - floor_px).max() > 50


# ------------------------------------------------------------------------------------------ GIF
@pytest.mark.slow
def test_gif_bytes_are_the_same_for_two_renders(cart, short_render, tmp_path):
    exp, initial = cart
    again, _ = render_episode(exp.plant, exp.controller, initial["theta"], START, 20, width=80, height=60)
    np.testing.assert_array_equal(again, short_render[0])
    first = write_gif(tmp_path / "a.gif", short_render[0], 50)
    second = write_gif(tmp_path / "b.gif", again, 50)
    assert first.read_bytes() == second.read_bytes() == gif_bytes(again, 50)
    with Image.open(first) as gif:
        assert gif.size == (80, 60)
        assert 1 < gif.n_frames <= 21  # identical consecutive frames are merged
        gif.seek(0)
        decoded = np.asarray(gif.convert("RGB"), dtype=int)
    # one 256-colour palette for the clip: a frame reads back close to what was rendered
    assert np.abs(decoded - short_render[0][0]).mean() < 4


def test_gif_delays_keep_real_time_on_average():
    frames = np.zeros((6, 4, 4, 3), np.uint8)
    frames[:, 0, 0, 0] = np.arange(6) * 40  # every frame differs: none merged
    with Image.open(io.BytesIO(gif_bytes(frames, 30))) as gif:
        delays = []
        for i in range(gif.n_frames):
            gif.seek(i)
            delays.append(gif.info["duration"])
    assert delays == [30, 40, 30, 30, 40, 30]  # 1/100 s steps summing to round(100 i / 30)


def test_write_gif_refuses_other_formats_and_rates(short_render, tmp_path):
    with pytest.raises(ValueError, match=r"must end in \.gif"):
        write_gif(tmp_path / "clip.mp4", short_render[0], 50)
    with pytest.raises(ValueError, match=r"fps must be a number in \(0, 50\]"):
        write_gif(tmp_path / "clip.gif", short_render[0], 60)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------------------------ physics
def _strip_scenery(xml_text: str) -> str:
    """The MJCF without what only a picture needs: lights, cameras, <visual>, non-colliding world geoms."""
    root = ET.fromstring(xml_text)
    for parent in root.iter():
        for child in list(parent):
            scenery = child.tag in ("light", "camera", "visual") or (
                parent.tag == "worldbody" and child.tag == "geom"
                and child.get("contype") == "0" and child.get("conaffinity") == "0")
            if scenery:
                parent.remove(child)
    return ET.tostring(root, encoding="unicode")


def _random_control_states(plant, starts, controls) -> np.ndarray:
    """qpos and qvel of every simulation after every control step, (N, steps + 1, nq + nv)."""
    batch = plant.batch(starts.shape[0])
    batch.reset(starts)
    states = [batch.state()]
    for u in controls:
        batch.apply(u)
        states.append(batch.state())
    return np.stack(states, axis=1)


@pytest.mark.slow
def test_scenery_changes_no_simulation(tmp_path, monkeypatch):
    rng = np.random.default_rng(0)
    n, steps = 100, 200
    cases = {
        "cartpole": (cartpole, cartpole.CartPole,
                     np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-0.3, 0.3, n), rng.uniform(-0.5, 0.5, n),
                                      rng.uniform(-0.5, 0.5, n)]),
                     rng.uniform(-12, 12, (steps, n)), (2, 0, 0)),  # beyond the force limit too
        "ball": (ball_interception_model, BallInterception,
                 np.column_stack([rng.uniform(0.2, 3.0, n), rng.uniform(-0.3, 0.3, n)]),
                 rng.uniform(-3, 3, (steps, n)), (8, 0, 0)),  # drives into the ball: contacts
    }
    for name, (module, plant_class, starts, controls, bare) in cases.items():
        full = plant_class()
        stripped_xml = tmp_path / f"{name}.xml"
        stripped_xml.write_text(_strip_scenery(module.XML_PATH.read_text()))
        with monkeypatch.context() as m:
            m.setattr(module, "XML_PATH", stripped_xml)
            if module is cartpole:
                m.setattr(cartpole, "place_scenery", lambda model, params: None)  # its markers are gone
            stripped = plant_class()
        assert (full.model.ncam, full.model.nlight) != (0, 0)
        # the stripped model is the physics alone: cart and pole / floor, robot (4), two rollers and ball
        assert (stripped.model.ngeom, stripped.model.ncam, stripped.model.nlight) == bare
        got = _random_control_states(full, starts, controls)
        want = _random_control_states(stripped, starts, controls)
        assert np.isfinite(want).all()
        assert np.array_equal(got, want), name  # bit for bit


# ------------------------------------------------------------------------------------------ play
def _play(capsys, *argv) -> dict:
    play.main([str(a) for a in argv])
    lines = capsys.readouterr().out.strip().splitlines()
    return {"header": lines[0], **dict(line.split(": ", 1) for line in lines[1:])}


def _evaluate(exp, theta, horizon: int, start=START) -> float:
    return float(evaluate(exp.plant, exp.controller, np.asarray(theta)[None], np.asarray(start)[None],
                          horizon).returns[0])


@pytest.mark.slow
def test_play_prints_the_imitations_return(cart, capsys, tmp_path):
    exp, initial = cart
    path = tmp_path / "initial.json"
    path.write_bytes(json_bytes(initial))
    out = _play(capsys, "--policy", path, "--horizon", 100)
    assert float(out["return"]) == _evaluate(exp, initial["theta"], 100)
    assert out["steps"] == "100" and out["outcome"] in ("reached target", "did not reach the target")
    horizon = exp.learner()[1].horizon
    out = _play(capsys, "--policy", path, "--start", "0.5,0.05")  # default horizon: the learner's
    assert float(out["return"]) == _evaluate(exp, initial["theta"], horizon)
    # reward -1 for every step whose state is outside the target region: all steps before the one that
    # first reaches it (state k is reached by step k), none after (it stays there, in_target_at_end)
    assert out["outcome"] == "reached target" and out["in_target_at_end"] == "True"
    assert float(out["return"]) == -(int(out["target_step"]) - 1)


@pytest.mark.slow
def test_play_with_a_video(cart, capsys, tmp_path):
    exp, initial = cart
    path = tmp_path / "initial.json"
    path.write_bytes(json_bytes(initial))
    video = tmp_path / "clip.gif"
    out = _play(capsys, "--policy", path, "--horizon", 10, "--video", video, "--size", "64x48")
    assert out["video"].startswith(f"{video} (11 frames, 64x48, 50 fps, {video.stat().st_size} bytes")
    assert float(out["return"]) == _evaluate(exp, initial["theta"], 10)


@pytest.mark.slow
def test_play_takes_hydra_style_arguments(cart, capsys, tmp_path):
    """``policy=... video=... start=[...]`` as the issue writes them, the same episode as the flags."""
    exp, initial = cart
    path = tmp_path / "initial.json"
    path.write_bytes(json_bytes(initial))
    video = tmp_path / "clip.gif"
    out = _play(capsys, f"policy={path}", "horizon=10", f"video={video}", "size=64x48", "start=[0.5,0.05]")
    assert out["video"].startswith(f"{video} (11 frames, 64x48")
    assert float(out["return"]) == _evaluate(exp, initial["theta"], 10, start=[0.5, 0.05])
    assert play.hydra_style(["policy=a.json", "policy.sigma=2", "+x=1", "~y", "--run", "3", "video=v.gif"]) == [
        "--policy", "a.json", "--override", "policy.sigma=2", "--override", "+x=1", "--override", "~y",
        "--run", "3", "--video", "v.gif"]
    with pytest.raises(SystemExit) as exit_info:  # a config override in Hydra's form is checked as a stage's
        play.main([f"policy={path}", "learner.alpha=abc"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err.startswith("error: cartpole.learners.reg.alpha (given as learner.alpha)")


@pytest.mark.slow
def test_play_a_history_a_job_directory_and_a_policy_file(cart, capsys, tmp_path):
    exp, initial = cart
    learner = dataclasses.replace(exp.learner()[1], updates=1, trials_per_update=4, horizon=40)
    hist = train(exp.plant, exp.controller, initial["theta"], exp.start, learner, 0, [0, 1])
    job = tmp_path / "job"
    (job / ".hydra").mkdir(parents=True)
    (job / "history.npz").write_bytes(npz_bytes(hist.arrays()))
    out = _play(capsys, "--policy", job / "history.npz", "--run", 1, "--update", -1, "--horizon", 40)
    assert float(out["return"]) == _evaluate(exp, hist.theta[1, -1], 40)
    # noise-free cart-pole: the training evaluated this theta over the same 40 steps from the same start
    assert f"evaluation return {float(hist.eval_reward[1, -1])!r}" in out["header"]

    overrides = ["cartpole.policy.sigma=2"]
    (job / ".hydra" / "overrides.yaml").write_text(json.dumps(overrides))
    _, cfg = _experiment(overrides=overrides)
    OmegaConf.save(cfg, job / ".hydra" / "config.yaml")
    out = _play(capsys, "--policy", job, "--horizon", 40)  # run 0, last update
    assert float(out["return"]) == _evaluate(exp, hist.theta[0, -1], 40)

    record = exp.policy_record(hist.theta[0, -1], {"stage": "test"})
    policy_file.write(tmp_path / "run_00.json", record)
    out = _play(capsys, "--policy", tmp_path / "run_00.json", "--horizon", 40)
    assert float(out["return"]) == _evaluate(exp, hist.theta[0, -1], 40)

    cfg.cartpole.policy.degrees = [4, 4]  # the job recorded another controller: refused
    OmegaConf.save(cfg, job / ".hydra" / "config.yaml")
    with pytest.raises(SystemExit) as exit_info:
        play.main(["--policy", str(job)])
    assert exit_info.value.code == 1
    assert "cartpole.policy composed from" in capsys.readouterr().err


@pytest.mark.parametrize("argv, status, message", [
    (["--policy", "no/such/initial.json"], 1, "error: play: --policy no/such/initial.json does not exist"),
    (["--video", "clip.mp4"], 2, "error: --video clip.mp4: must end in .gif"),
    (["--start", "0.5,x"], 2, "error: --start must be comma-separated numbers"),
    (["--override", "learner.alpha=abc"], 2, "error: cartpole.learners.reg.alpha (given as learner.alpha)"),
])
@pytest.mark.slow
def test_play_errors_are_one_line(cart, capsys, tmp_path, argv, status, message):
    path = tmp_path / "initial.json"
    path.write_bytes(json_bytes(cart[1]))
    args = argv if argv[0] == "--policy" else ["--policy", str(path), *argv]
    with pytest.raises(SystemExit) as exit_info:
        play.main(args)
    err = capsys.readouterr().err
    assert exit_info.value.code == status
    assert err.startswith(message) and err.count("\n") == 1, err
