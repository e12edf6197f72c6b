"""Watch a controller: one noise-free episode of a policy, its return and outcome, and optionally a GIF.

``python -m pipeline.tools.play policy=SOURCE [exp=NAME] [run=R] [update=U] [start=[x,angle]] [horizon=N]
[video=out.gif] [size=320x240] [fps=F] [KEY=VALUE ...]``

Arguments read as a Hydra app's do: ``key=value``, where the keys above are play's own and every other
``key=value`` (or ``+key=value``, ``~key``) is a config override as for any stage
(``policy.sigma=2``, ``robot.plant.capture_rule=proximity``). The same as flags: ``--policy SOURCE``,
``--video out.gif``, ``--start x,angle``, ..., ``--override KEY=VALUE ...``.

SOURCE is one of

- an imitation, ``initial.json`` (stage imitate), e.g. ``data/cartpole/initial.json``;
- a policy file (:mod:`zpolicy.policy_file`), e.g. ``data/cartpole/train/reg/policies/run_03.json``,
  checked against the experiment, degrees, mode and plant (``Experiment.check_policy``);
- a learning history, ``history.npz`` (stage train): the policy of run ``--run`` (its seed index,
  default 0) after update ``--update`` (default -1, the last; 0 is the imitation);
- a folder holding ``history.npz``: a DVC output folder (``data/cartpole/train/reg``), or a Hydra run
  or sweep job directory (``multirun/studies/sigma/2``), whose experiment is rebuilt from today's
  ``conf/`` with the job's overrides (``.hydra/overrides.yaml``) and refused if its plant or policy
  section differs from the one the job recorded (``.hydra/config.yaml``).

The experiment (``--exp``; default: the policy file's or the job's, else ``cartpole``) comes from
``conf/`` composed with ``--override`` (the stages' shorthand works: ``--override policy.sigma=2``),
checked like every stage's config. The episode starts at ``--start`` (default ``<exp>.train.start``;
checked by the plant, ``MujocoPlant.check_starts``: a cart-pole start inside the failure limits)
and runs ``--horizon`` steps (default the horizon of the learner ``variant``, the experiment's first
unless ``--override variant=...``: the length of the training's evaluation episodes), without
exploration or sensor noise. Printed: the source, the return, the
outcome and the task's times (``Experiment.episode_outcome``), and with ``--video`` the GIF's path,
frame count, pixel size and bytes (:mod:`zpolicy.render`; one frame per control step unless
``--fps`` asks for fewer; refused if the file exists).

It is no DVC stage and writes nothing a stage reads: it composes ``conf/`` with Hydra's compose API
(and so writes no Hydra run directory), and its own keys (a policy source, a start, a video) belong to
no stage's config. A mistake in the
arguments or the config is one line ``error: ...`` and exit status 2; a missing or unreadable
input, or a failure while running, one line ``error: play: ...`` and exit status 1.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import cast

import numpy as np

from pipeline import experiments
from pipeline.core import app
from pipeline.core.config import ConfigError, plain
from zpolicy.render import render_episode, write_gif
from zpolicy.rollout import evaluate

JOB_CONFIG = Path(".hydra") / "config.yaml"
JOB_OVERRIDES = Path(".hydra") / "overrides.yaml"
_JOB_SECTIONS = ("plant", "policy")  # what a job's policy needs to run as it was learned


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m pipeline.tools.play", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policy", required=True, metavar="SOURCE",
                   help="initial.json, a policy file, a history.npz or a folder holding one")
    p.add_argument("--exp", help="experiment (default: the policy file's or the job's, else cartpole)")
    p.add_argument("--run", type=int, help="a history's run (seed index; default 0)")
    p.add_argument("--update", type=int, help="a history's update, negative from the end (default -1, the last)")
    p.add_argument("--start", help="start state, comma-separated (default <exp>.train.start)")
    p.add_argument("--horizon", type=int, help="control steps (default the learner's horizon)")
    p.add_argument("--video", metavar="OUT.gif", help="write the episode as a GIF")
    p.add_argument("--size", metavar="WxH", help="video frame size in pixels (default 320x240)")
    p.add_argument("--fps", type=float, help="video frames per second of simulated time (default: every step)")
    p.add_argument("--override", action="extend", nargs="+", default=[], metavar="KEY=VALUE",
                   help="config overrides, as for any stage")
    return p


PLAY_KEYS = ("policy", "exp", "run", "update", "start", "horizon", "video", "size", "fps")


def hydra_style(argv: list[str]) -> list[str]:
    """``argv`` with Hydra-style arguments as flags: ``video=out.gif`` -> ``--video out.gif`` for play's own
    keys (:data:`PLAY_KEYS`; ``start=[0.5,0.05]`` -> ``--start 0.5,0.05``), any other ``key=value``,
    ``+key=value`` or ``~key`` -> ``--override ...``. Flags and their values pass unchanged."""
    out: list[str] = []
    flag_value = False  # the previous token was a flag that takes a value
    for token in argv:
        if flag_value or token.startswith("-"):
            out.append(token)
            flag_value = token.startswith("--") and "=" not in token and token not in ("--help",)
            continue
        key, eq, value = token.partition("=")
        if eq and key in PLAY_KEYS:
            if key == "start":
                value = value.strip().removeprefix("[").removesuffix("]")
            out += [f"--{key}", value]
        elif eq or token.startswith("~"):
            out += ["--override", token]
        else:
            out.append(token)  # argparse names it
    return out


def main(argv=None) -> None:
    args = parser().parse_args(hydra_style(sys.argv[1:] if argv is None else list(argv)))
    try:
        for line in play(args):
            print(line, flush=True)
    except ConfigError as err:
        _fail(f"error: {err}", 2)
    except (FileNotFoundError, FileExistsError, ValueError) as err:
        _fail(f"error: play: {err}", 1)


def _fail(message: str, status: int):
    print(" ".join(message.split()), file=sys.stderr, flush=True)
    raise SystemExit(status)


def play(args):
    """Run the episode of ``args`` (see :func:`parser`); yields the lines to print."""
    video = _video_path(args.video)
    if video is None and (args.size is not None or args.fps is not None):
        raise ConfigError("--size and --fps describe the video: give --video OUT.gif too")
    width, height = _size("320x240" if args.size is None else args.size)
    if args.horizon is not None and args.horizon < 1:
        raise ConfigError(f"--horizon must be an int >= 1, got {args.horizon}")
    source = Path(args.policy)
    if not source.exists():
        raise FileNotFoundError(f"--policy {source} does not exist (an initial.json, a policy file, a history.npz "
                                "or a folder holding history.npz)")
    kind, policy_path, job = _classify(source)
    if kind != "history" and (args.run is not None or args.update is not None):
        raise ConfigError(f"--run and --update pick a policy of a history; --policy {source} is {kind}")
    record = _read_record(policy_path) if kind == "policy file" else None
    exp_name = args.exp or (record.experiment if record is not None else None)
    run, exp, cfg = _experiment(exp_name, job, args.override)
    if job is not None:
        _check_job(job, cfg, run.exp)
    theta, label = _theta(exp, kind, policy_path, record, 0 if args.run is None else args.run,
                          -1 if args.update is None else args.update)
    start = exp.start if args.start is None else _start(exp, args.start)
    horizon = args.horizon if args.horizon is not None else exp.learner(run.variant)[1].horizon

    yield (f"{exp.name}: {label}; start {list(map(float, start))}, {horizon} steps of "
           f"{exp.plant.control_period:g} s")
    if video is None:
        episode = evaluate(exp.plant, exp.controller, theta[None], start[None], horizon, record_state=True)
    else:
        import mujoco

        # the plants' own MJCF name their camera "track"; another model (a configured one) gets MuJoCo's free camera
        camera = "track" if mujoco.mj_name2id(exp.plant.model, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0 else -1
        frames, episode = render_episode(exp.plant, exp.controller, theta, start, horizon, width=width,
                                         height=height, fps=args.fps, camera=camera)
        fps = args.fps if args.fps is not None else 1.0 / exp.plant.control_period
        write_gif(video, frames, fps)
    for key, value in exp.episode_outcome(episode).items():
        yield f"{key}: {_text(value)}"
    if video is not None:
        yield (f"video: {video} ({frames.shape[0]} frames, {width}x{height}, {fps:g} fps, "
               f"{video.stat().st_size} bytes)")


def _text(value) -> str:
    if value is None:
        return "none"
    if isinstance(value, float):
        return repr(value)
    return str(value)


# ------------------------------------------------------------------------------------------ arguments
def _video_path(text: str | None) -> Path | None:
    if text is None:
        return None
    path = Path(text)
    if path.suffix.lower() != ".gif":
        raise ConfigError(f"--video {text}: must end in .gif (the only video format written; MP4 would need an "
                          "encoder such as ffmpeg, which is not a dependency)")
    if not path.parent.is_dir():
        raise ConfigError(f"--video {text}: the folder {path.parent} does not exist")
    if path.exists():
        raise FileExistsError(f"--video {text} already exists; remove it or choose another file")
    return path


def _size(text: str) -> tuple[int, int]:
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match or min(int(match.group(1)), int(match.group(2))) < 1:
        raise ConfigError(f"--size must be WIDTHxHEIGHT in pixels, e.g. 320x240, got {text!r}")
    return int(match.group(1)), int(match.group(2))


def _start(exp, text: str) -> np.ndarray:
    try:
        start = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ConfigError(f"--start must be comma-separated numbers (e.g. 0.5,0.05), got {text!r}") from None
    if not np.all(np.isfinite(start)):
        raise ConfigError(f"--start must be finite, got {text!r}")
    try:
        exp.plant.check_starts(start[None])  # the plant's layout and, e.g., the cart-pole's failure limits
    except ValueError as err:
        raise ConfigError(f"--start {text}: {err}") from None
    return start


# ------------------------------------------------------------------------------------------ the source
def _classify(source: Path) -> tuple[str, Path, Path | None]:
    """(kind, the file holding the policy, the job directory or None)."""
    if source.is_dir():
        history = source / "history.npz"
        if not history.is_file():
            raise FileNotFoundError(f"--policy {source} is a folder without history.npz (a train output folder or a "
                                    "Hydra run/sweep job directory holds one)")
        job = source if (source / JOB_OVERRIDES).is_file() and (source / JOB_CONFIG).is_file() else None
        return "history", history, job
    if source.suffix == ".npz":
        return "history", source, None
    if source.suffix == ".json":
        try:
            doc = json.loads(source.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError) as err:
            raise ValueError(f"--policy {source} is not readable JSON ({err})") from None
        if isinstance(doc, dict) and "format" in doc:
            return "policy file", source, None
        if isinstance(doc, dict) and "theta" in doc and "degrees" in doc:
            return "imitation", source, None
        raise ValueError(f"--policy {source} is neither a policy file (no 'format') nor an imitation "
                         "(initial.json: 'theta' and 'degrees')")
    raise ValueError(f"--policy {source}: expected initial.json, a policy file (.json), a history.npz or a "
                     "folder holding history.npz")


def _read_record(path: Path):
    from zpolicy.policy_file import read

    try:
        return read(path)
    except ValueError as err:
        raise ValueError(f"--policy {path}: {err}") from None


def _theta(exp, kind: str, path: Path, record, run: int, update: int) -> tuple[np.ndarray, str]:
    if kind == "policy file":
        return exp.check_policy(record, str(path)), f"policy file {path}"
    if kind == "imitation":
        try:
            theta = exp.check_initial(json.loads(path.read_text(encoding="utf-8")))
        except ValueError as err:  # an initial.json does not name its experiment
            raise ValueError(f"--policy {path}: {err} (or it is another experiment's imitation: pass --exp)") from None
        return theta, f"imitation {path}"
    history = _read_history(path)
    seeds = [int(s) for s in history.seed_index]
    if run not in seeds:
        raise ValueError(f"--run {run}: {path} holds the runs {seeds}")
    row = seeds.index(run)
    updates = history.theta.shape[1] - 1
    if not -(updates + 1) <= update <= updates:
        raise ValueError(f"--update {update}: {path} has updates 0..{updates} (negative counts from the end)")
    index = update % (updates + 1)
    theta = np.asarray(history.theta[row, index], float)
    if theta.shape != (exp.controller.n_params,):
        raise ValueError(f"{path}'s policies have {theta.size} parameters, the controller of {exp.name}.policy.degrees "
                         f"{list(exp.controller.degrees)} has {exp.controller.n_params}; pass the job directory or "
                         "the --override the history was trained with")
    label = (f"history {path}, run {run}, update {index} of {updates} (training's evaluation return "
             f"{float(history.eval_reward[row, index])!r})")
    return theta, label


def _read_history(path: Path):
    from zpolicy.learn import History

    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
        return History.from_arrays(arrays)
    except (OSError, ValueError, EOFError) as err:
        raise ValueError(f"--policy {path} is not a learning history ({err})") from None


# ------------------------------------------------------------------------------------------ the config
def _experiment(exp_name: str | None, job: Path | None, overrides: list):
    """The typed run keys, the experiment object and the composed config (a plain dict)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parse = OverridesParser.create()
    for arg in overrides:
        if arg.lstrip("+~").startswith(("hydra.", "hydra/")):
            raise ConfigError(f"--override {arg}: play runs no Hydra job; hydra keys do not apply")
        try:
            parse.parse_overrides([arg])
        except HydraException as err:
            raise ConfigError(f"--override {arg!r} is malformed: {' '.join(str(err).split())}") from None
    argv = _job_overrides(job) if job is not None else []
    argv += ([f"exp={exp_name}"] if exp_name else []) + list(overrides)
    expanded, typed_as = app.expand_shorthand(argv)
    try:
        cfg = cast(dict, plain(app.compose_config(expanded)))  # a DictConfig's: a mapping
        run, sections = app.load(cfg)
    except ConfigError as err:
        raise ConfigError(app._as_typed(str(err), typed_as)) from None
    return run, experiments.get(run.exp)(sections[run.exp], run.seed), cfg


