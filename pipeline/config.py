"""From the composed config to library objects, with a strict schema: unknown keys are errors."""

from __future__ import annotations

import dataclasses

from omegaconf import DictConfig, ListConfig, OmegaConf

from zpolicy.controllers import SumController
from zpolicy.learn import LearnerConfig

TOP_KEYS = {"seed", "workers", "progress", "exp", "variant", "profile", "cartpole", "robot"}
EXPERIMENTS = ("cartpole", "robot")

# Keys of each experiment section (beyond plant/policy/learner, checked against the dataclasses).
SECTION_KEYS = {
    "cartpole": {
        "plant", "policy", "learner", "demo", "imitate", "train", "anchor", "generalise",
    },
    "robot": {"plant", "policy", "learner", "demo", "imitate", "train", "evaluate"},
}
SUB_KEYS = {
    ("cartpole", "demo"): {"start", "horizon", "gains"},
    ("cartpole", "imitate"): {"ridge"},
    ("cartpole", "train"): {"runs", "start", "variants"},
    ("cartpole", "anchor"): {"q", "r"},
    ("cartpole", "generalise"): {"positions", "angles", "horizon"},
    ("robot", "imitate"): {"ridge"},
    ("robot", "train"): {"runs", "start", "variants"},
    ("robot", "demo"): {"cruise_speed", "creep_speed", "brake_gain", "hand_rate", "reaction_delay", "jitter_std",
                        "jitter_time", "max_time"},
    ("robot", "evaluate"): {"trials"},
}
POLICY_KEYS = {"degrees", "sigma", "mode"}


class ConfigError(ValueError):
    """A malformed configuration: names the key and what was expected."""


def to_dict(node):
    if isinstance(node, (DictConfig, ListConfig)):
        return OmegaConf.to_container(node, resolve=True)
    return node


def strict(node, allowed, where: str) -> dict:
    node = to_dict(node)
    if not isinstance(node, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(node).__name__}")
    unknown = sorted(set(node) - set(allowed))
    if unknown:
        raise ConfigError(f"unknown config key(s) {', '.join(where + '.' + k for k in unknown)}; "
                          f"allowed: {', '.join(sorted(allowed))}")
    return node


def check(cfg) -> dict:
    """Check the whole composed config; return it as a plain dict."""
    root = strict(cfg, TOP_KEYS, "<root>")
    for name in EXPERIMENTS:
        if name in root:
            exp = strict(root[name], SECTION_KEYS[name], name)
            for (e, section), keys in SUB_KEYS.items():
                if e == name and section in exp:
                    strict(exp[section], keys, f"{name}.{section}")
            if "policy" in exp:
                strict(exp["policy"], POLICY_KEYS, f"{name}.policy")
            if "learner" in exp:
                strict(exp["learner"], {f.name for f in dataclasses.fields(LearnerConfig)}, f"{name}.learner")
    if root.get("exp") not in EXPERIMENTS:
        raise ConfigError(f"exp must be one of {EXPERIMENTS}, got {root.get('exp')!r}")
    if root.get("seed") is None or not isinstance(root["seed"], int) or root["seed"] < 0:
        raise ConfigError(f"seed must be an int >= 0, got {root.get('seed')!r}")
    return root


def experiment(cfg, name: str | None = None) -> dict:
    root = check(cfg)
    name = name or root["exp"]
    if name not in root:
        raise ConfigError(f"the config has no section for experiment {name!r}")
    return root[name]


def _dataclass(cls, node: dict, where: str):
    names = {f.name for f in dataclasses.fields(cls)}
    strict(node, names, where)
    try:
        return cls(**node)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where}: {err}") from err


def make_plant(node: dict):
    node = dict(node)
    kind = node.pop("kind", None)
    if kind == "cartpole":
        from zpolicy.plants.cartpole import CartPole, CartPoleParams

        return CartPole(_dataclass(CartPoleParams, node, "plant"))
    if kind == "ball_interception":
        from zpolicy.plants.ball_interception import BallInterception, BallInterceptionParams

        return BallInterception(_dataclass(BallInterceptionParams, node, "plant"))
    raise ConfigError(f"plant.kind must be 'cartpole' or 'ball_interception', got {kind!r}")


def make_controller(node: dict) -> SumController:
    node = strict(node, POLICY_KEYS, "policy")
    try:
        return SumController(tuple(node["degrees"]), float(node["sigma"]), node["mode"])
    except (TypeError, ValueError, KeyError) as err:
        raise ConfigError(f"policy: {err}") from err


def make_learner(exp: dict, variant: str | None = None) -> LearnerConfig:
    node = dict(exp["learner"])
    if variant is not None:
        variants = exp.get("train", {}).get("variants", {}) or {}
        if variant not in variants:
            raise ConfigError(f"variant {variant!r} is not one of train.variants: {sorted(variants)}")
        over = variants[variant] or {}
        strict(over, set(node), f"train.variants.{variant}")
        node.update(over)
    return _dataclass(LearnerConfig, node, "learner")
