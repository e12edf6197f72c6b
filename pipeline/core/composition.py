"""The one place a config is made: ``conf/`` composed (:func:`compose_config`) and typed (:func:`load`).

Hydra's compose API with one-line errors, the experiment shorthand (``learner.alpha`` ->
``<exp>.learners.<variant>.alpha``, :func:`expand_shorthand`), the resolvers that ``conf/`` uses,
and the check of a single run's config before Hydra starts (:func:`_precheck`).
"""

from __future__ import annotations

import re
from typing import Any, cast

from pipeline import experiments
from pipeline.core import composition_cache, yaml_loader
from pipeline.core.config import ConfigError, RunConfig, plain, typed
from pipeline.core.io import ROOT

CONF = ROOT / "conf"
SECTIONS = ("plant", "policy", "learner", "learners", "train", "demo", "imitate", "generalise", "anchor",
            "evaluate")
_SHORT = re.compile(r"^([+~]{0,2})(" + "|".join(SECTIONS) + r")([.=])")
def default_variant(exp: str, argv: list) -> str | None:
    """The learner a hand run trains: ``variant=`` if given, else the experiment's first learner."""
    for arg in argv:
        if arg.startswith("variant=") and arg.split("=", 1)[1] not in ("", "null"):
            return arg.split("=", 1)[1]
    cfg = compose_config([f"exp={exp}"])
    names = list(cfg[exp]["learners"]) if exp in cfg and "learners" in cfg[exp] else []
    return names[0] if names else None


def expand_shorthand(argv: list) -> tuple[list, dict]:
    """``learner.alpha=0`` means ``<exp>.learners.<variant>.alpha=0``, ``policy.sigma=1`` ``<exp>.policy.sigma=1``.

    Returns the expanded arguments and a map from each expanded key to the one typed.
    """
    exp = "cartpole"
    for arg in argv:
        if arg.startswith("exp="):
            exp = arg.split("=", 1)[1]
    out, typed_as = [], {}
    variant = None
    for arg in argv:
        match = _SHORT.match(arg)
        if not match:
            out.append(arg)
            continue
        prefix = f"{exp}."
        if match.group(2) == "learner":
            variant = variant or default_variant(exp, argv)
            if variant is not None and any(c in variant for c in ",()[]*"):
                raise ConfigError(f"{arg.split('=', 1)[0]}: the learner. shorthand needs one variant, got "
                                  f"variant={variant}; with a sweep over variants write the full keys "
                                  f"{exp}.learners.<name>.<key>")
            prefix = f"{exp}.learners.{variant}"
            # re.sub calls the lambda at once, in this iteration: no late binding
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(3)}", arg)  # noqa: B023
        else:
            # re.sub calls the lambda at once, in this iteration: no late binding
            new = _SHORT.sub(lambda m: f"{m.group(1)}{prefix}{m.group(2)}{m.group(3)}", arg)  # noqa: B023
        out.append(new)
        typed_as[new.split("=", 1)[0].lstrip("+~")] = arg.split("=", 1)[0].lstrip("+~")
    return out, typed_as


def _precheck(argv: list) -> None:
    """Compose and type a single run's config before Hydra starts, so that a mistake is one line and
    Hydra creates no run directory. A multirun's jobs are checked by each job (``task``).

    It composes exactly the overrides Hydra's run composes next, its own included (``hydra.run.dir=``,
    ``hydra.job.name=``), so that the stage can hand Hydra this composition (:func:`pipeline.core.app.stage`)."""
    takes_value = ("--config-dir", "-cd", "--config-name", "-cn", "--config-path", "-cp", "--info", "-i",
                   "--experimental-rerun", "--package", "-p")
    _check_overrides([arg for i, arg in enumerate(argv)
                      if not (arg.startswith("-") or (i > 0 and argv[i - 1] in takes_value))])
    if any(a.startswith("-") for a in argv):
        return  # multirun, --help, --cfg, --config-dir ...: Hydra's own handling
    load(compose_config(argv))


def compose_config(overrides=()):
    """``conf/`` composed with ``overrides`` (Hydra's compose API: no run directory, no logging set up).

    The one call of Hydra's compose API in the pipeline: every stage's check before Hydra starts, the
    shorthand's default learner, ``python -m pipeline.tools.compose``, ``play``, ``bench`` and the studies'
    rebuilt jobs compose ``conf/`` here.

    Raises
    ------
    ConfigError
        One line for what Hydra or OmegaConf refused: an option a group does not have (naming the
        group and its options), a key the config does not have, a malformed override.
    """
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    overrides = list(overrides)
    _check_overrides(overrides)
    _register_resolvers()
    try:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose(config_name="config", overrides=overrides)
    except (HydraException, OmegaConfBaseException, ValueError) as err:
        raise ConfigError(_composition_error(err, overrides)) from None