def _job_overrides(job: Path) -> list:
    import yaml

    try:
        overrides = yaml.safe_load((job / JOB_OVERRIDES).read_text()) or []
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f"{job / JOB_OVERRIDES} is unreadable ({err})") from None
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise ValueError(f"{job / JOB_OVERRIDES} is not a list of overrides")
    return [o for o in overrides if not o.lstrip("+~").startswith("hydra")]


def _check_job(job: Path, composed: dict, exp: str) -> None:
    """The job's recorded plant and policy sections must be those of the rebuilt experiment."""
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        recorded = OmegaConf.to_container(OmegaConf.load(job / JOB_CONFIG), resolve=True)
    except (OSError, ValueError, OmegaConfBaseException) as err:
        raise ValueError(f"{job / JOB_CONFIG} is unreadable ({' '.join(str(err).split())})") from None
    if not isinstance(recorded, dict):
        raise ValueError(f"{job / JOB_CONFIG} is not a config mapping")
    if recorded.get("exp", exp) != exp:
        raise ValueError(f"{job} ran exp={recorded.get('exp')}, this run asks for exp={exp}")
    for section in _JOB_SECTIONS:
        if composed[exp].get(section) != recorded.get(exp, {}).get(section):
            raise ValueError(f"{exp}.{section} composed from {job / JOB_OVERRIDES} (and --override) differs from the "
                             f"one the job recorded in {job / JOB_CONFIG}; its policies ran on that one")


if __name__ == "__main__":
    main()