def _check_overrides(overrides: list) -> None:
    """Raise ConfigError quoting the first override Hydra's grammar does not parse."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    parser = OverridesParser.create()
    for arg in overrides:
        try:
            parser.parse_overrides([arg])
        except HydraException as err:
            raise ConfigError(f"override {arg!r} is malformed: {' '.join(str(err).split())}") from None


def _group_options(group: str) -> list:
    """The options of the config group ``group`` of ``conf/`` (its YAML files), [] if it is none."""
    folder = CONF / group
    return sorted(p.stem for p in folder.glob("*.yaml")) if folder.is_dir() else []


def _composition_error(err: Exception, overrides: list) -> str:
    """Hydra's or OmegaConf's error as one line naming the key (or group) as typed."""
    from hydra.errors import MissingConfigException

    text = " ".join(str(err).split())
    typed_keys = [o.split("=", 1)[0].lstrip("+~") for o in overrides]
    missing = getattr(err, "missing_cfg_file", None) if isinstance(err, MissingConfigException) else None
    if missing and "/" in missing:
        group, option = missing.rsplit("/", 1)
        key = next((k for k in typed_keys if k.split("@", 1)[0] == group), group)
        options = list(cast(MissingConfigException, err).options or []) or _group_options(group)
        return f"{key}: no option {option!r}" + (f"; options: {', '.join(options)}" if options else "")
    unknown = re.match(r"Could not override '([^']+)'", text)
    if unknown:
        key = unknown.group(1)
        if "No match in the defaults list" in text and _group_options(key):
            return (f"{key}: a config group with no default here; add one with +{key}=<option> (options: "
                    f"{', '.join(_group_options(key))})")
        return (f"{key} is not a config key (`python -m pipeline.stages.<stage> --help`; "
                "docs/configuration.md)")
    return text.split(" Config search path:", 1)[0]


def load(cfg, only_run_experiment: bool = False, no_experiment: bool = False,
         own_code_only: bool = False) -> tuple[RunConfig, dict]:
    """The whole composed config, typed: the run keys and every experiment's section.

    With ``only_run_experiment``, only the section of ``exp`` is typed (and only its module
    imported): what a stage of one experiment runs on, so that its import closure, and so its
    ``dvc.yaml`` deps, hold no other experiment's code. The others are checked by
    ``python -m pipeline.tools.compose --check`` (``make repro``) and by every hand run.
    """
    root = plain(cfg)
    if not isinstance(root, dict):
        raise ConfigError(f"the config must be a mapping, got {type(root).__name__}")
    fields = set(RunConfig.__dataclass_fields__)
    # the experiments are the sections of the composed config (a mapping with a plant), not a list read from conf/
    names = [k for k, v in root.items() if k not in fields and isinstance(v, dict) and "plant" in v]
    unknown = sorted(set(root) - fields - set(names))
    if unknown:
        raise ConfigError(f"{unknown[0]} is not a config key (top-level keys: "
                          f"{', '.join(list(RunConfig.__dataclass_fields__) + names)}; an experiment's section "
                          "has a plant)")
    run = typed(RunConfig, {k: v for k, v in root.items() if k not in names}, "")
    if run.exp not in names:
        raise ConfigError(f"exp must be one of {', '.join(names)}, got {run.exp!r}")
    wanted = [n for n in names if (not only_run_experiment or n == run.exp)
              and not (own_code_only and experiments.is_configured(n))]
    sections = {} if no_experiment else {n: experiments.experiment_class(n).parse(root[n], n) for n in wanted}
    configured = [n for n in names if experiments.is_configured(n)]
    for n in configured:
        if n not in run.configured:
            raise ConfigError(f"configured.{n} is missing: conf/experiment/{n}.yaml has no module of its own, so its "
                              f"defaults list must begin with `- /registry@_global_.configured.{n}: configured` "
                              "(dvc.yaml's model stages run over the keys of configured)")
    for n, entry in run.configured.items():
        if n not in configured:
            raise ConfigError(f"configured.{n}: {n!r} is not an experiment without a module of its own "
                              f"({', '.join(configured) or 'there is none'}); its registry line names another "
                              "experiment")
        if not isinstance(entry, dict) or set(entry) != {"kind", "model_file"} or entry["kind"] != "configured":
            raise ConfigError(f"configured.{n} must be the registry entry {{kind: configured, model_file: ...}} "
                              f"(conf/registry/configured.yaml), got {entry!r}")
        if n in sections:  # the model stages' dvc.yaml deps name the file the plant reads
            from pipeline.experiments.configured import tracked_model_file

            model = sections[n].plant.model
            expected = tracked_model_file(model)
            if entry["model_file"] != expected:
                raise ConfigError(f"configured.{n}.model_file is {entry['model_file']!r}, but {n}.plant.model "
                                  f"({model}) is the file {expected}: recompose params.yaml "
                                  "(python -m pipeline.tools.compose), so that dvc.yaml's deps name the file the plant "
                                  "reads")
    own = [n for n in names if not experiments.is_configured(n)]
    for n in own:
        if n not in run.modules:
            raise ConfigError(f"modules.{n} is missing: pipeline/experiments/{n}.py makes {n} an experiment with a "
                              f"module of its own, so its defaults list must begin with "
                              f"`- /registry@_global_.modules.{n}: {n}` (conf/registry/{n}.yaml; dvc.yaml's "
                              "demonstrate, imitate, train and evaluate run over it)")
    for n, entry in run.modules.items():
        if n not in own:
            raise ConfigError(f"modules.{n}: {n!r} is not an experiment with a module of its own "
                              f"({', '.join(own) or 'there is none'})")
        plant = entry.get("plant") if isinstance(entry, dict) else None
        if not isinstance(entry, dict) or set(entry) != {"kind", "plant"} or entry["kind"] != "module" \
                or not isinstance(plant, str) or not (ROOT / "zpolicy" / "plants" / plant / "__init__.py").is_file():
            raise ConfigError(f"modules.{n} must be the registry entry {{kind: module, plant: <a package of "
                              f"zpolicy/plants/>}} (conf/registry/{n}.yaml), got {entry!r}")
    want: Any  # the trained/evaluated mapping, then per configured experiment its entry (or None)
    for mapping, step in (("trained", None), ("evaluated", "evaluate")):  # what the resolver derives from conf/
        want = {k: v for k, v in plain(_learners(step, _root_=root)).items() if v["experiment"] in sections}
        got = {k: v for k, v in getattr(run, mapping).items() if v.get("experiment") in sections} \
            if all(isinstance(v, dict) for v in getattr(run, mapping).values()) else None
        if got != want:
            raise ConfigError(f"{mapping} is {dict(getattr(run, mapping))!r}, but the learners of the experiments "
                              f"{'with an ' + step + ' section ' if step else ''}are {sorted(want)}: recompose "
                              "params.yaml (python -m pipeline.tools.compose), so that dvc.yaml's stage "
                              f"{'train' if step is None else step} runs exactly them")
    for mapping, step, stage in OPTIONAL_STEPS:  # dvc.yaml's <stage> runs over <mapping>: n iff n configures <step>
        listed = getattr(run, mapping)
        for n in configured:
            if n in sections:
                want = {"model_file": run.configured.get(n, {}).get("model_file")} \
                    if getattr(sections[n], step) is not None else None
                if listed.get(n) != want:
                    raise ConfigError(f"{mapping}.{n} is {listed.get(n)!r}, but {n}.{step} is "
                                      f"{'set' if want else 'null'}: recompose params.yaml (python -m "
                                      f"pipeline.tools.compose), so that dvc.yaml's stage {stage} runs exactly the "
                                      "experiments that configure it")
        for n in listed:
            if n not in configured:
                raise ConfigError(f"{mapping}.{n}: {n!r} is not a configured experiment "
                                  f"({', '.join(configured) or 'there is none'})")
    if run.variant is not None and run.exp in sections and run.variant not in sections[run.exp].learners:
        raise ConfigError(f"variant {run.variant!r} is not one of {run.exp}.learners: "
                          f"{', '.join(sections[run.exp].learners)}")
    return run, sections


# (params.yaml mapping, the configured experiments' optional section, the dvc.yaml stage that runs over the mapping)
OPTIONAL_STEPS = (("generalised", "generalise", "generalise_model"), ("referenced", "references", "references_model"))


def _help_experiments(*, _root_) -> str:
    """``${zpolicy_experiments:}`` in ``--help``: every experiment of the registry and its learners."""
    rows = []
    for n in experiments.names():
        section = _root_.get(n) or {}
        learners = ", ".join(section.get("learners", {}) or {}) or "none"
        kind = "configured, conf/experiment/" + n + ".yaml" if experiments.is_configured(n) else "its own module"
        rows.append(f"{n} ({kind}; learners {learners})")
    return "\n".join(f"{'':29}{r}" for r in rows).lstrip()


def _model_file(*, _parent_, _root_):
    """``${zpolicy_model_file:}`` in conf/registry/configured.yaml: the experiment's MJCF as dvc.yaml names it.

    The experiment is the key of the registry entry being resolved; None when its section names no
    model (:func:`load` then says what is wrong, in one line).
    """
    from pipeline.experiments.configured import tracked_model_file

    section = _root_.get(_parent_._key())
    plant = section.get("plant") if hasattr(section, "get") else None
    spec = plant.get("model") if hasattr(plant, "get") else None
    try:
        return tracked_model_file(spec)
    except ValueError:
        return None


def _configuring(step: str, *, _root_):
    """``${zpolicy_configuring:<step>}`` in conf/config.yaml: ``{name: {model_file}}`` of the configured experiments
    whose section sets ``<step>`` (not null), for the foreach of that step's dvc.yaml stage (DVC cannot filter)."""
    out = {}
    registry = _root_.get("configured")
    for name in (registry.keys() if hasattr(registry, "keys") else ()):
        section = _root_.get(name)
        if hasattr(section, "get") and section.get(step) is not None:
            out[str(name)] = {"model_file": registry[name].get("model_file")}
    from omegaconf import OmegaConf

    return OmegaConf.create(out)  # a container: OmegaConf.resolve (DVC's Hydra mode) refuses a plain dict


def _learners(step: str | None = None, *, _root_):
    """``${zpolicy_learners:[<step>]}`` in conf/config.yaml: ``{<name>-<learner>: {experiment, variant, plant}}``
    for every learner of the experiments in ``modules`` (with ``<step>``: of those whose section sets it), for the
    foreach of dvc.yaml's train (evaluate); ``plant`` is the experiment's registry entry's."""
    out = {}
    registry = _root_.get("modules")
    for name in (registry.keys() if hasattr(registry, "keys") else ()):
        section = _root_.get(name)
        learners: Any = section.get("learners") if hasattr(section, "get") else None
        if not hasattr(learners, "keys") or (step is not None and section.get(step) is None):
            continue
        plant = registry[name].get("plant") if hasattr(registry[name], "get") else None
        for learner in learners.keys():
            out[f"{name}-{learner}"] = {"experiment": str(name), "variant": str(learner), "plant": plant}
    from omegaconf import OmegaConf

    return OmegaConf.create(out)


def _register_resolvers() -> None:
    from omegaconf import OmegaConf

    if not OmegaConf.has_resolver("zpolicy_experiments"):
        OmegaConf.register_new_resolver("zpolicy_experiments", _help_experiments)
    if not OmegaConf.has_resolver("zpolicy_model_file"):
        OmegaConf.register_new_resolver("zpolicy_model_file", _model_file)
    if not OmegaConf.has_resolver("zpolicy_configuring"):
        OmegaConf.register_new_resolver("zpolicy_configuring", _configuring)
    if not OmegaConf.has_resolver("zpolicy_learners"):
        OmegaConf.register_new_resolver("zpolicy_learners", _learners)


def _as_typed(text: str, typed_as: dict) -> str:
    """Name the key as the user typed it too (``learner.alpha``) when the shorthand expanded it
    (:func:`expand_shorthand`'s ``typed_as``): a stage's errors and ``play``'s."""
    for full, short in typed_as.items():
        if short == full or full not in text:
            continue
        if f"'{full}=" in text:  # a quoted override: show it as typed, and its full key
            text = text.replace(f"'{full}=", f"'{short}=", 1)
            return text.replace(" is malformed:", f" is malformed (full key {full}):", 1)
        return re.sub(re.escape(full) + r"(?![=\w])", f"{full} (given as {short})", text, count=1)
    return text


# registered on import, so that any composition of conf/ after importing the pipeline resolves them
# (Hydra's own compose API in the tests, a multirun's jobs); and so is the YAML loader every composition reads its
# files with (OmegaConf's, on libyaml, each text loaded once per process: pipeline.core.yaml_loader), and the keeping
# of compositions (each composition of conf/ made once per process for the same inputs: pipeline.core.composition_cache)
_register_resolvers()
yaml_loader.install()
composition_cache.install(CONF)
